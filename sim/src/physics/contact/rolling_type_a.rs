//! Rolling friction of type A (EDEM's standard model), the seed paper's eq. (5):
//! T_r = -mu_r |F_n| R_i omega_i / |omega_i|, with the particle's own angular velocity
//! and radius, for each particle of the contact.
//!
//! This part only adds the magnitude mu_r |F_n| R to each particle's spin resistance. The
//! integrator applies the summed resistance against the spin after the other torques, and
//! caps it at what stops the spin within the half step. So as omega -> 0 the torque
//! brings the spin to rest and holds it there; it can neither chatter about zero nor
//! reverse the spin, and a particle whose driving torque is below the resistance stays
//! put (the static case of a sphere on an incline below tan(theta) = mu_r).

use super::{Category, Contact, ContactPart, PartContext};

#[derive(Debug, Default)]
pub struct RollingTypeA;

impl ContactPart for RollingTypeA {
    fn name(&self) -> &'static str {
        "type_a"
    }

    fn category(&self) -> Category {
        Category::Rolling
    }

    fn apply(&self, ctx: &PartContext<'_>, contacts: &mut [Contact], _history: usize) {
        for c in contacts {
            let mu = ctx.pairs[c.pair as usize].rolling_friction;
            let m = mu * c.fn_total.abs();
            c.spin_resist_i += m * c.r_i;
            c.spin_resist_j += m * c.r_j;
        }
    }
}
