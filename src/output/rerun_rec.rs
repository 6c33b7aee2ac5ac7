//! A rerun recording (`.rrd`) of a run, saved headless to a file for the rerun viewer.
//!
//! Entity layout (paths are stable, so viewer blueprints keep working across runs):
//! - `trough`: the view's frame, x along the trough (uphill), z up from the tooth valleys;
//! - `trough/surface`: the trough as a [`rerun::Mesh3D`], logged once, moved by a
//!   [`rerun::Transform3D`] per frame with the drive's displacement (one translation per
//!   frame instead of the whole mesh);
//! - `trough/beads`: the beads as [`rerun::Points3D`] with their radii, one frame every
//!   `every` seconds of simulated time;
//! - `plots/discharged`, `plots/heap_height_mm`, `plots/mean_vx_mm_s`,
//!   `plots/set_fx_n`, `plots/trough_x_mm`: time series, one point per record step.
//!
//! Everything is on the `sim_time` timeline, in seconds from the start of the drive
//! (negative while the trough fills), the `t_s` of `timeseries.csv`. Lengths in metres,
//! as the VTK files.

use super::vtk::{self, TroughSurface};
use crate::measures::Row;
use crate::scenario::Scenario;
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

/// The timeline everything is logged on.
const TIMELINE: &str = "sim_time";

/// Reads one time series' value from a row.
type Column = fn(&Row) -> f64;

/// The time series logged at every record step: entity path and the row's value.
const SERIES: [(&str, Column); 5] = [
    ("plots/discharged", |r| r.discharged as f64),
    ("plots/heap_height_mm", |r| r.heap_height_mm),
    ("plots/mean_vx_mm_s", |r| r.mean_vx_mm_s),
    ("plots/set_fx_n", |r| r.set_fx_n),
    ("plots/trough_x_mm", |r| r.trough_x_mm),
];

/// The trough's frame and its surface (`trough`, `trough/surface`), logged once.
pub(crate) fn log_trough(rec: &rerun::RecordingStream, sc: &Scenario) -> Result<()> {
    rec.log_static("trough", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
    let triangles = vtk::trough_triangles(&TroughSurface {
        trough: sc.trough,
        x_offset: 0.0,
    })
    .context("trough surface for the rerun recording")?;
    // f32 is what rerun stores; at the trough's sizes (cm) it resolves 1e-9 m.
    let vertices: Vec<[f32; 3]> = triangles
        .iter()
        .flatten()
        .map(|p| [p[0] as f32, p[1] as f32, p[2] as f32])
        .collect();
    let indices: Vec<[u32; 3]> = (0..triangles.len() as u32)
        .map(|i| [3 * i, 3 * i + 1, 3 * i + 2])
        .collect();
    rec.log_static(
        "trough/surface",
        &rerun::Mesh3D::new(vertices)
            .with_triangle_indices(indices)
            // Translucent grey, so the beads inside stay visible.
            .with_albedo_factor(rerun::Rgba32::from_unmultiplied_rgba(160, 160, 170, 90)),
    )?;
    Ok(())
}

/// One frame at the current time: the beads (`trough/beads`) and the trough moved by the
/// drive's displacement.
pub(crate) fn log_frame(rec: &rerun::RecordingStream, sc: &Scenario) -> Result<()> {
    let w = sc.sim.world();
    let p = &w.particles;
    let pos = p.pos.iter().map(|v| [v.x as f32, v.y as f32, v.z as f32]);
    let radii = p.radius.iter().map(|&r| r as f32);
    rec.log("trough/beads", &rerun::Points3D::new(pos).with_radii(radii))?;
    let body = &w.bodies[w.sinks[sc.discharge_sink].body];
    let d = body.disp;
    rec.log(
        "trough/surface",
        &rerun::Transform3D::from_translation([d.x as f32, d.y as f32, d.z as f32]),
    )?;
    Ok(())
}

/// A recording being saved to a file.
pub struct RrdRecorder {
    rec: rerun::RecordingStream,
    path: PathBuf,
    every: f64,
    /// Index of the next bead frame, due at world time `next * every`.
    next: u64,
}

impl RrdRecorder {
    /// Starts a recording saved to `path`, with bead frames every `every` seconds.
    pub fn create(path: &Path, every: f64, sc: &Scenario) -> Result<Self> {
        if !(every.is_finite() && every > 0.0) {
            bail!("output.rrd_every_s (--rrd-every-s) must be finite and > 0, got {every}");
        }
        let ctx = || format!("cannot start the rerun recording {}", path.display());
        // `--rrd out/x.rrd` may name a folder the run has not made yet.
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot create {}", dir.display()))?;
        }
        let rec = rerun::RecordingStreamBuilder::new("vibrotwin")
            .save(path)
            .with_context(ctx)?;
        log_trough(&rec, sc).with_context(ctx)?;
        for (path, _) in SERIES {
            let name = path.trim_start_matches("plots/");
            rec.log_static(path, &rerun::SeriesLines::new().with_names([name]))
                .with_context(ctx)?;
        }
        Ok(RrdRecorder {
            rec,
            path: path.to_path_buf(),
            every,
            next: 0,
        })
    }

    /// Logs the row's time series and, when due, a frame of the beads and the trough.
    pub fn record(&mut self, sc: &Scenario, row: &Row) -> Result<()> {
        let ctx = || format!("cannot write the rerun recording {}", self.path.display());
        let nanos = (row.t_s * 1e9).round() as i64;
        self.rec
            .set_time(TIMELINE, rerun::TimeCell::from_duration_nanos(nanos));
        for (path, value) in SERIES {
            self.rec
                .log(path, &rerun::Scalars::single(value(row)))
                .with_context(ctx)?;
        }
        let w = sc.sim.world();
        let now = w.time + 0.5 * w.dt;
        if now < self.next as f64 * self.every {
            return Ok(());
        }
        self.next = (now / self.every).floor() as u64 + 1;
        log_frame(&self.rec, sc).with_context(ctx)?;
        Ok(())
    }

    /// Flushes everything logged to the file.
    pub fn finish(self) -> Result<()> {
        self.rec
            .flush_blocking()
            .with_context(|| format!("cannot flush the rerun recording {}", self.path.display()))
    }
}
