//! The local runner: points on worker threads, one single-threaded run each, longest
//! first, every result through the cache.

use super::cache::{host_name, Cache, PointRecord};
use super::key::{content_key, key_for, EngineVersion};
use super::{check_ids, Point, PointResult, PointStatus, SweepOptions};
use crate::config::SimConfig;
use crate::runner::{self, RunOptions};
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use std::collections::{BTreeMap, VecDeque};
use std::sync::atomic::Ordering;
use std::sync::Mutex;
use std::time::{SystemTime, UNIX_EPOCH};

/// A point ready to run: its config (one thread), key and estimated wall time.
struct Job {
    id: String,
    key: String,
    content: String,
    config: SimConfig,
    estimate: f64,
}

/// [`super::run_points`] with the engine given (tests use another to check that results
/// of two engines are kept apart).
pub(crate) fn run_points_with(
    points: Vec<Point>,
    opts: &SweepOptions,
    engine: &EngineVersion,
) -> Result<Vec<PointResult>> {
    check_ids(points.iter().map(|p| p.id.as_str()))?;
    let cache = Cache::open(&opts.cache_dir, engine)
        .with_context(|| format!("sweep cache {}", opts.cache_dir.display()))?;
    let points_dir = cache.engine_dir().join("points");
    let mut results: Vec<Option<PointResult>> = vec![None; points.len()];
    // key -> the input positions sharing it; the first runs, the others take its result
    let mut by_key: BTreeMap<String, Vec<usize>> = BTreeMap::new();
    let mut jobs: Vec<Job> = Vec::new();
    for (i, p) in points.into_iter().enumerate() {
        let config = super::run_config(p.config);
        let keyed = crate::config::validate(&config)
            .context("invalid config")
            .and_then(|()| Ok((key_for(&config, engine)?, content_key(&config)?)));
        let (key, content) = match keyed {
            Ok(k) => k,
            Err(e) => {
                results[i] = Some(PointResult {
                    id: p.id.clone(),
                    key: String::new(),
                    dir: points_dir.clone(),
                    status: PointStatus::Failed(format!("point {}: {e:#}", p.id)),
                    wall_s: None,
                });
                continue;
            }
        };
        if let Some((dir, rec)) = cache.lookup(&key) {
            results[i] = Some(PointResult {
                id: p.id,
                key,
                dir,
                status: PointStatus::Cached,
                wall_s: Some(rec.wall_s),
            });
            continue;
        }
        let first = by_key.entry(key.clone()).or_default();
        first.push(i);
        if first.len() == 1 {
            let estimate = cache.timing(&content).unwrap_or(f64::NAN);
            jobs.push(Job {
                id: p.id,
                key,
                content,
                config,
                estimate,
            });
        } else {
            results[i] = Some(PointResult {
                id: p.id,
                key: key.clone(),
                dir: points_dir.join(&key),
                status: PointStatus::Stopped,
                wall_s: None,
            });
        }
    }
    order_longest_first(&mut jobs);
    let bar = progress_bar(opts.progress, jobs.len());
    let queue = Mutex::new(jobs.into_iter().collect::<VecDeque<Job>>());
    let done: Mutex<Vec<(String, PointResult)>> = Mutex::new(Vec::new());
    let running: Mutex<Vec<String>> = Mutex::new(Vec::new());
    let workers = opts
        .jobs
        .max(1)
        .min(queue.lock().map_or(1, |q| q.len().max(1)));
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| loop {
                let Some(job) = queue.lock().ok().and_then(|mut q| q.pop_front()) else {
                    return;
                };
                let result = if opts.stop.load(Ordering::Relaxed) {
                    PointResult {
                        id: job.id.clone(),
                        key: job.key.clone(),
                        dir: points_dir.join(&job.key),
                        status: PointStatus::Stopped,
                        wall_s: None,
                    }
                } else {
                    if let Ok(mut r) = running.lock() {
                        r.push(job.id.clone());
                        bar.set_message(r.join(" "));
                    }
                    let r = run_job(&job, &cache, opts, engine);
                    if let Ok(mut r) = running.lock() {
                        r.retain(|x| x != &job.id);
                        bar.set_message(r.join(" "));
                    }
                    r
                };
                match &result.status {
                    PointStatus::Failed(e) => bar.println(format!("failed: {e}")),
                    PointStatus::Ran => bar.println(format!(
                        "done: {} ({:.1} s)",
                        job.id,
                        result.wall_s.unwrap_or(f64::NAN)
                    )),
                    _ => {}
                }
                bar.inc(1);
                if let Ok(mut d) = done.lock() {
                    d.push((job.key.clone(), result));
                }
            });
        }
    });
    bar.finish_and_clear();
    let done = done.into_inner().unwrap_or_default();
    for (key, result) in done {
        let shared = by_key.get(&key).cloned().unwrap_or_default();
        for (n, &i) in shared.iter().enumerate() {
            let mut r = result.clone();
            if n > 0 {
                r.id = results[i].as_ref().map_or(r.id, |x| x.id.clone());
                if r.status == PointStatus::Ran {
                    r.status = PointStatus::Cached;
                }
            }
            results[i] = Some(r);
        }
    }
    Ok(results
        .into_iter()
        .enumerate()
        .map(|(i, r)| {
            r.unwrap_or_else(|| PointResult {
                id: format!("#{i}"),
                key: String::new(),
                dir: points_dir.clone(),
                status: PointStatus::Stopped,
                wall_s: None,
            })
        })
        .collect())
}

fn progress_bar(show: bool, n: usize) -> ProgressBar {
    if !show || n == 0 {
        return ProgressBar::hidden();
    }
    let b = ProgressBar::new(n as u64);
    b.set_style(
        ProgressStyle::with_template(
            "{bar:30} {pos}/{len} points  elapsed {elapsed}  eta {eta}  running: {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    b.enable_steady_tick(std::time::Duration::from_secs(1));
    b
}

/// Beads times steps: the work of a run, for points never timed.
fn work(c: &SimConfig) -> f64 {
    let dt = c.time.dt_s.unwrap_or(1e-6).max(1e-12);
    c.fill.count.max(1) as f64 * (c.time.generation_s + c.time.vibration_s).max(0.0) / dt
}

/// Known wall times first by length; the others before them, largest work first (a
/// point never timed may be the longest). Ties keep the input order.
fn order_longest_first(jobs: &mut [Job]) {
    for j in jobs.iter_mut() {
        if j.estimate.is_nan() {
            j.estimate = f64::INFINITY;
        }
    }
    jobs.sort_by(|a, b| {
        b.estimate
            .total_cmp(&a.estimate)
            .then_with(|| work(&b.config).total_cmp(&work(&a.config)))
    });
}

fn run_job(job: &Job, cache: &Cache, opts: &SweepOptions, engine: &EngineVersion) -> PointResult {
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        run_in_cache(job, cache, opts, engine)
    }));
    let status = match outcome {
        Ok(Ok((status, wall))) => {
            return PointResult {
                id: job.id.clone(),
                key: job.key.clone(),
                dir: cache.engine_dir().join("points").join(&job.key),
                status,
                wall_s: wall,
            }
        }
        Ok(Err(e)) => PointStatus::Failed(format!("point {}: {e:#}", job.id)),
        Err(p) => {
            let msg = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a panic".into());
            PointStatus::Failed(format!("point {}: the run panicked: {msg}", job.id))
        }
    };
    PointResult {
        id: job.id.clone(),
        key: job.key.clone(),
        dir: cache.engine_dir().join("points").join(&job.key),
        status,
        wall_s: None,
    }
}

/// Runs (or resumes) a job in a work folder and moves it into the cache when complete.
fn run_in_cache(
    job: &Job,
    cache: &Cache,
    opts: &SweepOptions,
    engine: &EngineVersion,
) -> Result<(PointStatus, Option<f64>)> {
    let (work, resumed) = cache.work_dir(&job.key)?;
    let ropts = RunOptions {
        out: work.clone(),
        progress: false,
        stop: opts.stop.clone(),
        checkpoint_every_s: opts.checkpoint_every_s,
        stop_at_s: None,
        rrd: None,
        resume_threads: resumed.then_some(1),
    };
    // the trough case or the hopper test, as the config says
    let outcome = match runner::run_case(&job.config, resumed, &ropts) {
        Ok(o) => o,
        Err(e) => {
            cache.discard(&work);
            return Err(e);
        }
    };
    if outcome.interrupted {
        return Ok((PointStatus::Stopped, None));
    }
    let wall = outcome.wall_s;
    let rec = PointRecord {
        key: job.key.clone(),
        id: job.id.clone(),
        engine: engine.clone(),
        canonical_config: super::key::canonical_config(&job.config)?,
        wall_s: wall,
        host: host_name(),
        finished_unix_s: SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_secs()),
    };
    cache.commit(&work, &rec)?;
    // a lost timing only costs the order of a later sweep
    let _ = cache.set_timing(&job.content, wall);
    Ok((PointStatus::Ran, Some(wall)))
}

/// The order [`run_points_with`] would start these configs in, as input positions.
#[cfg(test)]
pub(crate) fn order_for_test(cache: &Cache, configs: &[SimConfig]) -> Vec<usize> {
    let mut jobs: Vec<Job> = configs
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let content = content_key(c).unwrap_or_default();
            Job {
                id: i.to_string(),
                key: String::new(),
                estimate: cache.timing(&content).unwrap_or(f64::NAN),
                content,
                config: c.clone(),
            }
        })
        .collect();
    order_longest_first(&mut jobs);
    jobs.iter().filter_map(|j| j.id.parse().ok()).collect()
}
