//! Stokes drag of the surrounding gas on each bead, F = -3 pi mu d (v - v_gas): the first
//! plug-in effect. In air (mu = 1.8e-5 Pa s) a 0.5 mm glass bead feels 8.5e-8 N at
//! 1 m/s, about 5 % of its weight; on the Moon, in vacuum, it is absent.

use crate::error::SimError;
use crate::hooks::BodyForce;
use crate::particles::Particles;
use crate::physics::contact::PartParams;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AirDrag {
    /// Dynamic viscosity of the gas (Pa s).
    pub viscosity: f64,
}

impl AirDrag {
    /// Takes `viscosity_pa_s` (default that of air at 20 °C, 1.81e-5 Pa s).
    pub fn from_params(params: &PartParams) -> Result<Self, SimError> {
        let mut viscosity = 1.81e-5;
        for (k, v) in params {
            match k.as_str() {
                "viscosity_pa_s" => viscosity = *v,
                other => {
                    return Err(SimError::invalid(
                        format!("effects.air_drag.{other}"),
                        "unknown parameter (known: viscosity_pa_s)",
                    ))
                }
            }
        }
        if !(viscosity >= 0.0 && viscosity.is_finite()) {
            return Err(SimError::invalid(
                "effects.air_drag.viscosity_pa_s",
                "must be >= 0",
            ));
        }
        Ok(AirDrag { viscosity })
    }
}

impl BodyForce for AirDrag {
    fn name(&self) -> &str {
        "air_drag"
    }

    fn apply(&self, _time: f64, p: &mut Particles) {
        let k = 3.0 * std::f64::consts::PI * self.viscosity;
        for i in 0..p.len() {
            let d = p.vel.get(i) * (k * 2.0 * p.radius[i]);
            p.force.sub(i, d);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::NewParticle;
    use crate::physics::effects;
    use crate::physics::material::{Material, PairCoefficients};
    use crate::{SimulationBuilder, Vec3};

    #[test]
    fn falling_bead_reaches_stokes_terminal_velocity() {
        // A bead in a very viscous gas reaches v_t = m g / (3 pi mu d) quickly:
        // r = 0.25 mm, rho 2468, mu 0.05 Pa s -> v_t = 6.7e-3 m/s. Tolerance 0.5 %.
        let mut b = SimulationBuilder::new();
        let g = b.material(Material::from_shear_modulus(2468.0, 5e7, 0.23));
        b.pair(
            g,
            g,
            PairCoefficients {
                restitution: 0.5,
                friction: 0.5,
                rolling_friction: 0.0,
            },
        );
        b.particle(NewParticle {
            pos: Vec3::zeros(),
            vel: Vec3::zeros(),
            omega: Vec3::zeros(),
            radius: 0.25e-3,
            material: g,
        });
        let mut sim = b.build().expect("valid");
        let mut params = PartParams::new();
        params.insert("viscosity_pa_s".into(), 0.05);
        sim.add_body_force(effects::build("air_drag", &params).expect("registered"));
        sim.run_until(0.05).expect("stable");
        let p = &sim.world().particles;
        let vt = p.mass[0] * 9.81 / (3.0 * std::f64::consts::PI * 0.05 * 0.5e-3);
        let v = -p.vel.z[0];
        assert!((v - vt).abs() / vt < 5e-3, "{v} vs {vt}");
    }

    #[test]
    fn unknown_effect_and_parameter_are_named() {
        let err = effects::build("magic", &PartParams::new()).expect_err("unknown");
        assert!(err.to_string().contains("air_drag"), "{err}");
        let mut p = PartParams::new();
        p.insert("viscosity".into(), 1.0);
        let err = effects::build("air_drag", &p).expect_err("unknown key");
        assert!(
            err.to_string().contains("effects.air_drag.viscosity"),
            "{err}"
        );
    }
}
