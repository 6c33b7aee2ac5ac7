//! Simplified JKR cohesion (as LIGGGHTS's `cohesion sjkr`): an attractive normal force
//! k_c A over the Hertz contact area A = pi R* delta, with k_c the cohesion energy density
//! (J/m^3). Not part of the seed paper's dry-bead model; it is here as the first
//! cohesion plug-in (e.g. for moist beads or regolith fines).

use super::{Category, Contact, ContactPart, PartContext, PartParams};
use crate::error::SimError;

#[derive(Debug)]
pub struct Sjkr {
    energy_density: f64,
}

impl Sjkr {
    /// Takes `energy_density_j_per_m3` (> 0) from the parameters.
    pub fn from_params(params: &PartParams) -> Result<Self, SimError> {
        let mut energy_density = None;
        for (k, v) in params {
            match k.as_str() {
                "energy_density_j_per_m3" => energy_density = Some(*v),
                other => {
                    return Err(SimError::invalid(
                        format!("contact.cohesion.{other}"),
                        "unknown parameter of cohesion 'sjkr' (known: energy_density_j_per_m3)",
                    ))
                }
            }
        }
        let energy_density = energy_density.ok_or_else(|| {
            SimError::invalid(
                "contact.cohesion.energy_density_j_per_m3",
                "required by cohesion 'sjkr'",
            )
        })?;
        if !(energy_density >= 0.0 && energy_density.is_finite()) {
            return Err(SimError::invalid(
                "contact.cohesion.energy_density_j_per_m3",
                "must be >= 0",
            ));
        }
        Ok(Sjkr { energy_density })
    }
}

impl ContactPart for Sjkr {
    fn name(&self) -> &'static str {
        "sjkr"
    }

    fn category(&self) -> Category {
        Category::Cohesion
    }

    fn apply(&self, _ctx: &PartContext<'_>, contacts: &mut [Contact], _history: usize) {
        for c in contacts {
            let area = std::f64::consts::PI * c.r_eff * c.overlap;
            c.fn_total -= self.energy_density * area;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requires_and_names_its_parameter() {
        let err = Sjkr::from_params(&PartParams::new()).expect_err("missing");
        assert!(err.to_string().contains("energy_density_j_per_m3"));
        let mut p = PartParams::new();
        p.insert("energy_density".into(), 1.0);
        let err = Sjkr::from_params(&p).expect_err("unknown key");
        assert!(err.to_string().contains("contact.cohesion.energy_density"));
    }

    #[test]
    fn attraction_is_energy_density_times_area() {
        let mut p = PartParams::new();
        p.insert("energy_density_j_per_m3".into(), 1e5);
        let s = Sjkr::from_params(&p).expect("valid");
        let mut c = [Contact {
            overlap: 1e-6,
            r_eff: 1e-3,
            fn_total: 1.0,
            ..Default::default()
        }];
        s.apply(
            &PartContext {
                dt: 1e-7,
                pairs: &[],
            },
            &mut c,
            0,
        );
        let want = 1.0 - 1e5 * std::f64::consts::PI * 1e-9;
        assert!((c[0].fn_total - want).abs() < 1e-15);
    }
}
