//! Simplified JKR cohesion (as LIGGGHTS's `cohesion sjkr`): an attractive normal force
//! k_c A over the Hertz contact area A = pi R* delta, with k_c the cohesion energy density
//! (J/m^3). Not part of the seed paper's dry-particle model; it is here as the first
//! cohesion plug-in (e.g. for moist particles or regolith fines).

use super::{
    Bound, Category, Contact, ContactPart, Param, PartContext, PartInfo, Quantity, Registered,
    Scope, Slots, Values,
};
use crate::error::SimError;

#[derive(Debug)]
pub struct Sjkr {
    energy_density: f64,
}

impl Registered for Sjkr {
    const INFO: PartInfo = PartInfo {
        name: "sjkr",
        category: Category::Cohesion,
        parameters: &[Param {
            name: "energy_density_j_per_m3",
            scope: Scope::Model,
            bound: Bound::NonNegative,
            default: None,
            example: 1e3,
            doc: "cohesion energy density k_c",
        }],
        needs: &[Quantity::NormalForce],
        provides: &[],
        history: 0,
        coefficients: 0,
    };

    fn new(params: &Values) -> Result<Self, SimError> {
        Ok(Sjkr {
            energy_density: params.get("energy_density_j_per_m3")?,
        })
    }
}

impl ContactPart for Sjkr {
    fn info(&self) -> &'static PartInfo {
        &Self::INFO
    }

    fn apply(&self, _ctx: &PartContext, contacts: &mut [Contact], _at: Slots) {
        for c in contacts {
            let area = std::f64::consts::PI * c.geometry.r_eff * c.geometry.overlap;
            c.fn_total -= self.energy_density * area;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::contact::Geometry;

    #[test]
    fn attraction_is_energy_density_times_area() {
        let s = Sjkr {
            energy_density: 1e5,
        };
        let g = Geometry {
            overlap: 1e-6,
            r_eff: 1e-3,
            ..Default::default()
        };
        let mut c = [Contact {
            fn_total: 1.0,
            ..Contact::new(g, &Default::default(), &Default::default())
        }];
        s.apply(&PartContext { dt: 1e-7 }, &mut c, Slots::default());
        let want = 1.0 - 1e5 * std::f64::consts::PI * 1e-9;
        assert!((c[0].fn_total - want).abs() < 1e-15);
    }
}
