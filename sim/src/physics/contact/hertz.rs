//! Hertz normal force with restitution-based damping, the seed paper's eq. (3) with
//! eq. (6), as mended in NOTES.md: F_n = (4/3) E* sqrt(R*) delta^(3/2)
//! - 2 sqrt(5/6) beta sqrt(S_n m*) v_n, with S_n = 2 E* sqrt(R* delta).
//!
//! Computed as F_n = (4/3) E* sqrt(R* delta) delta + d_n sqrt(sqrt(R* delta) m*) v_n with
//! d_n = -2 sqrt(5/6) beta sqrt(2 E*) precomputed per pair: the same expression with one
//! square root per contact instead of two (the tangential part shares the root).
//!
//! The damping acts on the signed normal velocity and the total may turn slightly
//! attractive just before separation, exactly as in EDEM and LIGGGHTS; clamping it would
//! raise the realised restitution well above the configured e at low e.

use super::{Category, Contact, ContactPart, PartContext};

#[derive(Debug, Default)]
pub struct Hertz;

impl ContactPart for Hertz {
    fn name(&self) -> &'static str {
        "hertz"
    }

    fn category(&self) -> Category {
        Category::Normal
    }

    fn apply(&self, ctx: &PartContext<'_>, contacts: &mut [Contact], _history: usize) {
        for c in contacts {
            let p = &ctx.pairs[c.pair as usize];
            let sqrt_rd = (c.r_eff * c.overlap).sqrt();
            let root = (sqrt_rd * c.m_eff).sqrt();
            let elastic = (4.0 / 3.0) * p.e_star * sqrt_rd * c.overlap;
            let damping = p.damp_n * root * c.vn;
            c.sqrt_rd = sqrt_rd;
            c.root_rdm = root;
            c.fn_elastic = elastic;
            c.fn_total = elastic + damping;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::material::PairParams;
    use crate::Vec3;

    #[test]
    fn static_force_is_hertz() {
        let pairs = [PairParams::derive(1e8, 4e7, 0.5, 0.5, 0.0)];
        let mut c = [Contact {
            n: Vec3::z(),
            overlap: 1e-6,
            r_eff: 1e-3,
            m_eff: 1e-6,
            ..Default::default()
        }];
        Hertz.apply(
            &PartContext {
                dt: 1e-7,
                pairs: &pairs,
            },
            &mut c,
            0,
        );
        // (4/3) E* sqrt(R*) delta^1.5, exact to rounding
        let want = 4.0 / 3.0 * 1e8 * (1e-3f64).sqrt() * (1e-6f64).powf(1.5);
        assert!((c[0].fn_total - want).abs() / want < 1e-12);
        // approaching adds a repulsive damping force
        c[0].vn = 0.1;
        Hertz.apply(
            &PartContext {
                dt: 1e-7,
                pairs: &pairs,
            },
            &mut c,
            0,
        );
        assert!(c[0].fn_total > want);
    }
}
