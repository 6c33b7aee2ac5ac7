//! The fit behind the ranking: a linear least-squares problem in whitened units (each
//! residual and each signature divided by the comparison's sigma, so every entry is in
//! standard deviations), with Gaussian priors on the coefficients that have one (the
//! base parameters may move only as far as the calibration allows). Small and dense:
//! a campaign has tens of residuals and a handful of coefficients.

use nalgebra::{DMatrix, DVector};
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// The solution of one fit.
#[derive(Debug, Clone)]
pub struct Solution {
    /// The coefficients, one per column.
    pub coef: Vec<f64>,
    /// Their posterior covariance.
    pub cov: DMatrix<f64>,
    /// The residuals' sum of squares after the fit (the priors' terms left out).
    pub chi2: f64,
    /// The fit's effective number of parameters (the hat matrix's trace).
    pub edf: f64,
    /// The residuals after the fit.
    pub residual: Vec<f64>,
}

/// Minimises |y - A c|^2 + sum prec_j c_j^2, A's columns `cols`. None when the normal
/// equations are singular (a column of zeros with no prior, say).
pub fn solve(y: &[f64], cols: &[&[f64]], prec: &[f64]) -> Option<Solution> {
    let n = y.len();
    let p = cols.len();
    if p == 0 {
        let chi2 = y.iter().map(|v| v * v).sum();
        return Some(Solution {
            coef: vec![],
            cov: DMatrix::zeros(0, 0),
            chi2,
            edf: 0.0,
            residual: y.to_vec(),
        });
    }
    let a = DMatrix::from_fn(n, p, |i, j| cols[j][i]);
    let yv = DVector::from_column_slice(y);
    let mut m = a.transpose() * &a;
    for j in 0..p {
        m[(j, j)] += prec[j];
    }
    let cov = m.try_inverse()?;
    let c = &cov * a.transpose() * &yv;
    let r = &yv - &a * &c;
    let edf = (&a * &cov * a.transpose()).trace();
    Some(Solution {
        coef: c.iter().copied().collect(),
        cov,
        chi2: r.norm_squared(),
        edf,
        residual: r.iter().copied().collect(),
    })
}

/// The chance of a chi-square of `dof` degrees of freedom reaching `x`.
pub fn chi2_sf(x: f64, dof: f64) -> f64 {
    match ChiSquared::new(dof.max(0.5)) {
        Ok(d) if x.is_finite() => 1.0 - d.cdf(x.max(0.0)),
        _ => f64::NAN,
    }
}

/// `v` with its part in the span of `cols` (under their priors) removed: what of a
/// signature re-tuning the base parameters could not absorb.
pub fn residual_of(v: &[f64], cols: &[&[f64]], prec: &[f64]) -> Vec<f64> {
    solve(v, cols, prec).map_or_else(|| v.to_vec(), |s| s.residual)
}

/// The cosine of the angle between two vectors (0 when either is zero).
pub fn cosine(a: &[f64], b: &[f64]) -> f64 {
    let ab: f64 = a.iter().zip(b).map(|(x, y)| x * y).sum();
    let aa: f64 = a.iter().map(|x| x * x).sum();
    let bb: f64 = b.iter().map(|x| x * x).sum();
    if aa <= 0.0 || bb <= 0.0 {
        0.0
    } else {
        ab / (aa * bb).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_exact_line_is_fitted_exactly() {
        let x = [1.0, 2.0, 3.0, 4.0];
        let ones = [1.0; 4];
        let y: Vec<f64> = x.iter().map(|v| 2.0 + 0.5 * v).collect();
        let s = solve(&y, &[&ones, &x], &[0.0, 0.0]).expect("regular");
        assert!((s.coef[0] - 2.0).abs() < 1e-10 && (s.coef[1] - 0.5).abs() < 1e-10);
        assert!(s.chi2 < 1e-18 && (s.edf - 2.0).abs() < 1e-10);
    }

    #[test]
    fn a_prior_shrinks_the_coefficient_as_the_closed_form_says() {
        // one column a, c = a.y / (a.a + prec)
        let a = [1.0, 1.0];
        let y = [2.0, 2.0];
        let s = solve(&y, &[&a], &[2.0]).expect("regular");
        assert!((s.coef[0] - 1.0).abs() < 1e-12);
        assert!((s.cov[(0, 0)] - 0.25).abs() < 1e-12);
    }

    #[test]
    fn chi_square_tails_match_tables() {
        // chi2(1) beyond 9 is the normal beyond 3 sigma: 0.0027
        assert!((chi2_sf(9.0, 1.0) - 0.0027).abs() < 1e-4);
        assert!((chi2_sf(18.307, 10.0) - 0.05).abs() < 1e-4);
    }

    #[test]
    fn what_a_column_explains_is_removed() {
        let c = [1.0, 0.0, 0.0];
        let r = residual_of(&[3.0, 4.0, 0.0], &[&c], &[0.0]);
        assert!(r[0].abs() < 1e-12 && (r[1] - 4.0).abs() < 1e-12);
        assert!((cosine(&[1.0, 0.0], &[2.0, 0.0]) - 1.0).abs() < 1e-12);
        assert_eq!(cosine(&[0.0, 0.0], &[1.0, 0.0]), 0.0);
    }
}
