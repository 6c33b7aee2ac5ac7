//! Prediction against measurement, with the uncertainty of both, so that "different"
//! means something.
//!
//! For each measure (R_c, start-up delay, tail t_90, final height, and the curve's rms
//! difference) the predicted value is the ensemble's mean over seeds (packings); its
//! spread `s` is the seeds' standard deviation, pooled over the runs of a campaign where
//! there are several (relative for R_c and the final height, absolute for times and the
//! rms difference; pooling assumes the spread varies little between operating points).
//! The measurement's own uncertainty comes from the heap gauge's noise, read off the
//! record's roughness ([`super::curve::noise_rms`]), carried through each measure.
//!
//! A single measured curve is one draw of the experiment, so the difference is weighed
//! against the spread of a new packing about an ensemble mean: sigma^2 = s^2 (1 + 1/n) +
//! sigma_meas^2, z = (measured - predicted) / sigma. Three seeds give s with two degrees
//! of freedom, too few to judge by: the seeds' spread is therefore combined with a prior
//! spread (the model file's `[twin.spread_prior]`, measured once on an ensemble of many
//! seeds) as a conjugate (scaled inverse chi-square) update, s^2 = (nu0 s0^2 + sum
//! nu_i s_i^2) / (nu0 + sum nu_i), so the seeds and runs at hand take over as they
//! accumulate. The significance is Student's t with the Welch-Satterthwaite degrees of
//! freedom, and a measure differs when p < 0.0027 (three sigma of a normal). The verdict
//! is `agrees` unless some measure differs, and names those that do.

use super::curve::{self, Features};
use serde::Serialize;
use statrs::distribution::{ContinuousCDF, StudentsT};

/// A measure differs when its two-sided p is below this (three normal sigmas).
pub const P_DIFFERS: f64 = 0.0027;

/// The measures, in the order they are reported.
pub const MEASURES: [&str; 5] = ["rc", "startup", "t90", "final_height", "rmse"];

/// One curve (t_s, h_mm).
#[derive(Debug, Clone, Default)]
pub struct Curve {
    pub t: Vec<f64>,
    pub h: Vec<f64>,
}

/// What one run's comparison knows before the seed spread is pooled.
#[derive(Debug, Clone)]
pub struct RawComparison {
    pub full_mm: f64,
    pub heap_noise_mm: f64,
    pub measured: Features,
    pub seeds: Vec<Features>,
    /// The measurement's standard error per measure, in `MEASURES` order.
    pub meas_sigma: [f64; 5],
    pub rmse_mm: f64,
    /// rms differences of each seed's curve from the mean of the others, scaled to what
    /// a new packing's would be: the rms difference's spread under agreement.
    pub rmse_null: Vec<f64>,
    pub band: Band,
}

/// The heap curves on the measurement's times: measured, predicted mean and band.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Band {
    pub t: Vec<f64>,
    pub measured: Vec<f64>,
    pub mean: Vec<f64>,
    /// mean -+ 2 s(t) sqrt(1 + 1/n): where a new packing's curve would lie.
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
    pub seeds: Vec<Vec<f64>>,
}

/// The seed spread of one measure pooled over a campaign's runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Spread {
    /// Standard deviation (absolute, or relative to the mean when `relative`).
    pub sd: f64,
    pub relative: bool,
    pub dof: f64,
}

/// One measure compared.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Measure {
    pub name: &'static str,
    pub measured: Option<f64>,
    pub predicted: Option<f64>,
    pub relative_error: Option<f64>,
    /// Seed spread used (absolute), the measurement's standard error, and the combined
    /// standard deviation of the difference.
    pub seed_sd: f64,
    pub measurement_sd: f64,
    pub sigma: f64,
    pub z: Option<f64>,
    pub dof: f64,
    pub p: Option<f64>,
    pub differs: bool,
    /// Why a measure with no z differs: one curve defines it and the other cannot.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// A run's comparison.
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    pub measures: Vec<Measure>,
    /// The measured curve's linear part, which its R_c is taken over.
    pub window_s: Option<(f64, f64)>,
    pub heap_noise_mm: f64,
    pub seeds: usize,
    pub verdict: Verdict,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    /// "agrees" or "differs".
    pub verdict: String,
    pub differs_at: Vec<&'static str>,
}

impl Comparison {
    pub fn measure(&self, name: &str) -> Option<&Measure> {
        self.measures.iter().find(|m| m.name == name)
    }
}

fn value(f: &Features, k: usize) -> Option<f64> {
    match k {
        0 => f.rc_per_s,
        1 => f.startup_s,
        2 => f.t90_s,
        3 => f.final_mm,
        _ => None,
    }
}

/// Linear interpolation of (t, h) at `at`; held at the ends.
fn interp(t: &[f64], h: &[f64], at: f64) -> f64 {
    let k = t.partition_point(|&s| s <= at);
    if k == 0 {
        return h[0];
    }
    if k >= t.len() {
        return h[t.len() - 1];
    }
    let s = (at - t[k - 1]) / (t[k] - t[k - 1]);
    h[k - 1] + s * (h[k] - h[k - 1])
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    if v.len() < 2 {
        return (m, 0.0);
    }
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
    (m, var.sqrt())
}

/// Compares the measured heap curve with the ensemble's predicted curves, for a fill
/// whose full heap is `full_mm`. Predicted curves are read on the measured times that
/// lie within all of them.
pub fn compare_run(measured: &Curve, predicted: &[Curve], full_mm: f64) -> RawComparison {
    let t_end = predicted
        .iter()
        .filter_map(|c| c.t.last().copied())
        .fold(f64::INFINITY, f64::min);
    let keep: Vec<usize> = (0..measured.t.len())
        .filter(|&k| measured.t[k] >= 0.0 && measured.t[k] <= t_end + 1e-9)
        .collect();
    let t: Vec<f64> = keep.iter().map(|&k| measured.t[k]).collect();
    let h: Vec<f64> = keep.iter().map(|&k| measured.h[k]).collect();
    let seeds: Vec<Vec<f64>> = predicted
        .iter()
        .map(|c| t.iter().map(|&x| interp(&c.t, &c.h, x)).collect())
        .collect();
    let n = seeds.len().max(1) as f64;
    let mean: Vec<f64> = (0..t.len())
        .map(|k| seeds.iter().map(|s| s[k]).sum::<f64>() / n)
        .collect();
    let sd_t: Vec<f64> = (0..t.len())
        .map(|k| mean_sd(&seeds.iter().map(|s| s[k]).collect::<Vec<_>>()).1)
        .collect();
    let noise = curve::noise_rms(&h);

    let meas_f = curve::features(&t, &h, full_mm);
    let seed_f: Vec<Features> = seeds
        .iter()
        .map(|s| curve::features(&t, s, full_mm))
        .collect();

    let smooth = curve::running_median(&h, 5);
    let time_sigma = |at: Option<f64>| {
        at.and_then(|a| curve::local_slope(&t, &smooth, a, 0.25))
            .map_or(0.0, |s| noise / s)
    };
    let meas_sigma = [
        meas_f
            .rc_window_s
            .map_or(0.0, |(a, b)| curve::slope_sigma(&t, a, b, noise) / full_mm),
        time_sigma(meas_f.startup_s),
        time_sigma(meas_f.t90_s),
        noise / (curve::final_count(&t).max(1) as f64).sqrt(),
        0.0,
    ];

    let rms = |a: &[f64], b: &[f64]| {
        let s: f64 = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum();
        (s / a.len().max(1) as f64).sqrt()
    };
    let rmse_mm = rms(&h, &mean);
    // Leave one seed out: its rms difference from the others' mean has the variance
    // s^2 (1 + 1/(n-1)); a new packing's from the full mean s^2 (1 + 1/n), plus the
    // gauge's noise.
    let rmse_null: Vec<f64> = if seeds.len() >= 2 {
        let m = seeds.len() as f64;
        (0..seeds.len())
            .map(|j| {
                let others: Vec<f64> = (0..t.len())
                    .map(|k| (mean[k] * m - seeds[j][k]) / (m - 1.0))
                    .collect();
                let r = rms(&seeds[j], &others);
                let scale = (1.0 + 1.0 / m) / (1.0 + 1.0 / (m - 1.0));
                (r * r * scale + noise * noise).sqrt()
            })
            .collect()
    } else {
        Vec::new()
    };
    let k2 = 2.0 * (1.0 + 1.0 / n).sqrt();
    let band = Band {
        lo: mean.iter().zip(&sd_t).map(|(m, s)| m - k2 * s).collect(),
        hi: mean.iter().zip(&sd_t).map(|(m, s)| m + k2 * s).collect(),
        t,
        measured: h,
        mean,
        seeds,
    };
    RawComparison {
        full_mm,
        heap_noise_mm: noise,
        measured: meas_f,
        seeds: seed_f,
        meas_sigma,
        rmse_mm,
        rmse_null,
        band,
    }
}

/// The seed values of measure `k` of a run (for `rmse`, the null rms differences).
fn seed_values(r: &RawComparison, k: usize) -> Vec<f64> {
    if k == 4 {
        return r.rmse_null.clone();
    }
    r.seeds.iter().filter_map(|f| value(f, k)).collect()
}

/// A prior for each measure's seed spread (in `MEASURES` order, relative for R_c and the
/// final height, absolute for the rest) and its weight in degrees of freedom.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SpreadPrior {
    pub sd: [f64; 5],
    pub dof: f64,
}

/// Pools each measure's seed spread over the runs, with the prior: relative for R_c and
/// the final height, absolute for the rest.
pub fn pool(runs: &[&RawComparison], prior: &SpreadPrior) -> [Option<Spread>; 5] {
    let mut out = [None; 5];
    for (k, slot) in out.iter_mut().enumerate() {
        let relative = k == 0 || k == 3;
        let (mut ss, mut dof) = (prior.sd[k] * prior.sd[k] * prior.dof, prior.dof);
        // Two seeds' leave-one-out rms differences are one number twice (each seed's
        // distance from the other): they hold no spread, so the RMSE needs three.
        let least = if k == 4 { 3 } else { 2 };
        for r in runs {
            let v = seed_values(r, k);
            if v.len() < least {
                continue;
            }
            let (m, sd) = mean_sd(&v);
            let sd = if relative {
                if m.abs() <= 0.0 {
                    continue;
                }
                sd / m.abs()
            } else {
                sd
            };
            ss += sd * sd * (v.len() - 1) as f64;
            dof += (v.len() - 1) as f64;
        }
        if dof > 0.0 {
            *slot = Some(Spread {
                sd: (ss / dof).sqrt(),
                relative,
                dof,
            });
        }
    }
    out
}

/// The finished comparison of a run with the seed spreads `spread` (from [`pool`]).
pub fn finish(r: &RawComparison, spread: &[Option<Spread>; 5]) -> Comparison {
    let n = r.seeds.len().max(1) as f64;
    let measures: Vec<Measure> = (0..5)
        .map(|k| {
            let v = seed_values(r, k);
            let (predicted, measured) = if k == 4 {
                // the rms difference's expected value under agreement, and the measured
                ((!v.is_empty()).then(|| mean_sd(&v).0), Some(r.rmse_mm))
            } else {
                (
                    (!v.is_empty() && v.len() == r.seeds.len()).then(|| mean_sd(&v).0),
                    value(&r.measured, k),
                )
            };
            let (seed_sd, dof) = match (spread[k], predicted) {
                (Some(s), Some(p)) => (if s.relative { s.sd * p.abs() } else { s.sd }, s.dof),
                _ => (0.0, 0.0),
            };
            // the rms difference's null values already hold a new packing's spread
            let seed_var = if k == 4 {
                seed_sd * seed_sd
            } else {
                seed_sd * seed_sd * (1.0 + 1.0 / n)
            };
            let meas_var = r.meas_sigma[k] * r.meas_sigma[k];
            let sigma = (seed_var + meas_var).sqrt();
            // Welch-Satterthwaite: the measurement's variance is known (its dof large)
            let dof_eff = if seed_var > 0.0 && dof > 0.0 {
                (seed_var + meas_var).powi(2) / (seed_var * seed_var / dof)
            } else {
                f64::INFINITY
            };
            let z = match (measured, predicted) {
                (Some(m), Some(p)) if sigma > 0.0 => Some((m - p) / sigma),
                _ => None,
            };
            let p = z.map(|z| two_sided_p(z, dof_eff));
            // A curve that never reached the start-up or tail level against seeds that
            // all did (or the reverse): no z to give, but not in agreement either. (Not
            // for R_c: a noisy curve may fail the linear-part rule and still agree.)
            let all_seeds = !v.is_empty() && v.len() == r.seeds.len();
            let none_seeds = v.is_empty() && !r.seeds.is_empty();
            let note = match (k, measured, all_seeds, none_seeds) {
                (1..=2, None, true, _) => Some(format!(
                    "the measured curve has no {} and every seed's has",
                    MEASURES[k]
                )),
                (1..=2, Some(_), _, true) => Some(format!(
                    "the measured curve has a {} and no seed's has",
                    MEASURES[k]
                )),
                _ => None,
            };
            Measure {
                name: MEASURES[k],
                measured,
                predicted,
                relative_error: match (measured, predicted) {
                    (Some(m), Some(p)) if p != 0.0 && k != 4 => Some((m - p) / p),
                    _ => None,
                },
                seed_sd,
                measurement_sd: r.meas_sigma[k],
                sigma,
                z,
                dof: dof_eff,
                p,
                differs: p.is_some_and(|p| p < P_DIFFERS) || note.is_some(),
                note,
            }
        })
        .collect();
    let differs_at: Vec<&'static str> = measures
        .iter()
        .filter(|m| m.differs)
        .map(|m| m.name)
        .collect();
    Comparison {
        window_s: r.measured.rc_window_s,
        heap_noise_mm: r.heap_noise_mm,
        seeds: r.seeds.len(),
        verdict: Verdict {
            verdict: if differs_at.is_empty() {
                "agrees"
            } else {
                "differs"
            }
            .into(),
            differs_at,
        },
        measures,
    }
}

/// Two-sided p of a t statistic with `dof` degrees of freedom (a normal's for infinite
/// or very large dof).
pub fn two_sided_p(z: f64, dof: f64) -> f64 {
    let a = z.abs();
    let tail = if dof.is_finite() && dof < 1e6 {
        StudentsT::new(0.0, 1.0, dof.max(1e-3)).map_or(1.0, |d| 1.0 - d.cdf(a))
    } else {
        0.5 * libm_erfc(a / std::f64::consts::SQRT_2)
    };
    (2.0 * tail).clamp(0.0, 1.0)
}

fn libm_erfc(x: f64) -> f64 {
    statrs::function::erf::erfc(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A straight rise from `t0` at `rate` mm/s, capped at `cap` (the trough empty), at
    /// 50 Hz over 4 s.
    fn curve(t0: f64, rate: f64, cap: f64, wiggle: f64) -> Curve {
        let t: Vec<f64> = (0..200).map(|k| k as f64 * 0.02).collect();
        let h = t
            .iter()
            .enumerate()
            .map(|(k, &t)| {
                ((t - t0).max(0.0) * rate).min(cap) + wiggle * if k % 2 == 0 { 1.0 } else { -1.0 }
            })
            .collect();
        Curve { t, h }
    }

    #[test]
    fn a_measurement_inside_the_ensemble_agrees_and_one_far_off_differs() {
        let seeds = [
            curve(0.5, 1.0, 3.0, 0.0),
            curve(0.55, 1.05, 3.0, 0.0),
            curve(0.45, 0.95, 3.0, 0.0),
        ];
        let inside = compare_run(&curve(0.52, 1.02, 3.0, 0.01), &seeds, 3.1);
        let prior = SpreadPrior {
            sd: [0.05, 0.05, 0.1, 0.01, 0.05],
            dof: 4.0,
        };
        let c = finish(&inside, &pool(&[&inside], &prior));
        assert_eq!(c.verdict.verdict, "agrees", "{:#?}", c.measures);
        let rc = c.measure("rc").expect("rc");
        assert!(
            (rc.predicted.expect("p") - 1.0 / 3.1).abs() < 0.003,
            "{rc:?}"
        );
        assert!(rc.z.expect("z").abs() < 1.0);

        let slow = compare_run(&curve(0.5, 0.6, 3.0, 0.01), &seeds, 3.1);
        let c = finish(&slow, &pool(&[&slow], &prior));
        assert_eq!(c.verdict.verdict, "differs");
        assert!(c.verdict.differs_at.contains(&"rc"), "{:?}", c.verdict);
        let rc = c.measure("rc").expect("rc");
        assert!(rc.relative_error.expect("err") < -0.35);
    }

    #[test]
    fn two_seeds_give_the_rmse_no_spread_and_no_z() {
        let seeds = [curve(0.5, 1.0, 3.0, 0.0), curve(0.55, 1.05, 3.0, 0.0)];
        let r = compare_run(&curve(0.52, 1.02, 3.0, 0.01), &seeds, 3.1);
        let s = pool(&[&r], &SpreadPrior::default());
        assert!(s[4].is_none(), "{:?}", s[4]);
        let c = finish(&r, &s);
        let rmse = c.measure("rmse").expect("rmse");
        assert!(rmse.z.is_none() && !rmse.differs, "{rmse:?}");
        // R_c still has its two seeds' spread
        assert!(c.measure("rc").expect("rc").z.is_some());
    }

    #[test]
    fn pooling_turns_relative_spreads_into_each_run_s_scale() {
        let a = compare_run(
            &curve(0.5, 1.0, 3.0, 0.0),
            &[curve(0.5, 1.0, 3.0, 0.0), curve(0.5, 1.1, 3.0, 0.0)],
            3.1,
        );
        let b = compare_run(
            &curve(0.5, 2.0, 3.0, 0.0),
            &[curve(0.5, 2.0, 3.0, 0.0), curve(0.5, 2.2, 3.0, 0.0)],
            3.1,
        );
        let s = pool(&[&a, &b], &SpreadPrior::default());
        let rc = s[0].expect("pooled");
        assert!(rc.relative && rc.dof == 2.0, "{s:?}");
        let ca = finish(&a, &s);
        let cb = finish(&b, &s);
        let (sa, sb) = (ca.measures[0].seed_sd, cb.measures[0].seed_sd);
        assert!((sb / sa - 2.0).abs() < 0.05, "{sa} {sb}");
    }

    #[test]
    fn the_prior_weighs_as_its_degrees_of_freedom() {
        let a = compare_run(
            &curve(0.5, 1.0, 3.0, 0.0),
            &[curve(0.5, 1.0, 3.0, 0.0), curve(0.5, 1.1, 3.0, 0.0)],
            3.1,
        );
        let own = pool(&[&a], &SpreadPrior::default())[0].expect("own").sd;
        let prior = SpreadPrior {
            sd: [3.0 * own, 0.0, 0.0, 0.0, 0.0],
            dof: 1.0,
        };
        let s = pool(&[&a], &prior)[0].expect("pooled");
        // (1 * 9 s^2 + 1 * s^2) / 2
        assert!(
            (s.sd - own * 5f64.sqrt()).abs() < 1e-12 && s.dof == 2.0,
            "{s:?}"
        );
    }

    #[test]
    fn student_t_is_wider_than_the_normal_for_few_dof() {
        let n = two_sided_p(3.0, f64::INFINITY);
        assert!((n - 0.0027).abs() < 1e-4, "{n}");
        assert!(two_sided_p(3.0, 2.0) > 0.05);
        assert!((two_sided_p(3.0, 1e7) - n).abs() < 1e-6);
    }
}
