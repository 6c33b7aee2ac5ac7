//! One window of the motion fit: least squares of an offset and a few harmonics of the
//! drive, each with a linear change over the window, on the samples within it. The
//! coefficients' values at the window's centre are what the reconstruction keeps; the
//! linear terms are there so that a ramp or a drift does not bias them, also where the
//! window is cut off by the record's start or end.

use nalgebra::{DMatrix, DVector};

/// The fitted values at a window's centre.
#[derive(Debug, Clone)]
pub struct WindowFit {
    pub centre: f64,
    pub offset: f64,
    /// (a_k, b_k) for each harmonic asked for: the motion is a cos(k w t) + b sin(k w t).
    pub harmonics: Vec<(f64, f64)>,
    /// Standard error of one harmonic coefficient (from the residual).
    pub coef_sigma: f64,
    /// Residual sum of squares and its degrees of freedom.
    pub rss: f64,
    pub dof: usize,
}

/// Fits the samples `t`, `y` (one window's) around `centre`, half-width `half`, at
/// angular frequency `w` with the harmonic orders `orders`. None when the samples
/// cannot determine the fit (too few, or a singular system).
pub fn fit(
    t: &[f64],
    y: &[f64],
    centre: f64,
    half: f64,
    w: f64,
    orders: &[usize],
) -> Option<WindowFit> {
    let params = 2 + 4 * orders.len();
    let n = t.len();
    if n < 3 * params {
        return None;
    }
    let mut a = DMatrix::<f64>::zeros(n, params);
    for (r, &ti) in t.iter().enumerate() {
        let u = (ti - centre) / half;
        a[(r, 0)] = 1.0;
        a[(r, 1)] = u;
        for (h, &k) in orders.iter().enumerate() {
            let (s, c) = (k as f64 * w * ti).sin_cos();
            let col = 2 + 4 * h;
            a[(r, col)] = c;
            a[(r, col + 1)] = s;
            a[(r, col + 2)] = u * c;
            a[(r, col + 3)] = u * s;
        }
    }
    let b = DVector::from_column_slice(y);
    let qr = a.clone().qr();
    let coef = qr.r().solve_upper_triangular(&(qr.q().transpose() * &b))?;
    if coef.iter().any(|c| !c.is_finite()) {
        return None;
    }
    let resid = &b - &a * &coef;
    let rss = resid.norm_squared();
    let dof = n - params;
    // The harmonic coefficients of a well-spread window have variance about
    // 2 sigma^2 / n; this is what the harmonic selection compares amplitudes with.
    let sigma2 = rss / dof as f64;
    let coef_sigma = (2.0 * sigma2 / n as f64).sqrt();
    Some(WindowFit {
        centre,
        offset: coef[0],
        harmonics: (0..orders.len())
            .map(|h| (coef[2 + 4 * h], coef[3 + 4 * h]))
            .collect(),
        coef_sigma,
        rss,
        dof,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn recovers_a_ramped_two_tone_motion_at_the_centre() {
        // amplitude growing linearly through the window; the value at the centre is exact
        let w = 2.0 * PI * 50.0;
        let t: Vec<f64> = (0..320).map(|k| 1.0 + k as f64 / 2000.0).collect();
        let centre = 1.0 + 0.08;
        let y: Vec<f64> = t
            .iter()
            .map(|&t| {
                let amp = 0.3 * (1.0 + 2.0 * (t - centre));
                0.01 + amp * (w * t).sin() + 0.015 * (2.0 * w * t).cos()
            })
            .collect();
        let f = fit(&t, &y, centre, 0.08, w, &[1, 2]).expect("fits");
        assert!((f.offset - 0.01).abs() < 1e-9, "{}", f.offset);
        assert!((f.harmonics[0].1 - 0.3).abs() < 1e-9, "{:?}", f.harmonics);
        assert!(f.harmonics[0].0.abs() < 1e-9);
        assert!((f.harmonics[1].0 - 0.015).abs() < 1e-9);
        assert!(f.rss < 1e-18);
    }

    #[test]
    fn too_few_samples_give_no_fit() {
        let t: Vec<f64> = (0..10).map(|k| k as f64 * 1e-3).collect();
        let y = vec![0.0; 10];
        assert!(fit(&t, &y, 0.005, 0.005, 314.0, &[1, 2]).is_none());
    }
}
