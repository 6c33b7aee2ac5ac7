//! `summary.json`: the numbers of a run, from its time series (see `crate::measures` for
//! the rules that pick the linear part of the discharge curve and the steady velocity).

use crate::config::SimConfig;
use crate::measures::Row;
use crate::measures::{conveyance, force, rate};
use crate::scenario::Scenario;
use serde::Serialize;

#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub name: String,
    pub interrupted: bool,
    pub n_total: usize,
    pub discharged_final: usize,
    /// R_c,s of eq. (9) from the linear part of N_c(t); null if none was found.
    pub rc_per_s: Option<f64>,
    pub rc_fit: Option<FitSummary>,
    /// Why no R_c,s could be given, when it could not.
    pub rc_note: Option<String>,
    /// R_c of eq. (8) from the heap height in the silo.
    pub rc_heap_per_s: Option<f64>,
    /// Steady conveyance velocity v_cs of the selected set (median of v_c).
    pub vcs_mm_per_s: Option<f64>,
    pub vcs_note: Option<String>,
    /// Mean over the vibration periods of the positive and negative peaks of F_x on the
    /// selected set (F_x,u and F_x,d of §4.1), in N.
    pub fx_up_n: Option<f64>,
    pub fx_down_n: Option<f64>,
    pub phi_a: f64,
    pub y_h: f64,
    pub y_a: f64,
    pub y_b: f64,
    pub coordination: Vec<Coordination>,
    pub steps: u64,
    pub dt_s: f64,
    pub rayleigh_fraction: f64,
    pub simulated_s: f64,
    pub wall_s: f64,
    pub real_time_factor: f64,
    pub us_per_step: f64,
    pub threads: usize,
    /// Steps of this process (a resumed run counts from the resume) taken on one thread
    /// although `threads` > 1, because the engine found its workers often not running
    /// (more runnable threads than cores): nonzero explains a many-thread run as slow as
    /// one.
    pub crowded_steps: u64,
    /// Engine time per pipeline stage, µs per step, over the steps of this process
    /// (a resumed run counts from the resume).
    pub stage_us_per_step: std::collections::BTreeMap<String, f64>,
    /// For each stage split among the threads (none on one thread): the steps that split
    /// it and each thread's part, µs per such step, over the steps of this process.
    /// Equal parts are a balanced split; two parts each near the stage's one-thread time
    /// are threads slowed by what they share, not by their share of the work.
    pub thread_parts: std::collections::BTreeMap<String, ThreadParts>,
}

/// One stage's parts on the threads (see [`Summary::thread_parts`]).
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct ThreadParts {
    pub split_steps: u64,
    pub us_per_split_step: Vec<f64>,
}

/// The simulation's split stages, as [`Summary::thread_parts`] reports them.
pub fn thread_parts(sim: &sim::Simulation) -> std::collections::BTreeMap<String, ThreadParts> {
    sim.thread_parts()
        .into_iter()
        .filter(|(_, p)| p.runs > 0)
        .map(|(stage, p)| {
            let n = p.runs as f64;
            (
                stage.name().to_string(),
                ThreadParts {
                    split_steps: p.runs,
                    us_per_split_step: p.seconds.iter().map(|s| s * 1e6 / n).collect(),
                },
            )
        })
        .collect()
}

#[derive(Debug, Clone, Serialize)]
pub struct FitSummary {
    pub t_start_s: f64,
    pub t_end_s: f64,
    pub r: f64,
}

/// The coordination distribution at one vibration time (eq. 14).
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct Coordination {
    pub t_s: f64,
    pub in_trough: usize,
    pub cn50: Option<f64>,
    /// R_CN(n_p) for n_p = 0, 1, 2, ...
    pub r_cn: Vec<f64>,
    pub histogram: Vec<usize>,
}

pub fn summarise(
    cfg: &SimConfig,
    sc: &Scenario,
    rows: &[Row],
    coordination: Vec<Coordination>,
    wall_s: f64,
    interrupted: bool,
) -> Summary {
    let w = sc.sim.world();
    let d_p = sc.bead_diameter;
    let tr = &sc.trough;
    let vib: Vec<&Row> = rows.iter().filter(|r| r.t_s >= 0.0).collect();
    let t: Vec<f64> = vib.iter().map(|r| r.t_s).collect();
    let rule = rate::LinearRule::default();
    let n_c: Vec<f64> = vib.iter().map(|r| r.discharged as f64).collect();
    let (rc_per_s, rc_fit, rc_note) =
        match rate::rate_from_count(&t, &n_c, sc.n_total as f64, &rule) {
            Ok(f) => (
                Some(f.rate),
                Some(FitSummary {
                    t_start_s: f.fit.t_start,
                    t_end_s: f.fit.t_end,
                    r: f.fit.r,
                }),
                None,
            ),
            Err(e) => (None, None, Some(e.to_string())),
        };
    let h: Vec<f64> = vib.iter().map(|r| r.heap_height_mm * 1e-3).collect();
    let rc_heap_per_s = rate::rate_from_heap(
        &t,
        &h,
        cfg.fill.bulk_volume_mm3 * 1e-9,
        cfg.silo.diameter_mm * 1e-3,
        &rule,
    )
    .ok()
    .map(|f| f.rate);
    let v: Vec<f64> = vib.iter().map(|r| r.set_mean_vx_mm_s * 1e-3).collect();
    let (vcs_mm_per_s, vcs_note) = match conveyance::displacement(&t, &v)
        .and_then(|d| conveyance::conveyance_velocity(&t, &d, cfg.drive.frequency_hz))
        .and_then(|vc| {
            conveyance::steady_velocity(&vc, cfg.measures.vcs_window_s.map(|w| (w[0], w[1])))
        }) {
        Ok(s) => (Some(s.v_cs * 1e3), None),
        Err(e) => (None, Some(e.to_string())),
    };
    let fx: Vec<f64> = vib.iter().map(|r| r.set_fx_n).collect();
    let peaks = force::peaks_per_period(&t, &fx, cfg.drive.frequency_hz)
        .ok()
        .and_then(|p| force::mean_peaks(&p));
    let steps = w.step;
    Summary {
        fx_up_n: peaks.map(|p| p.0),
        fx_down_n: peaks.map(|p| p.1),
        name: cfg.run.name.clone(),
        interrupted,
        n_total: sc.n_total,
        discharged_final: sc.discharged(),
        rc_per_s,
        rc_fit,
        rc_note,
        rc_heap_per_s,
        vcs_mm_per_s,
        vcs_note,
        phi_a: tr.phi_a(d_p),
        y_h: tr.asperity_height / d_p,
        y_a: tr.tan_alpha,
        y_b: tr.tan_beta,
        coordination,
        steps,
        dt_s: w.dt,
        rayleigh_fraction: sc.sim.time_step().fraction,
        simulated_s: w.time,
        wall_s,
        real_time_factor: w.time / wall_s.max(1e-9),
        us_per_step: wall_s * 1e6 / (steps.max(1) as f64),
        threads: sc.sim.threads(),
        crowded_steps: sc.sim.crowded_steps(),
        stage_us_per_step: {
            let t = sc.sim.timers();
            let n = t.steps().max(1) as f64;
            t.table()
                .into_iter()
                .map(|(name, d)| (name.to_string(), d.as_secs_f64() * 1e6 / n))
                .collect()
        },
        thread_parts: thread_parts(&sc.sim),
    }
}

/// Writes `conveyance.csv`: the selected set's mean displacement d_x(t) (eq. 13) and the
/// conveyance velocity v_c(t) (slope of the envelope over three periods), empty cells
/// where v_c is not defined.
pub fn write_conveyance(
    path: &std::path::Path,
    cfg: &SimConfig,
    rows: &[Row],
) -> anyhow::Result<()> {
    use anyhow::Context;
    let vib: Vec<&Row> = rows.iter().filter(|r| r.t_s >= 0.0).collect();
    let t: Vec<f64> = vib.iter().map(|r| r.t_s).collect();
    let v: Vec<f64> = vib.iter().map(|r| r.set_mean_vx_mm_s * 1e-3).collect();
    let mut w = csv::Writer::from_path(path)
        .with_context(|| format!("cannot create {}", path.display()))?;
    w.write_record(["t_s", "d_x_mm", "v_c_mm_s"])?;
    if t.len() >= 2 {
        let d = conveyance::displacement(&t, &v).context("d_x")?;
        let vc =
            conveyance::conveyance_velocity(&t, &d, cfg.drive.frequency_hz).unwrap_or_default();
        let mut k = 0;
        for (ti, di) in t.iter().zip(&d) {
            // v_c samples sit at period centres; each is written on the first row at or
            // after its time
            let cell = if k < vc.len() && vc[k].t <= *ti + 1e-12 {
                k += 1;
                format!("{}", vc[k - 1].v_c * 1e3)
            } else {
                String::new()
            };
            w.write_record([format!("{ti}"), format!("{}", di * 1e3), cell])?;
        }
    }
    w.flush()
        .with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}
