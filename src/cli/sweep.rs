//! `vibrotwin sweep`: a study's runs (a TOML spec, `crate::sweep::spec`) on every core
//! or on a Slurm cluster, through the result cache; one results table and the run folders
//! under `--out`. See docs/CLUSTER.md.

use crate::sweep::slurm::{self, SlurmOptions};
use crate::sweep::spec::Study;
use crate::sweep::table::{self, TableRow};
use crate::sweep::{self, cache::Cache, EngineVersion, PointResult, PointStatus, SweepOptions};
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// Run a study's points in parallel (or on Slurm), cached and resumable.
#[derive(Debug, clap::Args)]
pub struct SweepCmd {
    /// Study spec (TOML): a base config and its points (a grid, a list or a CSV).
    #[arg(required_unless_present = "slurm_task")]
    pub spec: Option<PathBuf>,
    /// Output folder: results.csv, results.md, sweep.json, points/<id>/ (run folders).
    #[arg(long, required_unless_present = "slurm_task")]
    pub out: Option<PathBuf>,
    /// Runs at once, each on one thread (default: the available cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Result cache (default: $VIBROTWIN_SWEEP_CACHE, else ~/.cache/vibrotwin/sweep).
    #[arg(long, value_name = "DIR")]
    pub cache: Option<PathBuf>,
    /// Override a config value on every point, e.g. --set time.vibration_s=1 (repeatable;
    /// after the spec's base.set, before each point's own).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Show the points, their keys and what is cached, run nothing; with --slurm, print
    /// the job script.
    #[arg(long)]
    pub dry_run: bool,
    /// Run nothing: write the table of what the cache has (other points "stopped").
    #[arg(long, conflicts_with = "dry_run")]
    pub collect: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Also checkpoint each run every this many simulated seconds (a stop always does).
    #[arg(long, value_name = "SECONDS")]
    pub checkpoint_every_s: Option<f64>,
    /// Submit the points as a Slurm job array (one task per point; the cache and --out
    /// on a folder every node sees), wait, and collect.
    #[arg(long)]
    pub slurm: bool,
    /// One more #SBATCH option for the job, e.g. --sbatch-arg=--partition=short
    /// (repeatable).
    #[arg(
        long = "sbatch-arg",
        value_name = "OPTION",
        requires = "slurm",
        allow_hyphen_values = true
    )]
    pub sbatch_arg: Vec<String>,
    /// At most this many array tasks at once.
    #[arg(long, value_name = "N", requires = "slurm")]
    pub max_running: Option<usize>,
    /// Submit and return; collect later with --collect (or the same command again).
    #[arg(long, requires = "slurm")]
    pub no_wait: bool,
    /// (internal) Run one Slurm array task of a submission's manifest.
    #[arg(long, hide = true, value_name = "MANIFEST", conflicts_with_all = ["spec", "out"])]
    pub slurm_task: Option<PathBuf>,
    /// (internal) The task's index (default: $SLURM_ARRAY_TASK_ID).
    #[arg(long, hide = true, requires = "slurm_task")]
    pub index: Option<usize>,
}

/// The default cache folder: $VIBROTWIN_SWEEP_CACHE, $XDG_CACHE_HOME/vibrotwin/sweep or
/// ~/.cache/vibrotwin/sweep.
pub fn default_cache() -> Result<PathBuf> {
    let env = |k: &str| {
        std::env::var_os(k)
            .filter(|v| !v.is_empty())
            .map(PathBuf::from)
    };
    if let Some(p) = env("VIBROTWIN_SWEEP_CACHE") {
        return Ok(p);
    }
    if let Some(p) = env("XDG_CACHE_HOME") {
        return Ok(p.join("vibrotwin").join("sweep"));
    }
    match env("HOME") {
        Some(h) => Ok(h.join(".cache").join("vibrotwin").join("sweep")),
        None => bail!("no cache folder: give --cache DIR (or set VIBROTWIN_SWEEP_CACHE)"),
    }
}

impl SweepCmd {
    pub fn run(self) -> Result<()> {
        if let Some(m) = &self.slurm_task {
            let index = match self.index {
                Some(i) => i,
                None => std::env::var("SLURM_ARRAY_TASK_ID")
                    .context("--slurm-task needs --index or SLURM_ARRAY_TASK_ID")?
                    .trim()
                    .parse()
                    .context("SLURM_ARRAY_TASK_ID is not a number")?,
            };
            return slurm::run_task(m, index, super::stop_flag()?);
        }
        let (Some(spec), Some(out)) = (&self.spec, &self.out) else {
            bail!("give a SPEC and --out DIR");
        };
        if let Some(v) = self.checkpoint_every_s {
            if !(v > 0.0 && v.is_finite()) {
                bail!("--checkpoint-every-s {v}: must be a positive number of seconds");
            }
        }
        if self.jobs == Some(0) {
            bail!("--jobs 0: at least one run at a time");
        }
        let study = Study::load(spec)?;
        let points = study.configs(&self.set)?;
        let cache_dir = match &self.cache {
            Some(c) => c.clone(),
            None => default_cache()?,
        };
        let opts = SweepOptions {
            jobs: self.jobs.unwrap_or_else(sweep::default_jobs),
            cache_dir: cache_dir.clone(),
            progress: !self.quiet,
            stop: Arc::new(AtomicBool::new(false)),
            checkpoint_every_s: self.checkpoint_every_s,
        };
        let engine = EngineVersion::current();
        if self.dry_run && !self.slurm {
            return dry_run(&study, points, &opts, &engine);
        }
        let slurm_opts = if self.slurm {
            let mut s = SlurmOptions::new(absolute(&out.join("slurm"))?, &study.name)?;
            s.sbatch_args = self.sbatch_arg.clone();
            s.max_running = self.max_running;
            s.wait = !self.no_wait;
            if let Some(p) = std::env::var_os("VIBROTWIN_SBATCH") {
                s.sbatch = p.into();
            }
            if let Some(p) = std::env::var_os("VIBROTWIN_SCANCEL") {
                s.scancel = p.into();
            }
            Some(s)
        } else {
            None
        };
        if let (Some(s), true) = (&slurm_opts, self.dry_run) {
            let plan = slurm::plan(points, &opts, &engine, true)?;
            if plan.to_run.is_empty() {
                println!(
                    "# all {} points are in the cache: nothing to submit",
                    plan.known.len()
                );
                return Ok(());
            }
            let dir = slurm::new_submission_dir(s);
            print!("{}", slurm::script(&plan.manifest, &dir, s));
            eprintln!(
                "dry run: {} of {} points would be submitted; the manifest would be {}",
                plan.to_run.len(),
                plan.known.len(),
                dir.join("manifest.json").display()
            );
            return Ok(());
        }
        std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
        let cache = Cache::open(&cache_dir, &engine)
            .with_context(|| format!("sweep cache {}", cache_dir.display()))?;
        if !cache.other_engines.is_empty() {
            eprintln!(
                "note: cache {} also holds results of other engine versions ({}); they are kept \
                 apart and not used (this engine: {})",
                cache_dir.display(),
                cache.other_engines.join(", "),
                engine.id()
            );
        }
        let n = points.len();
        let results = if self.collect {
            collect_only(points, &cache, &engine)?
        } else if let Some(s) = &slurm_opts {
            let opts = SweepOptions {
                stop: super::stop_flag()?,
                ..opts
            };
            let plan = slurm::plan(points, &opts, &engine, false)?;
            eprintln!(
                "{}: {n} points, {} cached, {} to submit",
                study.name,
                plan.known
                    .iter()
                    .flatten()
                    .filter(|r| r.status.is_done())
                    .count(),
                plan.to_run.len()
            );
            if plan.to_run.is_empty() {
                slurm::collect(&plan, Path::new(""), &cache, None)
            } else {
                let sub = slurm::submit(&plan, s)?;
                eprintln!(
                    "submitted Slurm job {} ({}; logs in {})",
                    sub.job_id,
                    sub.dir.join("sweep.sbatch").display(),
                    sub.dir.join("logs").display()
                );
                if !s.wait {
                    eprintln!(
                        "not waiting: when it is done, `vibrotwin sweep {} --out {} --cache {} \
                         --collect` writes the table",
                        spec.display(),
                        out.display(),
                        cache_dir.display()
                    );
                    return Ok(());
                }
                slurm::wait_and_collect(&plan, sub, &opts, s)?
            }
        } else {
            let opts = SweepOptions {
                stop: super::stop_flag()?,
                ..opts
            };
            eprintln!(
                "{}: {n} points, {} at a time, cache {}",
                study.name,
                opts.jobs,
                cache_dir.display()
            );
            sweep::run_points(points, &opts)?
        };
        write_out(&study, out, &results, &engine, &cache_dir)?;
        report(&results, out)
    }
}

fn absolute(p: &Path) -> Result<PathBuf> {
    if p.is_absolute() {
        Ok(p.to_path_buf())
    } else {
        Ok(std::env::current_dir()
            .context("the current folder")?
            .join(p))
    }
}

fn collect_only(
    points: Vec<sweep::Point>,
    cache: &Cache,
    engine: &EngineVersion,
) -> Result<Vec<PointResult>> {
    let mut out = Vec::new();
    for p in points {
        let config = sweep::run_config(p.config);
        let key =
            sweep::key::key_for(&config, engine).with_context(|| format!("point {}", p.id))?;
        out.push(match cache.lookup(&key) {
            Some((dir, rec)) => PointResult {
                id: p.id,
                key,
                dir,
                status: PointStatus::Cached,
                wall_s: Some(rec.wall_s),
            },
            None => PointResult {
                id: p.id,
                dir: cache.engine_dir().join("points").join(&key),
                key,
                status: PointStatus::Stopped,
                wall_s: None,
            },
        });
    }
    Ok(out)
}

fn dry_run(
    study: &Study,
    points: Vec<sweep::Point>,
    opts: &SweepOptions,
    engine: &EngineVersion,
) -> Result<()> {
    let cache = Cache::peek(&opts.cache_dir, engine)
        .with_context(|| format!("sweep cache {}", opts.cache_dir.display()))?;
    println!("| id | key | in the cache | last wall time (s) |");
    println!("|---|---|---|---:|");
    let mut cached = 0;
    for p in &points {
        let c = sweep::run_config(p.config.clone());
        let key = sweep::key::key_for(&c, engine).with_context(|| format!("point {}", p.id))?;
        let content = sweep::key::content_key(&c).with_context(|| format!("point {}", p.id))?;
        let hit = cache.as_ref().is_some_and(|k| k.lookup(&key).is_some());
        cached += usize::from(hit);
        let t = cache
            .as_ref()
            .and_then(|k| k.timing(&content))
            .map_or("-".into(), |t| format!("{t:.1}"));
        println!(
            "| {} | {key} | {} | {t} |",
            p.id,
            if hit { "yes" } else { "no" }
        );
    }
    eprintln!(
        "dry run of {}: {} points, {cached} in the cache, {} to run on {} jobs; engine {}",
        study.name,
        points.len(),
        points.len() - cached,
        opts.jobs,
        engine.id()
    );
    Ok(())
}

/// Copies each finished point's folder to OUT/points/<id>, writes the tables and
/// sweep.json.
fn write_out(
    study: &Study,
    out: &Path,
    results: &[PointResult],
    engine: &EngineVersion,
    cache_dir: &Path,
) -> Result<()> {
    let points_dir = out.join("points");
    std::fs::create_dir_all(&points_dir)
        .with_context(|| format!("cannot create {}", points_dir.display()))?;
    for r in results.iter().filter(|r| r.status.is_done()) {
        let dest = points_dir.join(&r.id);
        if dest.exists() {
            std::fs::remove_dir_all(&dest)
                .with_context(|| format!("cannot replace {}", dest.display()))?;
        }
        std::fs::create_dir_all(&dest)
            .with_context(|| format!("cannot create {}", dest.display()))?;
        for e in std::fs::read_dir(&r.dir).with_context(|| format!("{}", r.dir.display()))? {
            let e = e?;
            if e.file_type()?.is_file() {
                std::fs::copy(e.path(), dest.join(e.file_name())).with_context(|| {
                    format!("copying {} to {}", e.path().display(), dest.display())
                })?;
            }
        }
    }
    let rows: Vec<TableRow> = results
        .iter()
        .zip(&study.points)
        .map(|(r, p)| TableRow {
            inputs: p.inputs.clone(),
            result: r.clone(),
        })
        .collect();
    table::write(
        out,
        &match &study.description {
            Some(d) => format!("Sweep {}\n\n{d}", study.name),
            None => format!("Sweep {}", study.name),
        },
        &study.input_columns,
        &study.table_columns,
        &rows,
        study.reference.as_ref(),
    )?;
    if let Some(b) = &study.bands {
        sweep::bands::write(out, &study.name, b, &rows).context("the seed bands")?;
    }
    let record = serde_json::json!({
        "name": study.name,
        "spec": study.spec_path,
        "engine": engine,
        "cache": cache_dir,
        "points": results.iter().map(|r| serde_json::json!({
            "id": r.id,
            "key": r.key,
            "status": r.status.word(),
            "error": match &r.status { PointStatus::Failed(e) => Some(e.clone()), _ => None },
            "wall_s": r.wall_s,
            "cache_dir": r.dir,
        })).collect::<Vec<_>>(),
    });
    sweep::cache::write_atomic(
        &out.join("sweep.json"),
        serde_json::to_string_pretty(&record)?.as_bytes(),
    )?;
    Ok(())
}

fn report(results: &[PointResult], out: &Path) -> Result<()> {
    let count = |w: &str| results.iter().filter(|r| r.status.word() == w).count();
    let (ran, cached, failed, stopped) = (
        count("ran"),
        count("cached"),
        count("failed"),
        count("stopped"),
    );
    println!(
        "{} points: {ran} ran, {cached} cached, {failed} failed, {stopped} not finished | wrote {}",
        results.len(),
        out.join("results.md").display()
    );
    for r in results {
        if let PointStatus::Failed(e) = &r.status {
            eprintln!("failed: {e}");
        }
    }
    if failed > 0 {
        bail!(
            "{failed} of {} points failed (see above; the others are kept)",
            results.len()
        );
    }
    if stopped > 0 {
        bail!(
            "{stopped} of {} points not finished; every finished point is in the cache, and the \
             same command resumes the others",
            results.len()
        );
    }
    Ok(())
}
