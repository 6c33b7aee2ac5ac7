//! `vibrotwin diagnose`: compare a campaign with its twin, see where the model fails,
//! learn which physical effect is missing, add it and watch the error fall.
//!
//! This file is the comparison's campaign view. The twin's replay (`crate::twin`) gives,
//! per run and per measure, the measured and predicted value with the combined
//! uncertainty of the seed ensemble and the measurement; here is what a campaign shows
//! that one run does not:
//!
//! - **where in time** each run departs from the band: the heap curve's residual in the
//!   start-up, the steady (linear) part and the tail ([`phases`]);
//! - **across the operating points**: each measure's z-scores combined over the campaign
//!   (Σz/√n, so that a difference of the same sign at every point, each below its run's
//!   threshold, is seen for what it is), and whether its size follows the drive (a trend
//!   of the error against Γ). The runs share one pooled seed spread, whose error moves
//!   every z together, so the sum is held against Student's t with the fewest degrees of
//!   freedom among the runs, not against the normal;
//! - a first **verdict** from these tests alone (`nothing missing` or `unexplained`),
//!   which stands when no candidate is tried (`--candidates none`).
//!
//! Which effect is missing: the candidate library ([`effects`]), their signatures
//! ([`signatures`]), the fit and ranking past re-tuning ([`fit`], [`ranking`]), the
//! experiment to run next ([`next`]), all driven by [`campaign`]; `--apply` is
//! [`apply`]. The pictures and tables are [`report`], [`heatmap`] and [`gallery`].

pub mod apply;
pub mod campaign;
pub mod effects;
pub mod fit;
pub mod gallery;
pub mod heatmap;
pub mod next;
pub mod phases;
pub mod ranking;
pub mod report;
mod report_effects;
pub mod signatures;

use crate::twin::compare::{two_sided_p, P_DIFFERS};
use crate::twin::replay::RunTwin;
use serde::Serialize;

/// The measures of the twin's comparison, in the order the tables show them.
pub const MEASURES: [&str; 5] = ["rc", "startup", "t90", "final_height", "rmse"];

/// One cell of the operating point x measure map.
#[derive(Debug, Clone, Serialize)]
pub struct Cell {
    pub measure: String,
    pub z: Option<f64>,
    pub differs: bool,
}

/// One run's row of the map: its measures, then its phases.
#[derive(Debug, Clone, Serialize)]
pub struct RunRow {
    pub id: String,
    pub amplitude_mm: f64,
    pub frequency_hz: f64,
    pub gamma: f64,
    pub measures: Vec<Cell>,
    pub phases: Vec<phases::Phase>,
}

/// A measure over the whole campaign.
#[derive(Debug, Clone, Serialize)]
pub struct CampaignMeasure {
    pub measure: String,
    /// Runs with a z for this measure.
    pub runs: usize,
    /// The combined z, sum z / sqrt(n).
    pub combined_z: Option<f64>,
    /// Its two-sided p, Student's t with `dof`.
    pub p: Option<f64>,
    /// The fewest degrees of freedom among the runs' z.
    pub dof: Option<f64>,
    pub differs: bool,
    /// Least-squares slope of the relative error against Γ (per unit Γ), where the
    /// measure has a relative error and at least three runs have one.
    pub error_slope_per_gamma: Option<f64>,
}

/// Something that differs, and where.
#[derive(Debug, Clone, Serialize)]
pub struct Finding {
    /// A run's id, or `campaign`.
    pub scope: String,
    pub measure: String,
    pub z: f64,
}

/// The diagnosis of a campaign.
#[derive(Debug, Clone, Serialize)]
pub struct Diagnosis {
    /// `nothing missing` or `unexplained`.
    pub verdict: String,
    /// One sentence a user reads first.
    pub summary: String,
    pub findings: Vec<Finding>,
    pub runs: Vec<RunRow>,
    pub campaign: Vec<CampaignMeasure>,
    /// Candidate effects tried (empty when the ranking was not asked for).
    pub candidates_tried: Vec<String>,
    /// Candidates ranked by the share of the residual each explains, best first.
    pub ranking: Vec<ranking::Ranked>,
    /// The operating point (and measurements) to run next.
    pub next_experiment: Option<next::NextExperiment>,
    /// The fit behind the ranking: re-tuning, what is not visible, what is left.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fit: Option<ranking::Ranking>,
    /// With `--apply`: the errors before and after (RMS z over every run and measure,
    /// in the base twin's sigmas), on every run and on runs held out of the fit.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error_before: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error_after: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub held_out_before: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub held_out_after: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub apply: Option<apply::Applied>,
    /// With `--reference`: the campaign the base parameters were calibrated on.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reference: Option<Reference>,
}

/// The known-good campaign the base parameters were calibrated on (`--reference`), and
/// what the calibration changed; the diagnosis then speaks of what differs from it.
#[derive(Debug, Clone, Serialize)]
pub struct Reference {
    pub campaign: String,
    pub calibrated: Vec<ranking::Retuned>,
    /// The calibrated model, which `twin` and `sim` take.
    pub model_file: String,
}

/// Slope of y against x by least squares; None under three points or no spread in x.
fn slope(points: &[(f64, f64)]) -> Option<f64> {
    if points.len() < 3 {
        return None;
    }
    let n = points.len() as f64;
    let mx = points.iter().map(|p| p.0).sum::<f64>() / n;
    let my = points.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    (sxx > 1e-12).then(|| sxy / sxx)
}

/// The diagnosis of the replayed runs of a campaign.
pub fn diagnose(twins: &[RunTwin]) -> Diagnosis {
    let runs: Vec<RunRow> = twins
        .iter()
        .map(|t| RunRow {
            id: t.id.clone(),
            amplitude_mm: t.drive_amplitude_mm,
            frequency_hz: t.drive_frequency_hz,
            gamma: crate::twin::report::gamma(t.drive_amplitude_mm, t.drive_frequency_hz),
            measures: MEASURES
                .iter()
                .map(|name| {
                    let m = t.comparison.measure(name);
                    Cell {
                        measure: name.to_string(),
                        z: m.and_then(|m| m.z),
                        differs: m.is_some_and(|m| m.differs),
                    }
                })
                .collect(),
            phases: phases::of(t),
        })
        .collect();

    let campaign: Vec<CampaignMeasure> = MEASURES
        .iter()
        .map(|name| {
            let (zs, dofs): (Vec<f64>, Vec<f64>) = twins
                .iter()
                .filter_map(|t| {
                    let m = t.comparison.measure(name)?;
                    m.z.filter(|z| z.is_finite()).map(|z| (z, m.dof))
                })
                .unzip();
            let combined =
                (!zs.is_empty()).then(|| zs.iter().sum::<f64>() / (zs.len() as f64).sqrt());
            let dof = dofs.iter().copied().reduce(f64::min);
            let p = combined.zip(dof).map(|(z, d)| two_sided_p(z, d));
            let errors: Vec<(f64, f64)> = twins
                .iter()
                .filter_map(|t| {
                    let e = t.comparison.measure(name).and_then(|m| m.relative_error)?;
                    let g = crate::twin::report::gamma(t.drive_amplitude_mm, t.drive_frequency_hz);
                    e.is_finite().then_some((g, e))
                })
                .collect();
            CampaignMeasure {
                measure: name.to_string(),
                runs: zs.len(),
                combined_z: combined,
                p,
                dof,
                // a single run is its own row: the campaign adds nothing to it
                differs: zs.len() > 1 && p.is_some_and(|p| p < P_DIFFERS),
                error_slope_per_gamma: slope(&errors),
            }
        })
        .collect();

    let mut findings = Vec::new();
    for r in &runs {
        for c in r.measures.iter().filter(|c| c.differs) {
            findings.push(Finding {
                scope: r.id.clone(),
                measure: c.measure.clone(),
                z: c.z.unwrap_or(f64::NAN),
            });
        }
    }
    for c in campaign.iter().filter(|c| c.differs) {
        findings.push(Finding {
            scope: "campaign".into(),
            measure: c.measure.clone(),
            z: c.combined_z.unwrap_or(f64::NAN),
        });
    }
    let (verdict, summary) = if findings.is_empty() {
        (
            "nothing missing",
            format!(
                "No measure differs beyond the uncertainty (p < {P_DIFFERS}) in any of the \
                 {} run(s) or over the campaign: nothing significant is missing.",
                runs.len()
            ),
        )
    } else {
        let mut what: Vec<String> = findings
            .iter()
            .map(|f| format!("{} at {} (z {:+.1})", f.measure, f.scope, f.z))
            .collect();
        what.truncate(6);
        (
            "unexplained",
            format!(
                "The model differs from the measurement: {}{}. No candidate effect was \
                 tried, so what is missing is unexplained.",
                what.join("; "),
                if findings.len() > 6 { "; ..." } else { "" }
            ),
        )
    };
    Diagnosis {
        verdict: verdict.into(),
        summary,
        findings,
        runs,
        campaign,
        candidates_tried: Vec::new(),
        ranking: Vec::new(),
        next_experiment: None,
        fit: None,
        error_before: None,
        error_after: None,
        held_out_before: None,
        held_out_after: None,
        apply: None,
        reference: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_slope_of_a_line_is_its_slope() {
        let pts = [(1.0, 0.1), (2.0, 0.3), (3.0, 0.5)];
        assert!((slope(&pts).expect("slope") - 0.2).abs() < 1e-12);
        assert_eq!(slope(&pts[..2]), None);
        assert_eq!(slope(&[(1.0, 0.0), (1.0, 1.0), (1.0, 2.0)]), None);
    }

    #[test]
    fn few_degrees_of_freedom_need_a_larger_combined_z() {
        // z 4.8 is far past 3 sigma against the normal, not against t with 4 dof
        assert!(two_sided_p(4.8, 1e9) < P_DIFFERS);
        assert!(two_sided_p(4.8, 4.0) > P_DIFFERS);
        assert!(two_sided_p(4.34, 8.0) < P_DIFFERS);
    }
}
