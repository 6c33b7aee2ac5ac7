//! Hertz normal force with restitution-based damping, the seed paper's eq. (3) with
//! eq. (6), as mended in NOTES.md: F_n = (4/3) E* sqrt(R*) delta^(3/2)
//! - 2 sqrt(5/6) beta sqrt(S_n m*) v_n, with S_n = 2 E* sqrt(R* delta).
//!
//! Computed as F_n = (4/3) E* sqrt(R* delta) delta + d_n sqrt(sqrt(R* delta) m*) v_n with
//! d_n = -2 sqrt(5/6) beta sqrt(2 E*) derived per pair: the same expression with the
//! roots the engine computes once per contact ([`Contact::sqrt_rd`],
//! [`Contact::root_rdm`]), which the tangential part shares.
//!
//! The damping acts on the signed normal velocity and the total may turn slightly
//! attractive just before separation, exactly as in EDEM and LIGGGHTS; clamping it would
//! raise the realised restitution well above the configured e at low e.

use super::{
    damping, Category, Contact, ContactPart, PairInput, PartContext, PartInfo, Quantity,
    Registered, Slots, Values,
};
use crate::error::SimError;
use crate::physics::material;

#[derive(Debug, Default)]
pub struct Hertz;

/// Its coefficient slots: E* and d_n.
pub(crate) const E_STAR: usize = 0;
pub(crate) const DAMP_N: usize = 1;

impl Registered for Hertz {
    const INFO: PartInfo = PartInfo {
        name: "hertz",
        category: Category::Normal,
        parameters: &[damping::RESTITUTION],
        needs: &[],
        provides: &[
            Quantity::NormalForce,
            Quantity::ElasticNormalForce,
            Quantity::HertzianContact,
        ],
        history: 0,
        coefficients: 2,
    };

    fn new(_params: &Values) -> Result<Self, SimError> {
        Ok(Hertz)
    }
}

impl ContactPart for Hertz {
    fn info(&self) -> &'static PartInfo {
        &Self::INFO
    }

    fn pair_coefficients(&self, pair: &PairInput<'_>, out: &mut [f64]) -> Result<(), SimError> {
        let e_star = material::equivalent_youngs_modulus(pair.a, pair.b);
        out[E_STAR] = e_star;
        out[DAMP_N] = damping::factor(pair.values.get("restitution")?) * (2.0 * e_star).sqrt();
        Ok(())
    }

    fn apply(&self, _ctx: &PartContext, contacts: &mut [Contact], at: Slots) {
        for c in contacts {
            let k = &c.coefficients[at.coefficients..];
            let elastic = (4.0 / 3.0) * k[E_STAR] * c.sqrt_rd * c.geometry.overlap;
            let damping = k[DAMP_N] * c.root_rdm * c.geometry.vn;
            c.fn_elastic = elastic;
            c.fn_total = elastic + damping;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::contact::Geometry;
    use crate::Vec3;

    #[test]
    fn static_force_is_hertz() {
        let mut k = [0.0; crate::physics::contact::MAX_COEFFICIENTS];
        (k[E_STAR], k[DAMP_N]) = (1e8, 1e3);
        let g = Geometry {
            n: Vec3::z(),
            overlap: 1e-6,
            r_eff: 1e-3,
            m_eff: 1e-6,
            ..Default::default()
        };
        let mut c = [Contact::new(g, &k, &Default::default())];
        let ctx = PartContext { dt: 1e-7 };
        Hertz.apply(&ctx, &mut c, Slots::default());
        // (4/3) E* sqrt(R*) delta^1.5, exact to rounding
        let want = 4.0 / 3.0 * 1e8 * (1e-3f64).sqrt() * (1e-6f64).powf(1.5);
        assert!((c[0].fn_total - want).abs() / want < 1e-12);
        // approaching adds a repulsive damping force (d_n > 0 for e < 1)
        let mut c = [Contact::new(
            Geometry { vn: 0.1, ..g },
            &k,
            &Default::default(),
        )];
        Hertz.apply(&ctx, &mut c, Slots::default());
        assert!(c[0].fn_total > want);
    }
}
