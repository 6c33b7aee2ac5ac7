//! Materials, the values set per pair of them (restitution, friction, ...), and the
//! equivalent moduli of a pair. What a contact part derives from these is the part's own
//! business ([`crate::physics::contact::ContactPart::pair_coefficients`]).

use crate::error::SimError;
use std::collections::BTreeMap;

/// Index of a material in the [`MaterialTable`].
pub type MaterialId = u16;

/// Bulk mechanical properties of a material (particles or walls).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    /// kg/m^3
    pub density: f64,
    /// Pa
    pub youngs_modulus: f64,
    /// dimensionless
    pub poisson_ratio: f64,
}

impl Material {
    /// Builds a material from its shear modulus, as the seed paper's Table 1 gives it:
    /// E = 2G(1+nu).
    pub fn from_shear_modulus(density: f64, shear_modulus: f64, poisson_ratio: f64) -> Self {
        Material {
            density,
            youngs_modulus: 2.0 * shear_modulus * (1.0 + poisson_ratio),
            poisson_ratio,
        }
    }

    /// Shear modulus G = E / (2(1+nu)).
    pub fn shear_modulus(&self) -> f64 {
        self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))
    }

    fn validate(&self, field: &str) -> Result<(), SimError> {
        if !(self.density.is_finite() && self.density > 0.0) {
            return Err(SimError::invalid(format!("{field}.density"), "must be > 0"));
        }
        if !(self.youngs_modulus.is_finite() && self.youngs_modulus > 0.0) {
            return Err(SimError::invalid(
                format!("{field}.youngs_modulus"),
                "must be > 0",
            ));
        }
        if !(self.poisson_ratio > -1.0 && self.poisson_ratio < 0.5) {
            return Err(SimError::invalid(
                format!("{field}.poisson_ratio"),
                "must lie in (-1, 0.5)",
            ));
        }
        Ok(())
    }
}

/// The three values the seed paper sets per material pair (it has e_pp != e_pt): a
/// shorthand for the [`PairValues`] `restitution`, `friction` and `rolling_friction`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairCoefficients {
    /// Coefficient of restitution e, in (0, 1].
    pub restitution: f64,
    /// Static (Coulomb) friction mu_s.
    pub friction: f64,
    /// Rolling friction mu_r.
    pub rolling_friction: f64,
}

/// Values set per material pair, by name (`restitution`, `friction`, ...): what the
/// contact parts derive their per-pair coefficients from, each part taking the values
/// it declares (see [`crate::physics::contact::Param`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PairValues {
    pub values: BTreeMap<String, f64>,
    /// How an error names one of them, `{}` standing for its name (e.g.
    /// `contact.{}_pw`); without it, `pairs[a,b].{}`.
    pub field: Option<String>,
}

impl PairValues {
    /// The value `name` set to `v`.
    pub fn with(mut self, name: &str, v: f64) -> Self {
        self.values.insert(name.to_string(), v);
        self
    }

    /// Errors name a value by `pattern`, `{}` standing for its name.
    pub fn named(mut self, pattern: &str) -> Self {
        self.field = Some(pattern.to_string());
        self
    }

    /// How an error names value `name` of pair (a, b).
    pub fn field_of(&self, name: &str, a: usize, b: usize) -> String {
        match &self.field {
            Some(p) => p.replace("{}", name),
            None => format!("pairs[{a},{b}].{name}"),
        }
    }
}

impl From<PairCoefficients> for PairValues {
    fn from(c: PairCoefficients) -> Self {
        PairValues::default()
            .with("restitution", c.restitution)
            .with("friction", c.friction)
            .with("rolling_friction", c.rolling_friction)
    }
}

/// All materials of a simulation and the values set for each pair of them.
#[derive(Debug, Clone, Default)]
pub struct MaterialTable {
    materials: Vec<Material>,
    pairs: Vec<Option<PairValues>>,
}

/// E* = 1/((1-nu1^2)/E1 + (1-nu2^2)/E2), the equivalent Young's modulus of a pair.
pub fn equivalent_youngs_modulus(m1: &Material, m2: &Material) -> f64 {
    let (e1, e2, n1, n2) = (
        m1.youngs_modulus,
        m2.youngs_modulus,
        m1.poisson_ratio,
        m2.poisson_ratio,
    );
    1.0 / ((1.0 - n1 * n1) / e1 + (1.0 - n2 * n2) / e2)
}

/// G* = 1/(2(2-nu1)(1+nu1)/E1 + 2(2-nu2)(1+nu2)/E2), the equivalent shear modulus of a
/// pair (as EDEM and LIGGGHTS take it).
pub fn equivalent_shear_modulus(m1: &Material, m2: &Material) -> f64 {
    let (e1, e2, n1, n2) = (
        m1.youngs_modulus,
        m2.youngs_modulus,
        m1.poisson_ratio,
        m2.poisson_ratio,
    );
    1.0 / (2.0 * (2.0 - n1) * (1.0 + n1) / e1 + 2.0 * (2.0 - n2) * (1.0 + n2) / e2)
}

impl MaterialTable {
    /// Adds a material and returns its id.
    pub fn add(&mut self, m: Material) -> MaterialId {
        self.materials.push(m);
        let n = self.materials.len();
        let mut grown = vec![None; n * n];
        for i in 0..n - 1 {
            for j in 0..n - 1 {
                grown[i * n + j] = self.pairs[i * (n - 1) + j].take();
            }
        }
        self.pairs = grown;
        (n - 1) as MaterialId
    }

    /// Sets the values of a pair (symmetric).
    pub fn set_pair(&mut self, a: MaterialId, b: MaterialId, v: impl Into<PairValues>) {
        let n = self.materials.len();
        let (a, b) = (a as usize, b as usize);
        if a < n && b < n {
            let v = v.into();
            self.pairs[a * n + b] = Some(v.clone());
            self.pairs[b * n + a] = Some(v);
        }
    }

    pub fn len(&self) -> usize {
        self.materials.len()
    }

    pub fn is_empty(&self) -> bool {
        self.materials.is_empty()
    }

    pub fn material(&self, id: MaterialId) -> Option<&Material> {
        self.materials.get(id as usize)
    }

    /// The values of pair (a, b), if set.
    pub fn pair(&self, a: MaterialId, b: MaterialId) -> Option<&PairValues> {
        let n = self.materials.len();
        let (a, b) = (a as usize, b as usize);
        if a < n && b < n {
            self.pairs[a * n + b].as_ref()
        } else {
            None
        }
    }

    /// Checks every material, and that every pair has its values.
    pub fn finalize(&self) -> Result<(), SimError> {
        let n = self.materials.len();
        for (i, m) in self.materials.iter().enumerate() {
            m.validate(&format!("materials[{i}]"))?;
        }
        for a in 0..n {
            for b in 0..n {
                if self.pairs[a * n + b].is_none() {
                    return Err(SimError::invalid(
                        format!("pairs[{a},{b}]"),
                        "no contact values set for this material pair",
                    ));
                }
            }
        }
        Ok(())
    }

    /// Index of the pair (a, b) in a contact model's coefficient table.
    #[inline]
    pub fn pair_index(&self, a: MaterialId, b: MaterialId) -> u32 {
        (a as usize * self.materials.len() + b as usize) as u32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_moduli_follow_from_shear_moduli() {
        // NOTES.md: G 5e7, nu 0.23 -> E 1.23e8; G 8.63e8, nu 0.39 -> E 2.399e9 (0.1 %).
        let glass = Material::from_shear_modulus(2468.0, 5e7, 0.23);
        let resin = Material::from_shear_modulus(1070.0, 8.63e8, 0.39);
        assert!((glass.youngs_modulus - 1.23e8).abs() / 1.23e8 < 1e-3);
        assert!((resin.youngs_modulus - 2.399e9).abs() / 2.399e9 < 1e-3);
        assert!((glass.shear_modulus() - 5e7).abs() < 1e-6);
    }

    #[test]
    fn equivalent_moduli_of_identical_materials() {
        let mut t = MaterialTable::default();
        let m = Material {
            density: 1000.0,
            youngs_modulus: 1e8,
            poisson_ratio: 0.25,
        };
        let a = t.add(m);
        t.set_pair(
            a,
            a,
            PairCoefficients {
                restitution: 0.5,
                friction: 0.5,
                rolling_friction: 0.0,
            },
        );
        t.finalize().expect("valid");
        let (e_star, g_star) = (
            equivalent_youngs_modulus(&m, &m),
            equivalent_shear_modulus(&m, &m),
        );
        // E* = E / (2(1-nu^2)), G* = E / (4(2-nu)(1+nu))  (rel. 1e-12)
        assert!((e_star - 1e8 / (2.0 * (1.0 - 0.0625))).abs() / e_star < 1e-12);
        assert!((g_star - 1e8 / (4.0 * 1.75 * 1.25)).abs() / g_star < 1e-12);
        assert_eq!(t.pair(a, a).map(|v| v.values["friction"]), Some(0.5));
    }

    #[test]
    fn missing_pair_is_named() {
        let mut t = MaterialTable::default();
        let m = Material {
            density: 1000.0,
            youngs_modulus: 1e8,
            poisson_ratio: 0.25,
        };
        t.add(m);
        t.add(m);
        let err = t.finalize().expect_err("pairs missing");
        assert!(err.to_string().contains("pairs[0,0]"), "{err}");
    }
}
