//! Which physical effect is missing: the candidates ranked by how much of the
//! campaign's significant residual each explains once re-tuning the base parameters
//! has been allowed to absorb what it can.
//!
//! The method (docs/DIAGNOSE.md says it for users):
//! 1. **Residuals** y_i = (measured - predicted) / sigma for every run and measure
//!    (R_c, start-up, t90, final height), sigma the comparison's (seed spread and
//!    measurement noise): the twin's replay of the records.
//! 2. **Signatures** a_k,i: the twin at the same operating points with effect k at its
//!    probe strength minus without it, same seeds, in the same whitened units
//!    ([`super::signatures`]); the base parameters (e_pt, mu_s, mu_r) likewise.
//! 3. **Re-tuning first.** y is fitted by the base parameters' signatures, each under a
//!    Gaussian prior of the calibration's spread (or not at all with a reference
//!    campaign, which fixed them). What is left, chi2_0 on nu = n - edf degrees of
//!    freedom, is what re-tuning cannot absorb; p(chi2_0) >= 0.0027 means nothing
//!    significant is missing.
//! 4. **Each candidate** is fitted together with the base parameters, its strength
//!    bounded to the physically possible; its share is (chi2_0 - chi2_k) / chi2_0, its
//!    interval the fit's 95 % one. A candidate whose signature does not stand out of
//!    its own seed noise (a chi-square test at p < 0.01) is listed as not visible on
//!    this campaign, not ranked.
//! 5. **Confusable**: candidates whose signatures, past the base parameters, point the
//!    same way (|cos| >= 0.9) cannot be told apart by this campaign.
//! 6. **Verdict**: `effect` when the best candidate's gain is significant
//!    (chi2_1 > 9) and leaves a residual consistent with the noise; `unexplained` when
//!    the residual is significant and no candidate does that.

use super::effects::EffectInfo;
use super::fit::{self, chi2_sf, cosine, Solution};
use super::signatures::{Readings, SIGNED};
use crate::twin::compare::P_DIFFERS;
use crate::twin::replay::RunTwin;
use serde::Serialize;

/// Signatures this close in direction are reported together.
pub const CONFUSABLE_COS: f64 = 0.9;
/// A signature is visible when its chi-square against its own seed noise has p below.
pub const VISIBLE_P: f64 = 0.01;

/// One residual: a run's measure.
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    pub run: usize,
    pub run_id: String,
    pub measure: &'static str,
    pub sigma: f64,
    pub z: f64,
}

/// The campaign as the fit sees it: residuals, and every variant's signature column.
#[derive(Debug, Clone)]
pub struct Problem {
    pub rows: Vec<Row>,
    /// Per variant (after the nominal): its column per probe strength, whitened.
    pub columns: Vec<Vec<f64>>,
    /// Per variant: each element's seed noise in the same units (zero for a gauge-only
    /// variant, which makes the nominal's own runs).
    pub noise: Vec<Vec<f64>>,
    /// The variants' labels, after the nominal.
    pub labels: Vec<String>,
}

impl Problem {
    /// From the replay of the campaign and the readings (the first the nominal).
    pub fn build(twins: &[RunTwin], readings: &Readings, seeds: usize) -> Problem {
        let mut rows = Vec::new();
        let mut cols = vec![Vec::new(); readings.labels.len().saturating_sub(1)];
        let mut noise = cols.clone();
        for (r, t) in twins.iter().enumerate() {
            for (m, name) in SIGNED.iter().enumerate() {
                let Some(meas) = t.comparison.measure(name) else {
                    continue;
                };
                let (Some(x), Some(p), Some(nom)) =
                    (meas.measured, meas.predicted, readings.readings[0][r][m])
                else {
                    continue;
                };
                if !(meas.sigma > 0.0 && meas.sigma.is_finite()) {
                    continue;
                }
                rows.push(Row {
                    run: r,
                    run_id: t.id.clone(),
                    measure: name,
                    sigma: meas.sigma,
                    z: (x - p) / meas.sigma,
                });
                for (v, col) in cols.iter_mut().enumerate() {
                    let with = readings.readings[v + 1][r][m];
                    let k = readings.scale[v + 1];
                    col.push(with.map_or(0.0, |w| k * (w - nom) / meas.sigma));
                    noise[v].push(if readings.same_runs[v + 1] {
                        0.0
                    } else {
                        k.abs() * meas.seed_sd * (2.0 / seeds.max(1) as f64).sqrt() / meas.sigma
                    });
                }
            }
        }
        Problem {
            rows,
            columns: cols,
            noise,
            labels: readings.labels[1..].to_vec(),
        }
    }

    /// The residuals' z.
    pub fn y(&self) -> Vec<f64> {
        self.rows.iter().map(|r| r.z).collect()
    }

    /// The problem on the rows `keep` says yes to (leave one operating point out).
    pub fn subset(&self, keep: impl Fn(&Row) -> bool) -> Problem {
        let idx: Vec<usize> = (0..self.rows.len())
            .filter(|&i| keep(&self.rows[i]))
            .collect();
        let pick = |v: &Vec<f64>| idx.iter().map(|&i| v[i]).collect::<Vec<f64>>();
        Problem {
            rows: idx.iter().map(|&i| self.rows[i].clone()).collect(),
            columns: self.columns.iter().map(pick).collect(),
            noise: self.noise.iter().map(pick).collect(),
            labels: self.labels.clone(),
        }
    }
}

/// A fit of the base parameters and at most one candidate.
#[derive(Debug, Clone)]
pub struct Fitted {
    pub solution: Solution,
    /// The base parameters' changes (in their units), then the candidate's strength.
    pub base: Vec<f64>,
    pub base_sd: Vec<f64>,
    pub strength: Option<f64>,
    pub strength_sd: Option<f64>,
    /// Whether the candidate's strength was held at a bound.
    pub at_bound: bool,
}

/// Fits `y` by the base columns `base` (indices into the problem's columns, with their
/// infos) and, when given, candidate column `cand`, its strength kept within bounds.
pub fn fit_with(
    pb: &Problem,
    y: &[f64],
    base: &[(usize, EffectInfo)],
    cand: Option<(usize, EffectInfo)>,
) -> Option<Fitted> {
    let mut cols: Vec<&[f64]> = base
        .iter()
        .map(|(i, _)| pb.columns[*i].as_slice())
        .collect();
    let mut prec: Vec<f64> = base
        .iter()
        .map(|(_, info)| info.prior_sd.map_or(1e-8, |sd| (info.probe / sd).powi(2)))
        .collect();
    let nb = base.len();
    let base_of = |s: &Solution| -> (Vec<f64>, Vec<f64>) {
        base.iter()
            .enumerate()
            .map(|(j, (_, info))| {
                (
                    s.coef[j] * info.probe,
                    s.cov[(j, j)].sqrt() * info.probe.abs(),
                )
            })
            .unzip()
    };
    let Some((ci, info)) = cand else {
        let s = fit::solve(y, &cols, &prec)?;
        let (b, bsd) = base_of(&s);
        return Some(Fitted {
            solution: s,
            base: b,
            base_sd: bsd,
            strength: None,
            strength_sd: None,
            at_bound: false,
        });
    };
    cols.push(pb.columns[ci].as_slice());
    prec.push(1e-8);
    let s = fit::solve(y, &cols, &prec)?;
    let strength = s.coef[nb] * info.probe;
    let sd = s.cov[(nb, nb)].sqrt() * info.probe.abs();
    let (lo, hi) = info.bounds;
    if (lo..=hi).contains(&strength) {
        let (b, bsd) = base_of(&s);
        return Some(Fitted {
            solution: s,
            base: b,
            base_sd: bsd,
            strength: Some(strength),
            strength_sd: Some(sd),
            at_bound: false,
        });
    }
    // held at the bound it crossed; the base parameters refitted around it
    let held = strength.clamp(lo, hi);
    let k = held / info.probe;
    let shifted: Vec<f64> = y
        .iter()
        .zip(&pb.columns[ci])
        .map(|(v, a)| v - k * a)
        .collect();
    let s = fit::solve(&shifted, &cols[..nb], &prec[..nb])?;
    let (b, bsd) = base_of(&s);
    Some(Fitted {
        solution: s,
        base: b,
        base_sd: bsd,
        strength: Some(held),
        strength_sd: Some(sd),
        at_bound: true,
    })
}

/// A candidate in the ranking.
#[derive(Debug, Clone, Serialize)]
pub struct Ranked {
    pub effect: String,
    pub title: String,
    pub share_explained: f64,
    pub strength: f64,
    /// 95 % interval of the strength, within its bounds.
    pub interval: [f64; 2],
    pub strength_unit: String,
    /// Its gain is significant (chi2 of one degree beyond 9).
    pub significant: bool,
    /// The chance of the residual left after fitting it.
    pub remaining_p: f64,
    pub at_bound: bool,
    pub confusable_with: Vec<String>,
}

/// A base parameter's change that re-tuning makes.
#[derive(Debug, Clone, Serialize)]
pub struct Retuned {
    pub parameter: String,
    pub change: f64,
    pub sd: f64,
}

/// The ranking of a campaign's candidates.
#[derive(Debug, Clone, Serialize)]
pub struct Ranking {
    /// `nothing missing`, `effect` or `unexplained`.
    pub verdict: String,
    pub summary: String,
    pub residuals: usize,
    /// chi2 of the residuals as the model stands, and after re-tuning.
    pub chi2_as_is: f64,
    pub chi2_retuned: f64,
    pub dof_retuned: f64,
    pub p_retuned: f64,
    pub retuning: Vec<Retuned>,
    pub ranking: Vec<Ranked>,
    /// Candidates whose signature does not stand out of the seed noise here.
    pub not_visible: Vec<String>,
    /// What is left after the best candidate's fit (or after re-tuning, with none):
    /// the rows beyond two sigma.
    pub left: Vec<Row>,
}

/// Ranks `candidates` (indices into the problem's columns with their infos) past the
/// `base` ones.
pub fn rank(
    pb: &Problem,
    base: &[(usize, EffectInfo)],
    candidates: &[(usize, EffectInfo)],
) -> Option<Ranking> {
    let y = pb.y();
    let n = y.len() as f64;
    let chi2_as_is: f64 = y.iter().map(|v| v * v).sum();
    let f0 = fit_with(pb, &y, base, None)?;
    let chi2_0 = f0.solution.chi2;
    let nu0 = (n - f0.solution.edf).max(1.0);
    let p0 = chi2_sf(chi2_0, nu0);
    let base_cols: Vec<&[f64]> = base
        .iter()
        .map(|(i, _)| pb.columns[*i].as_slice())
        .collect();
    let base_prec: Vec<f64> = base
        .iter()
        .map(|(_, info)| info.prior_sd.map_or(1e-8, |sd| (info.probe / sd).powi(2)))
        .collect();

    let mut ranked = Vec::new();
    let mut not_visible = Vec::new();
    let mut projected: Vec<(String, Vec<f64>)> = Vec::new();
    let mut best_fit: Option<(f64, Fitted)> = None;
    for &(ci, info) in candidates {
        let col = &pb.columns[ci];
        let nz = &pb.noise[ci];
        // a signature must stand out of its own seed noise to be read at all
        let visible = if nz.iter().all(|&s| s == 0.0) {
            col.iter().any(|a| a.abs() > 1e-9)
        } else {
            let chi2: f64 = col
                .iter()
                .zip(nz)
                .filter(|(_, s)| **s > 0.0)
                .map(|(a, s)| (a / s).powi(2))
                .sum();
            chi2_sf(chi2, col.len() as f64) < VISIBLE_P
        };
        if !visible {
            not_visible.push(info.name.to_string());
            continue;
        }
        let Some(fk) = fit_with(pb, &y, base, Some((ci, info))) else {
            not_visible.push(info.name.to_string());
            continue;
        };
        let gain = (chi2_0 - fk.solution.chi2).max(0.0);
        let s = fk.strength.unwrap_or(0.0);
        let sd = fk.strength_sd.unwrap_or(f64::NAN);
        let (lo, hi) = info.bounds;
        ranked.push(Ranked {
            effect: info.name.to_string(),
            title: info.title.to_string(),
            share_explained: if chi2_0 > 0.0 { gain / chi2_0 } else { 0.0 },
            strength: s,
            interval: [(s - 1.96 * sd).max(lo), (s + 1.96 * sd).min(hi)],
            strength_unit: info.strength.to_string(),
            significant: chi2_sf(gain, 1.0) < P_DIFFERS,
            remaining_p: chi2_sf(fk.solution.chi2, (nu0 - 1.0).max(1.0)),
            at_bound: fk.at_bound,
            confusable_with: Vec::new(),
        });
        projected.push((
            info.name.to_string(),
            fit::residual_of(col, &base_cols, &base_prec),
        ));
        if best_fit.as_ref().is_none_or(|(g, _)| gain > *g) {
            best_fit = Some((gain, fk));
        }
    }
    // confusable: the same direction past the base parameters
    for r in ranked.iter_mut() {
        let Some((_, me)) = projected.iter().find(|(n, _)| *n == r.effect) else {
            continue;
        };
        r.confusable_with = projected
            .iter()
            .filter(|(n, v)| *n != r.effect && cosine(me, v).abs() >= CONFUSABLE_COS)
            .map(|(n, _)| n.clone())
            .collect();
    }
    ranked.sort_by(|a, b| b.share_explained.total_cmp(&a.share_explained));

    let missing = p0 < P_DIFFERS;
    let best = ranked.first().filter(|b| b.significant);
    let (verdict, summary) = if !missing {
        (
            "nothing missing",
            format!(
                "After re-tuning the base parameters the residual is within the uncertainty \
                 (chi2 {chi2_0:.1} on {nu0:.1} dof, p {p0:.3}; as the model stands chi2 \
                 {chi2_as_is:.1} over {n} residuals): nothing significant is missing."
            ),
        )
    } else if let Some(b) = best.filter(|b| b.remaining_p >= P_DIFFERS) {
        let also = if b.confusable_with.is_empty() {
            String::new()
        } else {
            format!(
                " It cannot be told apart here from {}.",
                b.confusable_with.join(", ")
            )
        };
        (
            "effect",
            format!(
                "Something is missing (chi2 {chi2_0:.1} on {nu0:.1} dof after re-tuning, p \
                 {p0:.1e}); {} explains {:.0} % of it at strength {:.4} ({}), and leaves a \
                 residual within the uncertainty (p {:.3}).{also}",
                b.effect,
                100.0 * b.share_explained,
                b.strength,
                b.strength_unit,
                b.remaining_p
            ),
        )
    } else {
        let partial = ranked.first().map_or(String::new(), |b| {
            format!(
                " The best candidate, {}, explains {:.0} % and leaves p {:.1e}.",
                b.effect,
                100.0 * b.share_explained,
                b.remaining_p
            )
        });
        (
            "unexplained",
            format!(
                "Something is missing (chi2 {chi2_0:.1} on {nu0:.1} dof after re-tuning, p \
                 {p0:.1e}) and no candidate in the library explains it.{partial}"
            ),
        )
    };
    let leftover = match (verdict, &best_fit) {
        ("effect", Some((_, f))) | ("unexplained", Some((_, f))) => &f.solution.residual,
        _ => &f0.solution.residual,
    };
    let left = pb
        .rows
        .iter()
        .zip(leftover)
        .filter(|(_, z)| z.abs() >= 2.0)
        .map(|(r, z)| Row { z: *z, ..r.clone() })
        .collect();
    Some(Ranking {
        verdict: verdict.into(),
        summary,
        residuals: pb.rows.len(),
        chi2_as_is,
        chi2_retuned: chi2_0,
        dof_retuned: nu0,
        p_retuned: p0,
        retuning: base
            .iter()
            .zip(f0.base.iter().zip(&f0.base_sd))
            .map(|((_, info), (c, sd))| Retuned {
                parameter: info.name.into(),
                change: *c,
                sd: *sd,
            })
            .collect(),
        ranking: ranked,
        not_visible,
        left,
    })
}

#[cfg(test)]
#[path = "ranking_tests.rs"]
mod tests;
