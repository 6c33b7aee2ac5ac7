//! The viscous damping of the Hertz-Mindlin parts from the coefficient of restitution,
//! the seed paper's eq. (6): beta = ln e / sqrt(ln^2 e + pi^2), and the factor
//! -2 sqrt(5/6) of the damping terms of eqs. (3) and (4a). Shared by the normal and the
//! tangential part, which each derive their own damping coefficient from it.

use super::{Bound, Param, Scope};

/// -2 sqrt(5/6): the factor of the damping terms of eqs. (3) and (4a).
pub const DAMPING_FACTOR: f64 = -1.825_741_858_350_553_8;

/// The coefficient of restitution e of a material pair, as the parts that damp by it
/// declare it (config `restitution_pp`, `restitution_pw`).
pub const RESTITUTION: Param = Param {
    name: "restitution",
    scope: Scope::Pair,
    bound: Bound::UnitInterval,
    default: None,
    example: 0.5,
    doc: "coefficient of restitution e of the pair",
};

/// beta of eq. (6): ln e / sqrt(ln^2 e + pi^2); negative for e < 1, zero for e = 1.
pub fn beta(restitution: f64) -> f64 {
    if restitution >= 1.0 {
        return 0.0;
    }
    let l = restitution.ln();
    l / (l * l + std::f64::consts::PI * std::f64::consts::PI).sqrt()
}

/// -2 sqrt(5/6) beta: what a stiffness's root is multiplied by for the damping
/// coefficient of eqs. (3) and (4a).
pub fn factor(restitution: f64) -> f64 {
    DAMPING_FACTOR * beta(restitution)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn beta_is_negative_below_one_and_zero_at_one() {
        assert_eq!(beta(1.0), 0.0);
        // e = 0.5: ln 0.5 / sqrt(ln^2 0.5 + pi^2) = -0.2155 (1e-4)
        assert!((beta(0.5) + 0.2155).abs() < 1e-4, "{}", beta(0.5));
        assert!((DAMPING_FACTOR + 2.0 * (5.0f64 / 6.0).sqrt()).abs() < 1e-15);
    }
}
