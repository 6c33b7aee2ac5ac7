//! Runs a hopper test to its end and writes its outputs (see the module doc of
//! [`super`]). Ctrl-C (the `stop` flag) stops at the next record step with a checkpoint,
//! from which [`resume`] continues bitwise as if never stopped.

use super::HopperCase;
use crate::config::SimConfig;
use crate::measures::repose::{self, Repose, ReposeRule};
use crate::runner::RunOptions;
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::atomic::Ordering;
use std::time::Instant;

/// The layout of a hopper test's `checkpoint.bin` (it leads the file, as the trough
/// runner's does, so either runner names the other's checkpoint).
pub const FORMAT: &str = "vibrotwin-hopper-checkpoint/1";

/// One row of a hopper test's `timeseries.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HopperRow {
    /// Time from the lift's start (negative while filling).
    pub t_s: f64,
    pub lift_mm: f64,
    pub in_hopper: usize,
    /// The highest bead top outside the hopper.
    pub pile_height_mm: f64,
    pub mean_speed_mm_s: f64,
    pub contacts_pp: usize,
    pub contacts_pw: usize,
}

/// `summary.json` of a hopper test.
#[derive(Debug, Clone, Serialize)]
pub struct HopperSummary {
    pub name: String,
    pub interrupted: bool,
    pub n_total: usize,
    /// The angle of repose θ_r,s (mean over the sectors), degrees.
    pub aor_deg: Option<f64>,
    /// Sample standard deviation of the sectors' angles.
    pub aor_spread_deg: Option<f64>,
    pub aor_sectors_deg: Vec<Option<f64>>,
    /// Why no angle could be given, when it could not.
    pub aor_note: Option<String>,
    pub pile_height_mm: Option<f64>,
    /// Beads still inside the hopper at the end (0 when it emptied).
    pub in_hopper_final: usize,
    /// Time from the lift's start of the first record with no bead in the hopper.
    pub emptied_at_s: Option<f64>,
    /// The beads' mean speed at the end: near 0 when the pile has come to rest.
    pub mean_speed_final_mm_s: f64,
    pub steps: u64,
    pub dt_s: f64,
    pub rayleigh_fraction: f64,
    pub simulated_s: f64,
    pub wall_s: f64,
    pub real_time_factor: f64,
    pub us_per_step: f64,
    pub threads: usize,
    pub stage_us_per_step: std::collections::BTreeMap<String, f64>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct Progress {
    next_record: f64,
    wall_before_s: f64,
    rows: Vec<HopperRow>,
}

#[derive(Debug, Serialize, Deserialize)]
struct Checkpoint {
    format: String,
    config_toml: String,
    engine: sim::checkpoint::State,
    progress: Progress,
}

/// The effective config as a hopper run writes it: the trough-case stand-ins left out.
pub fn effective_toml(cfg: &SimConfig) -> Result<String> {
    let mut tree = toml::Table::try_from(cfg).context("serialising the effective config")?;
    crate::config::hopper::without_trough_case(&mut tree);
    toml::to_string(&tree).context("serialising the effective config")
}

/// Runs the hopper test of `cfg` from its start, writing under `opts.out`.
pub fn run(cfg: &SimConfig, opts: &RunOptions) -> Result<HopperSummary> {
    if opts.rrd.is_some() {
        bail!("the hopper test writes no rerun recording (--rrd)");
    }
    let case = super::build(cfg)?;
    std::fs::create_dir_all(&opts.out)
        .with_context(|| format!("cannot create {}", opts.out.display()))?;
    let text = effective_toml(cfg)?;
    write(&opts.out.join("config.toml"), &text)?;
    let progress = Progress {
        next_record: 0.0,
        wall_before_s: 0.0,
        rows: vec![sample(&case)],
    };
    drive(cfg, &text, case, progress, opts)
}

/// Whether the checkpoint in `dir` is a hopper test's.
pub fn is_hopper_checkpoint(dir: &Path) -> bool {
    std::fs::read(dir.join("checkpoint.bin"))
        .ok()
        .and_then(|b| bincode::deserialize::<String>(&b).ok())
        .is_some_and(|f| f == FORMAT)
}

/// Resumes the hopper test whose output folder is `opts.out` from its checkpoint.
pub fn resume(opts: &RunOptions) -> Result<HopperSummary> {
    let path = opts.out.join("checkpoint.bin");
    let bytes = std::fs::read(&path).with_context(|| format!("cannot read {}", path.display()))?;
    let damaged = || format!("{}: not a hopper checkpoint, or damaged", path.display());
    let format: String = bincode::deserialize(&bytes).with_context(damaged)?;
    if format != FORMAT {
        bail!("{}: format '{format}', expected '{FORMAT}'", path.display());
    }
    let ck: Checkpoint = bincode::deserialize(&bytes).with_context(damaged)?;
    let threads: Vec<String> = opts
        .resume_threads
        .map(|n| format!("run.threads={n}"))
        .into_iter()
        .collect();
    let cfg = crate::config::from_str(&ck.config_toml, "the checkpoint's config", &threads)?;
    let mut case = super::build(&cfg)?;
    case.sim
        .restore_state(ck.engine)
        .context("restoring the checkpoint")?;
    drive(&cfg, &ck.config_toml, case, ck.progress, opts)
}

fn write(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).with_context(|| format!("cannot write {}", path.display()))
}

fn sample(case: &HopperCase) -> HopperRow {
    let w = case.sim.world();
    let p = &w.particles;
    let (mut inside, mut top, mut speed) = (0usize, 0.0_f64, 0.0);
    for i in 0..p.len() {
        let x = p.pos.get(i);
        if case.inside(x) {
            inside += 1;
        } else {
            top = top.max(x.z + p.radius[i]);
        }
        speed += p.vel.get(i).norm();
    }
    let (pp, pw) = case.sim.contact_counts();
    HopperRow {
        t_s: w.time - case.lift_start,
        lift_mm: w.bodies[case.body].disp.z * 1e3,
        in_hopper: inside,
        pile_height_mm: top * 1e3,
        mean_speed_mm_s: speed / p.len().max(1) as f64 * 1e3,
        contacts_pp: pp,
        contacts_pw: pw,
    }
}

fn drive(
    cfg: &SimConfig,
    config_toml: &str,
    mut case: HopperCase,
    mut pg: Progress,
    opts: &RunOptions,
) -> Result<HopperSummary> {
    let every = cfg.time.record_every_s;
    let total = case.end_time;
    let started = Instant::now();
    let mut interrupted = false;
    let bar = if opts.progress {
        let b = indicatif::ProgressBar::new((total * 1e3).round() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template("{bar:30} {msg} eta {eta}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let mut next_checkpoint = opts
        .checkpoint_every_s
        .map(|e| (case.sim.world().time / e).floor() * e + e);
    let save = |case: &HopperCase, pg: &Progress| -> Result<()> {
        let mut p = pg.clone();
        p.wall_before_s += started.elapsed().as_secs_f64();
        let ck = Checkpoint {
            format: FORMAT.into(),
            config_toml: config_toml.into(),
            engine: case.sim.save_state(),
            progress: p,
        };
        let bytes = bincode::serialize(&ck).context("serialising the checkpoint")?;
        let tmp = opts.out.join("checkpoint.bin.tmp");
        std::fs::write(&tmp, bytes).with_context(|| format!("cannot write {}", tmp.display()))?;
        let path = opts.out.join("checkpoint.bin");
        std::fs::rename(&tmp, &path).with_context(|| format!("cannot write {}", path.display()))
    };
    while case.sim.world().time + 0.5 * case.sim.world().dt < total {
        let now = case.sim.world().time;
        let dt = case.sim.world().dt;
        if opts.stop.load(Ordering::Relaxed) || opts.stop_at_s.is_some_and(|s| now + 0.5 * dt >= s)
        {
            interrupted = true;
            save(&case, &pg)?;
            break;
        }
        let mut target = (pg.next_record + every).min(total);
        if let Some(s) = opts.stop_at_s {
            target = target.min(s);
        }
        if let Some(next) = next_checkpoint {
            target = target.min(next);
        }
        if now + 0.5 * dt >= target {
            case.sim.step().context("simulation step")?;
        } else {
            case.sim.run_until(target).context("simulation step")?;
        }
        let t = case.sim.world().time;
        if t + 0.5 * dt >= pg.next_record + every {
            pg.next_record += every;
            pg.rows.push(sample(&case));
            if let Some(r) = pg.rows.last() {
                bar.set_position((t * 1e3) as u64);
                bar.set_message(format!(
                    "t {t:.3} s | lift {:.2} mm | {} in the hopper | pile {:.2} mm",
                    r.lift_mm, r.in_hopper, r.pile_height_mm
                ));
            }
        }
        if let (Some(next), Some(e)) = (next_checkpoint, opts.checkpoint_every_s) {
            if t + 0.5 * dt >= next {
                save(&case, &pg)?;
                next_checkpoint = Some(next + e);
            }
        }
    }
    bar.finish_and_clear();
    let wall_s = pg.wall_before_s + started.elapsed().as_secs_f64();
    write_rows(&opts.out.join("timeseries.csv"), &pg.rows)?;
    let pos = positions(&case);
    write_pile(&opts.out.join("pile.csv"), &pos)?;
    let rule = ReposeRule {
        sectors: case.hopper.sectors,
        band: case.hopper.fit_band,
        bin: 2.0 * case.bead_radius,
    };
    // the pile is the beads outside the hopper
    let pile: Vec<[f64; 3]> = pos
        .iter()
        .filter(|p| !case.inside(sim::Vec3::new(p[0], p[1], p[2])))
        .copied()
        .collect();
    let measured = repose::angle_of_repose(&pile, case.bead_radius, &rule);
    if let Ok(m) = &measured {
        write_flanks(&opts.out.join("flanks.csv"), m)?;
    }
    let summary = summarise(cfg, &case, &pg.rows, measured, wall_s, interrupted);
    let json = serde_json::to_string_pretty(&summary).context("serialising the summary")?;
    write(&opts.out.join("summary.json"), &json)?;
    Ok(summary)
}

fn positions(case: &HopperCase) -> Vec<[f64; 3]> {
    let p = &case.sim.world().particles;
    (0..p.len())
        .map(|i| {
            let x = p.pos.get(i);
            [x.x, x.y, x.z]
        })
        .collect()
}

fn write_rows(path: &Path, rows: &[HopperRow]) -> Result<()> {
    let mut w = csv::Writer::from_path(path)
        .with_context(|| format!("cannot create {}", path.display()))?;
    for r in rows {
        w.serialize(r)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    w.flush()
        .with_context(|| format!("cannot write {}", path.display()))
}

fn write_pile(path: &Path, pos: &[[f64; 3]]) -> Result<()> {
    let mut w = csv::Writer::from_path(path)
        .with_context(|| format!("cannot create {}", path.display()))?;
    w.write_record(["x_mm", "y_mm", "z_mm"])?;
    for p in pos {
        w.write_record(p.map(|c| format!("{}", c * 1e3)))?;
    }
    w.flush()
        .with_context(|| format!("cannot write {}", path.display()))
}

/// `flanks.csv`: per sector, its surface points in the band and its line's two ends.
fn write_flanks(path: &Path, m: &Repose) -> Result<()> {
    let mut w = csv::Writer::from_path(path)
        .with_context(|| format!("cannot create {}", path.display()))?;
    w.write_record(["sector", "azimuth_deg", "kind", "r_mm", "z_mm"])?;
    for (s, f) in m.flanks.iter().enumerate() {
        let az = format!("{}", f.azimuth_deg);
        for p in &f.points {
            let row = [s.to_string(), az.clone(), "point".into()];
            w.write_record(row.into_iter().chain(p.map(|c| format!("{}", c * 1e3))))?;
        }
        if let (Some(a), Some(z0)) = (f.angle_deg, f.intercept_m) {
            let r_end = z0 / a.to_radians().tan();
            for (r, z) in [(0.0, z0), (r_end, 0.0)] {
                let row = [s.to_string(), az.clone(), "line".into()];
                w.write_record(
                    row.into_iter()
                        .chain([format!("{}", r * 1e3), format!("{}", z * 1e3)]),
                )?;
            }
        }
    }
    w.flush()
        .with_context(|| format!("cannot write {}", path.display()))
}

fn summarise(
    cfg: &SimConfig,
    case: &HopperCase,
    rows: &[HopperRow],
    measured: Result<Repose, crate::measures::MeasureError>,
    wall_s: f64,
    interrupted: bool,
) -> HopperSummary {
    let w = case.sim.world();
    let last = rows.last();
    let (aor_deg, aor_spread_deg, aor_sectors_deg, aor_note, pile_height_mm) = match measured {
        Ok(m) => (
            Some(m.angle_deg),
            Some(m.spread_deg),
            m.flanks.iter().map(|f| f.angle_deg).collect(),
            None,
            Some(m.height_m * 1e3),
        ),
        Err(e) => (None, None, Vec::new(), Some(e.to_string()), None),
    };
    let steps = w.step;
    HopperSummary {
        name: cfg.run.name.clone(),
        interrupted,
        n_total: case.n_total,
        aor_deg,
        aor_spread_deg,
        aor_sectors_deg,
        aor_note,
        pile_height_mm,
        in_hopper_final: last.map_or(0, |r| r.in_hopper),
        emptied_at_s: rows
            .iter()
            .find(|r| r.t_s > 0.0 && r.in_hopper == 0)
            .map(|r| r.t_s),
        mean_speed_final_mm_s: last.map_or(0.0, |r| r.mean_speed_mm_s),
        steps,
        dt_s: w.dt,
        rayleigh_fraction: case.sim.time_step().fraction,
        simulated_s: w.time,
        wall_s,
        real_time_factor: w.time / wall_s.max(1e-9),
        us_per_step: wall_s * 1e6 / (steps.max(1) as f64),
        threads: case.sim.threads(),
        stage_us_per_step: {
            let t = case.sim.timers();
            let n = t.steps().max(1) as f64;
            t.table()
                .into_iter()
                .map(|(name, d)| (name.to_string(), d.as_secs_f64() * 1e6 / n))
                .collect()
        },
    }
}
