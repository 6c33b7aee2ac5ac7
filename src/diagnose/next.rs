//! The experiment to run next: the operating point where the candidates that this
//! campaign cannot tell apart would differ most, or, with one clear candidate, where it
//! would show most (to confirm it and narrow its strength).
//!
//! A signature at a point not yet run is extrapolated from the campaign's: each
//! measure's signature is regressed on the drive (amplitude and frequency with three
//! points or more not on one line, else on Gamma, else held constant) and read on a
//! grid of drives the HEV-50 makes (A 0.15-0.45 mm, f 30-70 Hz), kept within 0.1 mm and
//! 10 Hz of the campaign's own points. It is a guess to be confirmed by the run itself,
//! and says so. Each candidate also names a measurement that isolates it.

use super::effects::EffectInfo;
use super::signatures::{Readings, SIGNED};
use crate::twin::replay::RunTwin;
use serde::Serialize;

#[derive(Debug, Clone, Serialize)]
pub struct NextExperiment {
    pub amplitude_mm: f64,
    pub frequency_hz: f64,
    pub gamma: f64,
    /// The candidates it should tell apart (or the one it should confirm).
    pub tells_apart: Vec<String>,
    /// The expected difference there, in standard deviations (root sum of squares over
    /// the measures).
    pub expected_separation_sigma: f64,
    /// Measurements (not operating points) that would isolate each of them.
    pub measurements: Vec<String>,
    pub basis: String,
}

/// One candidate's predicted change of each measure at its fitted strength.
struct Predictor {
    /// Per measure: regression coefficients on (1, A, f) or (1, Gamma) or (1,).
    coef: Vec<Vec<f64>>,
    basis: Basis,
}

#[derive(Clone, Copy, PartialEq)]
enum Basis {
    AmplitudeFrequency,
    Gamma,
    Constant,
}

fn features(b: Basis, a: f64, f: f64) -> Vec<f64> {
    match b {
        Basis::AmplitudeFrequency => vec![1.0, a, f / 50.0],
        Basis::Gamma => vec![1.0, crate::twin::report::gamma(a, f)],
        Basis::Constant => vec![1.0],
    }
}

fn basis_of(points: &[(f64, f64)]) -> Basis {
    let distinct = |v: Vec<f64>| {
        let mut v = v;
        v.sort_by(f64::total_cmp);
        v.dedup_by(|x, y| (*x - *y).abs() < 1e-9);
        v.len()
    };
    let gammas = distinct(
        points
            .iter()
            .map(|&(a, f)| crate::twin::report::gamma(a, f))
            .collect(),
    );
    if points.len() >= 3 && distinct(points.iter().map(|p| p.0).collect()) >= 2 {
        // not all on one line through (A, f)
        let x: Vec<Vec<f64>> = points
            .iter()
            .map(|&(a, f)| features(Basis::AmplitudeFrequency, a, f))
            .collect();
        let m = nalgebra::DMatrix::from_fn(x.len(), 3, |i, j| x[i][j]);
        if (m.transpose() * &m).determinant().abs() > 1e-10 {
            return Basis::AmplitudeFrequency;
        }
    }
    if gammas >= 2 {
        Basis::Gamma
    } else {
        Basis::Constant
    }
}

impl Predictor {
    /// From the change of each measure (`delta[run][measure]`, None where missing).
    fn new(points: &[(f64, f64)], delta: &[[Option<f64>; 4]], basis: Basis) -> Predictor {
        let coef = (0..4)
            .map(|m| {
                let rows: Vec<(Vec<f64>, f64)> = points
                    .iter()
                    .zip(delta)
                    .filter_map(|(&(a, f), d)| d[m].map(|v| (features(basis, a, f), v)))
                    .collect();
                let p = features(basis, 0.3, 50.0).len();
                if rows.len() < p {
                    let mean = rows.iter().map(|r| r.1).sum::<f64>() / rows.len().max(1) as f64;
                    let mut c = vec![0.0; p];
                    c[0] = mean;
                    return c;
                }
                let cols: Vec<Vec<f64>> = (0..p)
                    .map(|j| rows.iter().map(|r| r.0[j]).collect())
                    .collect();
                let refs: Vec<&[f64]> = cols.iter().map(|c| c.as_slice()).collect();
                let y: Vec<f64> = rows.iter().map(|r| r.1).collect();
                super::fit::solve(&y, &refs, &vec![1e-9; p]).map_or(vec![0.0; p], |s| s.coef)
            })
            .collect();
        Predictor { coef, basis }
    }

    fn at(&self, a: f64, f: f64) -> [f64; 4] {
        let x = features(self.basis, a, f);
        let mut out = [0.0; 4];
        for (m, c) in self.coef.iter().enumerate() {
            out[m] = c.iter().zip(&x).map(|(c, x)| c * x).sum();
        }
        out
    }
}

/// The next experiment for `candidates` (each: its index among the readings' variants,
/// its info and its fitted strength), the first the best.
pub fn suggest(
    twins: &[RunTwin],
    readings: &Readings,
    candidates: &[(usize, EffectInfo, f64)],
) -> Option<NextExperiment> {
    if candidates.is_empty() || twins.is_empty() {
        return None;
    }
    let points: Vec<(f64, f64)> = twins
        .iter()
        .map(|t| (t.drive_amplitude_mm, t.drive_frequency_hz))
        .collect();
    let basis = basis_of(&points);
    // each measure's typical sigma over the campaign
    let sigma: Vec<f64> = SIGNED
        .iter()
        .map(|name| {
            let v: Vec<f64> = twins
                .iter()
                .filter_map(|t| t.comparison.measure(name).map(|m| m.sigma))
                .filter(|s| *s > 0.0 && s.is_finite())
                .collect();
            if v.is_empty() {
                f64::INFINITY
            } else {
                v.iter().sum::<f64>() / v.len() as f64
            }
        })
        .collect();
    let predictors: Vec<Predictor> = candidates
        .iter()
        .map(|&(v, info, strength)| {
            let k = strength / info.probe;
            let delta: Vec<[Option<f64>; 4]> = (0..twins.len())
                .map(|r| {
                    let mut d = [None; 4];
                    for (m, slot) in d.iter_mut().enumerate() {
                        if let (Some(w), Some(n)) =
                            (readings.readings[v][r][m], readings.readings[0][r][m])
                        {
                            *slot = Some(k * (w - n));
                        }
                    }
                    d
                })
                .collect();
            Predictor::new(&points, &delta, basis)
        })
        .collect();
    let (amin, amax) = points
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.0), hi.max(p.0))
        });
    let (fmin, fmax) = points
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.1), hi.max(p.1))
        });
    let mut best: Option<(f64, f64, f64)> = None;
    for ia in 0..=6 {
        let a = 0.15 + 0.05 * ia as f64;
        for jf in 0..=8 {
            let f = 30.0 + 5.0 * jf as f64;
            if a < amin - 0.1 - 1e-9 || a > amax + 0.1 + 1e-9 || f < fmin - 10.0 || f > fmax + 10.0
            {
                continue;
            }
            if points
                .iter()
                .any(|p| (p.0 - a).abs() < 1e-6 && (p.1 - f).abs() < 1e-6)
            {
                continue;
            }
            let first = predictors[0].at(a, f);
            let score = if predictors.len() == 1 {
                (0..4).map(|m| (first[m] / sigma[m]).powi(2)).sum::<f64>()
            } else {
                // the pair that is hardest to tell apart there decides
                predictors[1..]
                    .iter()
                    .map(|p| {
                        let o = p.at(a, f);
                        (0..4)
                            .map(|m| ((first[m] - o[m]) / sigma[m]).powi(2))
                            .sum::<f64>()
                    })
                    .fold(f64::INFINITY, f64::min)
            };
            if score.is_finite() && best.is_none_or(|b| score > b.2) {
                best = Some((a, f, score));
            }
        }
    }
    let (a, f, score) = best?;
    let how = match basis {
        Basis::AmplitudeFrequency => "linearly in amplitude and frequency",
        Basis::Gamma => "linearly in Gamma",
        Basis::Constant => "as constant (the campaign has one drive)",
    };
    Some(NextExperiment {
        amplitude_mm: (a * 100.0).round() / 100.0,
        frequency_hz: f,
        gamma: crate::twin::report::gamma(a, f),
        tells_apart: candidates.iter().map(|c| c.1.name.to_string()).collect(),
        expected_separation_sigma: score.sqrt(),
        measurements: candidates
            .iter()
            .map(|c| format!("{}: {}", c.1.name, c.1.isolate))
            .collect(),
        basis: format!(
            "signatures extrapolated {how} from the campaign's {} point(s); confirm by running it",
            points.len()
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_trend_in_amplitude_is_extrapolated() {
        let pts = [(0.25, 50.0), (0.30, 50.0), (0.35, 50.0), (0.30, 40.0)];
        assert!(basis_of(&pts) == Basis::AmplitudeFrequency);
        let delta: Vec<[Option<f64>; 4]> = pts
            .iter()
            .map(|p| [Some(2.0 * p.0), Some(1.0), None, Some(p.1 / 50.0)])
            .collect();
        let pr = Predictor::new(&pts, &delta, Basis::AmplitudeFrequency);
        let at = pr.at(0.45, 60.0);
        assert!(
            (at[0] - 0.9).abs() < 1e-6 && (at[1] - 1.0).abs() < 1e-6,
            "{at:?}"
        );
        assert!((at[3] - 1.2).abs() < 1e-6, "{at:?}");
        assert!(basis_of(&pts[..2]) == Basis::Gamma);
        assert!(basis_of(&pts[..1]) == Basis::Constant);
    }
}
