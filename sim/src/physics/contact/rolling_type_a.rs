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

use super::{
    Bound, Category, Contact, ContactPart, PairInput, Param, PartContext, PartInfo, Quantity,
    Registered, Scope, Slots, Values,
};
use crate::error::SimError;

#[derive(Debug, Default)]
pub struct RollingTypeA;

/// Its coefficient slot: mu_r.
pub(crate) const ROLLING_FRICTION: usize = 0;

impl Registered for RollingTypeA {
    const INFO: PartInfo = PartInfo {
        name: "type_a",
        category: Category::Rolling,
        parameters: &[Param {
            name: "rolling_friction",
            scope: Scope::Pair,
            bound: Bound::NonNegative,
            default: None,
            example: 0.03,
            doc: "rolling friction coefficient mu_r of the pair",
        }],
        needs: &[Quantity::NormalForce],
        provides: &[],
        history: 0,
        coefficients: 1,
    };

    fn new(_params: &Values) -> Result<Self, SimError> {
        Ok(RollingTypeA)
    }
}

impl ContactPart for RollingTypeA {
    fn info(&self) -> &'static PartInfo {
        &Self::INFO
    }

    fn pair_coefficients(&self, pair: &PairInput<'_>, out: &mut [f64]) -> Result<(), SimError> {
        out[ROLLING_FRICTION] = pair.values.get("rolling_friction")?;
        Ok(())
    }

    fn apply(&self, _ctx: &PartContext, contacts: &mut [Contact], at: Slots) {
        for c in contacts {
            let mu = c.coefficients[at.coefficients + ROLLING_FRICTION];
            let m = mu * c.fn_total.abs();
            c.spin_resist_i += m * c.geometry.r_i;
            c.spin_resist_j += m * c.geometry.r_j;
        }
    }
}
