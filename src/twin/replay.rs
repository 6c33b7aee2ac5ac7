//! Replay: the twin of recorded runs. For each record, the trough's motion is
//! reconstructed from the laser's samples, an ensemble of seeds (the same seeds for
//! every run: common random numbers) is run through the DEM with that motion, and the
//! predicted heap is compared with the measured one; the seed spread is pooled over the
//! runs given together (a campaign).

use super::compare::{self, Curve, RawComparison, SpreadPrior};
use super::model::ModelFile;
pub use super::outcome::{MotionSummary, RunTwin};
use super::runs::{self, DemOptions};
use super::wall_motion::{self, Reconstruction, SensorResponse};
use super::{case, motion_file};
use crate::record::RunRecord;
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

/// How to replay.
#[derive(Debug, Clone)]
pub struct ReplayOptions {
    pub model: ModelFile,
    /// Where the model came from, for the report.
    pub model_origin: String,
    pub seeds: usize,
    pub out: PathBuf,
    pub motion: wall_motion::Settings,
    /// The laser's response for records that do not say (from the device map).
    pub sensor_default: Option<SensorResponse>,
    /// How the DEM runs are made (cores, cache, progress, stop).
    pub dem: DemOptions,
}

/// The part of a record the twin simulates: from the drive's start to the heap
/// record's end; the motion is needed until then or until the drive was switched off.
fn spans(record: &RunRecord) -> Result<((f64, f64), f64)> {
    let file = |f: &str| record.dir.join(f).display().to_string();
    let Some(&(_, _)) = record.heap.last() else {
        bail!("{}: no samples", file("heap.csv"));
    };
    if record.displacement.is_empty() {
        bail!("{}: no samples", file("displacement.csv"));
    }
    let t_end = record.heap.last().map_or(0.0, |h| h.0);
    if t_end <= 0.0 {
        bail!(
            "{}: the heap record ends at t = {t_end} s, before the drive started",
            file("heap.csv")
        );
    }
    let off = record
        .events
        .iter()
        .find(|e| e.kind == "drive_off")
        .map(|e| e.t_s);
    let motion_end = off.map_or(t_end, |o| o.min(t_end));
    Ok(((0.0, motion_end), t_end))
}

/// The sensor response of a record: its own `[sensor]`, or the default.
fn sensor_of(
    record: &RunRecord,
    default: Option<SensorResponse>,
) -> (SensorResponse, &'static str) {
    match (&record.run.sensor, default) {
        (Some(s), _) => (
            SensorResponse {
                time_constant_s: s.displacement_time_constant_s,
                gain: s.displacement_gain,
            },
            "record",
        ),
        (None, Some(d)) => (d, "device map"),
        (None, None) => (SensorResponse::NONE, "none"),
    }
}

/// Replays the records; writes each run's folder under `opts.out/<run id>/`.
pub fn replay(records: &[RunRecord], opts: &ReplayOptions) -> Result<Vec<RunTwin>> {
    if records.is_empty() {
        bail!("no run records to replay");
    }
    let mut ids: Vec<&str> = records.iter().map(|r| r.run.run.id.as_str()).collect();
    ids.sort_unstable();
    if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
        bail!(
            "two runs of the campaign have the id '{}': run ids must be unique",
            w[0]
        );
    }
    if opts.seeds == 0 {
        bail!("--seeds must be at least 1");
    }
    let seeds: Vec<u64> = (0..opts.seeds).map(|k| opts.model.twin.seed_k(k)).collect();

    // Everything that can be refused is refused before anything runs or is written.
    let mut prepared = Vec::new();
    for rec in records {
        let (span, t_end) = spans(rec)?;
        let (sensor, from) = sensor_of(rec, opts.sensor_default);
        let recon = wall_motion::reconstruct(
            &rec.displacement,
            rec.run.drive.frequency_hz,
            sensor,
            span,
            &opts.motion,
        )
        .with_context(|| format!("{}: the trough's motion", rec.dir.display()))?;
        let dir = opts.out.join(&rec.run.run.id);
        let motion_path =
            std::path::absolute(dir.join("wall_motion.csv")).context("the output folder's path")?;
        let configs: Vec<_> = seeds
            .iter()
            .map(|&s| {
                case::config(
                    &rec.run,
                    &rec.dir.join("run.toml"),
                    &opts.model,
                    &motion_path,
                    s,
                    t_end,
                )
            })
            .collect::<Result<_>>()?;
        prepared.push((rec, span, from, recon, dir, motion_path, configs));
    }

    let mut dem = Vec::new();
    for (rec, _, _, recon, dir, motion_path, configs) in &prepared {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        motion_file::write(motion_path, &recon.nodes)?;
        for (k, cfg) in configs.iter().enumerate() {
            dem.push((format!("{}_seed{}", rec.run.run.id, k + 1), cfg.clone()));
        }
    }
    let mut results = runs::run_all(dem, &opts.dem)?.into_iter();

    let mut raws: Vec<RawComparison> = Vec::new();
    let mut dem_dirs: Vec<Vec<PathBuf>> = Vec::new();
    for (rec, ..) in &prepared {
        let mut curves = Vec::new();
        let mut dirs = Vec::new();
        for _ in 0..seeds.len() {
            let (rows, dem_dir) = results
                .next()
                .ok_or_else(|| anyhow::anyhow!("missing DEM run"))?;
            dirs.push(dem_dir);

            curves.push(gauge_curve(&rows, &opts.model));
        }
        let measured = Curve {
            t: rec.heap.iter().map(|h| h.0).collect(),
            h: rec.heap.iter().map(|h| h.1).collect(),
        };
        raws.push(compare::compare_run(
            &measured,
            &curves,
            case::full_heap_mm(rec),
        ));
        dem_dirs.push(dirs);
    }
    let prior = prior_of(&opts.model, records);
    let spread = compare::pool(&raws.iter().collect::<Vec<_>>(), &prior);

    let mut out = Vec::new();
    for (((rec, span, from, recon, dir, ..), raw), dem_runs) in
        prepared.iter().zip(&raws).zip(dem_dirs)
    {
        let comparison = compare::finish(raw, &spread);
        let twin = RunTwin {
            id: rec.run.run.id.clone(),
            record: rec.dir.clone(),
            out: dir.clone(),
            model: opts.model_origin.clone(),
            drive_amplitude_mm: rec.run.drive.amplitude_mm,
            drive_frequency_hz: rec.run.drive.frequency_hz,
            seeds: seeds.clone(),
            dem_runs,
            motion: summary(recon, rec, from, *span),
            comparison,
            band: raw.band.clone(),
        };
        super::report::write_run(&twin, recon)?;
        out.push(twin);
    }
    if out.len() > 1 {
        super::report::write_campaign(&opts.out, &out)?;
    }
    Ok(out)
}

/// The heap of a DEM run's rows from the drive's start as the model's gauge reads it
/// (`[sensors]`; exactly the DEM's heap by default).
pub fn gauge_curve(rows: &[crate::measures::Row], model: &ModelFile) -> Curve {
    let t: Vec<f64> = rows
        .iter()
        .filter(|r| r.t_s >= -1e-9)
        .map(|r| r.t_s)
        .collect();
    let h: Vec<f64> = rows
        .iter()
        .filter(|r| r.t_s >= -1e-9)
        .map(|r| r.heap_height_mm)
        .collect();
    let h = model.sensors.read(&t, &h);
    Curve { t, h }
}

/// The model's spread prior, its relative spreads scaled from the fill it was measured
/// on to the records' (counting fluctuations: relative spread ~ 1 / sqrt(beads)).
fn prior_of(model: &ModelFile, records: &[RunRecord]) -> SpreadPrior {
    let p = &model.twin.spread_prior;
    let beads = records
        .iter()
        .map(|r| r.run.fill.bead_count as f64)
        .sum::<f64>()
        / records.len() as f64;
    let scale = (p.measured_on_beads / beads.max(1.0)).sqrt();
    SpreadPrior {
        sd: [
            p.rc_relative * scale,
            p.startup_s,
            p.t90_s,
            p.final_height_relative * scale,
            p.rmse_mm,
        ],
        dof: p.dof,
    }
}

fn summary(r: &Reconstruction, rec: &RunRecord, from: &str, span: (f64, f64)) -> MotionSummary {
    MotionSummary {
        frequency_hz: r.frequency_hz,
        commanded_amplitude_mm: rec.run.drive.amplitude_mm,
        amplitude_mm: r.amplitude_mm,
        read_amplitude_mm: r.read_amplitude_mm,
        harmonic_ratios: r.harmonic_ratios.clone(),
        noise_rms_mm: r.noise_rms_mm,
        sensor_time_constant_s: r.sensor.time_constant_s,
        sensor_gain: r.sensor.gain,
        sensor_from: from.into(),
        gaps_bridged: r.gaps.clone(),
        span_s: span,
    }
}

/// The run folders under `path`: itself when it holds a `run.toml`, else each folder in
/// it that does (a campaign), in name order.
pub fn find_runs(path: &Path) -> Result<Vec<PathBuf>> {
    if path.join("run.toml").is_file() {
        return Ok(vec![path.to_path_buf()]);
    }
    let entries =
        std::fs::read_dir(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut runs: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("run.toml").is_file())
        .collect();
    runs.sort();
    if runs.is_empty() {
        bail!(
            "{} is neither a run folder (no run.toml) nor a campaign (no folder in it has one)",
            path.display()
        );
    }
    Ok(runs)
}
