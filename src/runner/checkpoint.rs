//! `checkpoint.bin` in a run's output folder: the engine's state, where the runner is,
//! and the effective config it was built from. Written to a temporary file and renamed,
//! so a crash while writing leaves the previous checkpoint intact.

use super::Progress;
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The layout of `checkpoint.bin`: 2 since contact histories are 4 slots, not 8; 3 since
/// an inserter has a radius spread (bincode reads fields by position, so a layout-2 file
/// cannot be read as one with the spread 0).
const FORMAT: &str = "vibrotwin-checkpoint/3";

#[derive(Debug, Serialize, Deserialize)]
pub(crate) struct RunCheckpoint {
    pub format: String,
    pub config_toml: String,
    pub engine: sim::checkpoint::State,
    pub progress: Progress,
}

pub(crate) fn save(
    dir: &Path,
    config_toml: &str,
    engine: sim::checkpoint::State,
    progress: Progress,
) -> Result<()> {
    let ck = RunCheckpoint {
        format: FORMAT.into(),
        config_toml: config_toml.into(),
        engine,
        progress,
    };
    let bytes = bincode::serialize(&ck).context("serialising the checkpoint")?;
    let tmp = dir.join("checkpoint.bin.tmp");
    std::fs::write(&tmp, bytes).with_context(|| format!("cannot write {}", tmp.display()))?;
    let path = dir.join("checkpoint.bin");
    std::fs::rename(&tmp, &path).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

pub(crate) fn load(dir: &Path) -> Result<RunCheckpoint> {
    let path = dir.join("checkpoint.bin");
    let bytes = std::fs::read(&path).with_context(|| {
        format!(
            "cannot read {} (was the run started with --checkpoint-every-s, or stopped?)",
            path.display()
        )
    })?;
    // the format first (it leads the file), so that a checkpoint of another layout
    // is named as such rather than taken for a damaged one
    let damaged = || format!("{}: not a vibrotwin checkpoint, or damaged", path.display());
    let format: String = bincode::deserialize(&bytes).with_context(damaged)?;
    if format != FORMAT {
        bail!(
            "{}: format '{format}', expected '{FORMAT}' (written by another version of \
             vibrotwin: run it with that version, or start the run again)",
            path.display(),
        );
    }
    let ck: RunCheckpoint = bincode::deserialize(&bytes).with_context(damaged)?;
    Ok(ck)
}
