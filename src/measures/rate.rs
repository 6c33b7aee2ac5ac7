//! Conveyance rate from the linear part of a rising curve (seed paper eqs. 8 and 9).
//!
//! `R_c,s = (1/N_tot) dN_c/dt` from the discharged count and
//! `R_c = (pi d0² / 4 V_tot) dh/dt` from the heap height: both are the slope of a straight
//! line fitted to "the linear part" of the curve, divided by the curve's full-discharge
//! value. The paper asks for r > 0.9 and picked its window by eye ([6, 12] s for the
//! experiment). [`LinearRule`] makes that choice reproducible; [`fit_window`] takes a
//! window from the user instead.
//!
//! # The rule for the linear part
//! 1. **Start**: the first sample where the curve has risen by `start_fraction` (5 %) of its
//!    whole rise (`max(y) - y[0]`), and above its first value (so after the first discharge).
//! 2. **End**: the first sample where the curve reaches `end_fraction` (95 %) of its
//!    full-discharge value (`N_tot`, or the full heap height), else the last sample.
//! 3. Fit least squares over that window. It is linear when r ≥ `min_r` (0.9) **and** the
//!    slopes fitted to its first and last thirds (by time) are each within
//!    `max_slope_change` (10 %) of the whole window's slope. r alone is too weak: the
//!    peer code's 10 s discharge curve has r = 0.99 over 1-10 s while its slope doubles.
//! 4. If not linear, shrink the window by `trim_step` (2 %) of its first duration and go
//!    to 3. The end is moved back only when the last third is slower than the window by
//!    more than the tolerance and by at least as much as the first third is off (the curve
//!    saturates); otherwise the start is moved forward (the flow is still developing, so
//!    the late, developed part is kept).
//! 5. Give up with [`MeasureError::NotLinear`] when the window would become shorter than
//!    `min_fraction_of_duration` (30 %) of its first duration or hold fewer than
//!    `min_points` (9) samples.

use super::fit::{least_squares, LinearFit};
use super::{check_series, heap, positive, MeasureError};

/// Parameters of the rule that picks the linear part (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearRule {
    /// Least Pearson correlation of a linear window (the paper's 0.9).
    pub min_r: f64,
    /// The window starts once the curve has risen by this fraction of its whole rise.
    pub start_fraction: f64,
    /// The window ends once the curve reaches this fraction of the full-discharge value.
    pub end_fraction: f64,
    /// Largest relative difference between an end third's slope and the window's slope.
    pub max_slope_change: f64,
    /// Shortest window, as a fraction of the first window's duration.
    pub min_fraction_of_duration: f64,
    /// Fewest samples in a window.
    pub min_points: usize,
    /// How much each shrink takes off, as a fraction of the first window's duration.
    pub trim_step: f64,
}

impl Default for LinearRule {
    fn default() -> Self {
        Self {
            min_r: 0.9,
            start_fraction: 0.05,
            end_fraction: 0.95,
            max_slope_change: 0.10,
            min_fraction_of_duration: 0.3,
            min_points: 9,
            trim_step: 0.02,
        }
    }
}

impl LinearRule {
    fn validate(&self) -> Result<(), MeasureError> {
        let unit = |name, v: f64, lo_open: bool| {
            let ok = v.is_finite() && v <= 1.0 && if lo_open { v > 0.0 } else { v >= 0.0 };
            if ok {
                Ok(())
            } else {
                Err(MeasureError::InvalidParameter {
                    name,
                    value: v,
                    why: "must lie in [0, 1] (or (0, 1])",
                })
            }
        };
        unit("min_r", self.min_r, false)?;
        unit("start_fraction", self.start_fraction, false)?;
        unit("end_fraction", self.end_fraction, true)?;
        unit(
            "min_fraction_of_duration",
            self.min_fraction_of_duration,
            true,
        )?;
        unit("trim_step", self.trim_step, true)?;
        positive("max_slope_change", self.max_slope_change)?;
        Ok(())
    }
}

/// A conveyance rate (1/s, the fraction of the fill discharged per second) and the fit
/// it came from, so a summary can report the window and r.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RateFit {
    pub rate: f64,
    pub fit: LinearFit,
}

/// The linear part of a rising curve `y(t)` whose full-discharge value is `total`,
/// chosen by `rule`.
pub fn linear_part(
    t: &[f64],
    y: &[f64],
    total: f64,
    rule: &LinearRule,
) -> Result<LinearFit, MeasureError> {
    rule.validate()?;
    positive("total", total)?;
    let min_points = rule.min_points.max(3);
    check_series("curve", t, y, min_points)?;
    let y0 = y[0];
    let y_max = y.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if y_max <= y0 {
        return Err(MeasureError::NoRise);
    }
    let threshold = y0 + rule.start_fraction * (y_max - y0);
    let first = y
        .iter()
        .position(|&v| v >= threshold && v > y0)
        .ok_or(MeasureError::NoRise)?;
    let last = y
        .iter()
        .position(|&v| v >= rule.end_fraction * total)
        .unwrap_or(y.len() - 1);
    let (mut a, mut b) = (t[first], t[last]);
    let duration = b - a;
    let min_duration = rule.min_fraction_of_duration * duration;
    let step = rule.trim_step * duration;
    let mut last_seen = (a, b, 0.0, f64::INFINITY);
    // A little slack so that rounding in the repeated steps does not drop the last window.
    while b - a >= min_duration - 1e-9 * duration && b > a {
        let w = window(t, y, a, b);
        if w.0.len() < min_points {
            break;
        }
        let Some(fit) = least_squares(w.0, w.1) else {
            break;
        };
        let third = (b - a) / 3.0;
        let s1 = slope_in(t, y, a, a + third);
        let s3 = slope_in(t, y, b - third, b);
        let (Some(s1), Some(s3)) = (s1, s3) else {
            break;
        };
        let s = fit.slope;
        let (d1, d3) = if s > 0.0 {
            ((s1 - s).abs() / s, (s - s3) / s)
        } else {
            (f64::INFINITY, f64::NEG_INFINITY)
        };
        let change = d1.max(d3.abs());
        last_seen = (fit.t_start, fit.t_end, fit.r, change);
        if fit.r >= rule.min_r && change <= rule.max_slope_change {
            return Ok(fit);
        }
        if d3 > rule.max_slope_change && d3 >= d1 {
            b -= step;
        } else {
            a += step;
        }
    }
    Err(MeasureError::NotLinear {
        t_start: last_seen.0,
        t_end: last_seen.1,
        r: last_seen.2,
        slope_change: 100.0 * last_seen.3,
        min_duration,
        min_points,
    })
}

/// Least-squares line over the samples with `t0 <= t <= t1` (a window the user chose).
pub fn fit_window(t: &[f64], y: &[f64], t0: f64, t1: f64) -> Result<LinearFit, MeasureError> {
    check_series("curve", t, y, 2)?;
    let w = window(t, y, t0, t1);
    least_squares(w.0, w.1).ok_or(MeasureError::EmptyWindow {
        t0,
        t1,
        n: w.0.len(),
    })
}

/// `R_c,s` (eq. 9) from the discharged count `n_c(t)` of a fill of `n_tot` beads.
pub fn rate_from_count(
    t: &[f64],
    n_c: &[f64],
    n_tot: f64,
    rule: &LinearRule,
) -> Result<RateFit, MeasureError> {
    let fit = linear_part(t, n_c, n_tot, rule)?;
    Ok(RateFit {
        rate: fit.slope / n_tot,
        fit,
    })
}

/// `R_c` (eq. 8) from the heap height `h(t)` (m) in a silo of diameter `d0` (m), for a
/// fill of bulk volume `v_tot` (m³).
pub fn rate_from_heap(
    t: &[f64],
    h: &[f64],
    v_tot: f64,
    d0: f64,
    rule: &LinearRule,
) -> Result<RateFit, MeasureError> {
    let full = heap::full_height(v_tot, d0)?;
    let fit = linear_part(t, h, full, rule)?;
    Ok(RateFit {
        rate: fit.slope / full,
        fit,
    })
}

/// `R_c,s` over a window the user chose.
pub fn rate_from_count_in(
    t: &[f64],
    n_c: &[f64],
    n_tot: f64,
    t0: f64,
    t1: f64,
) -> Result<RateFit, MeasureError> {
    let n_tot = positive("n_tot", n_tot)?;
    let fit = fit_window(t, n_c, t0, t1)?;
    Ok(RateFit {
        rate: fit.slope / n_tot,
        fit,
    })
}

/// `R_c` from the heap height over a window the user chose.
pub fn rate_from_heap_in(
    t: &[f64],
    h: &[f64],
    v_tot: f64,
    d0: f64,
    t0: f64,
    t1: f64,
) -> Result<RateFit, MeasureError> {
    let full = heap::full_height(v_tot, d0)?;
    let fit = fit_window(t, h, t0, t1)?;
    Ok(RateFit {
        rate: fit.slope / full,
        fit,
    })
}

/// The samples with `t0 <= t <= t1`; `t` is sorted.
fn window<'a>(t: &'a [f64], y: &'a [f64], t0: f64, t1: f64) -> (&'a [f64], &'a [f64]) {
    let lo = t.partition_point(|&v| v < t0);
    let hi = t.partition_point(|&v| v <= t1).max(lo);
    (&t[lo..hi], &y[lo..hi])
}

fn slope_in(t: &[f64], y: &[f64], t0: f64, t1: f64) -> Option<f64> {
    let w = window(t, y, t0, t1);
    least_squares(w.0, w.1).map(|f| f.slope)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(t_end: f64, dt: f64) -> Vec<f64> {
        let n = (t_end / dt).round() as usize;
        (0..=n).map(|i| i as f64 * dt).collect()
    }

    #[test]
    fn straight_line_gives_its_slope_over_n_tot() {
        let t = grid(10.0, 0.01);
        let y: Vec<f64> = t.iter().map(|&v| 100.0 * v).collect();
        let r = rate_from_count(&t, &y, 1500.0, &LinearRule::default()).expect("linear");
        assert!((r.rate - 100.0 / 1500.0).abs() < 1e-12, "{}", r.rate);
        assert!((r.fit.r - 1.0).abs() < 1e-12);
        // Starts at 5 % of the rise (50 beads, t = 0.5 s), ends at the last sample.
        assert!((r.fit.t_start - 0.5).abs() < 1e-9, "{}", r.fit.t_start);
        assert_eq!(r.fit.t_end, 10.0);
    }

    #[test]
    fn curved_start_is_rejected() {
        // Nothing until 1 s, a parabolic ramp to slope 100/s at 3 s, then a straight line.
        let t = grid(10.0, 0.01);
        let y: Vec<f64> = t
            .iter()
            .map(|&v| {
                if v < 1.0 {
                    0.0
                } else if v < 3.0 {
                    25.0 * (v - 1.0).powi(2)
                } else {
                    100.0 + 100.0 * (v - 3.0)
                }
            })
            .collect();
        let r = rate_from_count(&t, &y, 1500.0, &LinearRule::default()).expect("linear");
        // The ramp is cut off well into it, and the slope is the straight part's within 3 %.
        assert!(r.fit.t_start > 2.0, "start {}", r.fit.t_start);
        assert!((r.rate * 1500.0 - 100.0).abs() < 3.0, "{}", r.rate * 1500.0);
        // The whole curve from the first discharge is 4 % low (95.6/s).
        let all = rate_from_count_in(&t, &y, 1500.0, 1.0, 10.0).expect("fit");
        assert!(all.rate * 1500.0 < 97.0, "{}", all.rate * 1500.0);
    }

    #[test]
    fn logistic_discharge_finds_the_middle() {
        // N(t) = 1500 / (1 + exp(-(t - 5))): peak rate k/4 = 0.25 /s at t = 5 s,
        // 95 % reached at 5 + ln 19 = 7.94 s.
        let t = grid(12.0, 0.01);
        let y: Vec<f64> = t
            .iter()
            .map(|&v| 1500.0 / (1.0 + (-(v - 5.0)).exp()))
            .collect();
        let r = rate_from_count(&t, &y, 1500.0, &LinearRule::default()).expect("linear");
        assert!(r.fit.t_start < 5.0 && r.fit.t_end > 5.0, "{:?}", r.fit);
        assert!(r.fit.t_end <= 5.0 + 19f64.ln() + 1e-9, "{:?}", r.fit);
        // Within 10 % below the peak rate: a straight window over an S is a chord.
        assert!(r.rate <= 0.25 && r.rate > 0.225, "{}", r.rate);
    }

    #[test]
    fn noisy_line_passes_and_keeps_its_slope() {
        let t = grid(10.0, 0.05);
        // Deterministic noise of +-5 beads.
        let y: Vec<f64> = t
            .iter()
            .enumerate()
            .map(|(i, &v)| 80.0 * v + 5.0 * ((i * 7919 % 101) as f64 / 50.0 - 1.0))
            .collect();
        let r = rate_from_count(&t, &y, 1500.0, &LinearRule::default()).expect("linear");
        assert!((r.rate * 1500.0 - 80.0).abs() < 0.8, "{}", r.rate * 1500.0);
        assert!(r.fit.r > 0.99);
    }

    #[test]
    fn strongly_curved_curve_has_no_linear_part() {
        let t = grid(10.0, 0.01);
        let y: Vec<f64> = t.iter().map(|&v| v.powi(4)).collect();
        let e = rate_from_count(&t, &y, 1e5, &LinearRule::default()).expect_err("curved");
        assert!(matches!(e, MeasureError::NotLinear { .. }), "{e}");
    }

    #[test]
    fn heap_rate_matches_eq_8() {
        // h rises 1 mm/s: R_c = pi d0² / (4 V_tot) * 1e-3 = 0.04158 /s for the paper silo.
        let t = grid(20.0, 0.05);
        let h: Vec<f64> = t.iter().map(|&v| 1e-3 * v).collect();
        let r = rate_from_heap(&t, &h, 170e-9, 3e-3, &LinearRule::default()).expect("linear");
        let expected = std::f64::consts::PI * 9e-6 / 4.0 / 170e-9 * 1e-3;
        assert!(
            (r.rate - expected).abs() < 1e-12 * expected.max(1.0),
            "{}",
            r.rate
        );
        // The full heap (24.05 mm) is never reached in 20 mm: the window runs to the end.
        assert_eq!(r.fit.t_end, 20.0);
        let w = rate_from_heap_in(&t, &h, 170e-9, 3e-3, 6.0, 12.0).expect("fit");
        assert!((w.rate - expected).abs() < 1e-9);
        assert!((w.fit.t_start - 6.0).abs() < 1e-9 && (w.fit.t_end - 12.0).abs() < 1e-9);
    }

    #[test]
    fn bad_inputs_are_errors() {
        let rule = LinearRule::default();
        let t = grid(1.0, 0.1);
        let flat = vec![3.0; t.len()];
        assert_eq!(
            rate_from_count(&t, &flat, 10.0, &rule),
            Err(MeasureError::NoRise)
        );
        assert!(matches!(
            rate_from_count(&t, &flat[1..], 10.0, &rule),
            Err(MeasureError::LengthMismatch { .. })
        ));
        let mut nan = t.clone();
        nan[3] = f64::NAN;
        assert!(matches!(
            rate_from_count(&t, &nan, 10.0, &rule),
            Err(MeasureError::NonFinite { index: 3, .. })
        ));
        let mut back = t.clone();
        back[4] = back[2];
        assert!(matches!(
            fit_window(&back, &t, 0.0, 1.0),
            Err(MeasureError::NotIncreasing { index: 4 })
        ));
        assert!(matches!(
            fit_window(&t, &t, 5.0, 6.0),
            Err(MeasureError::EmptyWindow { n: 0, .. })
        ));
        assert!(rate_from_count(&t, &t, 0.0, &rule).is_err());
        let bad = LinearRule { min_r: 2.0, ..rule };
        assert!(rate_from_count(&t, &t, 10.0, &bad).is_err());
    }
}
