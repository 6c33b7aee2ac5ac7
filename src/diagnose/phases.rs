//! Where in time a run departs from its twin: the heap curve's residual (measured minus
//! the ensemble's mean) in three phases, cut at the measured curve's linear part
//! (`Comparison::window_s`, the stretch R_c is rated over): the start-up before it, the
//! steady conveying inside it, the tail after it. A run without a linear part is one
//! phase, `whole`.
//!
//! Each phase's `bias` is the mean residual and `z` that bias over the rms of the
//! pointwise uncertainty: a new packing's spread about the mean (from the band,
//! mean ∓ 2 s √(1 + 1/n)) combined with the gauge's noise. The residual is strongly
//! correlated in time, so `z` is not averaged down by the number of samples: it says how
//! many band widths the phase sits off on average, and |z| ≥ 2 is marked `outside`.

use crate::twin::compare::Band;
use crate::twin::replay::RunTwin;
use serde::Serialize;

/// A phase's residual.
#[derive(Debug, Clone, Serialize)]
pub struct Phase {
    pub name: String,
    pub from_s: f64,
    pub to_s: f64,
    pub samples: usize,
    /// Mean of measured - predicted (mm).
    pub bias_mm: f64,
    /// Rms of measured - predicted (mm).
    pub rms_mm: f64,
    /// `bias_mm` over the rms pointwise uncertainty.
    pub z: f64,
    /// |z| >= 2.
    pub outside: bool,
}

/// |z| at which a phase is marked outside the band.
pub const OUTSIDE: f64 = 2.0;

/// The run's phases, in time order; phases without samples are left out.
pub fn of(t: &RunTwin) -> Vec<Phase> {
    split(&t.band, t.comparison.window_s, t.comparison.heap_noise_mm)
}

/// The phases of a band cut at `window` (the linear part), with the gauge's `noise`.
pub fn split(b: &Band, window: Option<(f64, f64)>, noise: f64) -> Vec<Phase> {
    let end = b.t.last().copied().unwrap_or(0.0);
    let cuts: Vec<(&str, f64, f64)> = match window {
        Some((a, z)) => vec![
            ("start-up", f64::NEG_INFINITY, a),
            ("steady", a, z),
            ("tail", z, f64::INFINITY),
        ],
        None => vec![("whole", f64::NEG_INFINITY, f64::INFINITY)],
    };
    cuts.into_iter()
        .filter_map(|(name, lo, hi)| {
            let idx: Vec<usize> = (0..b.t.len())
                .filter(|&i| b.t[i] >= lo && b.t[i] < hi && b.t[i] >= 0.0)
                .filter(|&i| b.measured[i].is_finite() && b.mean[i].is_finite())
                .collect();
            if idx.is_empty() {
                return None;
            }
            let n = idx.len() as f64;
            let r: Vec<f64> = idx.iter().map(|&i| b.measured[i] - b.mean[i]).collect();
            let bias = r.iter().sum::<f64>() / n;
            let rms = (r.iter().map(|x| x * x).sum::<f64>() / n).sqrt();
            let var = idx
                .iter()
                .map(|&i| ((b.hi[i] - b.lo[i]) / 4.0).powi(2) + noise * noise)
                .sum::<f64>()
                / n;
            let z = if var > 0.0 { bias / var.sqrt() } else { 0.0 };
            Some(Phase {
                name: name.into(),
                from_s: if lo.is_finite() { lo } else { b.t[idx[0]] },
                to_s: if hi.is_finite() { hi } else { end },
                samples: idx.len(),
                bias_mm: bias,
                rms_mm: rms,
                z,
                outside: z.abs() >= OUTSIDE,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A band of 1 s at 100 Hz: the mean rises 1 mm/s, the band is +-0.2 mm (s = 0.1).
    fn band(measured: impl Fn(f64) -> f64) -> Band {
        let t: Vec<f64> = (0..=100).map(|i| i as f64 * 0.01).collect();
        Band {
            measured: t.iter().map(|&t| measured(t)).collect(),
            mean: t.clone(),
            lo: t.iter().map(|t| t - 0.2).collect(),
            hi: t.iter().map(|t| t + 0.2).collect(),
            seeds: vec![],
            t,
        }
    }

    #[test]
    fn a_late_start_shows_in_the_start_up_only() {
        // measured lags by 0.3 mm before 0.3 s, then follows the mean
        let b = band(|t| if t < 0.3 { t - 0.3 } else { t });
        let p = split(&b, Some((0.3, 0.8)), 0.0);
        let names: Vec<&str> = p.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(names, ["start-up", "steady", "tail"]);
        // bias -0.3 mm over s = 0.1 mm: z = -3, outside
        assert!((p[0].bias_mm + 0.3).abs() < 1e-12 && (p[0].z + 3.0).abs() < 1e-9);
        assert!(p[0].outside);
        assert!(p[1].bias_mm.abs() < 1e-12 && !p[1].outside);
        assert!(p[2].bias_mm.abs() < 1e-12 && !p[2].outside);
        assert_eq!(p[0].samples + p[1].samples + p[2].samples, 101);
    }

    #[test]
    fn gauge_noise_widens_the_band_and_no_window_is_one_phase() {
        // a steady bias of 0.15 mm: z 1.5 alone; with 0.1 mm of noise, 0.15 / sqrt(0.02)
        let b = band(|t| t + 0.15);
        let p = split(&b, None, 0.1);
        assert_eq!(p.len(), 1);
        assert_eq!(p[0].name, "whole");
        assert!((p[0].z - 0.15 / 0.02f64.sqrt()).abs() < 1e-9, "{}", p[0].z);
        assert!(!p[0].outside);
    }
}
