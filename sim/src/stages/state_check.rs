//! Catches non-finite or exploding state at the end of a step and names the particle,
//! the step and the likely cause (rapier's quarantine habit).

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
