//! The results table of a sweep: one row per point with its inputs, its status and the
//! scalar measures of its `summary.json`, as CSV (every scalar field) and Markdown (the
//! main ones), and optionally each point's R_c,s beside a reference discharge curve
//! (LIGGGHTS's, `[reference]` in the spec).

use super::{PointResult, PointStatus};
use crate::measures::rate;
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// Summary fields first in the table, in this order; other scalar fields follow sorted.
const MEASURES: &[&str] = &[
    "rc_per_s",
    "vcs_mm_per_s",
    "discharged_final",
    "n_total",
    "rc_heap_per_s",
    "fx_up_n",
    "fx_down_n",
    "phi_a",
    "y_h",
    "y_a",
    "y_b",
    "simulated_s",
    "steps",
    "wall_s",
];
/// The summary fields of the Markdown table unless a spec names others.
pub const MD_MEASURES: &[&str] = &[
    "rc_per_s",
    "vcs_mm_per_s",
    "discharged_final",
    "n_total",
    "wall_s",
];
/// Summary fields not in the table (a label, a flag that is false for every finished run).
const SKIPPED: &[&str] = &["name", "interrupted"];

/// A reference discharge curve (`t_s,discharged`, vibration time) and fit windows.
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    pub path: PathBuf,
    pub curve: Vec<(f64, f64)>,
    pub windows_s: Vec<[f64; 2]>,
}

impl Reference {
    /// Reads the curve (as `vibrotwin compare --reference` does) and checks the windows.
    pub fn load(path: &Path, windows_s: &[[f64; 2]]) -> Result<Reference> {
        for (k, w) in windows_s.iter().enumerate() {
            if !(w[0].is_finite() && w[1].is_finite() && w[0] < w[1]) {
                anyhow::bail!(
                    "windows_s[{k}] = [{}, {}]: needs T0 < T1, both finite",
                    w[0],
                    w[1]
                );
            }
        }
        Ok(Reference {
            path: path.to_path_buf(),
            curve: crate::cli::compare::read_curve(path)?,
            windows_s: windows_s.to_vec(),
        })
    }

    fn columns(&self) -> Vec<String> {
        let mut c = vec!["ref_rc_per_s".to_string()];
        for w in &self.windows_s {
            c.push(format!("rc_{}-{}s_per_s", w[0], w[1]));
            c.push(format!("ref_rc_{}-{}s_per_s", w[0], w[1]));
        }
        c.push("max_abs_diff_discharged".into());
        c
    }

    /// The comparison cells of a finished run folder (empty cells where a rate has no
    /// fit).
    fn cells(&self, dir: &Path, n_total: f64) -> Vec<String> {
        let run = crate::cli::compare::read_curve(dir).unwrap_or_default();
        let fit = |c: &[(f64, f64)], w: Option<[f64; 2]>| -> String {
            let t: Vec<f64> = c.iter().map(|p| p.0).collect();
            let n: Vec<f64> = c.iter().map(|p| p.1).collect();
            let r = match w {
                None => rate::rate_from_count(&t, &n, n_total, &rate::LinearRule::default()),
                Some([a, b]) => rate::rate_from_count_in(&t, &n, n_total, a, b),
            };
            r.map_or(String::new(), |f| format!("{:.6}", f.rate))
        };
        let mut out = vec![fit(&self.curve, None)];
        for w in &self.windows_s {
            out.push(fit(&run, Some(*w)));
            out.push(fit(&self.curve, Some(*w)));
        }
        // at each reference time, the run's last sample at or before it (within 1 µs, less
        // than a step: a run's clock ends within half a step of its end time)
        let mut worst: Option<f64> = None;
        for &(t, n) in &self.curve {
            if run.last().is_some_and(|l| t <= l.0 + 1e-6) {
                let k = run.partition_point(|p| p.0 <= t + 1e-6);
                if k > 0 {
                    let d = (run[k - 1].1 - n).abs();
                    worst = Some(worst.map_or(d, |w: f64| w.max(d)));
                }
            }
        }
        out.push(worst.map_or(String::new(), |w| format!("{w:.0}")));
        out
    }
}

/// One row: a point's inputs (column, value) and its result.
#[derive(Debug, Clone)]
pub struct TableRow {
    pub inputs: Vec<(String, String)>,
    pub result: PointResult,
}

fn cell(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::Null => String::new(),
        serde_json::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// The table as rows of cells: a header, then one row per point.
pub fn cells(
    input_columns: &[String],
    rows: &[TableRow],
    reference: Option<&Reference>,
) -> Vec<Vec<String>> {
    let summaries: Vec<Option<serde_json::Map<String, serde_json::Value>>> = rows
        .iter()
        .map(|r| {
            r.result
                .status
                .is_done()
                .then(|| r.result.summary().ok())
                .flatten()
                .and_then(|v| v.as_object().cloned())
        })
        .collect();
    let mut extra: Vec<String> = summaries
        .iter()
        .flatten()
        .flat_map(|m| {
            m.iter()
                .filter(|(k, v)| {
                    let listed = MEASURES.contains(&k.as_str()) || SKIPPED.contains(&k.as_str());
                    !(v.is_object() || v.is_array() || listed)
                })
                .map(|(k, _)| k.clone())
        })
        .collect();
    extra.sort();
    extra.dedup();
    let measures: Vec<String> = MEASURES
        .iter()
        .map(|s| s.to_string())
        .chain(extra)
        .collect();
    let mut header = vec!["id".to_string(), "status".to_string()];
    header.extend(input_columns.iter().cloned());
    header.extend(measures.iter().cloned());
    if let Some(r) = reference {
        header.extend(r.columns());
    }
    header.extend(["key".to_string(), "error".to_string()]);
    let mut out = vec![header];
    for (row, summary) in rows.iter().zip(&summaries) {
        let mut line = vec![row.result.id.clone(), row.result.status.word().to_string()];
        for c in input_columns {
            line.push(
                row.inputs
                    .iter()
                    .find(|(k, _)| k == c)
                    .map_or(String::new(), |(_, v)| v.clone()),
            );
        }
        for m in &measures {
            line.push(
                summary
                    .as_ref()
                    .and_then(|s| s.get(m))
                    .map_or(String::new(), cell),
            );
        }
        if let Some(r) = reference {
            match summary {
                Some(s) => {
                    let n = s.get("n_total").and_then(|v| v.as_f64()).unwrap_or(0.0);
                    line.extend(r.cells(&row.result.dir, n));
                }
                None => line.extend(r.columns().iter().map(|_| String::new())),
            }
        }
        line.push(row.result.key.clone());
        line.push(match &row.result.status {
            PointStatus::Failed(e) => e.clone(),
            _ => String::new(),
        });
        out.push(line);
    }
    out
}

fn md_escape(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

fn short(s: &str) -> String {
    match s.parse::<f64>() {
        Ok(v) if s.contains('.') || s.contains('e') => {
            let a = v.abs();
            if a != 0.0 && !(1e-3..1e5).contains(&a) {
                format!("{v:.3e}")
            } else {
                format!("{}", (v * 1e4).round() / 1e4)
            }
        }
        _ => s.to_string(),
    }
}

/// Writes `results.csv` (every column) and `results.md` (inputs, status, the summary
/// fields `md_measures`, the reference columns, then the failures) into `dir`.
pub fn write(
    dir: &Path,
    title: &str,
    input_columns: &[String],
    md_measures: &[String],
    rows: &[TableRow],
    reference: Option<&Reference>,
) -> Result<()> {
    let table = cells(input_columns, rows, reference);
    let csv_path = dir.join("results.csv");
    let mut w = csv::Writer::from_writer(Vec::new());
    for line in &table {
        w.write_record(line)?;
    }
    let bytes = w.into_inner().context("writing the table")?;
    super::cache::write_atomic(&csv_path, &bytes)?;
    let header = &table[0];
    let find = |name: &str| header.iter().position(|h| h == name);
    let mut wanted: Vec<String> = vec!["id".into(), "status".into()];
    wanted.extend(input_columns.iter().cloned());
    wanted.extend(md_measures.iter().cloned());
    if let Some(r) = reference {
        wanted.extend(r.columns());
    }
    let mut md_cols: Vec<usize> = Vec::new();
    for w in &wanted {
        if let Some(i) = find(w) {
            if !md_cols.contains(&i) {
                md_cols.push(i);
            }
        }
    }
    let mut md = format!("# {title}\n\n");
    md.push_str(&format!(
        "| {} |\n|{}|\n",
        md_cols
            .iter()
            .map(|&i| md_escape(&header[i]))
            .collect::<Vec<_>>()
            .join(" | "),
        md_cols.iter().map(|_| "---").collect::<Vec<_>>().join("|")
    ));
    for line in &table[1..] {
        md.push_str(&format!(
            "| {} |\n",
            md_cols
                .iter()
                .map(|&i| md_escape(&short(&line[i])))
                .collect::<Vec<_>>()
                .join(" | ")
        ));
    }
    let failures: Vec<String> = rows
        .iter()
        .filter_map(|r| match &r.result.status {
            PointStatus::Failed(e) => Some(format!("- {}", md_escape(e))),
            _ => None,
        })
        .collect();
    if !failures.is_empty() {
        md.push_str(&format!("\nFailed points:\n\n{}\n", failures.join("\n")));
    }
    md.push_str(
        "\nEvery summary.json scalar is in results.csv; each point's run folder is in points/.\n",
    );
    super::cache::write_atomic(&dir.join("results.md"), md.as_bytes())?;
    Ok(())
}
