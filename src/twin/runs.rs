//! The twin's DEM runs go through the sweep runner (`crate::sweep`): one run per core,
//! each on one thread, every finished run kept in the cache under the key of its
//! effective config, wall-motion file and engine, so a second replay (or a diagnosis of
//! the same records) reruns nothing. This module turns the runner's results into the
//! rows the twin compares, and its failures into errors that name the run.

use crate::config::SimConfig;
use crate::measures::Row;
use crate::sweep::{self, Point, PointStatus, SweepOptions};
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// Where and how the DEM runs are made.
#[derive(Debug, Clone)]
pub struct DemOptions {
    pub jobs: usize,
    pub cache_dir: PathBuf,
    pub progress: bool,
    pub stop: Arc<AtomicBool>,
}

/// Runs each (id, config) through the cache; returns each run's rows and its folder, in
/// the order given. Any run that failed or was stopped fails the call, naming every
/// such run (the finished ones stay cached).
pub fn run_all(
    points: Vec<(String, SimConfig)>,
    opts: &DemOptions,
) -> Result<Vec<(Vec<Row>, PathBuf)>> {
    let sweep_opts = SweepOptions {
        jobs: opts.jobs.max(1),
        cache_dir: opts.cache_dir.clone(),
        progress: opts.progress,
        stop: Arc::clone(&opts.stop),
        checkpoint_every_s: None,
    };
    let points: Vec<Point> = points
        .into_iter()
        .map(|(id, config)| Point { id, config })
        .collect();
    let results = sweep::run_points(points, &sweep_opts)
        .with_context(|| format!("the DEM runs (cache {})", opts.cache_dir.display()))?;
    let mut bad = Vec::new();
    for r in &results {
        match &r.status {
            PointStatus::Ran | PointStatus::Cached => {}
            PointStatus::Failed(e) => bad.push(format!("{}: {e}", r.id)),
            PointStatus::Stopped => bad.push(format!("{}: stopped", r.id)),
        }
    }
    if !bad.is_empty() {
        bail!("{} DEM run(s) not made: {}", bad.len(), bad.join("; "));
    }
    results
        .into_iter()
        .map(|r| Ok((read_rows(&r.dir)?, r.dir)))
        .collect()
}

/// The rows of a finished run's `timeseries.csv`.
pub fn read_rows(dir: &Path) -> Result<Vec<Row>> {
    let path = dir.join("timeseries.csv");
    let mut rdr =
        csv::Reader::from_path(&path).with_context(|| format!("cannot read {}", path.display()))?;
    rdr.deserialize()
        .map(|r| r.with_context(|| format!("{}: a row", path.display())))
        .collect()
}
