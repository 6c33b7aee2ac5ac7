//! Hertz normal force whose damping can follow the viscoelastic-sphere law
//! (Kuwabara & Kono 1987; Brilliantov, Spahn, Hertzsch & Pöschel 1996), so that the
//! restitution falls with the impact speed, blended with the seed paper's constant-e
//! damping ([`super::hertz`]) by a strength s in [0, 1] (`velocity_dependence`):
//!
//! F_n = (4/3) E* sqrt(R*) delta^(3/2) + (1 - s) F_paper + s F_visco,
//!
//! with F_paper the paper's damping exactly as [`super::hertz`] computes it and
//! F_visco = 2 A E* sqrt(R* delta) v_n = rho A' sqrt(delta) v_n (rho = (4/3) E* sqrt(R*),
//! A' = (3/2) A, A the material's dissipative time constant). Alone, F_visco gives
//! restitution that depends on one dimensionless number,
//!
//! q = A' (rho / m*)^(2/5) v^(1/5):
//!
//! the collision m* delta'' = -rho (delta^(3/2) + A' delta^(1/2) delta') scaled by
//! delta_0 = (m* v^2 / rho)^(2/5) and delta_0 / v is x'' = -(x^(3/2) + q x^(1/2) x'),
//! x(0) = 0, x'(0) = 1, and e(q) is -x' when x is back at zero ([`restitution_at`];
//! for small q, e = 1 - 1.15344 q + 0.79826 q^2 - ..., Schwager & Pöschel 1998). So
//! (1 - e) grows as v^(1/5) for weak dissipation, and e -> 0 for fast impacts.
//!
//! A is not a config value: it is chosen per contact so that a head-on collision at the
//! reference speed v_ref (`reference_speed_m_s`, model-wide) has the pair's configured
//! restitution e. Each pair's q_e with e(q_e) = e is found once, when the pair's
//! coefficients are derived ([`dissipation_for`], by bisection on the integrated
//! collision, not the series, which fails at e ~ 0.5); per contact
//! A' = q_e (m* / rho)^(2/5) v_ref^(-1/5), which makes
//! F_visco = q_e v_ref^(-1/5) ((4/3) E*)^(3/5) (m*^2 / R*)^(1/5) sqrt(R* delta) v_n.
//! With s = 0 the part is [`super::hertz`] to the bit; with s = 1 it is the viscoelastic
//! law alone; in between the restitution at v_ref is near e but not exactly e (the two
//! damping laws grow differently with the overlap).
//!
//! The elastic force is Hertz's, so the part provides the Hertzian contact that
//! Mindlin's tangential part needs; like [`super::hertz`] it acts on the signed normal
//! velocity, and [`restitution_at`] ends the collision where the engine does: when the
//! overlap is back at zero, the force left unclamped.

use super::hertz::{Hertz, DAMP_N, E_STAR};
use super::{
    damping, Bound, Category, Contact, ContactPart, PairInput, Param, PartContext, PartInfo,
    Quantity, Registered, Scope, Slots, Values,
};
use crate::error::SimError;

/// The part: the strength s and the reference speed v_ref (m/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HertzViscoelastic {
    velocity_dependence: f64,
    reference_speed: f64,
}

/// Its third coefficient slot (after [`super::hertz`]'s two, laid out as there):
/// q_e v_ref^(-1/5) ((4/3) E*)^(3/5).
pub(crate) const VISCO: usize = 2;

impl Registered for HertzViscoelastic {
    const INFO: PartInfo = PartInfo {
        name: "hertz_viscoelastic",
        category: Category::Normal,
        parameters: &[
            damping::RESTITUTION,
            Param {
                name: "velocity_dependence",
                scope: Scope::Model,
                bound: Bound::Fraction,
                default: Some(1.0),
                example: 0.5,
                doc: "strength s of the viscoelastic damping (0: the paper's constant-e \
                      Hertz damping, 1: the viscoelastic law alone)",
            },
            Param {
                name: "reference_speed_m_s",
                scope: Scope::Model,
                bound: Bound::Positive,
                default: Some(0.1),
                example: 0.1,
                doc: "impact speed v_ref at which the restitution is the pair's e",
            },
        ],
        needs: &[],
        provides: &[
            Quantity::NormalForce,
            Quantity::ElasticNormalForce,
            Quantity::HertzianContact,
        ],
        history: 0,
        coefficients: 3,
    };

    fn new(params: &Values) -> Result<Self, SimError> {
        Ok(HertzViscoelastic {
            velocity_dependence: params.get("velocity_dependence")?,
            reference_speed: params.get("reference_speed_m_s")?,
        })
    }
}

impl HertzViscoelastic {
    /// The part at strength `s` with reference speed `v_ref` (m/s), as config would
    /// give them.
    pub fn with(s: f64, v_ref: f64) -> Self {
        HertzViscoelastic {
            velocity_dependence: s,
            reference_speed: v_ref,
        }
    }
}

impl ContactPart for HertzViscoelastic {
    fn info(&self) -> &'static PartInfo {
        &Self::INFO
    }

    fn pair_coefficients(&self, pair: &PairInput<'_>, out: &mut [f64]) -> Result<(), SimError> {
        // the paper's two slots, derived by the paper's part itself
        Hertz.pair_coefficients(pair, out)?;
        let e = pair.values.get("restitution")?;
        let q_e = dissipation_for(e).ok_or_else(|| {
            SimError::invalid(
                "restitution",
                format!(
                    "{e}: below what normal 'hertz_viscoelastic' reaches at the reference \
                     speed (q up to {Q_MAX} gives e = {:.2e})",
                    restitution_at(Q_MAX)
                ),
            )
        })?;
        out[VISCO] = q_e * self.reference_speed.powf(-0.2) * (4.0 / 3.0 * out[E_STAR]).powf(0.6);
        Ok(())
    }

    fn apply(&self, ctx: &PartContext, contacts: &mut [Contact], at: Slots) {
        let s = self.velocity_dependence;
        if s == 0.0 {
            // the paper's part itself on the same slots: the same bits by construction
            Hertz.apply(ctx, contacts, at);
            return;
        }
        for c in contacts {
            let k = &c.coefficients[at.coefficients..];
            let g = &c.geometry;
            let elastic = (4.0 / 3.0) * k[E_STAR] * c.sqrt_rd * g.overlap;
            let paper = k[DAMP_N] * c.root_rdm * g.vn;
            let visco = k[VISCO] * (g.m_eff * g.m_eff / g.r_eff).powf(0.2) * c.sqrt_rd * g.vn;
            c.fn_elastic = elastic;
            c.fn_total = elastic + ((1.0 - s) * paper + s * visco);
        }
    }
}

/// The largest dissipation number [`dissipation_for`] tries: far past any restitution
/// a granular material has (e(Q_MAX) is below 1e-3).
pub const Q_MAX: f64 = 64.0;

/// The restitution of the viscoelastic law at dissipation number `q`: the exit speed of
/// x'' = -(x^(3/2) + q x^(1/2) x') from x = 0 at unit speed, when x is back at zero.
/// Integrated by fourth-order Runge-Kutta with step doubling (local error 1e-12), the
/// last step interpolated to x = 0; 0 if the collision has not ended by time 1e6.
pub fn restitution_at(q: f64) -> f64 {
    if q <= 0.0 {
        return 1.0;
    }
    // sqrt(x) (x + q v), with x >= 0: a stage that overshoots zero sees no force
    let acc = |x: f64, v: f64| -> f64 {
        let x = x.max(0.0);
        -(x.sqrt() * (x + q * v))
    };
    let rk4 = |x: f64, v: f64, h: f64| -> (f64, f64) {
        let (k1x, k1v) = (v, acc(x, v));
        let (k2x, k2v) = (v + 0.5 * h * k1v, acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
        let (k3x, k3v) = (v + 0.5 * h * k2v, acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
        let (k4x, k4v) = (v + h * k3v, acc(x + h * k3x, v + h * k3v));
        (
            x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x),
            v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v),
        )
    };
    const TOL: f64 = 1e-12;
    const H_MIN: f64 = 1e-9;
    const H_MAX: f64 = 0.5;
    let (mut x, mut v, mut h, mut t) = (0.0f64, 1.0f64, 1e-4f64, 0.0f64);
    while t < 1e6 {
        let full = rk4(x, v, h);
        let mid = rk4(x, v, 0.5 * h);
        let half = rk4(mid.0, mid.1, 0.5 * h);
        let err = (full.0 - half.0).abs().max((full.1 - half.1).abs());
        if err > TOL && h > H_MIN {
            h = (h * (0.9 * (TOL / err).powf(0.2)).max(0.1)).max(H_MIN);
            continue;
        }
        let (xn, vn) = half;
        if xn <= 0.0 && vn < 0.0 {
            // back at zero within this step, where the force is nearly nil: the speed
            // there by linear interpolation in x
            let frac = x / (x - xn);
            return -(v + frac * (vn - v));
        }
        (x, v, t) = (xn, vn, t + h);
        let grow = if err > 0.0 {
            0.9 * (TOL / err).powf(0.2)
        } else {
            2.0
        };
        h = (h * grow.clamp(0.2, 2.0)).min(H_MAX);
    }
    0.0
}

/// The dissipation number q with [`restitution_at`]`(q) = e`, for e in (0, 1]: 0 at
/// e = 1, found by bisection (e(q) falls with q) to a relative 1e-12; `None` if e is
/// below e([`Q_MAX`]).
pub fn dissipation_for(e: f64) -> Option<f64> {
    if e >= 1.0 {
        return Some(0.0);
    }
    if e.is_nan() || e <= 0.0 {
        return None;
    }
    let mut hi = 1.0;
    while restitution_at(hi) > e {
        if hi >= Q_MAX {
            return None;
        }
        hi *= 2.0;
    }
    let mut lo = 0.0;
    while hi - lo > 1e-12 * hi {
        let mid = 0.5 * (lo + hi);
        if restitution_at(mid) > e {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::contact::{Geometry, MAX_COEFFICIENTS};
    use crate::physics::material::{Material, PairValues};
    use crate::Vec3;

    #[test]
    fn restitution_of_the_collision_equation_matches_the_series_and_inverts() {
        // elastic: the exit speed is the entry speed
        assert!((restitution_at(1e-300) - 1.0).abs() < 1e-9);
        // small q: Schwager & Pöschel's series 1 - C1 q + 0.79826 q^2, whose next term
        // is O(q^3) (1e-6 at q = 0.01); C1 = sqrt(pi) G(3/5) / (2^(1/5) 5^(2/5) G(21/10))
        // (G the gamma function), their 1.15344 to the digits a q of 1e-3 needs
        const C1: f64 = 1.153_448_858_095_288;
        for q in [1e-3, 1e-2] {
            let series = 1.0 - C1 * q + 0.79826 * q * q;
            let got = restitution_at(q);
            assert!(
                (got - series).abs() < 2.0 * q * q * q,
                "q {q}: {got} vs {series}"
            );
        }
        // falls monotonically and far below the series' reach
        let es: Vec<f64> = [0.1, 0.5, 1.0, 2.0, 4.0, 8.0]
            .iter()
            .map(|&q| restitution_at(q))
            .collect();
        assert!(es.windows(2).all(|w| w[1] < w[0]), "{es:?}");
        assert!(restitution_at(Q_MAX) < 1e-3, "{}", restitution_at(Q_MAX));
        // the inverse gives back e to 1e-9 across the range the paper uses
        for e in [0.05, 0.3, 0.5, 0.9, 0.99] {
            let q = dissipation_for(e).expect("reachable");
            assert!((restitution_at(q) - e).abs() < 1e-9, "e {e}: q {q}");
        }
        assert_eq!(dissipation_for(1.0), Some(0.0));
        assert_eq!(dissipation_for(1e-12), None);
    }

    /// Coefficients of one glass pair at restitution `e`, from `part`.
    fn coefficients(part: &dyn ContactPart, e: f64) -> [f64; MAX_COEFFICIENTS] {
        let glass = Material::from_shear_modulus(2468.0, 5e7, 0.23);
        let resin = Material::from_shear_modulus(1070.0, 8.63e8, 0.39);
        let values = crate::physics::params::resolve(
            "test",
            part.info().parameters,
            Scope::Pair,
            |k| {
                PairValues::default()
                    .with("restitution", e)
                    .values
                    .get(k)
                    .copied()
            },
            |k| k.to_string(),
        )
        .expect("valid");
        let mut k = [0.0; MAX_COEFFICIENTS];
        let n = part.info().coefficients;
        part.pair_coefficients(
            &PairInput {
                a: &glass,
                b: &resin,
                values: &values,
            },
            &mut k[..n],
        )
        .expect("derives");
        k
    }

    #[test]
    fn at_strength_zero_it_is_hertz_to_the_bit() {
        let mut next = crate::testing::uniform(3);
        let ctx = PartContext { dt: 1e-6 };
        for e in [0.3, 0.9, 1.0] {
            let kh = coefficients(&Hertz, e);
            let kv = coefficients(&HertzViscoelastic::with(0.0, 0.1), e);
            assert_eq!(kh[..2], kv[..2], "the paper's slots are the paper's");
            let mut a = Vec::new();
            let mut b = Vec::new();
            for case in 0..500 {
                let g = Geometry {
                    n: Vec3::z(),
                    overlap: 1e-6 * next(),
                    r_eff: 0.25e-3 * (0.5 + next()),
                    m_eff: 6e-8 * (0.5 + next()),
                    vn: (2.0 * next() - 1.0) * if case % 7 == 0 { 0.0 } else { 1.0 },
                    ..Default::default()
                };
                a.push(Contact::new(g, &kh, &Default::default()));
                b.push(Contact::new(g, &kv, &Default::default()));
            }
            Hertz.apply(&ctx, &mut a, Slots::default());
            HertzViscoelastic::with(0.0, 0.1).apply(&ctx, &mut b, Slots::default());
            for (x, y) in a.iter().zip(&b) {
                assert_eq!(x.fn_total.to_bits(), y.fn_total.to_bits());
                assert_eq!(x.fn_elastic.to_bits(), y.fn_elastic.to_bits());
            }
        }
    }

    /// A head-on collision of a particle of mass m* and radius R* with a wall at `speed`,
    /// integrated with the part alone (velocity Verlet, the damping on the half-step
    /// speed, 20000 steps a collision): the rebound speed over the impact speed.
    fn collide(part: &HertzViscoelastic, k: &[f64; MAX_COEFFICIENTS], speed: f64) -> f64 {
        let (r, m): (f64, f64) = (0.25e-3, 1.6e-7);
        let delta_0 = (m * speed * speed / (4.0 / 3.0 * k[E_STAR] * r.sqrt())).powf(0.4);
        let dt = delta_0 / speed * 3.3 / 20_000.0;
        let ctx = PartContext { dt };
        let force = |overlap: f64, vn: f64| -> f64 {
            let g = Geometry {
                n: Vec3::z(),
                overlap,
                r_eff: r,
                m_eff: m,
                r_i: r,
                is_wall: true,
                vn,
                ..Default::default()
            };
            let mut c = [Contact::new(g, k, &Default::default())];
            part.apply(&ctx, &mut c, Slots::default());
            c[0].fn_total
        };
        let (mut d, mut v) = (0.0f64, speed);
        let mut a = 0.0;
        for _ in 0..10_000_000 {
            let vh = v + 0.5 * dt * a;
            d += dt * vh;
            if d <= 0.0 {
                return -vh / speed;
            }
            a = -force(d, vh) / m;
            v = vh + 0.5 * dt * a;
        }
        panic!("the collision never ended");
    }

    #[test]
    fn restitution_is_e_at_the_reference_speed_and_falls_with_speed() {
        let v_ref = 0.1;
        for e in [0.3, 0.5, 0.9] {
            let part = HertzViscoelastic::with(1.0, v_ref);
            let k = coefficients(&part, e);
            // the configured e at v_ref, within 0.5 % (the step's error is ~1e-4)
            let at_ref = collide(&part, &k, v_ref);
            assert!((at_ref - e).abs() < 5e-3 * e, "e {e}: {at_ref}");
            // lower when faster, higher when slower, each as e(q) of the collision
            // equation at q_e (v / v_ref)^(1/5) predicts
            let q_e = dissipation_for(e).expect("reachable");
            for ratio in [0.1, 10.0] {
                let got = collide(&part, &k, ratio * v_ref);
                let want = restitution_at(q_e * f64::powf(ratio, 0.2));
                assert!(
                    (got - want).abs() < 5e-3 * want,
                    "e {e} x{ratio}: {got} {want}"
                );
                assert!(if ratio > 1.0 { got < e } else { got > e }, "{got}");
            }
        }
    }

    #[test]
    fn weak_dissipation_grows_as_the_fifth_root_of_the_speed() {
        // e = 0.999 at v_ref (q ~ 1e-3): (1 - e) over two decades of speed, slope 1/5
        // on a log-log plot within 2 %
        let part = HertzViscoelastic::with(1.0, 0.1);
        let k = coefficients(&part, 0.999);
        let speeds = [0.01, 0.1, 1.0];
        let loss: Vec<f64> = speeds
            .iter()
            .map(|&v| 1.0 - collide(&part, &k, v))
            .collect();
        for w in 0..2 {
            let slope = (loss[w + 1] / loss[w]).ln() / 10f64.ln();
            assert!((slope - 0.2).abs() < 0.2 * 0.02, "{slope} ({loss:?})");
        }
    }

    #[test]
    fn a_restitution_out_of_reach_is_refused_by_its_field() {
        use crate::physics::contact::{ContactModel, ModelSpec, PartChoice};
        use crate::physics::material::MaterialTable;
        let mut t = MaterialTable::default();
        let g = t.add(Material::from_shear_modulus(2468.0, 5e7, 0.23));
        let pair = PairValues::default()
            .with("restitution", 1e-12)
            .named("contact.{}_pw");
        t.set_pair(g, g, pair);
        let spec = ModelSpec {
            normal: PartChoice::named("hertz_viscoelastic"),
            tangential: None,
            rolling: None,
            cohesion: None,
        };
        let err = ContactModel::build(&spec, &t).expect_err("e out of reach");
        assert!(err.to_string().contains("contact.restitution_pw"), "{err}");
    }

    #[test]
    fn half_strength_keeps_e_near_the_configured_one_at_the_reference_speed() {
        // the blend of two laws each giving e at v_ref: near e, not exactly (within 1 %;
        // 0.12 % off at e = 0.3 when measured)
        let part = HertzViscoelastic::with(0.5, 0.1);
        for e in [0.3, 0.9] {
            let k = coefficients(&part, e);
            let got = collide(&part, &k, 0.1);
            assert!((got - e).abs() < 0.01 * e, "e {e}: {got}");
            let fast = collide(&part, &k, 1.0);
            assert!(fast < got, "{fast} {got}");
        }
    }
}
