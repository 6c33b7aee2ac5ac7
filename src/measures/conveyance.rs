//! Mean bead displacement and conveyance velocity (seed paper §4.1, eq. 13).
//!
//! `d_x(t) = ∫ v_x dt` is integrated from a sampled mean velocity by the trapezoid rule.
//! The beads' motion is a local oscillation at the drive frequency on top of a drift; the
//! conveyance velocity `v_c` is the slope of the envelope of `d_x`.
//!
//! # The rule for v_c and v_cs
//! Time is cut into whole vibration periods `T = 1/f` counted from the first sample (the
//! drive start, so the periods are phase-locked to the drive). In each period the
//! envelope point is the maximum of `d_x`: the largest sample, refined by the vertex of the
//! parabola through it and its two neighbours (so that the sample grid does not jitter the
//! peak's time, which would enter the slope as a whole sample interval). `v_c` for three adjacent periods
//! `k, k+1, k+2` is the least-squares slope through their three envelope points, and is
//! reported at the middle of period `k+1`. A period not wholly covered by samples is not
//! used. Because the maxima of a periodic oscillation sit at the same phase in each period,
//! the oscillation drops out of the slope, and a drift so fast that `d_x` never turns back
//! still gives its slope (the maxima then sit at the period ends).
//!
//! The steady `v_cs` is the median of the `v_c` values whose time lies in a given range
//! (all of them when none is given); the median ignores the start-up and the
//! emptying-trough tail that a mean would blend in. Its spread is reported as the median
//! absolute deviation.

use super::fit::least_squares;
use super::{check_series, positive, MeasureError};

/// Fewest samples a vibration period must hold for its maximum to mean anything.
pub const MIN_SAMPLES_PER_PERIOD: usize = 4;

/// `d_x(t)` from `v_x(t)` by the trapezoid rule, starting at 0 at `t[0]`.
pub fn displacement(t: &[f64], v: &[f64]) -> Result<Vec<f64>, MeasureError> {
    check_series("velocity", t, v, 1)?;
    let mut d = Vec::with_capacity(t.len());
    let mut acc = 0.0;
    d.push(acc);
    for i in 1..t.len() {
        acc += 0.5 * (v[i] + v[i - 1]) * (t[i] - t[i - 1]);
        d.push(acc);
    }
    Ok(d)
}

/// One value of the conveyance velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VcSample {
    /// Middle of the centre period of the three (s).
    pub t: f64,
    /// Slope of the envelope through the three periods (m/s).
    pub v_c: f64,
}

/// `v_c(t)` from `d_x(t)` for drive frequency `frequency` (Hz), by the rule in the module
/// docs. Empty when fewer than three whole periods are covered.
pub fn conveyance_velocity(
    t: &[f64],
    d: &[f64],
    frequency: f64,
) -> Result<Vec<VcSample>, MeasureError> {
    let period = 1.0 / positive("frequency", frequency)?;
    check_series("displacement", t, d, 1)?;
    let t0 = t[0];
    let t_last = t[t.len() - 1];
    // Whole periods only; the small slack keeps a period ending exactly on the last sample.
    let whole = ((t_last - t0) / period + 1e-9).floor();
    let n_periods = if whole.is_finite() && whole > 0.0 {
        whole as usize
    } else {
        0
    };
    let mut envelope = Vec::with_capacity(n_periods);
    let mut lo = 0;
    for k in 0..n_periods {
        let end = t0 + (k as f64 + 1.0) * period;
        // A sample on the boundary belongs to the next period, except the very last one.
        let hi = if k + 1 == n_periods {
            t.partition_point(|&v| v <= end + 1e-9 * period)
        } else {
            t.partition_point(|&v| v < end)
        };
        if hi - lo < MIN_SAMPLES_PER_PERIOD {
            return Err(MeasureError::TooFewSamples {
                what: "vibration period",
                needed: MIN_SAMPLES_PER_PERIOD,
                got: hi - lo,
            });
        }
        let mut best = lo;
        for i in lo..hi {
            if d[i] > d[best] {
                best = i;
            }
        }
        envelope.push(refine_peak(t, d, best));
        lo = hi;
    }
    let mut out = Vec::with_capacity(envelope.len().saturating_sub(2));
    for (k, w) in envelope.windows(3).enumerate() {
        let ts = [w[0].0, w[1].0, w[2].0];
        let ds = [w[0].1, w[1].1, w[2].1];
        if let Some(f) = least_squares(&ts, &ds) {
            out.push(VcSample {
                t: t0 + (k as f64 + 1.5) * period,
                v_c: f.slope,
            });
        }
    }
    Ok(out)
}

/// The vertex of the parabola through samples `i - 1, i, i + 1` when it is a maximum
/// between them; the sample itself otherwise (at either end, or no curvature).
fn refine_peak(t: &[f64], d: &[f64], i: usize) -> (f64, f64) {
    if i == 0 || i + 1 >= t.len() {
        return (t[i], d[i]);
    }
    let (x0, x1, x2) = (t[i - 1], t[i], t[i + 1]);
    let (y0, y1, y2) = (d[i - 1], d[i], d[i + 1]);
    let f01 = (y1 - y0) / (x1 - x0);
    let f12 = (y2 - y1) / (x2 - x1);
    let a = (f12 - f01) / (x2 - x0);
    if a.is_nan() || a >= 0.0 {
        return (t[i], d[i]);
    }
    let x = (0.5 * (x0 + x1) - f01 / (2.0 * a)).clamp(x0, x2);
    let y = y0 + f01 * (x - x0) + a * (x - x0) * (x - x1);
    if x.is_finite() && y.is_finite() {
        (x, y)
    } else {
        (t[i], d[i])
    }
}

/// The steady conveyance velocity and what it was taken over.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteadyVelocity {
    /// Median of `v_c` over the range (m/s).
    pub v_cs: f64,
    /// Median absolute deviation of those `v_c` from `v_cs` (m/s).
    pub mad: f64,
    pub t_start: f64,
    pub t_end: f64,
    /// Number of `v_c` values used.
    pub n: usize,
}

/// `v_cs`: the median of `v_c` over `range` (`[t0, t1]` s, inclusive), or over all values.
pub fn steady_velocity(
    vc: &[VcSample],
    range: Option<(f64, f64)>,
) -> Result<SteadyVelocity, MeasureError> {
    let (t0, t1) = range.unwrap_or((f64::NEG_INFINITY, f64::INFINITY));
    let picked: Vec<&VcSample> = vc.iter().filter(|s| s.t >= t0 && s.t <= t1).collect();
    if let Some(i) = picked.iter().position(|s| !s.v_c.is_finite()) {
        return Err(MeasureError::NonFinite {
            what: "v_c",
            index: i,
        });
    }
    let mut v: Vec<f64> = picked.iter().map(|s| s.v_c).collect();
    let Some(v_cs) = median(&mut v) else {
        return Err(MeasureError::TooFewSamples {
            what: "v_c in the steady range",
            needed: 1,
            got: 0,
        });
    };
    let mut dev: Vec<f64> = v.iter().map(|x| (x - v_cs).abs()).collect();
    let mad = median(&mut dev).unwrap_or(0.0);
    let t_start = picked.iter().map(|s| s.t).fold(f64::INFINITY, f64::min);
    let t_end = picked.iter().map(|s| s.t).fold(f64::NEG_INFINITY, f64::max);
    Ok(SteadyVelocity {
        v_cs,
        mad,
        t_start,
        t_end,
        n: v.len(),
    })
}

/// Median of finite values (sorts `v`); the mean of the middle two for an even count.
fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    Some(if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn grid(t_end: f64, dt: f64) -> Vec<f64> {
        let n = (t_end / dt).round() as usize;
        (0..=n).map(|i| i as f64 * dt).collect()
    }

    #[test]
    fn trapezoid_integrates_a_linear_velocity_exactly() {
        let t = grid(2.0, 0.01);
        let v: Vec<f64> = t.iter().map(|&x| 3.0 + 2.0 * x).collect();
        let d = displacement(&t, &v).expect("valid");
        for (x, dx) in t.iter().zip(&d) {
            assert!((dx - (3.0 * x + x * x)).abs() < 1e-12, "{x}: {dx}");
        }
    }

    #[test]
    fn drift_plus_oscillation_recovers_the_drift() {
        // d = v t + A sin(2 pi f t): paper-like v = 11.85 mm/s, A = 0.3 mm, f = 50 Hz,
        // sampled at 1 kHz (the paper's record interval). Within 1 %.
        let (v, a, f) = (11.85e-3, 0.3e-3, 50.0);
        let t = grid(2.0, 1e-3);
        check_drift(&t, v, a, f, 98);
        // A sample interval that does not divide the period moves the maxima off phase.
        check_drift(&grid(2.0, 0.7e-3), v, a, f, 97);
    }

    fn check_drift(t: &[f64], v: f64, a: f64, f: f64, n: usize) {
        let d: Vec<f64> = t
            .iter()
            .map(|&x| v * x + a * (2.0 * PI * f * x).sin())
            .collect();
        let vc = conveyance_velocity(t, &d, f).expect("valid");
        assert_eq!(vc.len(), n);
        for s in &vc {
            assert!((s.v_c - v).abs() < 0.01 * v, "{s:?}");
        }
        assert!((vc[0].t - 0.03).abs() < 1e-12);
        let steady = steady_velocity(&vc, None).expect("values");
        assert!((steady.v_cs - v).abs() < 0.01 * v);
    }

    #[test]
    fn velocity_route_matches_displacement_route() {
        // v_x = v + A 2 pi f cos(2 pi f t) integrates to the same d_x as above.
        let (v, a, f) = (5e-3, 0.3e-3, 50.0);
        let t = grid(1.0, 1e-4);
        let vx: Vec<f64> = t
            .iter()
            .map(|&x| v + a * 2.0 * PI * f * (2.0 * PI * f * x).cos())
            .collect();
        let d = displacement(&t, &vx).expect("valid");
        let vc = conveyance_velocity(&t, &d, f).expect("valid");
        let s = steady_velocity(&vc, Some((0.2, 0.8))).expect("values");
        assert!((s.v_cs - v).abs() < 0.01 * v, "{s:?}");
        assert!(s.t_start >= 0.2 && s.t_end <= 0.8);
    }

    #[test]
    fn steady_median_ignores_start_up_and_tail() {
        let vc: Vec<VcSample> = (0..21)
            .map(|i| VcSample {
                t: f64::from(i) * 0.1,
                v_c: if i < 3 {
                    0.0
                } else if i > 18 {
                    0.05
                } else {
                    0.01 + 1e-4 * f64::from(i % 3)
                },
            })
            .collect();
        let s = steady_velocity(&vc, None).expect("values");
        assert!((s.v_cs - 0.0101).abs() < 1e-12, "{s:?}");
        let r = steady_velocity(&vc, Some((0.5, 1.5))).expect("values");
        assert_eq!(r.n, 11);
        assert!((r.v_cs - 0.0101).abs() < 1e-12, "{r:?}");
        assert!(steady_velocity(&vc, Some((5.0, 6.0))).is_err());
    }

    #[test]
    fn coarse_sampling_and_bad_frequency_are_errors() {
        let t = grid(1.0, 0.01);
        let d = vec![0.0; t.len()];
        // 50 Hz at 100 Hz sampling: two samples a period.
        assert!(matches!(
            conveyance_velocity(&t, &d, 50.0),
            Err(MeasureError::TooFewSamples { .. })
        ));
        assert!(conveyance_velocity(&t, &d, 0.0).is_err());
        assert!(conveyance_velocity(&t, &d[1..], 5.0).is_err());
        let short = conveyance_velocity(&t, &d, 1.5).expect("valid");
        assert!(short.is_empty());
    }
}
