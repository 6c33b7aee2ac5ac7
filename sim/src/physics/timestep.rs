//! The time step: the Rayleigh time of the particles and the policy that checks a step
//! against it (the habit of LIGGGHTS's `fix check/timestep/gran`).

use crate::error::SimError;
use crate::physics::material::Material;

/// How the user chose the time step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TimeStep {
    /// A fixed step in seconds.
    Fixed(f64),
    /// A fraction of the Rayleigh time of the smallest, softest particle.
    RayleighFraction(f64),
}

/// Above this fraction of the Rayleigh time a warning is given.
pub const WARN_FRACTION: f64 = 0.30;

/// Rayleigh time from the particle radius: dt_R = pi r sqrt(rho/G) / (0.1631 nu + 0.8766).
pub fn rayleigh_time(radius: f64, material: &Material) -> f64 {
    let g = material.shear_modulus();
    std::f64::consts::PI * radius * (material.density / g).sqrt()
        / (0.1631 * material.poisson_ratio + 0.8766)
}

/// A resolved step: the value in seconds and its fraction of the Rayleigh time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResolvedStep {
    pub dt: f64,
    pub rayleigh: f64,
    pub fraction: f64,
    /// True when the fraction is above [`WARN_FRACTION`]; the host shows a warning.
    pub warn: bool,
}

/// Resolves and checks a time step against the smallest Rayleigh time over the given
/// (radius, material) pairs. Refuses a step above 100 % of it.
pub fn resolve(
    step: TimeStep,
    particles: impl IntoIterator<Item = (f64, Material)>,
) -> Result<ResolvedStep, SimError> {
    let mut worst: Option<(f64, f64)> = None;
    for (r, m) in particles {
        let t = rayleigh_time(r, &m);
        if worst.is_none_or(|(w, _)| t < w) {
            worst = Some((t, r));
        }
    }
    let (rayleigh, radius) = worst.ok_or_else(|| {
        SimError::invalid(
            "time_step",
            "no particle radius is known, so the Rayleigh time cannot be computed",
        )
    })?;
    let dt = match step {
        TimeStep::Fixed(dt) => dt,
        TimeStep::RayleighFraction(f) => {
            if !(f > 0.0 && f.is_finite()) {
                return Err(SimError::invalid(
                    "time_step.rayleigh_fraction",
                    "must be > 0",
                ));
            }
            f * rayleigh
        }
    };
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(SimError::invalid("time_step.dt_s", "must be > 0"));
    }
    let fraction = dt / rayleigh;
    if fraction > 1.0 {
        return Err(SimError::TimeStepTooLarge {
            dt,
            rayleigh,
            percent: 100.0 * fraction,
            radius,
        });
    }
    Ok(ResolvedStep {
        dt,
        rayleigh,
        fraction,
        warn: fraction > WARN_FRACTION,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn glass() -> Material {
        Material::from_shear_modulus(2468.0, 5e7, 0.23)
    }

    #[test]
    fn paper_step_is_a_quarter_of_rayleigh() {
        // NOTES.md: r 0.25 mm, rho 2468, G 5e7, nu 0.23 -> 6.04e-6 s; 1.51e-6 s is 25 %.
        let t = rayleigh_time(0.25e-3, &glass());
        assert!((t - 6.04e-6).abs() / 6.04e-6 < 2e-3, "{t}");
        let s = resolve(TimeStep::Fixed(1.51e-6), [(0.25e-3, glass())]).expect("ok");
        assert!((s.fraction - 0.25).abs() < 0.01);
        assert!(!s.warn);
    }

    #[test]
    fn warns_above_thirty_percent() {
        let s = resolve(TimeStep::RayleighFraction(0.5), [(0.25e-3, glass())]).expect("ok");
        assert!(s.warn);
    }

    #[test]
    fn refuses_above_rayleigh() {
        let err = resolve(TimeStep::Fixed(1e-5), [(0.25e-3, glass())]).expect_err("too big");
        let msg = err.to_string();
        assert!(msg.contains("Rayleigh time"), "{msg}");
        assert!(msg.contains("at most 100 %"), "{msg}");
        assert!(matches!(err, SimError::TimeStepTooLarge { .. }));
    }
}
