//! Materials and the per-pair contact coefficients, with the equivalent moduli that the
//! Hertz-Mindlin parts need (as in EDEM and LIGGGHTS).

use crate::error::SimError;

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

/// Coefficients set per material pair (the paper has e_pp != e_pt).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairCoefficients {
    /// Coefficient of restitution e, in (0, 1].
    pub restitution: f64,
    /// Static (Coulomb) friction mu_s.
    pub friction: f64,
    /// Rolling friction mu_r.
    pub rolling_friction: f64,
}

/// What the contact parts read for one material pair, derived once at build time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairParams {
    /// E* = 1/((1-nu1^2)/E1 + (1-nu2^2)/E2)
    pub e_star: f64,
    /// G* = 1/(2(2-nu1)(1+nu1)/E1 + 2(2-nu2)(1+nu2)/E2)
    pub g_star: f64,
    /// beta = ln e / sqrt(ln^2 e + pi^2); negative for e < 1, zero for e = 1.
    pub beta: f64,
    pub restitution: f64,
    pub friction: f64,
    pub rolling_friction: f64,
    /// -2 sqrt(5/6) beta sqrt(2 E*): the normal damping force is this times
    /// sqrt(sqrt(R* delta) m*) v_n (eq. 3 with S_n = 2 E* sqrt(R* delta)).
    pub damp_n: f64,
    /// -2 sqrt(5/6) beta sqrt(8 G*): the tangential damping coefficient is this times
    /// sqrt(sqrt(R* delta) m*) (eq. 4a with S_t = 8 G* sqrt(R* delta)).
    pub damp_t: f64,
}

impl PairParams {
    /// The parameters of a pair from its equivalent moduli and coefficients.
    pub fn derive(
        e_star: f64,
        g_star: f64,
        restitution: f64,
        friction: f64,
        rolling_friction: f64,
    ) -> Self {
        let beta = damping_beta(restitution);
        let f = crate::physics::contact::DAMPING_FACTOR * beta;
        PairParams {
            e_star,
            g_star,
            beta,
            restitution,
            friction,
            rolling_friction,
            damp_n: f * (2.0 * e_star).sqrt(),
            damp_t: f * (8.0 * g_star).sqrt(),
        }
    }
}

/// All materials of a simulation and the dense table of their pair parameters.
#[derive(Debug, Clone, Default)]
pub struct MaterialTable {
    materials: Vec<Material>,
    coefficients: Vec<Option<PairCoefficients>>,
    params: Vec<PairParams>,
}

/// beta of eq. (6): ln e / sqrt(ln^2 e + pi^2).
pub fn damping_beta(restitution: f64) -> f64 {
    if restitution >= 1.0 {
        return 0.0;
    }
    let l = restitution.ln();
    l / (l * l + std::f64::consts::PI * std::f64::consts::PI).sqrt()
}

impl MaterialTable {
    /// Adds a material and returns its id.
    pub fn add(&mut self, m: Material) -> MaterialId {
        self.materials.push(m);
        let n = self.materials.len();
        let mut grown = vec![None; n * n];
        for i in 0..n - 1 {
            for j in 0..n - 1 {
                grown[i * n + j] = self.coefficients[i * (n - 1) + j];
            }
        }
        self.coefficients = grown;
        (n - 1) as MaterialId
    }

    /// Sets the coefficients of a pair (symmetric).
    pub fn set_pair(&mut self, a: MaterialId, b: MaterialId, c: PairCoefficients) {
        let n = self.materials.len();
        let (a, b) = (a as usize, b as usize);
        if a < n && b < n {
            self.coefficients[a * n + b] = Some(c);
            self.coefficients[b * n + a] = Some(c);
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

    /// Checks every material and pair, and derives the pair parameters.
    pub fn finalize(&mut self) -> Result<(), SimError> {
        let n = self.materials.len();
        for (i, m) in self.materials.iter().enumerate() {
            m.validate(&format!("materials[{i}]"))?;
        }
        let mut params = Vec::with_capacity(n * n);
        for a in 0..n {
            for b in 0..n {
                let c = self.coefficients[a * n + b].ok_or_else(|| {
                    SimError::invalid(
                        format!("pairs[{a},{b}]"),
                        "no contact coefficients set for this material pair",
                    )
                })?;
                let field = format!("pairs[{a},{b}]");
                if !(c.restitution > 0.0 && c.restitution <= 1.0) {
                    return Err(SimError::invalid(
                        format!("{field}.restitution"),
                        "must lie in (0, 1]",
                    ));
                }
                if !(c.friction >= 0.0 && c.friction.is_finite()) {
                    return Err(SimError::invalid(
                        format!("{field}.friction"),
                        "must be >= 0",
                    ));
                }
                if !(c.rolling_friction >= 0.0 && c.rolling_friction.is_finite()) {
                    return Err(SimError::invalid(
                        format!("{field}.rolling_friction"),
                        "must be >= 0",
                    ));
                }
                let (m1, m2) = (self.materials[a], self.materials[b]);
                let (e1, e2, n1, n2) = (
                    m1.youngs_modulus,
                    m2.youngs_modulus,
                    m1.poisson_ratio,
                    m2.poisson_ratio,
                );
                let e_star = 1.0 / ((1.0 - n1 * n1) / e1 + (1.0 - n2 * n2) / e2);
                let g_star =
                    1.0 / (2.0 * (2.0 - n1) * (1.0 + n1) / e1 + 2.0 * (2.0 - n2) * (1.0 + n2) / e2);
                params.push(PairParams::derive(
                    e_star,
                    g_star,
                    c.restitution,
                    c.friction,
                    c.rolling_friction,
                ));
            }
        }
        self.params = params;
        Ok(())
    }

    /// Index of the pair (a, b) in [`MaterialTable::params`].
    #[inline]
    pub fn pair_index(&self, a: MaterialId, b: MaterialId) -> u32 {
        (a as usize * self.materials.len() + b as usize) as u32
    }

    /// The derived parameters, indexed by [`MaterialTable::pair_index`].
    pub fn params(&self) -> &[PairParams] {
        &self.params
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
        let p = t.params()[t.pair_index(a, a) as usize];
        // E* = E / (2(1-nu^2)), G* = E / (4(2-nu)(1+nu))  (rel. 1e-12)
        assert!((p.e_star - 1e8 / (2.0 * (1.0 - 0.0625))).abs() / p.e_star < 1e-12);
        assert!((p.g_star - 1e8 / (4.0 * 1.75 * 1.25)).abs() / p.g_star < 1e-12);
        assert!(p.beta < 0.0);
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
