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
//! History: F_te (3 slots) and S_t of the previous step (1 slot).

use super::{Category, Contact, ContactPart, PartContext};
use crate::Vec3;

#[derive(Debug, Default)]
pub struct MindlinNoSlip;

/// Below this sliding speed (m/s) the sliding direction is taken from the trial force.
const SLIP_SPEED_EPS: f64 = 1e-12;

impl ContactPart for MindlinNoSlip {
    fn name(&self) -> &'static str {
        "mindlin_no_slip"
    }

    fn category(&self) -> Category {
        Category::Tangential
    }

    fn history_len(&self) -> usize {
        4
    }

    /// The stored force (entries 0-2) is the force on i, so it changes sign; the
    /// stiffness (entry 3) is the pair's.
    fn mirror_history(&self, h: &mut [f64]) -> bool {
        for f in h.iter_mut().take(3) {
            *f = -*f;
        }
        true
    }

    fn apply(&self, ctx: &PartContext<'_>, contacts: &mut [Contact], h: usize) {
        for c in contacts {
            let p = &ctx.pairs[c.pair as usize];
            let mut f = Vec3::new(c.history[h], c.history[h + 1], c.history[h + 2]);
            let s_prev = c.history[h + 3];
            let s_t = 8.0 * p.g_star * c.sqrt_rd;

            // rotate into the tangent plane keeping the size: one root of the ratio of
            // squares instead of two norms
            let size2 = f.norm_squared();
            if size2 > 0.0 {
                f -= c.n * f.dot(&c.n);
                let in_plane2 = f.norm_squared();
                if in_plane2 > 0.0 {
                    f *= (size2 / in_plane2).sqrt();
                }
            }
            if s_prev > 0.0 && s_t < s_prev {
                f *= s_t / s_prev;
            }
            f += c.vt * (s_t * ctx.dt);

            let damping = p.damp_t * c.root_rdm;
            let mut ft = -f - c.vt * damping;
            let limit = p.friction * c.fn_total.abs();
            if ft.norm_squared() > limit * limit {
                let speed2 = c.vt.norm_squared();
                let dir = if speed2 > SLIP_SPEED_EPS * SLIP_SPEED_EPS {
                    c.vt * (1.0 / speed2.sqrt())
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
            let arm = c.n.cross(&ft);
            c.torque_i += arm * c.r_i;
            c.torque_j += arm * c.r_j;
            c.history[h] = f.x;
            c.history[h + 1] = f.y;
            c.history[h + 2] = f.z;
            c.history[h + 3] = s_t;
        }
    }
}
