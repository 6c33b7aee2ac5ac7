//! Ordinary least-squares straight line, with the Pearson correlation the paper's
//! linearity test (r > 0.9) is stated in.

/// A straight line `y = slope * t + intercept` fitted over `[t_start, t_end]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearFit {
    pub slope: f64,
    pub intercept: f64,
    /// Pearson correlation of `t` and `y`; 0 when `y` is constant (undefined there, and a
    /// flat curve is not a rising one).
    pub r: f64,
    pub t_start: f64,
    pub t_end: f64,
    /// Number of samples in the fit.
    pub n: usize,
}

impl LinearFit {
    /// The line's value at `t`.
    pub fn at(&self, t: f64) -> f64 {
        self.slope * t + self.intercept
    }
}

/// Least-squares line through `(t[i], y[i])`.
///
/// `None` when the slices differ in length, hold fewer than two points, hold a non-finite
/// value, or all `t` are equal. Sums are taken about the means so that times far from zero
/// (a long record) do not cancel digits.
pub fn least_squares(t: &[f64], y: &[f64]) -> Option<LinearFit> {
    let n = t.len();
    if n != y.len() || n < 2 || t.iter().chain(y).any(|v| !v.is_finite()) {
        return None;
    }
    let nf = n as f64;
    let mt = t.iter().sum::<f64>() / nf;
    let my = y.iter().sum::<f64>() / nf;
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    for (a, b) in t.iter().zip(y) {
        let (dt, dy) = (a - mt, b - my);
        sxx += dt * dt;
        syy += dy * dy;
        sxy += dt * dy;
    }
    if sxx <= 0.0 || !sxx.is_finite() || !syy.is_finite() {
        return None;
    }
    let slope = sxy / sxx;
    let r = if syy > 0.0 {
        (sxy / (sxx.sqrt() * syy.sqrt())).clamp(-1.0, 1.0)
    } else {
        0.0
    };
    let (t_start, t_end) = t
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    Some(LinearFit {
        slope,
        intercept: my - slope * mt,
        r,
        t_start,
        t_end,
        n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_line_is_recovered_exactly() {
        let t: Vec<f64> = (0..50).map(|i| 100.0 + 0.01 * f64::from(i)).collect();
        let y: Vec<f64> = t.iter().map(|&v| 3.5 * v - 7.25).collect();
        let f = least_squares(&t, &y).expect("fit");
        // Exact up to rounding: 1e-9 relative.
        assert!((f.slope - 3.5).abs() < 1e-9, "{}", f.slope);
        assert!((f.intercept + 7.25).abs() < 1e-6, "{}", f.intercept);
        assert!((f.r - 1.0).abs() < 1e-12, "{}", f.r);
        assert_eq!(f.n, 50);
        assert_eq!(f.t_start, t[0]);
        assert_eq!(f.t_end, t[49]);
    }

    #[test]
    fn falling_line_has_r_minus_one() {
        let t = [0.0, 1.0, 2.0, 3.0];
        let y = [3.0, 1.0, -1.0, -3.0];
        let f = least_squares(&t, &y).expect("fit");
        assert!((f.slope + 2.0).abs() < 1e-12);
        assert!((f.r + 1.0).abs() < 1e-12);
    }

    #[test]
    fn known_scatter_gives_textbook_values() {
        // y = 1, 3, 2, 5 at t = 0..3: slope 1.1, intercept 1.1, r = 11/sqrt(5 * 8.75 * 3.2)...
        let t = [0.0, 1.0, 2.0, 3.0];
        let y = [1.0, 3.0, 2.0, 5.0];
        let f = least_squares(&t, &y).expect("fit");
        // sxx = 5, sxy = 5.5, syy = 8.75.
        assert!((f.slope - 1.1).abs() < 1e-12);
        assert!((f.intercept - 1.1).abs() < 1e-12);
        assert!((f.r - 5.5 / (5.0f64 * 8.75).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn degenerate_inputs_are_refused() {
        assert!(least_squares(&[1.0], &[1.0]).is_none());
        assert!(least_squares(&[1.0, 1.0], &[1.0, 2.0]).is_none());
        assert!(least_squares(&[1.0, 2.0], &[1.0]).is_none());
        assert!(least_squares(&[1.0, 2.0], &[1.0, f64::NAN]).is_none());
        let flat = least_squares(&[1.0, 2.0, 3.0], &[4.0, 4.0, 4.0]).expect("flat fits");
        assert_eq!(flat.slope, 0.0);
        assert_eq!(flat.r, 0.0);
    }
}
