//! Output files for viewers: legacy VTK particles and surfaces.
//!
//! [`Outputs`] is what a run writes for viewers beside its time series: VTK snapshots for
//! ParaView ([`snapshots`]) and, with the `rerun` feature, a rerun recording
//! (`rerun_rec`). `docs/OUTPUTS.md` describes the files.

pub mod snapshots;
pub mod vtk;

#[cfg(feature = "rerun")]
pub mod rerun_rec;

use crate::config::SimConfig;
use crate::measures::Row;
use crate::scenario::Scenario;
use anyhow::Result;
use snapshots::Snapshots;
use std::path::Path;

/// Seconds of simulated time between bead frames in a rerun recording when
/// `output.rrd_every_s` is not set.
pub const DEFAULT_RRD_EVERY_S: f64 = 0.01;

/// The viewer outputs of a run, written at its record steps.
pub struct Outputs {
    snapshots: Option<Snapshots>,
    #[cfg(feature = "rerun")]
    rrd: Option<rerun_rec::RrdRecorder>,
}

impl Outputs {
    /// VTK snapshots under `out/vtk` if `output.vtk_every_s` is set; a rerun recording to
    /// `rrd` if given, which needs the `rerun` feature.
    pub fn create(cfg: &SimConfig, out: &Path, rrd: Option<&Path>, sc: &Scenario) -> Result<Self> {
        // Refuse before anything is written, so a missing feature costs no run.
        #[cfg(not(feature = "rerun"))]
        if let Some(path) = rrd {
            anyhow::bail!(
                "cannot write {}: this vibrotwin was built without rerun support; \
                 rebuild with `cargo build --release --features rerun`",
                path.display()
            );
        }
        // The recording first: its interval is checked there, not by the config's
        // validation, and a refusal should leave no vtk/ folder behind.
        #[cfg(feature = "rerun")]
        let rrd = rrd
            .map(|path| {
                let every = cfg.output.rrd_every_s.unwrap_or(DEFAULT_RRD_EVERY_S);
                rerun_rec::RrdRecorder::create(path, every, sc)
            })
            .transpose()?;
        let snapshots = cfg
            .output
            .vtk_every_s
            .map(|every| Snapshots::create(&out.join("vtk"), every, sc))
            .transpose()?;
        Ok(Outputs {
            snapshots,
            #[cfg(feature = "rerun")]
            rrd,
        })
    }

    /// Called at every record step with the row just taken.
    pub fn record(&mut self, sc: &Scenario, row: &Row) -> Result<()> {
        if let Some(s) = &mut self.snapshots {
            s.maybe_write(sc)?;
        }
        #[cfg(feature = "rerun")]
        if let Some(r) = &mut self.rrd {
            r.record(sc, row)?;
        }
        // Only the rerun time series read the row; the VTK files take the scenario.
        #[cfg(not(feature = "rerun"))]
        let _ = row;
        Ok(())
    }

    /// Number of VTK snapshots written so far.
    pub fn snapshot_count(&self) -> usize {
        self.snapshots.as_ref().map_or(0, Snapshots::count)
    }

    /// Flushes what is buffered (the rerun recording) to its file.
    pub fn finish(self) -> Result<()> {
        #[cfg(feature = "rerun")]
        if let Some(r) = self.rrd {
            r.finish()?;
        }
        Ok(())
    }
}
