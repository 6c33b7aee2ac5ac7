//! Synthetic campaigns: run records made by the plant from a spec. Each run is a new
//! pour (its own seed, from the campaign's), driven by the true motion; its DEM heap is
//! read by the heap gauge and its motion by the laser. The records are what the bench
//! would have written (`shared/spec/run-record.md`); the truth stays beside them in
//! `<run>/truth/` (the true heap and the truth model), which no reader of records uses.

use super::motion::{MotionSpec, TrueMotion};
use super::sensors::{HeapGauge, Laser};
use crate::record::run_toml::{Drive, Fill, RunInfo, RunToml, Sensor, Silo, Trough};
use crate::twin::model::ModelFile;
use crate::twin::motion_file::{self, MotionNodes};
use crate::twin::report::write_whole;
use crate::twin::runs::{self, DemOptions};
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A synthetic campaign's spec.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignSpec {
    pub campaign: CampaignInfo,
    pub trough: Trough,
    pub fill: Fill,
    pub silo: Silo,
    pub motion: MotionSpec,
    #[serde(default)]
    pub laser: Laser,
    #[serde(default)]
    pub heap_gauge: HeapGauge,
    #[serde(rename = "run")]
    pub runs: Vec<RunPoint>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignInfo {
    pub name: String,
    #[serde(default)]
    pub notes: String,
    /// The plant's seeds come from this one (a new pour for every run).
    pub seed: u64,
    /// The truth model (relative to the spec file); default: the paper's model.
    #[serde(default)]
    pub truth_model: Option<String>,
    /// Overrides on the truth model (`dotted.key=value`): the hidden effects.
    #[serde(default)]
    pub truth_set: Vec<String>,
    /// Heap record after the drive goes off (s).
    #[serde(default = "tail")]
    pub tail_s: f64,
    /// Where runs' `truth_discharge_csv` files are (relative to the spec file).
    #[serde(default)]
    pub truth_dir: Option<String>,
}

fn tail() -> f64 {
    0.2
}

/// One operating point of the campaign.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunPoint {
    pub id: String,
    pub amplitude_mm: f64,
    pub frequency_hz: f64,
    #[serde(default)]
    pub notes: String,
    /// The truth as a discharge curve made elsewhere (`t_s,discharged`: another DEM code's,
    /// e.g. LIGGGHTS's), relative to `campaign.truth_dir`; the plant's own DEM then does
    /// not run for this point.
    #[serde(default)]
    pub truth_discharge_csv: Option<String>,
}

impl CampaignSpec {
    /// Reads a spec; the truth model's path is taken from the spec's folder.
    pub fn load(path: &Path) -> Result<(Self, ModelFile)> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        let spec: CampaignSpec = toml::from_str(&text)
            .map_err(|e| anyhow::anyhow!("{}: {}", path.display(), e.message().trim()))?;
        spec.check()
            .with_context(|| format!("{}: invalid campaign spec", path.display()))?;
        let base = path.parent().unwrap_or(Path::new("."));
        let model_path = spec.campaign.truth_model.as_ref().map(|m| base.join(m));
        let model = ModelFile::load(model_path.as_deref(), &spec.campaign.truth_set)
            .with_context(|| format!("{}: campaign.truth_model", path.display()))?;
        Ok((spec, model))
    }

    fn check(&self) -> Result<()> {
        if self.runs.is_empty() {
            bail!("no [[run]]: a campaign needs at least one operating point");
        }
        let mut ids: Vec<&str> = self.runs.iter().map(|r| r.id.as_str()).collect();
        ids.sort_unstable();
        if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
            bail!("run.id '{}' is given twice", w[0]);
        }
        for (k, r) in self.runs.iter().enumerate() {
            if r.id.trim().is_empty() || r.id.contains(['/', '\\']) {
                bail!("run[{k}].id '{}': must be a non-empty folder name", r.id);
            }
            super::sensors::check(
                &format!("run[{k}]"),
                &[
                    ("amplitude_mm", r.amplitude_mm, false),
                    ("frequency_hz", r.frequency_hz, true),
                ],
            )?;
        }
        if !(self.campaign.tail_s.is_finite() && self.campaign.tail_s >= 0.0) {
            bail!(
                "campaign.tail_s = {}: must be zero or positive",
                self.campaign.tail_s
            );
        }
        self.motion.check("motion")?;
        self.laser.check("laser")?;
        self.heap_gauge.check("heap_gauge")?;
        Ok(())
    }

    /// The `run.toml` of point `k`.
    fn run_toml(&self, k: usize) -> RunToml {
        let p = &self.runs[k];
        let mut r = RunToml::new(
            RunInfo {
                id: p.id.clone(),
                notes: format!(
                    "synthetic ({}): {}{}",
                    self.campaign.name,
                    self.campaign.notes,
                    if p.notes.is_empty() {
                        String::new()
                    } else {
                        format!("; {}", p.notes)
                    }
                ),
            },
            Drive {
                amplitude_mm: p.amplitude_mm,
                frequency_hz: p.frequency_hz,
            },
            self.trough.clone(),
            self.fill.clone(),
            self.silo.clone(),
        );
        r.sensor = Some(Sensor {
            displacement_time_constant_s: self
                .laser
                .recorded_time_constant_s
                .unwrap_or(self.laser.time_constant_s),
            displacement_gain: self.laser.recorded_gain.unwrap_or(self.laser.gain),
            heap_interval_s: 1.0 / self.heap_gauge.rate_hz,
        });
        r
    }
}

/// The k-th plant seed of a campaign (splitmix64, as the twin's seeds are made).
fn plant_seed(base: u64, k: usize) -> u64 {
    let t = crate::twin::model::TwinSettings {
        seed: base,
        ..Default::default()
    };
    t.seed_k(k)
}

/// Writes the campaign's records into `out` (one folder per run). `jobs` DEM runs at a
/// time. Refuses to write into a folder that already holds a run of the same id.
/// `truth_dir` is where the runs' `truth_discharge_csv` files are.
pub fn synthesise(
    spec: &CampaignSpec,
    truth: &ModelFile,
    truth_dir: &Path,
    out: &Path,
    dem_opts: &DemOptions,
) -> Result<Vec<PathBuf>> {
    for p in &spec.runs {
        if out.join(&p.id).exists() {
            bail!(
                "{} exists: the campaign would overwrite it",
                out.join(&p.id).display()
            );
        }
    }
    let scratch = out.join(".plant");
    let off = spec.motion.drive_off_s();
    let t_end = off + spec.campaign.tail_s;
    let mut dem = Vec::new();
    let mut motions = Vec::new();
    // Curves given from elsewhere are read (and refused) before anything runs.
    let mut given: Vec<Option<Vec<crate::runner::Row>>> = Vec::new();
    for p in &spec.runs {
        given.push(match &p.truth_discharge_csv {
            None => None,
            Some(f) => Some(given_rows(&truth_dir.join(f), &spec.run_toml(0), t_end)?),
        });
    }
    for (k, p) in spec.runs.iter().enumerate() {
        let m = TrueMotion {
            spec: spec.motion.clone(),
            amplitude_mm: p.amplitude_mm,
            frequency_hz: p.frequency_hz,
        };
        if given[k].is_some() {
            motions.push(m);
            continue;
        }
        let dir = scratch.join(&p.id);
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("cannot create {}", dir.display()))?;
        let motion_path =
            std::path::absolute(dir.join("true_motion.csv")).context("the output folder's path")?;
        motion_file::write(&motion_path, &tabulate(&m, off))?;
        let run = spec.run_toml(k);
        let cfg = crate::twin::case::config(
            &run,
            &out.join(&p.id).join("run.toml"),
            truth,
            &motion_path,
            plant_seed(spec.campaign.seed, k),
            t_end,
        )?;
        dem.push((format!("plant_{}", p.id), cfg));
        motions.push(m);
    }
    // Records are written only when every run has made its truth: a campaign is whole.
    let made = runs::run_all(dem, dem_opts);
    std::fs::remove_dir_all(&scratch).ok();
    let mut made = made.context("no record written")?.into_iter();
    let mut all = Vec::new();
    for g in given {
        match g.or_else(|| made.next().map(|(rows, _)| rows)) {
            Some(rows) => all.push(rows),
            None => bail!("no record written: a DEM run was not made"),
        }
    }

    let mut written = Vec::new();
    for ((k, p), (rows, m)) in spec
        .runs
        .iter()
        .enumerate()
        .zip(all.into_iter().zip(&motions))
    {
        let seed = plant_seed(spec.campaign.seed, k) ^ 0x5EED_5E45_0000_0000;
        let disp = spec.laser.read(&|t| m.at(t).0, off, seed);
        // the truth model's own gauge and silo ([sensors]), then the bench's gauge
        let crate::twin::compare::Curve { t, h: read } =
            crate::twin::replay::gauge_curve(&rows, truth);
        let heap = spec.heap_gauge.read(&t, &read, t_end, seed.wrapping_add(1));
        let dir = out.join(&p.id);
        write_record(&dir, &spec.run_toml(k), &disp, &heap, &spec.motion)?;
        let kept = dir.join("truth");
        std::fs::create_dir_all(&kept)
            .with_context(|| format!("cannot create {}", kept.display()))?;
        let mut csv = String::from("t_s,h_mm,discharged\n");
        for r in rows.iter().filter(|r| r.t_s >= -1e-9) {
            let _ = writeln!(csv, "{},{},{}", r.t_s, r.heap_height_mm, r.discharged);
        }
        write_whole(&kept.join("heap_true.csv"), &csv)?;
        // the truth is named as it was made: a model file of this engine, or the curve
        // another code made (then no model file would be true)
        match &p.truth_discharge_csv {
            None => write_whole(
                &kept.join("model.toml"),
                &toml::to_string(truth).context("serialising the truth model")?,
            )?,
            Some(f) => write_whole(
                &kept.join("source.txt"),
                &format!(
                    "discharge curve {} (campaign {}: {})\n",
                    truth_dir.join(f).display(),
                    spec.campaign.name,
                    spec.campaign.notes
                ),
            )?,
        }
        written.push(dir);
    }
    Ok(written)
}

/// The true motion at 10 kHz for the plant's DEM, until the drive is off.
fn tabulate(m: &TrueMotion, off: f64) -> MotionNodes {
    super::motion::tabulate(|t| m.at(t), off, 1e-4)
}

/// Writes a record folder whole: every file to a temporary name first.
fn write_record(
    dir: &Path,
    run: &RunToml,
    disp: &[(f64, f64)],
    heap: &[(f64, f64)],
    motion: &MotionSpec,
) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let series = |header: &str, rows: &[(f64, f64)]| {
        let mut s = String::with_capacity(rows.len() * 24);
        s.push_str(header);
        s.push('\n');
        for (t, v) in rows {
            let _ = writeln!(s, "{t:.6},{v:.6}");
        }
        s
    };
    write_whole(&dir.join("displacement.csv"), &series("t_s,x_mm", disp))?;
    write_whole(&dir.join("heap.csv"), &series("t_s,h_mm", heap))?;
    let off = motion.drive_off_s();
    let events = format!(
        "t_s,kind,detail\n0.000000,drive_on,synthetic\n{:.6},ramp_up_done,\n{:.6},ramp_down,\n{off:.6},drive_off,\n",
        motion.ramp_s,
        off - motion.ramp_s
    );
    write_whole(&dir.join("events.csv"), &events)?;
    write_whole(
        &dir.join("run.toml"),
        &toml::to_string(run).context("serialising run.toml")?,
    )
}

/// A discharge curve made elsewhere as the rows the plant reads its truth from: heap by
/// eq. 8 in the run's silo. It must cover the record (`t_end`).
fn given_rows(path: &Path, run: &RunToml, t_end: f64) -> Result<Vec<crate::runner::Row>> {
    let curve = crate::cli::compare::read_curve(path)?;
    let last = curve.last().map_or(0.0, |c| c.0);
    if last + 1e-6 < t_end {
        bail!(
            "{}: the curve ends at t = {last} s, before the record would ({t_end} s)",
            path.display()
        );
    }
    let n_total = run.fill.bead_count as f64;
    let full = crate::twin::case::full_heap_of(run);
    Ok(curve
        .into_iter()
        .map(|(t, n)| crate::runner::Row {
            t_s: t,
            discharged: n as usize,
            in_trough: (n_total - n).max(0.0) as usize,
            heap_height_mm: n / n_total * full,
            trough_x_mm: 0.0,
            trough_vx_mm_s: 0.0,
            mean_vx_mm_s: 0.0,
            set_count: 0,
            set_mean_vx_mm_s: 0.0,
            set_fx_n: 0.0,
            contacts_pp: 0,
            contacts_pw: 0,
        })
        .collect())
}
