//! Linear spring-dashpot normal force, LIGGGHTS's `model hooke`: F_n = k_n delta +
//! gamma_n v_n, with the stiffness chosen, per contact, so that a Hertz contact hit at
//! the characteristic velocity v_c would reach the same overlap,
//! k_n = (16/15) sqrt(R*) E* (15 m* v_c^2 / (16 sqrt(R*) E*))^(1/5), and the damping
//! gamma_n = sqrt(4 m* k_n / (1 + (pi / ln e)^2)) = 2 |beta| sqrt(m* k_n) that makes the
//! restitution exactly e at every impact speed (beta of eq. 6).
//!
//! Not the seed paper's law: it is here as the engine's second normal part, a part with
//! a model-wide parameter (`characteristic_velocity_m_s`), and so that a model whose
//! tangential part needs a Hertzian contact is refused behind it.

use super::{
    damping, Bound, Category, Contact, ContactPart, PairInput, Param, PartContext, PartInfo,
    Quantity, Registered, Scope, Slots, Values,
};
use crate::error::SimError;
use crate::physics::material;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hooke {
    /// v_c (m/s).
    characteristic_velocity: f64,
}

/// Its coefficient slots: E* and beta^2 = ln^2 e / (ln^2 e + pi^2).
const E_STAR: usize = 0;
const BETA2: usize = 1;

impl Registered for Hooke {
    const INFO: PartInfo = PartInfo {
        name: "hooke",
        category: Category::Normal,
        parameters: &[
            Param {
                name: "characteristic_velocity_m_s",
                scope: Scope::Model,
                bound: Bound::Positive,
                default: None,
                example: 0.5,
                doc: "impact speed v_c at which the stiffness matches Hertz's",
            },
            damping::RESTITUTION,
        ],
        needs: &[],
        provides: &[Quantity::NormalForce, Quantity::ElasticNormalForce],
        history: 0,
        coefficients: 2,
    };

    fn new(params: &Values) -> Result<Self, SimError> {
        Ok(Hooke {
            characteristic_velocity: params.get("characteristic_velocity_m_s")?,
        })
    }
}

impl ContactPart for Hooke {
    fn info(&self) -> &'static PartInfo {
        &Self::INFO
    }

    fn pair_coefficients(&self, pair: &PairInput<'_>, out: &mut [f64]) -> Result<(), SimError> {
        let beta = damping::beta(pair.values.get("restitution")?);
        out[E_STAR] = material::equivalent_youngs_modulus(pair.a, pair.b);
        out[BETA2] = beta * beta;
        Ok(())
    }

    fn apply(&self, _ctx: &PartContext, contacts: &mut [Contact], at: Slots) {
        let vc2 = self.characteristic_velocity * self.characteristic_velocity;
        for c in contacts {
            let k = &c.coefficients[at.coefficients..];
            let g = c.geometry;
            let se = g.r_eff.sqrt() * k[E_STAR];
            let kn = 16.0 / 15.0 * se * (15.0 * g.m_eff * vc2 / (16.0 * se)).powf(0.2);
            let gamma = (4.0 * g.m_eff * kn * k[BETA2]).sqrt();
            c.fn_elastic = kn * g.overlap;
            c.fn_total = c.fn_elastic + gamma * g.vn;
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::particles::NewParticle;
    use crate::physics::contact::{ModelSpec, PartChoice};
    use crate::physics::material::{Material, PairCoefficients};
    use crate::physics::timestep::TimeStep;
    use crate::{SimulationBuilder, Vec3};

    /// Two equal spheres meeting head on at `speed` each way: the ratio of their speeds
    /// after and before.
    fn restitution(e: f64, speed: f64) -> f64 {
        let mut b = SimulationBuilder::new();
        let glass = b.material(Material::from_shear_modulus(2500.0, 5e7, 0.25));
        b.pair(
            glass,
            glass,
            PairCoefficients {
                restitution: e,
                friction: 0.0,
                rolling_friction: 0.0,
            },
        );
        let mut normal = PartChoice::named("hooke");
        normal
            .params
            .insert("characteristic_velocity_m_s".into(), 0.5);
        b.model(ModelSpec {
            normal,
            tangential: None,
            rolling: None,
            cohesion: None,
        });
        b.gravity(Vec3::zeros());
        b.time_step(TimeStep::RayleighFraction(0.02));
        let r = 1e-3;
        for (x, v) in [(-1.01 * r, speed), (1.01 * r, -speed)] {
            b.particle(NewParticle {
                pos: Vec3::new(x, 0.0, 0.0),
                vel: Vec3::new(v, 0.0, 0.0),
                omega: Vec3::zeros(),
                radius: r,
                material: glass,
            });
        }
        let mut sim = b.build().expect("valid");
        let flight = 0.02 * r / speed;
        sim.run_until(20.0 * flight).expect("stable");
        let v = &sim.world().particles.vel;
        (v.x[1] - v.x[0]) / (2.0 * speed)
    }

    #[test]
    fn restitution_is_e_at_any_impact_speed() {
        // a linear spring-dashpot returns exactly e (the damped oscillator's decay over
        // half a period); the step's discretisation leaves some 1e-3
        for e in [0.3, 0.9] {
            for speed in [0.25, 1.0] {
                let got = restitution(e, speed);
                assert!((got - e).abs() < 3e-3, "e {e} at {speed} m/s: {got}");
            }
        }
    }
}
