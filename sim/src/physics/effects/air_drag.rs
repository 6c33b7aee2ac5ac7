//! Stokes drag of the surrounding gas on each particle, F = -3 pi mu d (v - v_gas): the
//! first plug-in effect. In air (mu = 1.8e-5 Pa s) a 0.5 mm glass particle feels 8.5e-8 N
//! at 1 m/s, about 5 % of its weight; on the Moon, in vacuum, it is absent.

use super::{EffectInfo, Registered};
use crate::error::SimError;
use crate::hooks::BodyForce;
use crate::particles::Particles;
use crate::physics::params::{Bound, Param, Scope, Values};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AirDrag {
    /// Dynamic viscosity of the gas (Pa s).
    pub viscosity: f64,
}

impl Registered for AirDrag {
    const INFO: EffectInfo = EffectInfo {
        name: "air_drag",
        parameters: &[Param {
            name: "viscosity_pa_s",
            scope: Scope::Model,
            bound: Bound::NonNegative,
            default: Some(1.81e-5),
            example: 1.8e-5,
            doc: "dynamic viscosity of the gas (air at 20 °C: 1.81e-5 Pa s)",
        }],
    };

    fn new(params: &Values) -> Result<Self, SimError> {
        Ok(AirDrag {
            viscosity: params.get("viscosity_pa_s")?,
        })
    }
}

impl BodyForce for AirDrag {
    fn name(&self) -> &str {
        Self::INFO.name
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
    use crate::particles::NewParticle;
    use crate::physics::effects;
    use crate::physics::material::{Material, PairCoefficients};
    use crate::physics::params::PartParams;
    use crate::{SimulationBuilder, Vec3};

    #[test]
    fn falling_particle_reaches_stokes_terminal_velocity() {
        // A particle in a very viscous gas reaches v_t = m g / (3 pi mu d) quickly:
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
