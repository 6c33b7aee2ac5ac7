//! `vibrotwin twin`: replays recorded runs through the DEM twin and compares predicted
//! with measured heap height and R_c.

use crate::record::read_run;
use crate::twin::model::ModelFile;
use crate::twin::replay::{self, ReplayOptions};
use crate::twin::wall_motion::{SensorResponse, Settings};
use anyhow::Result;
use std::path::PathBuf;

/// Replay a run record (or a campaign folder of them) through the DEM twin.
#[derive(Debug, clap::Args)]
pub struct TwinCmd {
    /// A run folder (with run.toml) or a campaign: a folder of run folders.
    pub runs: PathBuf,
    /// Model file (materials, contact set, effects); default: the paper's calibrated set
    /// (configs/models/paper.toml, built in).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Override a model value, e.g. --set contact.friction_pp=0.5 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Seeds (packings) in the ensemble; default: the model's `twin.seeds` (3).
    #[arg(long)]
    pub seeds: Option<usize>,
    /// Output folder; each run gets OUT/<run id>/.
    #[arg(long, default_value = "out/twin")]
    pub out: PathBuf,
    /// DEM runs at once (each on one thread); default: one per core.
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Longest gap in the laser's samples that is bridged (s).
    #[arg(long, default_value_t = Settings::default().max_gap_s)]
    pub max_gap_s: f64,
    /// The laser's first-order time constant (s) for records without a [sensor] table
    /// (the HG-C1030's response time as the bench sets it: docs/BENCH.md).
    #[arg(long, default_value_t = 1.5e-3)]
    pub laser_lag_s: f64,
    /// Run cache (default: the sweep's: $VIBROTWIN_SWEEP_CACHE, else
    /// ~/.cache/vibrotwin/sweep); a replay reruns nothing that is in it.
    #[arg(long)]
    pub cache: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

impl TwinCmd {
    /// The records and the replay's options, everything checked; prints the cost line.
    pub fn prepare(&self) -> Result<(Vec<crate::record::RunRecord>, ReplayOptions)> {
        if !(self.max_gap_s.is_finite() && self.max_gap_s > 0.0) {
            anyhow::bail!("--max-gap-s {}: must be a positive number", self.max_gap_s);
        }
        if !(self.laser_lag_s.is_finite() && self.laser_lag_s >= 0.0) {
            anyhow::bail!(
                "--laser-lag-s {}: must be zero or positive",
                self.laser_lag_s
            );
        }
        let model = ModelFile::load(self.model.as_deref(), &self.set)?;
        let dirs = replay::find_runs(&self.runs)?;
        let records = dirs
            .iter()
            .map(|d| read_run(d).map_err(anyhow::Error::from))
            .collect::<Result<Vec<_>>>()?;
        for r in &records {
            for g in &r.gaps {
                tracing::warn!(
                    "{}: {} has a gap from {:.4} s to {:.4} s",
                    r.dir.display(),
                    g.file,
                    g.from_s,
                    g.to_s
                );
            }
        }
        let seeds = self.seeds.unwrap_or(model.twin.seeds);
        let jobs = self
            .jobs
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
        let stop = super::stop_flag()?;
        eprintln!(
            "twin: {} run(s) x {seeds} seed(s) = {} DEM runs, {jobs} at a time, model {}",
            records.len(),
            records.len() * seeds,
            self.model
                .as_ref()
                .map_or("paper (built in)".into(), |p| p.display().to_string())
        );
        let opts = ReplayOptions {
            model_origin: self
                .model
                .as_ref()
                .map_or("paper (built in)".into(), |p| p.display().to_string()),
            model,
            seeds,
            out: self.out.clone(),
            motion: Settings {
                max_gap_s: self.max_gap_s,
                ..Settings::default()
            },
            sensor_default: Some(SensorResponse {
                time_constant_s: self.laser_lag_s,
                gain: 1.0,
            }),
            dem: crate::twin::runs::DemOptions {
                jobs,
                cache_dir: match &self.cache {
                    Some(c) => c.clone(),
                    None => crate::cli::sweep::default_cache()?,
                },
                progress: !self.quiet,
                stop,
            },
        };

        Ok((records, opts))
    }

    pub fn run(self) -> Result<()> {
        let (records, opts) = self.prepare()?;
        let started = std::time::Instant::now();
        let twins = replay::replay(&records, &opts)?;
        print_table(&twins);
        println!(
            "wrote {} ({:.0} s)",
            self.out.display(),
            started.elapsed().as_secs_f64()
        );
        Ok(())
    }
}

/// The replay's table on the terminal: a line per run.
pub fn print_table(twins: &[replay::RunTwin]) {
    {
        println!(
            "{:<24} {:>8} {:>7} {:>10} {:>18} {:>7} {:>9}  verdict",
            "run", "A (mm)", "f (Hz)", "R_c meas.", "R_c pred. (±σ)", "z", "rmse mm"
        );
        for t in twins {
            let c = &t.comparison;
            let rc = c.measure("rc");
            let rm = c.measure("rmse");
            let f = |v: Option<f64>, d: usize| v.map_or("-".into(), |v| format!("{v:.d$}"));
            println!(
                "{:<24} {:>8.3} {:>7.1} {:>10} {:>18} {:>7} {:>9}  {}{}",
                t.id,
                t.drive_amplitude_mm,
                t.drive_frequency_hz,
                f(rc.and_then(|m| m.measured), 4),
                format!(
                    "{} ± {}",
                    f(rc.and_then(|m| m.predicted), 4),
                    f(rc.map(|m| m.sigma), 4)
                ),
                f(rc.and_then(|m| m.z), 2),
                f(rm.and_then(|m| m.measured), 3),
                c.verdict.verdict,
                if c.verdict.differs_at.is_empty() {
                    String::new()
                } else {
                    format!(" at {}", c.verdict.differs_at.join(", "))
                }
            );
        }
    }
}
