//! The live twin of one setpoint: its DEM case (the record's trough, fill and silo, the
//! model's physics, one seed), poured at once, then advanced only as far as the trough's
//! motion has been reconstructed from the samples that arrived; every `ROW_EVERY_S` of
//! record time a row of predicted against measured heap height goes to `twin_live.csv`.

use super::motion::{ChunkInfo, LiveMotion, MotionFeed};
use super::status::TwinStatus;
use super::LiveOptions;
use crate::record::run_toml::{Fill, Silo, Trough};
use crate::record::RunToml;
use crate::scenario::{self, Scenario};
use crate::twin::{case, curve, wall_motion};
use anyhow::{Context, Result};
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Record time between two rows of `twin_live.csv` (s).
pub const ROW_EVERY_S: f64 = 0.01;
/// Every this many rows, one row of the wall motion goes to `twin_live_motion.csv`...
const MOTION_ROW_EVERY_NODES: usize = 5;
/// Wall time over which the real-time factor is measured (s).
const RTF_WINDOW_S: f64 = 1.0;

pub const CSV: &str = "twin_live.csv";
pub const MOTION_CSV: &str = "twin_live_motion.csv";
pub const SUMMARY: &str = "twin_live.json";

/// The heap curves so far: measured rows as they came, predicted rows as made.
#[derive(Debug, Default)]
struct Curves {
    measured: Vec<(f64, f64)>,
    t: Vec<f64>,
    predicted: Vec<f64>,
}

impl Curves {
    fn measured_at(&self, t: f64) -> Option<f64> {
        let k = self.measured.partition_point(|r| r.0 <= t + 1e-9);
        self.measured.get(k.checked_sub(1)?).map(|r| r.1)
    }

    fn rc(&self, full_mm: f64) -> (Option<f64>, Option<f64>) {
        let (mt, mh): (Vec<f64>, Vec<f64>) = self.measured.iter().copied().unzip();
        (
            curve::features(&mt, &mh, full_mm).rc_per_s,
            curve::features(&self.t, &self.predicted, full_mm).rc_per_s,
        )
    }
}

/// The end of `twin_live.json`.
#[derive(Debug, Clone, Serialize)]
pub struct LiveSummary {
    pub id: String,
    pub model: String,
    /// One seed: the ensemble's band is the replay's (`vibrotwin twin`).
    pub seed: u64,
    /// `finished`, `stopped at the bench's end`, `stopped` or `failed: ...`.
    pub ending: String,
    pub record_end_s: f64,
    pub simulated_to_s: f64,
    pub wall_s: f64,
    /// Record time simulated per wall second over the drive (the pour left out).
    pub rtf: f64,
    /// How far the twin was behind the bench when the bench's record closed, and at most.
    pub behind_at_bench_end_s: f64,
    pub behind_max_s: f64,
    pub commanded_amplitude_mm: f64,
    pub commanded_frequency_hz: f64,
    /// The reconstructed motion the trough followed: the fundamental's amplitude over
    /// the hold (the upper half of the chunks), corrected and as the laser read it.
    pub wall_amplitude_mm: Option<f64>,
    pub wall_read_amplitude_mm: Option<f64>,
    pub sensor_time_constant_s: f64,
    pub sensor_gain: f64,
    pub h_measured_final_mm: Option<f64>,
    pub h_predicted_final_mm: Option<f64>,
    pub rc_measured_per_s: Option<f64>,
    pub rc_predicted_per_s: Option<f64>,
    pub rc_relative_difference: Option<f64>,
    pub discharged: usize,
    pub bead_count: usize,
    pub gaps_bridged: Vec<wall_motion::BridgedGap>,
    /// Motion chunks made, and rows simulated, while the bench was still recording.
    pub chunks_while_recording: usize,
    pub rows_while_recording: usize,
    /// Messages the bench could not hand over (a full channel): 0 unless the twin's
    /// thread was starved; nothing of the bench's own record is ever lost to it.
    pub dropped_messages: u64,
    pub chunks: Vec<ChunkInfo>,
    pub files: Vec<PathBuf>,
}

/// A record's DEM case with its fill poured (or being poured): built before the record
/// opens where the trough, fill and silo are known ahead (the recipe's), so the twin
/// starts with the drive.
pub struct Case {
    geometry: (Trough, Fill, Silo),
    sc: Scenario,
    motion: LiveMotion,
}

impl Case {
    /// The case of the record `run` (its `run.toml` at `origin`, for errors).
    pub fn build(run: &RunToml, origin: &Path, opts: &LiveOptions) -> Result<Self> {
        let seed = opts.model.twin.seed_k(0);
        // The file named here is never read: the trough follows `LiveMotion` instead.
        let mut cfg = case::config(run, origin, &opts.model, Path::new("-"), seed, 1.0)?;
        cfg.drive.motion_csv = None;
        let mut sc = scenario::build(&cfg).context("building the live twin's DEM case")?;
        let motion = LiveMotion::default();
        let body = sc.sim.world().sinks[sc.discharge_sink].body;
        sc.sim.world_mut().bodies[body].motion = Box::new(motion.clone());
        Ok(Self {
            geometry: (run.trough.clone(), run.fill.clone(), run.silo.clone()),
            sc,
            motion,
        })
    }

    /// Whether this case is the one of `run` (its trough, fill and silo).
    pub fn fits(&self, run: &RunToml) -> bool {
        self.geometry == (run.trough.clone(), run.fill.clone(), run.silo.clone())
    }

    pub fn poured(&self) -> bool {
        let w = self.sc.sim.world();
        w.time + 0.5 * w.dt >= self.sc.vibration_start
    }

    /// Pours on for a stretch; false once poured.
    pub fn pour(&mut self) -> Result<bool> {
        if self.poured() {
            return Ok(false);
        }
        let to = (self.sc.sim.world().time + POUR_SLICE_S).min(self.sc.vibration_start);
        self.sc.sim.run_until(to).context("the DEM (pour)")?;
        Ok(true)
    }
}

/// Simulated time poured at once (s): the worker looks at the bench's messages between.
const POUR_SLICE_S: f64 = 0.05;

/// One setpoint being twinned.
pub struct SetpointTwin {
    pub id: String,
    pub dir: PathBuf,
    run: RunToml,
    seed: u64,
    model: String,
    sc: Scenario,
    motion: LiveMotion,
    pub feed: MotionFeed,
    full_mm: f64,
    curves: Curves,
    next_row_s: f64,
    csv: std::io::BufWriter<std::fs::File>,
    motion_csv: std::io::BufWriter<std::fs::File>,
    motion_written: usize,
    began: Instant,
    drive_wall: Option<(Instant, f64)>,
    rtf_mark: (Instant, f64),
    rtf: f64,
    /// Newest record time the bench has reached (its samples).
    pub bench_s: f64,
    /// The bench closed this setpoint's record.
    pub ended: bool,
    behind_at_end: Option<f64>,
    live_chunks: usize,
    live_rows: usize,
    behind_max: f64,
    pub failed: Option<String>,
    #[cfg(feature = "rerun")]
    viewer: Option<super::viewer::TwinViewer>,
}

impl SetpointTwin {
    /// Opens the twin of the record that `run` starts in `dir`: on `ready` if that is
    /// its case (poured ahead), else on a case built now.
    pub fn start(
        run: RunToml,
        dir: &Path,
        opts: &LiveOptions,
        ready: Option<Case>,
    ) -> Result<Self> {
        let seed = opts.model.twin.seed_k(0);
        let Case { sc, motion, .. } = match ready.filter(|c| c.fits(&run)) {
            Some(c) => c,
            None => Case::build(&run, &dir.join("run.toml"), opts)?,
        };
        let w = sc.sim.world();
        tracing::info!(
            "live twin of {}: {:.3} s of the pour left",
            run.run.id,
            (sc.vibration_start - w.time).max(0.0)
        );
        let sensor = match &run.sensor {
            Some(s) => wall_motion::SensorResponse {
                time_constant_s: s.displacement_time_constant_s,
                gain: s.displacement_gain,
            },
            None => opts.sensor_default,
        };
        let feed = MotionFeed::new(run.drive.frequency_hz, sensor, opts.motion.clone());
        let create = |name: &str| -> Result<std::io::BufWriter<std::fs::File>> {
            let p = dir.join(name);
            let f = std::fs::File::create(&p)
                .with_context(|| format!("cannot create {}", p.display()))?;
            Ok(std::io::BufWriter::new(f))
        };
        let mut csv = create(CSV)?;
        writeln!(
            csv,
            "t_s,h_measured_mm,h_predicted_mm,h_difference_mm,x_wall_mm,discharged,rtf,behind_s,wall_s"
        )?;
        let mut motion_csv = create(MOTION_CSV)?;
        writeln!(motion_csv, "t_s,x_mm,v_mm_s")?;
        #[cfg(feature = "rerun")]
        let viewer = Some(super::viewer::TwinViewer::create(
            &dir.join(super::viewer::RRD),
            opts.viewer,
            &sc,
            &run.run.id,
        )?);
        let now = Instant::now();
        Ok(Self {
            id: run.run.id.clone(),
            dir: dir.to_path_buf(),
            full_mm: case::full_heap_of(&run),
            run,
            seed,
            model: opts.model.name.clone(),
            sc,
            motion,
            feed,
            curves: Curves::default(),
            next_row_s: 0.0,
            csv,
            motion_csv,
            motion_written: 0,
            began: now,
            drive_wall: None,
            rtf_mark: (now, 0.0),
            rtf: 0.0,
            bench_s: 0.0,
            ended: false,
            behind_at_end: None,
            live_chunks: 0,
            live_rows: 0,
            behind_max: 0.0,
            failed: None,
            #[cfg(feature = "rerun")]
            viewer,
        })
    }

    /// Record time the DEM has reached (negative while the beads are poured).
    pub fn sim_s(&self) -> f64 {
        self.sc.sim.world().time - self.sc.vibration_start
    }

    pub fn behind_s(&self) -> f64 {
        (self.bench_s - self.sim_s()).max(0.0)
    }

    pub fn displacement(&mut self, samples: &[(f64, f64)]) {
        if let Some(&(t, _)) = samples.last() {
            self.bench_s = self.bench_s.max(t);
        }
        self.feed.push(samples);
    }

    pub fn heap(&mut self, rows: &[(f64, f64)]) {
        for &(t, h) in rows {
            if t.is_finite() && h.is_finite() && self.curves.measured.last().is_none_or(|r| t > r.0)
            {
                self.curves.measured.push((t, h));
            }
        }
    }

    /// The bench closed the record.
    pub fn end(&mut self) {
        self.ended = true;
        self.behind_at_end = Some(self.behind_s());
        self.behind_max = self.behind_max.max(self.behind_s());
    }

    /// The record time the DEM may reach now: as far as the motion is known; once the
    /// record is closed, also on to its last heap row (the drive is off by then).
    fn goal_s(&self) -> f64 {
        if self.ended {
            let heap_end = self.curves.measured.last().map_or(0.0, |r| r.0);
            self.feed.done_to_s.max(heap_end)
        } else {
            self.feed.done_to_s
        }
    }

    /// Done with everything the record asks for.
    pub fn done(&self) -> bool {
        self.failed.is_some() || (self.ended && self.next_row_s > self.goal_s() + 1e-9)
    }

    /// One stretch of work: reconstruct what the samples allow and simulate up to the
    /// next row (or as far as the motion goes). False when it must wait for samples.
    pub fn work(&mut self) -> bool {
        if self.failed.is_some() {
            return false;
        }
        match self.try_work() {
            Ok(worked) => worked,
            Err(e) => {
                let msg = format!("{e:#}");
                tracing::warn!(
                    "live twin of {}: {msg}; the bench run goes on without it",
                    self.id
                );
                self.failed = Some(msg);
                false
            }
        }
    }

    fn try_work(&mut self) -> Result<bool> {
        self.feed.advance(self.ended)?;
        if !self.ended {
            self.live_chunks = self.feed.chunks.len();
        }
        let w = self.sc.sim.world();
        let (now, dt) = (w.time, w.dt);
        let start = self.sc.vibration_start;
        if now + 0.5 * dt < start {
            // the rest of the pour: the beads settle while the first samples come in
            let to = (now + POUR_SLICE_S).min(start);
            let t0 = Instant::now();
            self.sc.sim.run_until(to).context("the DEM (pour)")?;
            tracing::debug!(
                "live twin of {}: poured to {:.4} s in {:.3} s",
                self.id,
                to - start,
                t0.elapsed().as_secs_f64()
            );
            return Ok(true);
        }
        let goal = self.goal_s();
        if self.next_row_s > goal + 1e-9 {
            return Ok(false);
        }
        let target = self.next_row_s;
        if self.sim_s() + 0.5 * dt < target {
            let from = self.sim_s();
            if let Some(table) = self.feed.table(start, from, target) {
                self.motion.set(table);
            }
            if self.drive_wall.is_none() {
                self.drive_wall = Some((Instant::now(), from));
                self.rtf_mark = (Instant::now(), from);
            }
            self.sc.sim.run_until(start + target).context("the DEM")?;
        }
        self.row(target)?;
        self.next_row_s += ROW_EVERY_S;
        if !self.ended {
            self.live_rows += 1;
        }
        Ok(true)
    }

    fn row(&mut self, t: f64) -> Result<()> {
        let discharged = self.sc.discharged();
        let n = self.sc.n_total.max(1) as f64;
        let h_pred = discharged as f64 / n * self.full_mm;
        let h_meas = self.curves.measured_at(t);
        self.curves.t.push(t);
        self.curves.predicted.push(h_pred);
        let now = Instant::now();
        let span = now.duration_since(self.rtf_mark.0).as_secs_f64();
        if span >= RTF_WINDOW_S || (self.rtf == 0.0 && span > 0.05) {
            self.rtf = (self.sim_s() - self.rtf_mark.1) / span;
            self.rtf_mark = (now, self.sim_s());
        }
        let behind = self.behind_s();
        self.behind_max = self.behind_max.max(behind);
        let x = self.feed.x_mm_at(t).unwrap_or(0.0);
        let opt = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.5}"));
        writeln!(
            self.csv,
            "{t:.4},{},{h_pred:.5},{},{x:.6},{discharged},{:.5},{behind:.4},{:.3}",
            opt(h_meas),
            opt(h_meas.map(|m| h_pred - m)),
            self.rtf,
            self.began.elapsed().as_secs_f64()
        )?;
        while self.motion_written < self.feed.nodes.len()
            && self.feed.nodes[self.motion_written].0 <= t
        {
            let (nt, nx, nv) = self.feed.nodes[self.motion_written];
            writeln!(self.motion_csv, "{nt:.5},{:.7},{:.5}", nx * 1e3, nv * 1e3)?;
            self.motion_written += MOTION_ROW_EVERY_NODES;
        }
        // a reader of the files as they grow (a plot, a tail) sees whole rows
        self.csv.flush()?;
        #[cfg(feature = "rerun")]
        if let Some(v) = self.viewer.as_mut() {
            let (rc_m, rc_p) = if self.curves.t.len() % 50 == 0 {
                self.curves.rc(self.full_mm)
            } else {
                (None, None)
            };
            v.row(&self.sc, t, h_meas, h_pred, rc_m, rc_p, self.rtf, behind);
        }
        Ok(())
    }

    pub fn status(&self) -> TwinStatus {
        let (rc_measured, rc_predicted) = self.curves.rc(self.full_mm);
        TwinStatus {
            id: self.id.clone(),
            sim_s: self.sim_s(),
            goal_s: self.goal_s(),
            rtf: self.rtf,
            behind_s: self.behind_s(),
            h_measured_mm: self.curves.measured.last().map(|r| r.1),
            h_measured_at_sim_mm: self.curves.measured_at(self.sim_s()),
            h_predicted_mm: self.curves.predicted.last().copied(),
            rc_measured,
            rc_predicted,
            failed: self.failed.is_some(),
        }
    }

    /// Closes the files and writes `twin_live.json`; `stopped` says why the twin ends
    /// before the record's end, if it does.
    pub fn close(mut self, stopped: Option<&str>, dropped: u64) -> Result<LiveSummary> {
        self.csv.flush()?;
        self.motion_csv.flush()?;
        let (rc_m, rc_p) = self.curves.rc(self.full_mm);
        let ending = match (&self.failed, stopped) {
            (Some(e), _) => format!("failed: {e}"),
            (None, Some(why)) => why.to_string(),
            (None, None) => "finished".to_string(),
        };
        let hold: Vec<&ChunkInfo> = {
            let mut c: Vec<&ChunkInfo> = self.feed.chunks.iter().collect();
            c.sort_by(|a, b| a.amplitude_mm.total_cmp(&b.amplitude_mm));
            let half = c.len() / 2;
            c.split_off(half)
        };
        let median = |f: fn(&ChunkInfo) -> f64| {
            let mut v: Vec<f64> = hold.iter().map(|c| f(c)).collect();
            v.sort_by(f64::total_cmp);
            v.get(v.len() / 2).copied()
        };
        let drive_rtf = self.drive_wall.map_or(0.0, |(w, s0)| {
            let wall = w.elapsed().as_secs_f64();
            if wall > 0.0 {
                (self.sim_s() - s0) / wall
            } else {
                0.0
            }
        });
        let mut files = vec![self.dir.join(CSV), self.dir.join(MOTION_CSV)];
        #[cfg(feature = "rerun")]
        if let Some(v) = self.viewer.take() {
            files.push(v.finish()?);
        }
        files.push(self.dir.join(SUMMARY));
        let summary = LiveSummary {
            id: self.id.clone(),
            model: self.model.clone(),
            seed: self.seed,
            ending,
            record_end_s: self
                .curves
                .measured
                .last()
                .map_or(self.bench_s, |r| r.0.max(self.bench_s)),
            simulated_to_s: self.curves.t.last().copied().unwrap_or(0.0),
            wall_s: self.began.elapsed().as_secs_f64(),
            rtf: drive_rtf,
            behind_at_bench_end_s: self.behind_at_end.unwrap_or_else(|| self.behind_s()),
            behind_max_s: self.behind_max,
            commanded_amplitude_mm: self.run.drive.amplitude_mm,
            commanded_frequency_hz: self.run.drive.frequency_hz,
            wall_amplitude_mm: median(|c| c.amplitude_mm),
            wall_read_amplitude_mm: median(|c| c.read_amplitude_mm),
            sensor_time_constant_s: self.feed.sensor().time_constant_s,
            sensor_gain: self.feed.sensor().gain,
            h_measured_final_mm: self.curves.measured.last().map(|r| r.1),
            h_predicted_final_mm: self.curves.predicted.last().copied(),
            rc_measured_per_s: rc_m,
            rc_predicted_per_s: rc_p,
            rc_relative_difference: match (rc_m, rc_p) {
                (Some(m), Some(p)) if m != 0.0 => Some((p - m) / m),
                _ => None,
            },
            discharged: self.sc.discharged(),
            bead_count: self.sc.n_total,
            gaps_bridged: self.feed.gaps.clone(),
            chunks_while_recording: self.live_chunks,
            rows_while_recording: self.live_rows,
            dropped_messages: dropped,
            chunks: self.feed.chunks.clone(),
            files,
        };
        let path = self.dir.join(SUMMARY);
        let text = serde_json::to_string_pretty(&summary).context("the live twin's summary")?;
        std::fs::write(&path, text).with_context(|| format!("cannot write {}", path.display()))?;
        Ok(summary)
    }
}
