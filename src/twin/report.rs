//! What a replay writes: per run `twin.csv` (measured and predicted heap with the band,
//! each seed's curve), `comparison.json` and `twin.png`; for a campaign
//! `campaign.csv`, `campaign.md` and `campaign.png`. Each file is written whole, to a
//! temporary name first, so an interrupted replay never leaves half a file.

pub use super::outcome::gamma;
use super::outcome::RunTwin;
use super::wall_motion::Reconstruction;
use anyhow::{Context, Result};
use std::fmt::Write as _;
use std::path::Path;

/// Writes `text` to `path` through a temporary file.
pub fn write_whole(path: &Path, text: &str) -> Result<()> {
    let tmp = path.with_extension("part");
    std::fs::write(&tmp, text).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))
}

/// One run's files.
pub fn write_run(twin: &RunTwin, recon: &Reconstruction) -> Result<()> {
    let b = &twin.band;
    let mut csv = String::from("t_s,h_measured_mm,h_predicted_mm,h_band_lo_mm,h_band_hi_mm");
    for k in 0..b.seeds.len() {
        let _ = write!(csv, ",h_seed_{}_mm", k + 1);
    }
    csv.push('\n');
    for i in 0..b.t.len() {
        let _ = write!(
            csv,
            "{},{},{},{},{}",
            b.t[i], b.measured[i], b.mean[i], b.lo[i], b.hi[i]
        );
        for s in &b.seeds {
            let _ = write!(csv, ",{}", s[i]);
        }
        csv.push('\n');
    }
    write_whole(&twin.out.join("twin.csv"), &csv)?;
    let json = serde_json::to_string_pretty(twin).context("serialising the comparison")?;
    write_whole(&twin.out.join("comparison.json"), &json)?;
    super::plot::run_png(&twin.out.join("twin.png"), twin, recon)
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".into(), |v| format!("{v:.digits$}"))
}

/// The campaign's table (CSV and Markdown) and its picture of R_c over the operating
/// points.
pub fn write_campaign(out: &Path, runs: &[RunTwin]) -> Result<()> {
    let mut csv = String::from(
        "id,amplitude_mm,frequency_hz,gamma,rc_measured_per_s,rc_predicted_per_s,rc_sigma_per_s,\
         rc_relative_error,rc_z,startup_measured_s,startup_predicted_s,final_measured_mm,\
         final_predicted_mm,rmse_mm,verdict,differs_at\n",
    );
    let mut md = String::from(
        "| run | A (mm) | f (Hz) | Γ | R_c measured (1/s) | R_c predicted (1/s) | error | z | \
         start-up meas./pred. (s) | final meas./pred. (mm) | rmse (mm) | verdict |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|\n",
    );
    for r in runs {
        let c = &r.comparison;
        let m = |n: &str| c.measure(n).cloned();
        let (rc, st, fi, rm) = (m("rc"), m("startup"), m("final_height"), m("rmse"));
        let g = gamma(r.drive_amplitude_mm, r.drive_frequency_hz);
        let _ = writeln!(
            csv,
            "{},{},{},{:.4},{},{},{},{},{},{},{},{},{},{},{},{}",
            r.id,
            r.drive_amplitude_mm,
            r.drive_frequency_hz,
            g,
            opt(rc.as_ref().and_then(|m| m.measured), 6),
            opt(rc.as_ref().and_then(|m| m.predicted), 6),
            opt(rc.as_ref().map(|m| m.sigma), 6),
            opt(rc.as_ref().and_then(|m| m.relative_error), 4),
            opt(rc.as_ref().and_then(|m| m.z), 3),
            opt(st.as_ref().and_then(|m| m.measured), 4),
            opt(st.as_ref().and_then(|m| m.predicted), 4),
            opt(fi.as_ref().and_then(|m| m.measured), 4),
            opt(fi.as_ref().and_then(|m| m.predicted), 4),
            opt(rm.as_ref().and_then(|m| m.measured), 4),
            c.verdict.verdict,
            c.verdict.differs_at.join(" "),
        );
        let pair = |m: &Option<super::compare::Measure>, d: usize| {
            m.as_ref().map_or("-".into(), |m| {
                format!("{} / {}", opt(m.measured, d), opt(m.predicted, d))
            })
        };
        let _ = writeln!(
            md,
            "| {} | {:.3} | {:.1} | {:.2} | {} | {} ± {} | {} | {} | {} | {} | {} | {}{} |",
            r.id,
            r.drive_amplitude_mm,
            r.drive_frequency_hz,
            g,
            opt(rc.as_ref().and_then(|m| m.measured), 4),
            opt(rc.as_ref().and_then(|m| m.predicted), 4),
            opt(rc.as_ref().map(|m| m.sigma), 4),
            opt(
                rc.as_ref()
                    .and_then(|m| m.relative_error)
                    .map(|e| 100.0 * e),
                1
            ) + " %",
            opt(rc.as_ref().and_then(|m| m.z), 2),
            pair(&st, 2),
            pair(&fi, 2),
            opt(rm.as_ref().and_then(|m| m.measured), 3),
            c.verdict.verdict,
            if c.verdict.differs_at.is_empty() {
                String::new()
            } else {
                format!(" ({})", c.verdict.differs_at.join(", "))
            },
        );
    }
    write_whole(&out.join("campaign.csv"), &csv)?;
    write_whole(&out.join("campaign.md"), &md)?;
    super::plot::campaign_png(&out.join("campaign.png"), runs)
}
