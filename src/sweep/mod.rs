//! Many runs at once: a study's DEM runs (points) in parallel, one single-threaded run
//! per core, each result kept in a cache under a key of everything that determines it,
//! so that a repeated point is never rerun, a stopped sweep resumes where it was, and
//! results of two engine versions never mix. The same points go to a Slurm cluster as a
//! job array ([`slurm`]). `vibrotwin sweep` (`src/cli/sweep.rs`) is the command; the twin
//! and the diagnosis submit their runs through [`run_points`].
//!
//! # The API
//!
//! ```text
//! pub struct Point { pub id: String, pub config: SimConfig }
//! pub struct SweepOptions { pub jobs, pub cache_dir, pub progress, pub stop, pub checkpoint_every_s }
//! pub enum PointStatus { Ran, Cached, Failed(String), Stopped }
//! pub struct PointResult { pub id, pub key, pub dir, pub status, pub wall_s }
//! pub fn run_points(points: Vec<Point>, opts: &SweepOptions) -> anyhow::Result<Vec<PointResult>>
//! pub fn cache_key(config: &SimConfig) -> anyhow::Result<String>
//! pub fn run_config(config: SimConfig) -> SimConfig   // what a point runs with
//! pub fn slurm::run_points_slurm(points: Vec<Point>, opts: &SweepOptions, slurm: &SlurmOptions)
//!     -> anyhow::Result<Vec<PointResult>>
//! pub fn spec::Study::load(path) -> Result<Study>; Study::configs(&self, extra_sets) -> Result<Vec<Point>>
//! ```
//!
//! - `Point::config` is the effective config, `run.seed` included. `run.threads` is set
//!   to 1 for the run (results are bitwise the same on any count; throughput comes from
//!   running points side by side). The `[output]` table is ignored: a sweep writes no
//!   VTK or rerun frames.
//! - Results come back in the order of the input. A point whose config is refused, whose
//!   input file cannot be read, or whose run fails is `Failed` with the error chain
//!   (the point named) and does not stop the others; `Err` is only for a cache that
//!   cannot be used or duplicate ids. Points with equal keys run once.
//! - `stop` (Ctrl-C) stops the running points at their next record step, with a
//!   checkpoint, and starts no new one: those points are `Stopped`, every finished point
//!   is in the cache, and the next call resumes the stopped ones from their checkpoints
//!   (bitwise as if never stopped).
//! - `PointResult::dir` is the run's folder in the cache: `config.toml`,
//!   `timeseries.csv`, `summary.json`, `conveyance.csv` (as `vibrotwin sim` writes them,
//!   docs/OUTPUTS.md) and `point.json` (key, engine, canonical config, wall time). It is
//!   shared by every later sweep with the same key: read it, never write to it.
//! - Points start longest first by the wall times the cache keeps from earlier runs of
//!   the same config (any engine version); points never timed start first, largest first
//!   by beads × steps.
//!
//! # The key
//!
//! See [`key`]: SHA-256 of the cache layout, the engine's crate version and source
//! fingerprint ([`fingerprint::ENGINE_SOURCES`], hashed by `build.rs`), and the canonical
//! effective config without `run.threads`, `run.name` and `[output]`, with each input file
//! ([`crate::config::input_files`], today `trough.mesh_stl`) replaced by the hash of its
//! content. A config field that names an input file is added there, in one line.
//!
//! # The cache layout
//!
//! ```text
//! CACHE/CACHE.toml                        layout = 1 (another layout is refused)
//! CACHE/timings/<content key>.json        last wall time of a config, any engine
//! CACHE/<version>-<fingerprint16>/        one folder per engine, never read by another
//!     ENGINE.toml                         crate version, full fingerprint, sources
//!     points/<key>/                       finished runs (entered by one rename)
//!     partial/<key>.<host>.<pid>.<n>/     runs under way, or stopped with a checkpoint
//! ```
//!
//! A folder enters `points/` only complete: a run is made in `partial/` and renamed. Folders
//! of other engines are kept apart and reported ([`cache::Cache::other_engines`]); delete
//! them when no longer wanted.
//!
//! # Studies and their bases
//!
//! A study (a TOML spec, [`spec`]) names a base and its points (a grid, a list, or a CSV,
//! with seeds as one more axis); [`spec::Study::configs`] turns it into [`Point`]s. The base
//! is [`spec::Base`], today one kind (`Base::Config`, a config file). **Extension point:**
//! a base made from a run record and a model file (the twin's) is one more variant of
//! `spec::Base` and its arm in `Base::toml_text` (the base config as TOML text, to which
//! each point's `--set` overrides are applied), plus its fields in the spec's `[base]`
//! table (`spec::BaseFile`); nothing else changes.

pub mod bands;
pub mod cache;
pub mod fingerprint;
pub mod key;
mod local;
pub mod slurm;
pub mod spec;
pub mod table;

pub use key::{cache_key, EngineVersion};

use crate::config::SimConfig;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// One run of a study: its id (a folder name: letters, digits, `._=+-`) and its effective
/// config, `run.seed` included.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    pub id: String,
    pub config: SimConfig,
}

/// How to run points.
#[derive(Debug, Clone)]
pub struct SweepOptions {
    /// Runs at once (each single-threaded); default: the available cores.
    pub jobs: usize,
    pub cache_dir: PathBuf,
    /// A progress bar over points with ETA, on stderr.
    pub progress: bool,
    /// Set from outside (Ctrl-C) to stop; finished points are kept.
    pub stop: Arc<AtomicBool>,
    /// Also write a checkpoint every this many simulated seconds (a stop always writes
    /// one), so that a point killed outright (a node lost) loses at most this much.
    pub checkpoint_every_s: Option<f64>,
}

impl SweepOptions {
    /// Defaults: one run per available core, no progress bar, a fresh stop flag.
    pub fn new(cache_dir: impl Into<PathBuf>) -> Self {
        SweepOptions {
            jobs: default_jobs(),
            cache_dir: cache_dir.into(),
            progress: false,
            stop: Arc::new(AtomicBool::new(false)),
            checkpoint_every_s: None,
        }
    }
}

/// The available cores (1 when unknown).
pub fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// What became of a point.
#[derive(Debug, Clone, PartialEq)]
pub enum PointStatus {
    /// Ran now (its result is now in the cache).
    Ran,
    /// Found in the cache; not rerun.
    Cached,
    /// Refused or failed; the error chain, the point named.
    Failed(String),
    /// Not finished: stopped (Ctrl-C), or on Slurm not done when collected. The next
    /// sweep resumes it.
    Stopped,
}

impl PointStatus {
    /// A finished result is in [`PointResult::dir`].
    pub fn is_done(&self) -> bool {
        matches!(self, PointStatus::Ran | PointStatus::Cached)
    }

    /// A one-word name, for tables.
    pub fn word(&self) -> &'static str {
        match self {
            PointStatus::Ran => "ran",
            PointStatus::Cached => "cached",
            PointStatus::Failed(_) => "failed",
            PointStatus::Stopped => "stopped",
        }
    }
}

/// A point's outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct PointResult {
    pub id: String,
    /// The cache key (empty when none could be made: the config was refused).
    pub key: String,
    /// The run folder in the cache (exists when the status is done).
    pub dir: PathBuf,
    pub status: PointStatus,
    /// The run's wall time (from its summary; for a cached point, of the run that made it).
    pub wall_s: Option<f64>,
}

impl PointResult {
    /// The run's `summary.json`.
    pub fn summary(&self) -> anyhow::Result<serde_json::Value> {
        use anyhow::Context;
        let p = self.dir.join("summary.json");
        let text = std::fs::read_to_string(&p)
            .with_context(|| format!("point {}: cannot read {}", self.id, p.display()))?;
        serde_json::from_str(&text).with_context(|| format!("point {}: {}", self.id, p.display()))
    }
}

/// Runs the points (see the module doc): in parallel up to `opts.jobs`, each on one
/// thread, cached results taken from `opts.cache_dir`, results in input order.
pub fn run_points(points: Vec<Point>, opts: &SweepOptions) -> anyhow::Result<Vec<PointResult>> {
    local::run_points_with(points, opts, &EngineVersion::current())
}

/// The config a point runs with: one thread, no `[output]` (VTK, rerun frames), the rest
/// as given. Neither change alters a result, and neither enters the key.
pub fn run_config(mut config: SimConfig) -> SimConfig {
    config.run.threads = 1;
    config.output = Default::default();
    config
}

/// Checks that ids are usable folder names and unique.
pub fn check_ids<'a>(ids: impl IntoIterator<Item = &'a str>) -> anyhow::Result<()> {
    let mut seen = std::collections::BTreeSet::new();
    for id in ids {
        check_id(id)?;
        if !seen.insert(id) {
            anyhow::bail!("point id '{id}' is given twice: ids must be unique");
        }
    }
    Ok(())
}

/// Checks one id (a folder name: letters, digits and `._=+-`, not starting with a dot).
pub fn check_id(id: &str) -> anyhow::Result<()> {
    let ok = !id.is_empty()
        && !id.starts_with('.')
        && id.len() <= 200
        && id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "._=+-".contains(c));
    if !ok {
        anyhow::bail!(
            "point id '{id}': an id is a folder name of letters, digits and . _ = + - \
             (not starting with a dot, at most 200 characters)"
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests;
