//! Seed bands of a sweep (`[bands]` in a spec): the points that differ only in their
//! seed are one group; for one summary field, each group's mean, sample standard
//! deviation, extremes and run times, beside a paper's value (an input column of the
//! spec, e.g. from its CSV) and a reference level (the experiment's), as `bands.csv`,
//! `bands.md` and `bands.png` in the sweep's output folder.
//!
//! ```toml
//! [bands]
//! measure = "aor_deg"            # a scalar of each point's summary.json
//! label = "set"                  # optional: the input column naming a group (else its inputs)
//! paper = "paper_aor_deg"        # optional: the input column with the paper's value
//! level = 25.4                   # optional: a horizontal line on the plot ...
//! level_label = "experiment"     # ... and its name
//! unit = "deg"                   # optional: the measure's unit, for the plot's axis
//! ```

use super::table::TableRow;
use anyhow::{bail, Context, Result};
use plotters::prelude::*;
use serde::Deserialize;
use std::path::Path;

/// The input column of a point's seed; it does not split groups.
const SEED: &str = "run.seed";

/// The spec's `[bands]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bands {
    pub measure: String,
    pub label: Option<String>,
    pub paper: Option<String>,
    pub level: Option<f64>,
    pub level_label: Option<String>,
    #[serde(default)]
    pub unit: String,
}

impl Bands {
    /// Checks the columns it names against the study's input columns.
    pub fn check(&self, input_columns: &[String]) -> Result<()> {
        if self.measure.trim().is_empty() {
            bail!("bands.measure: empty (name a scalar field of the points' summary.json)");
        }
        for (field, col) in [("bands.label", &self.label), ("bands.paper", &self.paper)] {
            if let Some(c) = col {
                if !input_columns.contains(c) {
                    bail!("{field} = '{c}': not an input column of the study (it has {input_columns:?})");
                }
            }
        }
        if self.level.is_some_and(|v| !v.is_finite()) {
            bail!("bands.level: must be a finite number");
        }
        Ok(())
    }
}

/// One group's band.
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    pub label: String,
    /// The inputs the group shares (its seed left out).
    pub inputs: Vec<(String, String)>,
    /// The measure of each finished point that has it.
    pub values: Vec<f64>,
    /// Points of the group (finished or not).
    pub points: usize,
    pub paper: Option<f64>,
    /// Run times of the finished points (s).
    pub wall_s: Vec<f64>,
}

impl Band {
    pub fn mean(&self) -> Option<f64> {
        (!self.values.is_empty())
            .then(|| self.values.iter().sum::<f64>() / self.values.len() as f64)
    }
    /// Sample standard deviation (None under two values).
    pub fn sd(&self) -> Option<f64> {
        let m = self.mean()?;
        let n = self.values.len();
        (n > 1).then(|| {
            (self.values.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        })
    }
    fn min(&self) -> Option<f64> {
        self.values.iter().copied().reduce(f64::min)
    }
    fn max(&self) -> Option<f64> {
        self.values.iter().copied().reduce(f64::max)
    }
}

/// Groups the rows (points that differ only in their seed) and reads each one's measure.
pub fn bands(b: &Bands, rows: &[TableRow]) -> Vec<Band> {
    let mut out: Vec<Band> = Vec::new();
    for r in rows {
        let inputs: Vec<(String, String)> = r
            .inputs
            .iter()
            .filter(|(k, _)| k != SEED)
            .cloned()
            .collect();
        let label = match &b.label {
            Some(c) => inputs
                .iter()
                .find(|(k, _)| k == c)
                .map_or(String::new(), |(_, v)| v.clone()),
            None => inputs
                .iter()
                .map(|(k, v)| format!("{k}={v}"))
                .collect::<Vec<_>>()
                .join(" "),
        };
        let k = match out.iter().position(|g| g.inputs == inputs) {
            Some(k) => k,
            None => {
                let paper = b.paper.as_ref().and_then(|c| {
                    inputs
                        .iter()
                        .find(|(k, _)| k == c)
                        .and_then(|(_, v)| v.parse().ok())
                });
                out.push(Band {
                    label,
                    inputs,
                    values: Vec::new(),
                    points: 0,
                    paper,
                    wall_s: Vec::new(),
                });
                out.len() - 1
            }
        };
        let g = &mut out[k];
        g.points += 1;
        if !r.result.status.is_done() {
            continue;
        }
        let summary = r.result.summary().ok();
        let value = summary
            .as_ref()
            .and_then(|s| s.get(&b.measure))
            .and_then(|v| v.as_f64());
        if let Some(v) = value.filter(|v| v.is_finite()) {
            g.values.push(v);
        }
        if let Some(w) = r.result.wall_s {
            g.wall_s.push(w);
        }
    }
    out
}

fn num(v: Option<f64>, digits: usize) -> String {
    v.map_or(String::new(), |x| format!("{x:.digits$}"))
}

/// Writes `bands.csv`, `bands.md` and `bands.png` into `dir`; returns the bands.
pub fn write(dir: &Path, title: &str, b: &Bands, rows: &[TableRow]) -> Result<Vec<Band>> {
    let groups = bands(b, rows);
    let m = &b.measure;
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "group".to_string(),
        "inputs".into(),
        "points".into(),
        "values".into(),
        format!("{m}_mean"),
        format!("{m}_sd"),
        format!("{m}_min"),
        format!("{m}_max"),
        "paper".into(),
        "wall_s_mean".into(),
        "wall_s_max".into(),
    ])?;
    let mut md = format!(
        "# {title}: {m} over seeds\n\n| group | runs | {m} mean ± sd | min-max | paper | time per run (s) |\n|---|---|---|---|---|---|\n"
    );
    for g in &groups {
        let inputs = g
            .inputs
            .iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect::<Vec<_>>()
            .join(" ");
        let wall_mean =
            (!g.wall_s.is_empty()).then(|| g.wall_s.iter().sum::<f64>() / g.wall_s.len() as f64);
        let wall_max = g.wall_s.iter().copied().reduce(f64::max);
        w.write_record([
            g.label.clone(),
            inputs,
            g.points.to_string(),
            g.values.len().to_string(),
            num(g.mean(), 4),
            num(g.sd(), 4),
            num(g.min(), 4),
            num(g.max(), 4),
            num(g.paper, 4),
            num(wall_mean, 1),
            num(wall_max, 1),
        ])?;
        md.push_str(&format!(
            "| {} | {} of {} | {} ± {} | {}-{} | {} | {} (max {}) |\n",
            g.label,
            g.values.len(),
            g.points,
            num(g.mean(), 2),
            num(g.sd(), 2),
            num(g.min(), 2),
            num(g.max(), 2),
            num(g.paper, 2),
            num(wall_mean, 0),
            num(wall_max, 0),
        ));
    }
    if let (Some(v), Some(l)) = (b.level, &b.level_label) {
        md.push_str(&format!("\n{l}: {v}\n"));
    }
    let bytes = w.into_inner().context("writing bands.csv")?;
    super::cache::write_atomic(&dir.join("bands.csv"), &bytes)?;
    super::cache::write_atomic(&dir.join("bands.md"), md.as_bytes())?;
    plot(&dir.join("bands.png"), title, b, &groups)?;
    Ok(groups)
}

/// Each group's values (small dots), mean ± sd (a bar and a disc) and the paper's value
/// (a cross), and the reference level.
fn plot(path: &Path, title: &str, b: &Bands, groups: &[Band]) -> Result<()> {
    crate::bench::plot::register_font();
    let e = |x: String| anyhow::anyhow!("{}: {x}", path.display());
    let mut all: Vec<f64> = groups
        .iter()
        .flat_map(|g| g.values.iter().copied().chain(g.paper))
        .collect();
    all.extend(b.level);
    let lo = all.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = all.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let (lo, hi) = if lo.is_finite() && hi.is_finite() {
        let pad = 0.1 * (hi - lo).max(1.0);
        (lo - pad, hi + pad)
    } else {
        (0.0, 1.0)
    };
    let n = groups.len().max(1);
    let root = BitMapBackend::new(path, (900, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(14)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(-0.5..(n as f64 - 0.5), lo..hi)
        .map_err(|x| e(x.to_string()))?;
    let labels: Vec<String> = groups.iter().map(|g| g.label.clone()).collect();
    let y_desc = if b.unit.is_empty() {
        b.measure.clone()
    } else {
        format!("{} ({})", b.measure, b.unit)
    };
    chart
        .configure_mesh()
        .x_labels(n)
        .x_label_formatter(&|x: &f64| {
            let k = x.round();
            if (x - k).abs() < 1e-6 && k >= 0.0 {
                labels.get(k as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .disable_x_mesh()
        .y_desc(y_desc)
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(|x| e(x.to_string()))?;
    let ours = BLUE;
    for (k, g) in groups.iter().enumerate() {
        let x = k as f64;
        chart
            .draw_series(g.values.iter().enumerate().map(|(j, &v)| {
                Circle::new((x - 0.12 + 0.06 * j as f64, v), 3, ours.mix(0.5).filled())
            }))
            .map_err(|x| e(x.to_string()))?;
        if let Some(m) = g.mean() {
            let s = g.sd().unwrap_or(0.0);
            chart
                .draw_series([PathElement::new(
                    vec![(x, m - s), (x, m + s)],
                    ours.stroke_width(2),
                )])
                .map_err(|x| e(x.to_string()))?;
            let series = chart
                .draw_series([Circle::new((x, m), 6, ours.filled())])
                .map_err(|x| e(x.to_string()))?;
            if k == 0 {
                series
                    .label("this engine: mean ± sd over seeds (dots: each seed)")
                    .legend(move |(x, y)| Circle::new((x + 9, y), 5, ours.filled()));
            }
        }
        if let Some(p) = g.paper {
            let series = chart
                .draw_series([Cross::new((x + 0.15, p), 7, RED.stroke_width(3))])
                .map_err(|x| e(x.to_string()))?;
            if k == 0 {
                series
                    .label("paper")
                    .legend(|(x, y)| Cross::new((x + 9, y), 6, RED.stroke_width(3)));
            }
        }
    }
    if let Some(v) = b.level {
        let name = b.level_label.clone().unwrap_or_else(|| "reference".into());
        chart
            .draw_series(LineSeries::new(
                [(-0.5, v), (n as f64 - 0.5, v)],
                BLACK.stroke_width(1),
            ))
            .map_err(|x| e(x.to_string()))?
            .label(format!("{name} {v}"))
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(|x| e(x.to_string()))?;
    root.present().map_err(|x| e(x.to_string()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::{PointResult, PointStatus};

    fn row(dir: &Path, id: &str, set: &str, seed: u64, aor: Option<f64>) -> TableRow {
        let d = dir.join(id);
        std::fs::create_dir_all(&d).expect("dir");
        let s = serde_json::json!({ "aor_deg": aor, "wall_s": 10.0 });
        std::fs::write(d.join("summary.json"), s.to_string()).expect("summary");
        TableRow {
            inputs: vec![
                ("set".into(), set.into()),
                (
                    "paper".into(),
                    if set == "a" { "28.3" } else { "34.8" }.into(),
                ),
                (SEED.into(), seed.to_string()),
            ],
            result: PointResult {
                id: id.into(),
                key: id.into(),
                dir: d,
                status: PointStatus::Ran,
                wall_s: Some(10.0 + seed as f64),
            },
        }
    }

    #[test]
    fn points_that_differ_in_their_seed_are_one_band() {
        let dir = std::env::temp_dir().join(format!("vt-bands-{}", std::process::id()));
        let rows = vec![
            row(&dir, "a1", "a", 1, Some(26.0)),
            row(&dir, "b1", "b", 1, Some(35.0)),
            row(&dir, "a2", "a", 2, Some(28.0)),
            row(&dir, "b2", "b", 2, None),
            row(&dir, "a3", "a", 3, Some(30.0)),
        ];
        let b = Bands {
            measure: "aor_deg".into(),
            label: Some("set".into()),
            paper: Some("paper".into()),
            level: Some(25.4),
            level_label: Some("experiment".into()),
            unit: "deg".into(),
        };
        b.check(&["set".into(), "paper".into(), SEED.into()])
            .expect("columns exist");
        let g = write(&dir, "test", &b, &rows).expect("written");
        assert_eq!(g.len(), 2);
        assert_eq!(
            (g[0].label.as_str(), g[0].points, g[0].values.len()),
            ("a", 3, 3)
        );
        assert!((g[0].mean().expect("mean") - 28.0).abs() < 1e-12);
        assert!((g[0].sd().expect("sd") - 2.0).abs() < 1e-12);
        assert_eq!(g[0].paper, Some(28.3));
        // a point without the measure counts as a point, not as a value
        assert_eq!((g[1].points, g[1].values.len(), g[1].sd()), (2, 1, None));
        let md = std::fs::read_to_string(dir.join("bands.md")).expect("md");
        assert!(
            md.contains("| a | 3 of 3 | 28.00 ± 2.00 | 26.00-30.00 | 28.30 |"),
            "{md}"
        );
        let png = std::fs::metadata(dir.join("bands.png")).expect("png");
        assert!(png.len() > 1000);
        let e = Bands {
            paper: Some("nope".into()),
            ..b
        }
        .check(&["set".into()])
        .expect_err("unknown column");
        assert!(e.to_string().contains("bands.paper"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
