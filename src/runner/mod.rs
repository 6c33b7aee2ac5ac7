//! Runs a scenario to its end: steps the engine, records the measures every
//! `record_every_s` into `timeseries.csv` (flushed as it goes, so an interrupted run keeps
//! what it wrote), takes the coordination distributions at the chosen times, and writes
//! `summary.json`. Ctrl-C stops at the next step and keeps everything written.

mod checkpoint;
mod record;
mod summary;

/// A row of the time series (defined in `measures`, which the outputs read it from too).
pub use crate::measures::Row;
pub use summary::{thread_parts, Summary, ThreadParts};

use crate::config::SimConfig;
use crate::measures::coordination;
use crate::output::Outputs;
use crate::scenario::Scenario;
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// How to run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub out: PathBuf,
    pub progress: bool,
    /// Set from outside (Ctrl-C) to stop cleanly.
    pub stop: Arc<AtomicBool>,
    /// Write `checkpoint.bin` every this many simulated seconds (and always on a stop).
    pub checkpoint_every_s: Option<f64>,
    /// Stop (with a checkpoint) when the simulated time reaches this.
    pub stop_at_s: Option<f64>,
    /// Save a rerun recording here (needs the `rerun` feature).
    pub rrd: Option<PathBuf>,
    /// On resume: threads to continue with (results do not depend on it).
    pub resume_threads: Option<usize>,
}

/// What a run produced.
#[derive(Debug)]
pub struct Outcome {
    pub summary: Summary,
    pub rows: Vec<Row>,
}

/// Where the runner is, beside the engine's own state; saved in checkpoints.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub(crate) struct Progress {
    pub next_record: f64,
    pub cn_times: Vec<f64>,
    pub coordination: Vec<summary::Coordination>,
    /// Wall time spent before this process (resumed runs).
    pub wall_before_s: f64,
    pub set: Option<Vec<u64>>,
    pub rows_written: usize,
}

/// How a run of either case ended: what a sweep keeps of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CaseEnd {
    pub interrupted: bool,
    pub wall_s: f64,
}

/// Runs a config's case, the trough or the hopper test (`[hopper]`, [`crate::hopper`]),
/// from its start; or, with `resume`, continues it from the checkpoint in `opts.out`.
pub fn run_case(cfg: &SimConfig, resume: bool, opts: &RunOptions) -> Result<CaseEnd> {
    if cfg.hopper.is_some() {
        let s = if resume {
            crate::hopper::run::resume(opts).context("resuming its stopped hopper test")?
        } else {
            crate::hopper::run::run(cfg, opts)?
        };
        return Ok(CaseEnd {
            interrupted: s.interrupted,
            wall_s: s.wall_s,
        });
    }
    let o = if resume {
        self::resume(opts).context("resuming its stopped run")?
    } else {
        let sc = crate::scenario::build(cfg).context("building the scenario")?;
        run(cfg, sc, opts)?
    };
    Ok(CaseEnd {
        interrupted: o.summary.interrupted,
        wall_s: o.summary.wall_s,
    })
}

/// Runs the scenario from its start and writes its outputs under `opts.out`.
pub fn run(cfg: &SimConfig, sc: Scenario, opts: &RunOptions) -> Result<Outcome> {
    // Refuse what cannot be written (e.g. --rrd without the feature) before writing.
    let mut outputs = Outputs::create(cfg, &opts.out, opts.rrd.as_deref(), &sc)?;
    std::fs::create_dir_all(&opts.out)
        .with_context(|| format!("cannot create {}", opts.out.display()))?;
    let effective = toml::to_string(cfg).context("serialising the effective config")?;
    std::fs::write(opts.out.join("config.toml"), &effective)
        .with_context(|| format!("cannot write {}", opts.out.join("config.toml").display()))?;
    let mut rec = record::Recorder::create(&opts.out.join("timeseries.csv"), cfg, &sc)?;
    rec.sample(&sc)?;
    if let Some(row) = rec.last() {
        outputs.record(&sc, row)?;
    }
    let mut cn_times: Vec<f64> = cfg.measures.coordination_times_s.clone();
    cn_times.sort_by(f64::total_cmp);
    let progress = Progress {
        next_record: 0.0,
        cn_times,
        coordination: Vec::new(),
        wall_before_s: 0.0,
        set: None,
        rows_written: 0,
    };
    drive(cfg, &effective, sc, rec, outputs, progress, opts)
}

/// Resumes the run whose output folder is `opts.out` from its `checkpoint.bin`.
pub fn resume(opts: &RunOptions) -> Result<Outcome> {
    let ck = checkpoint::load(&opts.out)?;
    let threads: Vec<String> = opts
        .resume_threads
        .map(|n| format!("run.threads={n}"))
        .into_iter()
        .collect();
    let cfg = crate::config::from_str(&ck.config_toml, "the checkpoint's config", &threads)?;
    let mut sc = crate::scenario::build(&cfg)?;
    sc.sim
        .restore_state(ck.engine)
        .context("restoring the checkpoint")?;
    let rec = record::Recorder::resume(
        &opts.out.join("timeseries.csv"),
        &cfg,
        &sc,
        ck.progress.rows_written,
        ck.progress.set.clone(),
    )?;
    let outputs = Outputs::create(&cfg, &opts.out, opts.rrd.as_deref(), &sc)?;
    drive(&cfg, &ck.config_toml, sc, rec, outputs, ck.progress, opts)
}

fn drive(
    cfg: &SimConfig,
    config_toml: &str,
    mut sc: Scenario,
    mut rec: record::Recorder,
    mut outputs: Outputs,
    mut pg: Progress,
    opts: &RunOptions,
) -> Result<Outcome> {
    let step_info = sc.sim.time_step();
    if step_info.warn {
        tracing::warn!(
            "the time step is {:.0} % of the Rayleigh time; 30 % or less is advised",
            100.0 * step_info.fraction
        );
    }
    let total = sc.end_time;
    let bar = if opts.progress {
        let b = ProgressBar::new((total * 1e3).round() as u64);
        b.set_style(
            ProgressStyle::with_template("{bar:30} {msg} eta {eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        b
    } else {
        ProgressBar::hidden()
    };
    let every = cfg.time.record_every_s;
    let started = Instant::now();
    let mut interrupted = false;
    let critical = cfg.measures.critical_distance_dp * sc.bead_diameter;
    let mut next_checkpoint = opts
        .checkpoint_every_s
        .map(|e| (sc.sim.world().time / e).floor() * e + e);
    let save = |sc: &Scenario, pg: &mut Progress, rec: &mut record::Recorder| -> Result<()> {
        rec.flush()?;
        pg.rows_written = rec.rows().len();
        pg.set = rec.set_ids();
        let mut p = pg.clone();
        p.wall_before_s += started.elapsed().as_secs_f64();
        checkpoint::save(&opts.out, config_toml, sc.sim.save_state(), p)
    };
    while sc.sim.world().time + 0.5 * sc.sim.world().dt < total {
        let now = sc.sim.world().time;
        if opts.stop.load(Ordering::Relaxed)
            || opts
                .stop_at_s
                .is_some_and(|s| now + 0.5 * sc.sim.world().dt >= s)
        {
            interrupted = true;
            save(&sc, &mut pg, &mut rec)?;
            break;
        }
        // Step on to the next moment something is due (a record, a checkpoint, the stop
        // time, the end): the same steps as one at a time, but the engine enters its
        // thread pool once per stretch instead of once per step.
        let dt = sc.sim.world().dt;
        let mut target = (pg.next_record + every).min(total);
        if let Some(s) = opts.stop_at_s {
            target = target.min(s);
        }
        if let Some(next) = next_checkpoint {
            target = target.min(next);
        }
        if now + 0.5 * dt >= target {
            sc.sim.step().context("simulation step")?;
        } else {
            sc.sim.run_until(target).context("simulation step")?;
        }
        let t = sc.sim.world().time;
        if t + 0.5 * sc.sim.world().dt >= pg.next_record + every {
            pg.next_record += every;
            rec.sample(&sc)?;
            if let Some(row) = rec.last() {
                outputs.record(&sc, row)?;
            }
            let t_vib = t - sc.vibration_start;
            while pg.cn_times.first().is_some_and(|&c| t_vib + 1e-9 >= c) {
                pg.cn_times.remove(0);
                pg.coordination.push(coordination_at(&sc, t_vib, critical));
            }
            let wall = started.elapsed().as_secs_f64();
            bar.set_position((t * 1e3) as u64);
            bar.set_message(format!(
                "t = {t:.3} / {total:.3} s  real-time factor {:.4}  out {}",
                t / wall.max(1e-9),
                sc.discharged()
            ));
        }
        if let (Some(next), Some(e)) = (next_checkpoint, opts.checkpoint_every_s) {
            if t + 0.5 * sc.sim.world().dt >= next {
                save(&sc, &mut pg, &mut rec)?;
                next_checkpoint = Some(next + e);
            }
        }
    }
    bar.finish_and_clear();
    let wall_s = pg.wall_before_s + started.elapsed().as_secs_f64();
    let rows = rec.finish()?;
    outputs.finish()?;
    let summary = summary::summarise(cfg, &sc, &rows, pg.coordination, wall_s, interrupted);
    summary::write_conveyance(&opts.out.join("conveyance.csv"), cfg, &rows)?;
    let json = serde_json::to_string_pretty(&summary).context("serialising the summary")?;
    std::fs::write(opts.out.join("summary.json"), json)
        .with_context(|| format!("cannot write {}", opts.out.join("summary.json").display()))?;
    Ok(Outcome { summary, rows })
}

/// The coordination distribution of the beads still in the trough.
fn coordination_at(sc: &Scenario, t_vib: f64, critical: f64) -> summary::Coordination {
    let p = &sc.sim.world().particles;
    let pos: Vec<[f64; 3]> = p.pos.iter().map(|v| [v.x, v.y, v.z]).collect();
    let cn = coordination::coordination_numbers(&pos, critical);
    summary::Coordination {
        t_s: t_vib,
        in_trough: p.len(),
        cn50: coordination::cn50(&cn),
        r_cn: coordination::r_cn_curve(&cn),
        histogram: coordination::cn_histogram(&cn),
    }
}
