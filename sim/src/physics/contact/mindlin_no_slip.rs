//! No-slip Mindlin tangential force, the seed paper's eq. (4), stored per contact as an
//! incremental elastic *force* F_te (not a displacement, as LIGGGHTS does):
//!
//! - the stored force is first rotated into the current tangent plane, keeping its size,
//!   so that it follows a contact that turns rigidly;
//! - while unloading (the stiffness S_t = 8 G* sqrt(R* delta) falls, which is the
//!   elastic normal force falling) it is rescaled by S_t^n / S_t^(n-1) (eq. 4c), and
//!   otherwise kept (eq. 4b); then S_t^n times the tangential displacement increment is
//!   added;
//! - the force on i is -F_te minus viscous damping (only while sticking);
//! - above the Coulomb limit mu_s |F_n| the contact slides: the force is mu_s |F_n|
//!   against the sliding velocity and the stored force is set to that limit, so it cannot
//!   grow while sliding.
//!
//! History: F_te (3 slots) and S_t of the previous step (1 slot). Coefficients per pair:
//! G*, the damping coefficient d_t = -2 sqrt(5/6) beta sqrt(8 G*) and mu_s.
//!
//! It needs a Hertzian normal part: S_t = 8 G* a with a = sqrt(R* delta), the Hertz
//! contact radius, is Mindlin's result for a Hertz contact.

use super::{
    damping, Bound, Category, Contact, ContactPart, PairInput, Param, PartContext, PartInfo,
    Quantity, Registered, Scope, Slots, Values,
};
use crate::error::SimError;
use crate::physics::material;
use crate::Vec3;

#[derive(Debug, Default)]
pub struct MindlinNoSlip;

/// Below this sliding speed (m/s) the sliding direction is taken from the trial force.
const SLIP_SPEED_EPS: f64 = 1e-12;

/// Its coefficient slots: G*, d_t and mu_s.
pub(crate) const G_STAR: usize = 0;
pub(crate) const DAMP_T: usize = 1;
pub(crate) const FRICTION: usize = 2;

impl Registered for MindlinNoSlip {
    const INFO: PartInfo = PartInfo {
        name: "mindlin_no_slip",
        category: Category::Tangential,
        parameters: &[
            damping::RESTITUTION,
            Param {
                name: "friction",
                scope: Scope::Pair,
                bound: Bound::NonNegative,
                default: None,
                example: 0.5,
                doc: "static (Coulomb) friction coefficient mu_s of the pair",
            },
        ],
        needs: &[Quantity::NormalForce, Quantity::HertzianContact],
        provides: &[],
        history: 4,
        coefficients: 3,
    };

    fn new(_params: &Values) -> Result<Self, SimError> {
        Ok(MindlinNoSlip)
    }
}

impl ContactPart for MindlinNoSlip {
    fn info(&self) -> &'static PartInfo {
        &Self::INFO
    }

    fn pair_coefficients(&self, pair: &PairInput<'_>, out: &mut [f64]) -> Result<(), SimError> {
        let g_star = material::equivalent_shear_modulus(pair.a, pair.b);
        out[G_STAR] = g_star;
        out[DAMP_T] = damping::factor(pair.values.get("restitution")?) * (8.0 * g_star).sqrt();
        out[FRICTION] = pair.values.get("friction")?;
        Ok(())
    }

    /// The stored force (entries 0-2) is the force on i, so it changes sign; the
    /// stiffness (entry 3) is the pair's.
    fn mirror_history(&self, h: &mut [f64]) -> bool {
        for f in h.iter_mut().take(3) {
            *f = -*f;
        }
        true
    }

    fn apply(&self, ctx: &PartContext, contacts: &mut [Contact], at: Slots) {
        let h = at.history;
        for c in contacts {
            let k = &c.coefficients[at.coefficients..];
            let g = c.geometry;
            let mut f = Vec3::new(c.history[h], c.history[h + 1], c.history[h + 2]);
            let s_prev = c.history[h + 3];
            let s_t = 8.0 * k[G_STAR] * c.sqrt_rd;

            // rotate into the tangent plane keeping the size: one root of the ratio of
            // squares instead of two norms
            let size2 = f.norm_squared();
            if size2 > 0.0 {
                f -= g.n * f.dot(&g.n);
                let in_plane2 = f.norm_squared();
                if in_plane2 > 0.0 {
                    f *= (size2 / in_plane2).sqrt();
                }
            }
            if s_prev > 0.0 && s_t < s_prev {
                f *= s_t / s_prev;
            }
            f += g.vt * (s_t * ctx.dt);

            let damping = k[DAMP_T] * c.root_rdm;
            let mut ft = -f - g.vt * damping;
            let limit = k[FRICTION] * c.fn_total.abs();
            if ft.norm_squared() > limit * limit {
                let speed2 = g.vt.norm_squared();
                let dir = if speed2 > SLIP_SPEED_EPS * SLIP_SPEED_EPS {
                    g.vt * (1.0 / speed2.sqrt())
                } else {
                    let m2 = f.norm_squared();
                    if m2 > 0.0 {
                        f * (1.0 / m2.sqrt())
                    } else {
                        Vec3::zeros()
                    }
                };
                ft = -dir * limit;
                f = dir * limit;
            }

            c.ft += ft;
            let arm = g.n.cross(&ft);
            c.torque_i += arm * g.r_i;
            c.torque_j += arm * g.r_j;
            c.history[h] = f.x;
            c.history[h + 1] = f.y;
            c.history[h + 2] = f.z;
            c.history[h + 3] = s_t;
        }
    }
}
