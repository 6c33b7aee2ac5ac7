//! The live twin in rerun (`rerun` feature only): a recording per setpoint saved to
//! `twin_live.rrd` in the run's folder, and streamed to the viewer with `--viewer`, on
//! the `record_time` timeline (s from drive-on, as the bench's own recording):
//! - `twin/heap/measured_mm`, `twin/heap/predicted_mm`, `twin/heap/difference_mm`;
//! - `twin/rc/measured_per_s`, `twin/rc/predicted_per_s` (as they settle);
//! - `twin/speed/rtf`, `twin/speed/behind_s`;
//! - `trough`, `trough/surface`, `trough/beads`: the DEM's trough and beads in 3D
//!   (the entity layout of `vibrotwin sim --rrd`), a frame every `FRAME_EVERY_S`.
//!
//! The layout (a 3D view beside three plots) is a blueprint sent from here.

use crate::output::rerun_rec;
use crate::scenario::Scenario;
use anyhow::{Context, Result};
use rerun::blueprint::{
    Blueprint, BlueprintActivation, Horizontal, Spatial3DView, TimeSeriesView, Vertical,
};
use std::path::{Path, PathBuf};

pub const RRD: &str = "twin_live.rrd";
const TIMELINE: &str = "record_time";
/// Record time between two 3D frames (s).
const FRAME_EVERY_S: f64 = 0.01;

pub struct TwinViewer {
    rec: rerun::RecordingStream,
    path: PathBuf,
    next_frame_s: f64,
    failed: bool,
}

fn blueprint() -> Blueprint {
    Blueprint::new(Horizontal::new([
        Spatial3DView::new("trough and beads (DEM)")
            .with_origin("/trough")
            .into(),
        Vertical::new([
            TimeSeriesView::new("heap height: measured, predicted, difference (mm)")
                .with_origin("/twin/heap")
                .into(),
            TimeSeriesView::new("R_c measured and predicted (1/s)")
                .with_origin("/twin/rc")
                .into(),
            TimeSeriesView::new("twin: real-time factor, behind the bench (s)")
                .with_origin("/twin/speed")
                .into(),
        ])
        .into(),
    ]))
}

impl TwinViewer {
    /// Starts the recording of setpoint `id` saved to `path` (and streamed to the
    /// viewer the bench's `--viewer` started, when `stream`).
    pub fn create(path: &Path, stream: bool, sc: &Scenario, id: &str) -> Result<Self> {
        let ctx = || format!("cannot start the rerun recording {}", path.display());
        let mut sinks: Vec<Box<dyn rerun::sink::LogSink>> = vec![Box::new(
            rerun::sink::FileSink::new(path).with_context(ctx)?,
        )];
        if stream {
            sinks.push(Box::new(rerun::sink::GrpcSink::default()));
        }
        let rec = rerun::RecordingStreamBuilder::new("vibrotwin-live-twin")
            .recording_name(format!("twin {id}"))
            .set_sinks(sinks)
            .with_context(ctx)?;
        blueprint()
            .send(&rec, BlueprintActivation::default())
            .with_context(ctx)?;
        rerun_rec::log_trough(&rec, sc).with_context(ctx)?;
        for (entity, name) in [
            ("twin/heap/measured_mm", "measured"),
            ("twin/heap/predicted_mm", "predicted"),
            ("twin/heap/difference_mm", "predicted - measured"),
            ("twin/rc/measured_per_s", "measured"),
            ("twin/rc/predicted_per_s", "predicted"),
            ("twin/speed/rtf", "real-time factor"),
            ("twin/speed/behind_s", "behind (s)"),
        ] {
            rec.log_static(entity, &rerun::SeriesLines::new().with_names([name]))
                .with_context(ctx)?;
        }
        Ok(Self {
            rec,
            path: path.to_path_buf(),
            next_frame_s: 0.0,
            failed: false,
        })
    }

    fn log(&mut self, entity: &str, v: f64) {
        if let Err(e) = self.rec.log(entity, &rerun::Scalars::single(v)) {
            if !std::mem::replace(&mut self.failed, true) {
                tracing::warn!("live twin's rerun recording: {e}; the twin goes on without it");
            }
        }
    }

    /// One row of the twin at record time `t`.
    #[allow(clippy::too_many_arguments)]
    pub fn row(
        &mut self,
        sc: &Scenario,
        t: f64,
        h_measured: Option<f64>,
        h_predicted: f64,
        rc_measured: Option<f64>,
        rc_predicted: Option<f64>,
        rtf: f64,
        behind_s: f64,
    ) {
        self.rec.set_time(
            TIMELINE,
            rerun::TimeCell::from_duration_nanos((t * 1e9).round() as i64),
        );
        self.log("twin/heap/predicted_mm", h_predicted);
        if let Some(m) = h_measured {
            self.log("twin/heap/measured_mm", m);
            self.log("twin/heap/difference_mm", h_predicted - m);
        }
        if let Some(r) = rc_measured {
            self.log("twin/rc/measured_per_s", r);
        }
        if let Some(r) = rc_predicted {
            self.log("twin/rc/predicted_per_s", r);
        }
        self.log("twin/speed/rtf", rtf);
        self.log("twin/speed/behind_s", behind_s);
        if t + 1e-9 >= self.next_frame_s {
            self.next_frame_s = t + FRAME_EVERY_S;
            if let Err(e) = rerun_rec::log_frame(&self.rec, sc) {
                if !std::mem::replace(&mut self.failed, true) {
                    tracing::warn!("live twin's rerun recording: {e:#}");
                }
            }
        }
    }

    /// Flushes the recording; returns its file.
    pub fn finish(self) -> Result<PathBuf> {
        self.rec
            .flush_blocking()
            .with_context(|| format!("cannot flush the rerun recording {}", self.path.display()))?;
        Ok(self.path)
    }
}
