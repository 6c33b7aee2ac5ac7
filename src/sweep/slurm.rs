//! Points on a Slurm cluster: one job-array task per point to run, each a
//! `vibrotwin sweep --slurm-task MANIFEST --index N` that runs its point through the same
//! cache (on a folder every node sees), then the results collected from that cache.
//!
//! A submission is a folder `WORK/<unix time>-<pid>/`: `manifest.json` (the engine, the
//! cache folder, and each point to run with its key and effective config), `sweep.sbatch`
//! (the array job), `logs/` (one file per task) and `status/<N>.json` (each task's
//! outcome, its error when it failed). Points found in the cache are not submitted. The
//! manifest holds the configs, so a task does not depend on the spec or its files being
//! unchanged; a task whose engine or input files differ from the submission's (another
//! binary on the node, an edited mesh) computes another key and fails, saying so.

use super::cache::{write_atomic, Cache};
use super::key::{key_for, EngineVersion, LAYOUT};
use super::{check_ids, Point, PointResult, PointStatus, SweepOptions};
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::Ordering;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

/// How to submit.
#[derive(Debug, Clone)]
pub struct SlurmOptions {
    /// Where submissions go (on a folder every node sees).
    pub work_dir: PathBuf,
    /// More `#SBATCH` options, e.g. `--partition=short`, `--time=02:00:00`.
    pub sbatch_args: Vec<String>,
    /// At most this many tasks at once (`--array=...%N`).
    pub max_running: Option<usize>,
    /// The vibrotwin binary the tasks run (every node must see it).
    pub exe: PathBuf,
    /// The tasks' working folder (relative paths in configs are taken from it).
    pub chdir: PathBuf,
    pub job_name: String,
    /// The `sbatch` and `scancel` commands.
    pub sbatch: PathBuf,
    pub scancel: PathBuf,
    /// Wait for the job and collect its results (else return after submitting).
    pub wait: bool,
    /// Seconds between looks at the cache while waiting.
    pub poll_s: f64,
}

impl SlurmOptions {
    /// Defaults: this binary, the current folder, `sbatch`/`scancel` from PATH, waiting.
    pub fn new(work_dir: impl Into<PathBuf>, job_name: &str) -> Result<Self> {
        Ok(SlurmOptions {
            work_dir: work_dir.into(),
            sbatch_args: Vec::new(),
            max_running: None,
            exe: std::env::current_exe().context("finding this binary's path")?,
            chdir: std::env::current_dir().context("the current folder")?,
            job_name: job_name.to_string(),
            sbatch: "sbatch".into(),
            scancel: "scancel".into(),
            wait: true,
            poll_s: 2.0,
        })
    }
}

/// What the tasks read.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Manifest {
    pub layout: u32,
    pub engine: EngineVersion,
    pub cache_dir: PathBuf,
    pub checkpoint_every_s: Option<f64>,
    pub points: Vec<ManifestPoint>,
}

/// One task's point.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ManifestPoint {
    pub id: String,
    pub key: String,
    /// The effective config (TOML), as the point's run folder will hold it.
    pub config_toml: String,
}

/// A task's outcome (`status/<N>.json`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TaskStatus {
    pub id: String,
    pub key: String,
    pub status: String,
    pub error: Option<String>,
}

/// The points split into known results (cached, refused) and those to submit.
#[derive(Debug, Clone)]
pub struct Plan {
    /// One per input point, in order: `Some` when known without running.
    pub known: Vec<Option<PointResult>>,
    /// Input positions of the points to run, in manifest order.
    pub to_run: Vec<usize>,
    pub manifest: Manifest,
    ids: Vec<String>,
}

/// Keys the points and looks them up in the cache (creating it, unless `dry`: then
/// nothing is written).
pub fn plan(
    points: Vec<Point>,
    opts: &SweepOptions,
    engine: &EngineVersion,
    dry: bool,
) -> Result<Plan> {
    check_ids(points.iter().map(|p| p.id.as_str()))?;
    let cache = if dry {
        Cache::peek(&opts.cache_dir, engine)
    } else {
        Cache::open(&opts.cache_dir, engine).map(Some)
    }
    .with_context(|| format!("sweep cache {}", opts.cache_dir.display()))?;
    let cache_dir = if opts.cache_dir.is_absolute() {
        opts.cache_dir.clone()
    } else {
        std::env::current_dir()
            .context("the current folder")?
            .join(&opts.cache_dir)
    };
    let points_dir = cache_dir.join(engine.id()).join("points");
    let mut known = Vec::new();
    let mut to_run = Vec::new();
    let mut mpoints: Vec<ManifestPoint> = Vec::new();
    let mut ids = Vec::new();
    for (i, p) in points.into_iter().enumerate() {
        ids.push(p.id.clone());
        let config = super::run_config(p.config);
        let keyed = crate::config::validate(&config)
            .context("invalid config")
            .and_then(|()| Ok(key_for(&config, engine)?))
            .and_then(|k| Ok((k, toml::to_string(&config).context("serialising")?)));
        match keyed {
            Err(e) => known.push(Some(PointResult {
                id: p.id.clone(),
                key: String::new(),
                dir: points_dir.clone(),
                status: PointStatus::Failed(format!("point {}: {e:#}", p.id)),
                wall_s: None,
            })),
            Ok((key, config_toml)) => match cache.as_ref().and_then(|c| c.lookup(&key)) {
                Some((dir, rec)) => known.push(Some(PointResult {
                    id: p.id,
                    key,
                    dir,
                    status: PointStatus::Cached,
                    wall_s: Some(rec.wall_s),
                })),
                None => {
                    known.push(None);
                    to_run.push(i);
                    mpoints.push(ManifestPoint {
                        id: p.id,
                        key,
                        config_toml,
                    });
                }
            },
        }
    }
    Ok(Plan {
        known,
        to_run,
        manifest: Manifest {
            layout: LAYOUT,
            engine: engine.clone(),
            cache_dir,
            checkpoint_every_s: opts.checkpoint_every_s,
            points: mpoints,
        },
        ids,
    })
}

/// Single-quotes a word for the shell.
fn sh(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// The array job that runs `manifest` (which lies in `submission`).
pub fn script(manifest: &Manifest, submission: &Path, slurm: &SlurmOptions) -> String {
    let n = manifest.points.len();
    let throttle = slurm.max_running.map_or(String::new(), |m| format!("%{m}"));
    let mut s = String::from("#!/bin/bash\n");
    s.push_str(&format!(
        "# vibrotwin sweep '{}': {n} points, one array task each (written by `vibrotwin sweep \
         --slurm`).\n# Engine {} {}; cache {}.\n",
        slurm.job_name,
        manifest.engine.crate_version,
        manifest.engine.fingerprint,
        manifest.cache_dir.display()
    ));
    let name: String = slurm
        .job_name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "._-".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    s.push_str(&format!("#SBATCH --job-name=vt-{name}\n"));
    s.push_str(&format!(
        "#SBATCH --array=0-{}{throttle}\n",
        n.saturating_sub(1)
    ));
    s.push_str("#SBATCH --ntasks=1\n#SBATCH --cpus-per-task=1\n");
    s.push_str(&format!(
        "#SBATCH --output={}/logs/%A_%a.out\n",
        submission.display()
    ));
    s.push_str(&format!("#SBATCH --chdir={}\n", slurm.chdir.display()));
    for a in &slurm.sbatch_args {
        s.push_str(&format!("#SBATCH {a}\n"));
    }
    s.push_str("set -euo pipefail\n");
    s.push_str(&format!(
        "exec {} sweep --slurm-task {} --index \"${{SLURM_ARRAY_TASK_ID:?not a Slurm array task}}\"\n",
        sh(&slurm.exe.display().to_string()),
        sh(&submission.join("manifest.json").display().to_string())
    ));
    s
}

/// A new submission folder's path (not created).
pub fn new_submission_dir(slurm: &SlurmOptions) -> PathBuf {
    let t = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    slurm.work_dir.join(format!("{t}-{}", std::process::id()))
}

/// A submitted job.
#[derive(Debug)]
pub struct Submission {
    pub job_id: String,
    pub dir: PathBuf,
    /// `sbatch --wait`, while it waits.
    child: Option<std::process::Child>,
}

/// Writes the submission folder and runs `sbatch` (with `--wait` when `slurm.wait`).
pub fn submit(plan: &Plan, slurm: &SlurmOptions) -> Result<Submission> {
    let dir = new_submission_dir(slurm);
    for d in [dir.join("logs"), dir.join("status")] {
        std::fs::create_dir_all(&d).with_context(|| format!("cannot create {}", d.display()))?;
    }
    let dir = std::fs::canonicalize(&dir).with_context(|| format!("{}", dir.display()))?;
    let json = serde_json::to_string_pretty(&plan.manifest).context("the manifest")?;
    write_atomic(&dir.join("manifest.json"), json.as_bytes())?;
    let script_path = dir.join("sweep.sbatch");
    write_atomic(&script_path, script(&plan.manifest, &dir, slurm).as_bytes())?;
    let mut cmd = Command::new(&slurm.sbatch);
    cmd.arg("--parsable");
    if slurm.wait {
        cmd.arg("--wait");
    }
    cmd.arg(&script_path)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let mut child = cmd.spawn().with_context(|| {
        format!(
            "cannot run {} (is Slurm installed?)",
            slurm.sbatch.display()
        )
    })?;
    let stdout = child.stdout.take().context("sbatch's output")?;
    let mut line = String::new();
    BufReader::new(stdout)
        .read_line(&mut line)
        .context("reading sbatch's output")?;
    let job_id = line.trim().split(';').next().unwrap_or("").to_string();
    if job_id.is_empty() || !job_id.chars().all(|c| c.is_ascii_digit()) {
        let out = child.wait_with_output().context("waiting for sbatch")?;
        bail!(
            "{} {} did not submit ({}): {}{}",
            slurm.sbatch.display(),
            script_path.display(),
            out.status,
            line.trim(),
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    Ok(Submission {
        job_id,
        dir,
        child: slurm.wait.then_some(child),
    })
}

/// Waits for a submitted job (progress over finished points in the cache; `stop` cancels
/// the job with `scancel`), then collects.
pub fn wait_and_collect(
    plan: &Plan,
    mut sub: Submission,
    opts: &SweepOptions,
    slurm: &SlurmOptions,
) -> Result<Vec<PointResult>> {
    let cache = Cache::open(&opts.cache_dir, &plan.manifest.engine)?;
    let bar = if opts.progress {
        let b = indicatif::ProgressBar::new(plan.to_run.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:30} {pos}/{len} points  elapsed {elapsed}  eta {eta}  Slurm job {msg}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b.set_message(sub.job_id.clone());
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let mut cancelled = false;
    if let Some(child) = sub.child.as_mut() {
        loop {
            let finished = plan
                .manifest
                .points
                .iter()
                .enumerate()
                .filter(|(n, p)| {
                    cache.lookup(&p.key).is_some()
                        || sub.dir.join("status").join(format!("{n}.json")).is_file()
                })
                .count();
            bar.set_position(finished as u64);
            if child.try_wait().context("waiting for sbatch")?.is_some() {
                break;
            }
            if opts.stop.load(Ordering::Relaxed) {
                bar.println(format!("stopping: scancel {}", sub.job_id));
                let _ = Command::new(&slurm.scancel).arg(&sub.job_id).status();
                let _ = child.wait();
                cancelled = true;
                break;
            }
            std::thread::sleep(Duration::from_secs_f64(slurm.poll_s.max(0.05)));
        }
    }
    bar.finish_and_clear();
    let ended = (sub.child.is_some() && !cancelled).then_some(sub.job_id.as_str());
    Ok(collect(plan, &sub.dir, &cache, ended))
}

/// The results of a submission as far as the cache and the tasks' status files have them.
/// With `ended` (the job's id, when it ended without being cancelled), a point whose task
/// left neither a result nor a status (killed outright: out of memory, a lost node) is
/// `Failed`, pointing at its log; otherwise such a point is `Stopped`.
pub fn collect(
    plan: &Plan,
    submission: &Path,
    cache: &Cache,
    ended: Option<&str>,
) -> Vec<PointResult> {
    let mut out: Vec<Option<PointResult>> = plan.known.clone();
    for (n, &i) in plan.to_run.iter().enumerate() {
        let p = &plan.manifest.points[n];
        let status_file = submission.join("status").join(format!("{n}.json"));
        let r = match cache.lookup(&p.key) {
            Some((dir, rec)) => PointResult {
                id: p.id.clone(),
                key: p.key.clone(),
                dir,
                status: PointStatus::Ran,
                wall_s: Some(rec.wall_s),
            },
            None => {
                let task: Option<TaskStatus> = std::fs::read_to_string(&status_file)
                    .ok()
                    .and_then(|t| serde_json::from_str(&t).ok());
                let status = match (task, ended) {
                    (Some(TaskStatus { error: Some(e), .. }), _) => PointStatus::Failed(e),
                    (None, Some(job)) => PointStatus::Failed(format!(
                        "point {}: its Slurm task left no result and no status; see {}",
                        p.id,
                        submission
                            .join("logs")
                            .join(format!("{job}_{n}.out"))
                            .display()
                    )),
                    _ => PointStatus::Stopped,
                };
                PointResult {
                    id: p.id.clone(),
                    key: p.key.clone(),
                    dir: cache.engine_dir().join("points").join(&p.key),
                    status,
                    wall_s: None,
                }
            }
        };
        out[i] = Some(r);
    }
    out.into_iter()
        .zip(&plan.ids)
        .map(|(r, id)| {
            r.unwrap_or_else(|| PointResult {
                id: id.clone(),
                key: String::new(),
                dir: PathBuf::new(),
                status: PointStatus::Stopped,
                wall_s: None,
            })
        })
        .collect()
}

/// [`super::run_points`] on Slurm: submits the points not in the cache as one job array,
/// waits, and returns every point's result in input order. With `slurm.wait` false it
/// returns after submitting, the submitted points `Stopped` (collect them later by
/// calling again: finished points are then cached).
pub fn run_points_slurm(
    points: Vec<Point>,
    opts: &SweepOptions,
    slurm: &SlurmOptions,
) -> Result<Vec<PointResult>> {
    let engine = EngineVersion::current();
    let plan = plan(points, opts, &engine, false)?;
    let cache = Cache::open(&opts.cache_dir, &engine)?;
    if plan.to_run.is_empty() {
        return Ok(collect(&plan, Path::new(""), &cache, None));
    }
    let sub = submit(&plan, slurm)?;
    if !slurm.wait {
        return Ok(collect(&plan, &sub.dir, &cache, None));
    }
    wait_and_collect(&plan, sub, opts, slurm)
}

/// One array task: runs point `index` of the manifest into the cache and writes its
/// status file; an error when the point failed or was stopped.
pub fn run_task(
    manifest_path: &Path,
    index: usize,
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
) -> Result<()> {
    let text = std::fs::read_to_string(manifest_path)
        .with_context(|| format!("cannot read {}", manifest_path.display()))?;
    let m: Manifest = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a sweep manifest", manifest_path.display()))?;
    let dir = manifest_path.parent().unwrap_or(Path::new("."));
    let Some(p) = m.points.get(index) else {
        bail!(
            "{}: no point {index} (the manifest has {})",
            manifest_path.display(),
            m.points.len()
        );
    };
    let outcome = task_outcome(&m, p, stop);
    let ts = TaskStatus {
        id: p.id.clone(),
        key: p.key.clone(),
        status: outcome.as_ref().map_or("failed", |s| s.word()).to_string(),
        error: outcome.as_ref().err().map(|e| format!("{e:#}")),
    };
    let status_dir = dir.join("status");
    std::fs::create_dir_all(&status_dir)
        .with_context(|| format!("cannot create {}", status_dir.display()))?;
    write_atomic(
        &status_dir.join(format!("{index}.json")),
        serde_json::to_string_pretty(&ts)?.as_bytes(),
    )?;
    match outcome? {
        PointStatus::Stopped => bail!(
            "point {}: stopped (SIGTERM: scancel or the time limit); its checkpoint is kept, a \
             new submission resumes it",
            p.id
        ),
        s => {
            println!("point {}: {} (key {})", p.id, s.word(), p.key);
            Ok(())
        }
    }
}

fn task_outcome(
    m: &Manifest,
    p: &ManifestPoint,
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
) -> Result<PointStatus> {
    let engine = EngineVersion::current();
    if m.layout != LAYOUT || m.engine != engine {
        bail!(
            "point {}: this binary's engine ({} {}, cache layout {LAYOUT}) is not the one that \
             submitted the sweep ({} {}, layout {}): give the nodes the same binary",
            p.id,
            engine.crate_version,
            engine.fingerprint,
            m.engine.crate_version,
            m.engine.fingerprint,
            m.layout
        );
    }
    let config = crate::config::from_str(&p.config_toml, &format!("point {}", p.id), &[])?;
    let key = key_for(&config, &engine)?;
    if key != p.key {
        bail!(
            "point {}: its key here is {key}, not the submitted {}: an input file changed since \
             the submission",
            p.id,
            p.key
        );
    }
    let opts = SweepOptions {
        jobs: 1,
        cache_dir: m.cache_dir.clone(),
        progress: false,
        stop,
        checkpoint_every_s: m.checkpoint_every_s,
    };
    let r = super::run_points(
        vec![Point {
            id: p.id.clone(),
            config,
        }],
        &opts,
    )?;
    let Some(r) = r.into_iter().next() else {
        bail!("point {}: no result", p.id);
    };
    match r.status {
        PointStatus::Failed(e) => bail!("{e}"),
        s => Ok(s),
    }
}
