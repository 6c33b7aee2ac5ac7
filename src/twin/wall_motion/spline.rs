//! A natural cubic spline through (t_j, y_j): value, slope and curvature anywhere, so
//! the slowly varying coefficients of the motion fit can be differentiated smoothly.

/// The spline's knots and second derivatives at them.
#[derive(Debug, Clone)]
pub struct Spline {
    t: Vec<f64>,
    y: Vec<f64>,
    m: Vec<f64>,
}

impl Spline {
    /// Knot times must increase strictly; one knot gives a constant, two a line.
    pub fn new(t: Vec<f64>, y: Vec<f64>) -> Self {
        let n = t.len();
        let mut m = vec![0.0; n];
        if n >= 3 {
            // Tridiagonal system for the interior second derivatives (natural ends),
            // solved by the Thomas algorithm.
            let mut diag = vec![0.0; n];
            let mut rhs = vec![0.0; n];
            let mut upper = vec![0.0; n];
            for i in 1..n - 1 {
                let h0 = t[i] - t[i - 1];
                let h1 = t[i + 1] - t[i];
                diag[i] = 2.0 * (h0 + h1);
                upper[i] = h1;
                rhs[i] = 6.0 * ((y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0);
            }
            for i in 2..n - 1 {
                let lower = t[i] - t[i - 1];
                let w = lower / diag[i - 1];
                diag[i] -= w * upper[i - 1];
                rhs[i] -= w * rhs[i - 1];
            }
            for i in (1..n - 1).rev() {
                let next = if i + 1 < n - 1 { m[i + 1] } else { 0.0 };
                m[i] = (rhs[i] - upper[i] * next) / diag[i];
            }
        }
        Spline { t, y, m }
    }

    /// Value, first and second derivative at `x` (held linear beyond the end knots).
    pub fn eval(&self, x: f64) -> (f64, f64, f64) {
        let n = self.t.len();
        match n {
            0 => return (0.0, 0.0, 0.0),
            1 => return (self.y[0], 0.0, 0.0),
            _ => {}
        }
        let k = self.t.partition_point(|&s| s <= x).clamp(1, n - 1) - 1;
        let (t0, t1) = (self.t[k], self.t[k + 1]);
        let h = t1 - t0;
        let (y0, y1, m0, m1) = (self.y[k], self.y[k + 1], self.m[k], self.m[k + 1]);
        let slope0 = (y1 - y0) / h - h * (2.0 * m0 + m1) / 6.0;
        if x < t0 {
            return (y0 + slope0 * (x - t0), slope0, 0.0);
        }
        if x > t1 {
            let slope1 = (y1 - y0) / h + h * (m0 + 2.0 * m1) / 6.0;
            return (y1 + slope1 * (x - t1), slope1, 0.0);
        }
        let a = (t1 - x) / h;
        let b = (x - t0) / h;
        let value = a * y0 + b * y1 + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * h * h / 6.0;
        let slope = (y1 - y0) / h + ((1.0 - 3.0 * a * a) * m0 + (3.0 * b * b - 1.0) * m1) * h / 6.0;
        let curvature = a * m0 + b * m1;
        (value, slope, curvature)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn passes_its_knots_and_follows_a_smooth_curve() {
        // sin over knots 0.05 apart: a natural spline is within 1e-5 inside and its
        // derivatives within 1e-3 away from the ends (where the natural condition bends it)
        let t: Vec<f64> = (0..=40).map(|k| k as f64 * 0.05).collect();
        let y: Vec<f64> = t.iter().map(|t| t.sin()).collect();
        let s = Spline::new(t.clone(), y.clone());
        for (ti, yi) in t.iter().zip(&y) {
            assert!((s.eval(*ti).0 - yi).abs() < 1e-12);
        }
        for k in 0..100 {
            let x = 0.5 + k as f64 * 0.01;
            let (v, d, c) = s.eval(x);
            assert!((v - x.sin()).abs() < 1e-5, "{x}");
            assert!((d - x.cos()).abs() < 1e-3, "{x}");
            assert!((c + x.sin()).abs() < 1e-2, "{x}");
        }
    }

    #[test]
    fn short_series_are_constants_and_lines() {
        assert_eq!(Spline::new(vec![1.0], vec![2.0]).eval(5.0), (2.0, 0.0, 0.0));
        let l = Spline::new(vec![0.0, 1.0], vec![0.0, 2.0]);
        let (v, d, c) = l.eval(0.25);
        assert!((v - 0.5).abs() < 1e-15 && (d - 2.0).abs() < 1e-15 && c == 0.0);
        let (v, _, _) = l.eval(2.0);
        assert!((v - 4.0).abs() < 1e-15);
    }
}
