//! `summary.json`: the numbers of a run, from its time series.

use super::record::Row;
use crate::config::SimConfig;
use crate::scenario::Scenario;
use serde::Serialize;

#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub name: String,
    pub interrupted: bool,
    pub n_total: usize,
    pub discharged_final: usize,
    /// R_c,s of eq. (9) from the linear part of N_c(t); null if no linear part was found.
    pub rc_per_s: Option<f64>,
    pub rc_fit: Option<FitSummary>,
    /// Steady conveyance velocity v_cs of the selected set.
    pub vcs_mm_per_s: Option<f64>,
    pub phi_a: f64,
    pub y_h: f64,
    pub y_a: f64,
    pub y_b: f64,
    pub steps: u64,
    pub dt_s: f64,
    pub rayleigh_fraction: f64,
    pub simulated_s: f64,
    pub wall_s: f64,
    pub real_time_factor: f64,
    pub us_per_step: f64,
    pub threads: usize,
}

#[derive(Debug, Clone, Serialize)]
pub struct FitSummary {
    pub t_start_s: f64,
    pub t_end_s: f64,
    pub r: f64,
}

pub fn summarise(
    cfg: &SimConfig,
    sc: &Scenario,
    rows: &[Row],
    wall_s: f64,
    interrupted: bool,
) -> Summary {
    let w = sc.sim.world();
    let d_p = sc.bead_diameter;
    let t = &sc.trough;
    let vib: Vec<&Row> = rows.iter().filter(|r| r.t_s >= 0.0).collect();
    let (rc_per_s, rc_fit) = rate(&vib, sc.n_total);
    let steps = w.step;
    Summary {
        name: cfg.run.name.clone(),
        interrupted,
        n_total: sc.n_total,
        discharged_final: w.removed_by(sc.discharge_sink),
        rc_per_s,
        rc_fit,
        vcs_mm_per_s: None,
        phi_a: t.phi_a(d_p),
        y_h: t.asperity_height / d_p,
        y_a: t.tan_alpha,
        y_b: t.tan_beta,
        steps,
        dt_s: w.dt,
        rayleigh_fraction: sc.sim.time_step().fraction,
        simulated_s: w.time,
        wall_s,
        real_time_factor: w.time / wall_s.max(1e-9),
        us_per_step: wall_s * 1e6 / (steps.max(1) as f64),
        threads: sc.sim.threads(),
    }
}

fn rate(_rows: &[&Row], _n_total: usize) -> (Option<f64>, Option<FitSummary>) {
    (None, None)
}
