//! The twin's DEM runs, many at once: one run per core, each on one thread (two runs on
//! two cores give more than one run on two threads), with a progress bar over them.

use crate::config::SimConfig;
use anyhow::{anyhow, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// One DEM run to make: its config and the folder its outputs go to.
#[derive(Debug, Clone)]
pub struct DemRun {
    pub id: String,
    pub config: SimConfig,
    pub out: PathBuf,
}

/// Runs `runs` on up to `jobs` threads; each result is the run's rows or its error,
/// in the order given. A failed run does not stop the others; `stop` stops them all at
/// their next record step (their results are then errors).
pub fn run_all(
    runs: &[DemRun],
    jobs: usize,
    progress: bool,
    stop: &Arc<AtomicBool>,
) -> Vec<Result<Vec<crate::runner::Row>>> {
    let bar = if progress {
        let b = ProgressBar::new(runs.len() as u64);
        b.set_style(
            ProgressStyle::with_template("{bar:30} {pos}/{len} DEM runs  {msg}  eta {eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        b
    } else {
        ProgressBar::hidden()
    };
    let next = AtomicUsize::new(0);
    let results: Vec<Mutex<Option<Result<Vec<crate::runner::Row>>>>> =
        runs.iter().map(|_| Mutex::new(None)).collect();
    std::thread::scope(|s| {
        for _ in 0..jobs.clamp(1, runs.len().max(1)) {
            s.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::SeqCst);
                let Some(run) = runs.get(k) else { break };
                let r = one(run, stop);
                bar.inc(1);
                bar.set_message(run.id.clone());
                if let Ok(mut slot) = results[k].lock() {
                    *slot = Some(r);
                }
            });
        }
    });
    bar.finish_and_clear();
    results
        .into_iter()
        .map(|m| {
            m.into_inner()
                .ok()
                .flatten()
                .unwrap_or_else(|| Err(anyhow!("the run was not made")))
        })
        .collect()
}

fn one(run: &DemRun, stop: &Arc<AtomicBool>) -> Result<Vec<crate::runner::Row>> {
    let sc = crate::scenario::build(&run.config).with_context(|| format!("DEM run {}", run.id))?;
    let opts = crate::runner::RunOptions {
        out: run.out.clone(),
        progress: false,
        stop: Arc::clone(stop),
        checkpoint_every_s: None,
        stop_at_s: None,
        rrd: None,
        resume_threads: None,
    };
    let outcome = crate::runner::run(&run.config, sc, &opts)
        .with_context(|| format!("DEM run {}", run.id))?;
    if outcome.summary.interrupted {
        return Err(anyhow!("DEM run {} was stopped", run.id));
    }
    Ok(outcome.rows)
}
