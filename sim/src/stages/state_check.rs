//! The state-check stage: catches overlaps beyond belief and non-finite or exploding
//! state at the end of a step, and names the particle, the step and the likely cause
//! (rapier's quarantine habit). The contact stages note the largest overlap as they go
//! ([`Worst`]) and the kicks whether a particle failed the quick check, so the full
//! check runs only when something is wrong.

use crate::error::SimError;
use crate::world::World;

/// Limits beyond which a run is stopped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Largest believable particle speed (m/s).
    pub max_speed: f64,
    /// Largest believable overlap as a fraction of the smaller radius.
    pub max_overlap_fraction: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_speed: 50.0,
            max_overlap_fraction: 0.25,
        }
    }
}

/// Largest overlap / radius seen by a contact stage, and which particle (by id); the
/// first one in stage order wins ties, so it does not depend on threads.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Worst {
    pub fraction: f64,
    pub id: u64,
}

impl Worst {
    /// Notes an overlap of a particle of radius `r`; divides only when it is a new
    /// worst, so the common case costs a multiply.
    #[inline(always)]
    pub fn see(&mut self, overlap: f64, r: f64, id: u64) {
        if overlap > self.fraction * r {
            let fraction = overlap / r;
            if fraction > self.fraction {
                *self = Worst { fraction, id };
            }
        }
    }

    /// Combines with a later stage or chunk.
    pub fn then(self, later: Worst) -> Worst {
        if later.fraction > self.fraction {
            later
        } else {
            self
        }
    }
}

/// Refuses the step if the largest overlap is beyond the limit, or, when a kick found
/// a particle not finite or too fast (`bad`), names it.
pub(crate) fn run(
    world: &World,
    worst: Worst,
    bad: bool,
    limits: &Limits,
    rayleigh_fraction: f64,
) -> Result<(), SimError> {
    if worst.fraction > limits.max_overlap_fraction {
        return Err(overlap_error(
            world,
            worst.id,
            worst.fraction,
            rayleigh_fraction,
        ));
    }
    if bad {
        check_state(world, limits, rayleigh_fraction)?;
    }
    Ok(())
}

/// Checks every particle after the step; `rayleigh_fraction` enters the hint.
pub fn check_state(world: &World, limits: &Limits, rayleigh_fraction: f64) -> Result<(), SimError> {
    let p = &world.particles;
    for i in 0..p.len() {
        let finite = p.pos.get(i).iter().all(|c| c.is_finite())
            && p.vel.get(i).iter().all(|c| c.is_finite())
            && p.omega.get(i).iter().all(|c| c.is_finite());
        if !finite {
            return Err(SimError::Unstable {
                step: world.step,
                time: world.time,
                particle: p.id[i],
                what: "has a non-finite position or velocity".into(),
                cause: format!(
                    "a force blew up: the time step ({:.0} % of the Rayleigh time) is too \
                     large for the stiffness, or a particle has zero radius or mass",
                    100.0 * rayleigh_fraction
                ),
            });
        }
        let speed = p.vel.get(i).norm();
        if speed > limits.max_speed {
            return Err(SimError::Unstable {
                step: world.step,
                time: world.time,
                particle: p.id[i],
                what: format!("moves at {speed:.3e} m/s (limit {} m/s)", limits.max_speed),
                cause: format!(
                    "energy is being created: the time step ({:.0} % of the Rayleigh time) \
                     is too large, particles were inserted overlapping, or a wall moves \
                     faster than intended",
                    100.0 * rayleigh_fraction
                ),
            });
        }
    }
    Ok(())
}

/// Error for an overlap beyond the limit.
pub fn overlap_error(
    world: &World,
    particle: u64,
    fraction: f64,
    rayleigh_fraction: f64,
) -> SimError {
    SimError::Unstable {
        step: world.step,
        time: world.time,
        particle,
        what: format!(
            "overlaps a neighbour or wall by {:.0} % of its radius",
            100.0 * fraction
        ),
        cause: format!(
            "the contacts are too soft for the impact speed, or the time step ({:.0} % of \
             the Rayleigh time) is too large, or particles were placed inside a wall",
            100.0 * rayleigh_fraction
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn worst_keeps_the_first_of_equal_overlaps() {
        let mut w = Worst::default();
        w.see(0.1, 1.0, 5);
        w.see(0.2, 2.0, 6);
        assert_eq!(w.id, 5);
        assert_eq!(
            w.then(Worst {
                fraction: 0.1,
                id: 9
            })
            .id,
            5
        );
        assert_eq!(
            w.then(Worst {
                fraction: 0.2,
                id: 9
            })
            .id,
            9
        );
    }
}
