//! What a heap-height curve h(t) is reduced to for a comparison: the conveyance rate
//! R_c of the seed paper's eq. 8 over the curve's own linear part (as the paper rates
//! the experiment and each simulation), the start-up delay, the tail (t_90) and the
//! final height; and the noise of a measured curve, from its sample-to-sample roughness.
//! The same functions measure the measured and the predicted curves, so the two are the
//! same quantities.

use crate::measures::rate::{linear_part, LinearRule};

/// The start-up delay is when the curve first reaches this fraction of the full heap.
pub const START_FRACTION: f64 = 0.05;
/// The tail is when the curve reaches this fraction of its final height.
pub const TAIL_FRACTION: f64 = 0.9;
/// The final height is the mean over this last stretch of the curve (s).
pub const FINAL_STRETCH_S: f64 = 0.25;

/// The measures of one curve; None where the curve does not define one (no rise).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Features {
    /// Conveyance rate (1/s) over the linear part, and that window (s).
    pub rc_per_s: Option<f64>,
    pub rc_window_s: Option<(f64, f64)>,
    pub startup_s: Option<f64>,
    pub t90_s: Option<f64>,
    pub final_mm: Option<f64>,
}

/// The window R_c is taken over: the curve's linear part by the rule of
/// `measures::rate`, found on the curve smoothed by a running median (so one noisy
/// sample does not start it).
pub fn rate_window(t: &[f64], h: &[f64], full_mm: f64) -> Option<(f64, f64)> {
    let smooth = running_median(h, 5);
    let fit = linear_part(t, &smooth, full_mm, &LinearRule::default()).ok()?;
    Some((fit.t_start, fit.t_end))
}

/// The features of h(t) (mm) for a fill whose full heap is `full_mm`.
pub fn features(t: &[f64], h: &[f64], full_mm: f64) -> Features {
    let smooth = running_median(h, 5);
    let window = rate_window(t, h, full_mm);
    let rc_per_s = window
        .and_then(|(a, b)| slope(t, h, a, b))
        .map(|s| s / full_mm);
    let final_mm = final_height(t, h);
    Features {
        rc_per_s,
        rc_window_s: window,
        startup_s: crossing(t, &smooth, START_FRACTION * full_mm),
        t90_s: final_mm.and_then(|f| {
            if f > START_FRACTION * full_mm {
                crossing(t, &smooth, TAIL_FRACTION * f)
            } else {
                None
            }
        }),
        final_mm,
    }
}

/// Least-squares slope of h over [a, b].
pub fn slope(t: &[f64], h: &[f64], a: f64, b: f64) -> Option<f64> {
    let i = t.partition_point(|&s| s < a);
    let j = t.partition_point(|&s| s <= b);
    crate::measures::fit::least_squares(&t[i..j], &h[i..j]).map(|f| f.slope)
}

/// Standard error of that slope for white noise of `sigma` on each sample.
pub fn slope_sigma(t: &[f64], a: f64, b: f64, sigma: f64) -> f64 {
    let i = t.partition_point(|&s| s < a);
    let j = t.partition_point(|&s| s <= b);
    let w = &t[i..j];
    if w.len() < 3 {
        return f64::INFINITY;
    }
    let mean = w.iter().sum::<f64>() / w.len() as f64;
    let sxx: f64 = w.iter().map(|x| (x - mean) * (x - mean)).sum();
    sigma / sxx.sqrt()
}

/// Mean of the last [`FINAL_STRETCH_S`] of the curve, and how many samples it took.
pub fn final_height(t: &[f64], h: &[f64]) -> Option<f64> {
    let end = *t.last()?;
    let i = t.partition_point(|&s| s < end - FINAL_STRETCH_S);
    let tail = &h[i..];
    (!tail.is_empty()).then(|| tail.iter().sum::<f64>() / tail.len() as f64)
}

/// Samples in the final stretch (for the final height's standard error).
pub fn final_count(t: &[f64]) -> usize {
    let Some(&end) = t.last() else { return 0 };
    t.len() - t.partition_point(|&s| s < end - FINAL_STRETCH_S)
}

/// First time the curve reaches `level`, interpolated between samples.
pub fn crossing(t: &[f64], h: &[f64], level: f64) -> Option<f64> {
    let k = h.iter().position(|&v| v >= level)?;
    if k == 0 {
        return Some(t[0]);
    }
    let (h0, h1) = (h[k - 1], h[k]);
    let s = if h1 > h0 {
        (level - h0) / (h1 - h0)
    } else {
        1.0
    };
    Some(t[k - 1] + s * (t[k] - t[k - 1]))
}

/// Local slope of the curve around time `at` (over +- `half` s), for turning a
/// height's noise into a time's.
pub fn local_slope(t: &[f64], h: &[f64], at: f64, half: f64) -> Option<f64> {
    slope(t, h, at - half, at + half).filter(|s| *s > 0.0)
}

/// The rms noise of a sampled curve from its second differences: for white noise e,
/// e[k+1] - 2 e[k] + e[k-1] has variance 6 sigma^2, while a smooth curve's second
/// difference at the gauge's rate is tiny. The median absolute value keeps arrivals of
/// single beads and the odd step from inflating it.
pub fn noise_rms(h: &[f64]) -> f64 {
    if h.len() < 5 {
        return 0.0;
    }
    let mut d: Vec<f64> = h
        .windows(3)
        .map(|w| (w[2] - 2.0 * w[1] + w[0]).abs())
        .collect();
    let mid = d.len() / 2;
    let mad = *d.select_nth_unstable_by(mid, f64::total_cmp).1;
    1.4826 * mad / 6f64.sqrt()
}

/// Median over a centred window of `width` samples (shorter at the ends).
pub fn running_median(h: &[f64], width: usize) -> Vec<f64> {
    let half = width / 2;
    (0..h.len())
        .map(|k| {
            let a = k.saturating_sub(half);
            let b = (k + half + 1).min(h.len());
            let mut w = h[a..b].to_vec();
            w.sort_by(f64::total_cmp);
            w[w.len() / 2]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    /// A heap that starts at 0.8 s and rises at 1 mm/s to 4 mm (the whole fill of a full
    /// heap of 4.2 mm but for a few beads), sampled at 50 Hz.
    fn ramp(noise: f64) -> (Vec<f64>, Vec<f64>) {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let n = Normal::new(0.0, noise.max(1e-300)).expect("valid");
        let t: Vec<f64> = (0..300).map(|k| k as f64 * 0.02).collect();
        let h = t
            .iter()
            .map(|&t| {
                (t - 0.8).clamp(0.0, 4.0) + if noise > 0.0 { n.sample(&mut rng) } else { 0.0 }
            })
            .collect();
        (t, h)
    }

    #[test]
    fn features_of_a_known_curve() {
        let (t, h) = ramp(0.0);
        let full = 4.2;
        let f = features(&t, &h, full);
        assert!(
            (f.rc_per_s.expect("rate") - 1.0 / full).abs() < 1e-9,
            "{f:?}"
        );
        // 5 % of the full heap (0.21 mm) at 1.01 s; 90 % of the final 4 mm at 4.4 s
        assert!((f.startup_s.expect("start") - 1.01).abs() < 1e-9);
        assert!((f.t90_s.expect("tail") - 4.4).abs() < 1e-9);
        assert!((f.final_mm.expect("final") - 4.0).abs() < 1e-12);
    }

    #[test]
    fn noise_is_read_from_the_roughness_not_the_rise() {
        let (_, h) = ramp(0.05);
        let s = noise_rms(&h);
        assert!((s - 0.05).abs() < 0.008, "{s}");
        let (_, h) = ramp(0.0);
        assert!(noise_rms(&h) < 1e-9);
    }

    #[test]
    fn a_flat_curve_has_no_rate_start_or_tail() {
        let t: Vec<f64> = (0..100).map(|k| k as f64 * 0.02).collect();
        let h = vec![0.0; 100];
        assert_eq!(rate_window(&t, &h, 10.0), None);
        let f = features(&t, &h, 10.0);
        assert_eq!((f.rc_per_s, f.startup_s, f.t90_s), (None, None, None));
        assert_eq!(f.final_mm, Some(0.0));
    }
}
