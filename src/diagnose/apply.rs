//! `--apply EFFECT`: enable the effect, refit its strength together with the base
//! parameters, rerun the twin with the refitted model, and show the error before and
//! after, on every run and on runs held out of the fit.
//!
//! The fit is the ranking's (linear in the signatures, the strength within its bounds,
//! the base parameters under their priors); the rerun is the twin's replay of the
//! records, measured motion and all, with the refitted model written as a model file
//! (`twin --model` takes it). Held out: for each operating point, the fit is made on the
//! others and the twin of that point alone is rerun with it; its residual is the
//! held-out error. Errors are RMS z over every run and measure, each in the base
//! replay's sigma, so that before and after are in the same units.

use super::campaign::{changed_model, Ranked};
use super::effects::Effect;
use super::ranking::{self, Problem, Retuned};
use crate::record::RunRecord;
use crate::twin::model::ModelFile;
use crate::twin::replay::{self, ReplayOptions, RunTwin};
use crate::twin::report::write_whole;
use anyhow::{bail, Context, Result};
use serde::Serialize;
use std::path::Path;

/// One run's errors.
#[derive(Debug, Clone, Serialize)]
pub struct RunErrors {
    pub run: String,
    pub before: f64,
    pub after: f64,
    pub held_out_after: f64,
}

/// What applying an effect did.
#[derive(Debug, Clone, Serialize)]
pub struct Applied {
    pub effect: String,
    pub strength: f64,
    pub strength_sd: f64,
    pub base_changes: Vec<Retuned>,
    /// The refitted model file.
    pub model_file: String,
    pub error_before: f64,
    pub error_after: f64,
    pub held_out_before: f64,
    pub held_out_after: f64,
    pub runs: Vec<RunErrors>,
    /// DEM runs the reruns asked for.
    pub dem_runs: usize,
}

impl Applied {
    /// Fills the diagnosis's `--apply` fields (`error_before` and the rest) with this.
    pub fn record_into(self, d: &mut super::Diagnosis) {
        d.error_before = Some(self.error_before);
        d.error_after = Some(self.error_after);
        d.held_out_before = Some(self.held_out_before);
        d.held_out_after = Some(self.held_out_after);
        d.apply = Some(self);
    }
}

/// The residual z of `twin`'s measures at the problem's rows of run `run`, in the base
/// sigmas (None where the rerun has no value).
fn z_at(pb: &Problem, run: usize, twin: &RunTwin) -> Vec<(usize, f64)> {
    pb.rows
        .iter()
        .enumerate()
        .filter(|(_, r)| r.run == run)
        .filter_map(|(i, r)| {
            let m = twin.comparison.measure(r.measure)?;
            let (x, p) = (m.measured?, m.predicted?);
            Some((i, (x - p) / r.sigma))
        })
        .collect()
}

fn rms(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

/// The fit of `effect` (a column of the ranking's plan) and the base parameters on the
/// rows `keep` says yes to: the model it gives and its strength.
fn fitted(
    ranked: &Ranked,
    col: usize,
    model: &ModelFile,
    effect: &dyn Effect,
    keep: &dyn Fn(&ranking::Row) -> bool,
) -> Result<(ModelFile, f64, f64, Vec<Retuned>)> {
    let pb = ranked.problem.subset(keep);
    let info = effect.info();
    let Some(f) = ranking::fit_with(&pb, &pb.y(), &ranked.plan.base, Some((col, info))) else {
        bail!("the fit of {} is singular", info.name);
    };
    let changes = super::campaign::retuned(&ranked.plan.base, &f);
    let s = f.strength.unwrap_or(0.0);
    let m = changed_model(model, &changes, Some((effect, s)))?;
    Ok((m, s, f.strength_sd.unwrap_or(f64::NAN), changes))
}

/// Applies `effect`; reruns go under `out/apply/`, the model file to `out`.
#[allow(clippy::too_many_arguments)]
pub fn apply(
    effect: &dyn Effect,
    ranked: &Ranked,
    records: &[RunRecord],
    twins: &[RunTwin],
    model: &ModelFile,
    opts: &ReplayOptions,
    out: &Path,
) -> Result<Applied> {
    let info = effect.info();
    let Some(&(col, _)) = ranked
        .plan
        .candidates
        .iter()
        .find(|(_, i)| i.name == info.name)
    else {
        bail!(
            "--apply {}: the effect was not among the candidates tried",
            info.name
        );
    };
    let pb = &ranked.problem;
    let (m_all, strength, sd, changes) = fitted(ranked, col, model, effect, &|_| true)?;
    let file = out.join(format!("model_{}.toml", info.name));
    let text = toml::to_string(&m_all).context("serialising the refitted model")?;
    write_whole(&file, &text)?;
    let seeds = opts.seeds;
    let mut dem_runs = records.len() * seeds;

    let rerun = |m: &ModelFile, recs: &[RunRecord], sub: &str| -> Result<Vec<RunTwin>> {
        let o = ReplayOptions {
            model: m.clone(),
            model_origin: format!("{} (refitted)", m.name),
            out: out.join("apply").join(sub),
            ..opts.clone()
        };
        replay::replay(recs, &o).with_context(|| format!("rerunning the twin ({sub})"))
    };
    let after = rerun(&m_all, records, "all")?;
    let mut before_z = vec![f64::NAN; pb.rows.len()];
    for (i, r) in pb.rows.iter().enumerate() {
        before_z[i] = r.z;
    }
    let mut after_z = vec![f64::NAN; pb.rows.len()];
    for (r, t) in after.iter().enumerate() {
        for (i, z) in z_at(pb, r, t) {
            after_z[i] = z;
        }
    }
    let mut held_z = vec![f64::NAN; pb.rows.len()];
    for (p, rec) in records.iter().enumerate() {
        let (m_p, ..) = fitted(ranked, col, model, effect, &|row| row.run != p)?;
        let t = rerun(
            &m_p,
            std::slice::from_ref(rec),
            &format!("held_out_{}", rec.run.run.id),
        )?;
        dem_runs += seeds;
        if let Some(t) = t.first() {
            for (i, z) in z_at(pb, p, t) {
                held_z[i] = z;
            }
        }
    }
    let of = |z: &[f64], keep: &dyn Fn(usize) -> bool| -> f64 {
        let v: Vec<f64> = (0..z.len())
            .filter(|&i| keep(i) && z[i].is_finite())
            .map(|i| z[i])
            .collect();
        rms(&v)
    };
    let runs = twins
        .iter()
        .enumerate()
        .map(|(r, t)| {
            let mine = |i: usize| pb.rows[i].run == r;
            RunErrors {
                run: t.id.clone(),
                before: of(&before_z, &mine),
                after: of(&after_z, &mine),
                held_out_after: of(&held_z, &mine),
            }
        })
        .collect();
    Ok(Applied {
        effect: info.name.into(),
        strength,
        strength_sd: sd,
        base_changes: changes,
        model_file: file.display().to_string(),
        error_before: of(&before_z, &|_| true),
        error_after: of(&after_z, &|_| true),
        held_out_before: of(&before_z, &|i| held_z[i].is_finite()),
        held_out_after: of(&held_z, &|_| true),
        runs,
        dem_runs,
    })
}
