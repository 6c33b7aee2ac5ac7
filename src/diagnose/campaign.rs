//! The diagnosis of a campaign from its replay to its ranking: which variants of the
//! model are run (the model as it stands, each base parameter and each candidate at its
//! probe strength), their signatures, the fit and the next experiment; and, with a
//! reference campaign, the calibration of the base parameters on it first.

use super::effects::{base::BASE, Effect, EffectInfo};
use super::next::{self, NextExperiment};
use super::ranking::{self, Problem, Ranking, Retuned};
use super::signatures::{self, Readings, Variant};
use crate::record::RunRecord;
use crate::twin::model::ModelFile;
use crate::twin::replay::RunTwin;
use crate::twin::runs::DemOptions;
use anyhow::{bail, Context, Result};

/// The variants to run: the model as it stands first, then (with `retune`) the base
/// parameters, then the candidates; and which column of the problem each of the latter
/// two is.
pub struct Plan {
    pub variants: Vec<Variant>,
    /// The candidate effects themselves, in the order of `candidates`.
    pub effects: Vec<&'static dyn Effect>,
    pub base: Vec<(usize, EffectInfo)>,
    pub candidates: Vec<(usize, EffectInfo)>,
}

impl Plan {
    pub fn new(
        model: &ModelFile,
        retune: bool,
        candidates: &[&'static dyn Effect],
    ) -> Result<Plan> {
        let mut variants = vec![Variant {
            label: "nominal".into(),
            model: model.clone(),
        }];
        let mut base = Vec::new();
        if retune {
            for e in BASE {
                let i = e.info();
                base.push((variants.len() - 1, i));
                variants.push(Variant::of(model, *e, i.probe, i.name.into())?);
            }
        }
        let mut cands = Vec::new();
        for e in candidates {
            let i = e.info();
            cands.push((variants.len() - 1, i));
            variants.push(Variant::of(model, *e, i.probe, i.name.into())?);
        }
        Ok(Plan {
            effects: candidates.to_vec(),
            variants,
            base,
            candidates: cands,
        })
    }

    /// DEM runs the signatures ask for at most (variants that change only the gauge's
    /// reading share the nominal's; cached runs cost nothing).
    pub fn dem_runs(&self, records: usize, seeds: usize) -> usize {
        let dem_variants = self
            .variants
            .iter()
            .filter(|v| {
                let mut m = v.model.clone();
                m.sensors = Default::default();
                let mut n = self.variants[0].model.clone();
                n.sensors = Default::default();
                v.label == "nominal" || m != n
            })
            .count();
        dem_variants * records * seeds
    }
}

/// The ensemble's first `n` seeds (the replay's own: common random numbers).
pub fn seeds(model: &ModelFile, n: usize) -> Vec<u64> {
    (0..n).map(|k| model.twin.seed_k(k)).collect()
}

/// How many of the leading candidates have their signature retaken at the fitted
/// strength.
pub const RETAKEN: usize = 3;

/// The strength a candidate fitted at `fitted` has its signature retaken at: the nearest
/// of the probe's multiples by powers of sqrt(2), with the fitted sign, within the
/// bounds. On a grid, so that another campaign on the same bench (or the same one with
/// other options) whose fit lands near it finds those runs in the cache; a factor of
/// sqrt(2) at most from the fit, so the secant is still taken where the fit is. None for
/// a strength fitted to zero (nothing to retake).
pub fn retake_strength(info: &EffectInfo, fitted: f64) -> Option<f64> {
    if fitted == 0.0 || !fitted.is_finite() || info.probe == 0.0 {
        return None;
    }
    let steps = (2.0 * (fitted / info.probe).abs().log2()).round();
    let sign = if (fitted > 0.0) == (info.probe > 0.0) {
        1.0
    } else {
        -1.0
    };
    let s = sign * info.probe * 2f64.powf(steps / 2.0);
    let s = s.clamp(info.bounds.0, info.bounds.1);
    (s != 0.0).then_some(s)
}

/// The library effects a plan's candidates are (by name), for retaking signatures.
fn candidates_of(plan: &Plan) -> &[&'static dyn Effect] {
    &plan.effects
}

/// Everything the ranking made, for the report and for `--apply`.
pub struct Ranked {
    pub plan: Plan,
    pub readings: Readings,
    pub problem: Problem,
    pub ranking: Ranking,
    pub next: Option<NextExperiment>,
}

/// Signatures, fit, ranking and next experiment of a replayed campaign.
pub fn rank(
    records: &[RunRecord],
    twins: &[RunTwin],
    plan: Plan,
    signature_seeds: &[u64],
    dem: &DemOptions,
) -> Result<Ranked> {
    let mut readings = signatures::read_all(records, &plan.variants, signature_seeds, dem)
        .context("the candidates' signatures")?;
    let mut problem = Problem::build(twins, &readings, signature_seeds.len());
    if problem.rows.is_empty() {
        bail!("no run of the campaign has a measure both measured and predicted to fit");
    }
    let Some(mut ranking) = ranking::rank(&problem, &plan.base, &plan.candidates) else {
        bail!("the fit's equations are singular: the signatures are degenerate");
    };
    // The confirmation: the leading candidates whose fitted strength is far from the
    // probe have their signature retaken at that strength (the secant replaces the
    // tangent; the measures are not linear in a strength) and all are ranked again.
    let retake: Vec<(usize, f64)> = ranking
        .ranking
        .iter()
        .filter(|r| r.significant)
        .take(RETAKEN)
        .filter_map(|r| {
            let (col, info) = plan.candidates.iter().find(|(_, i)| i.name == r.effect)?;
            let s = retake_strength(info, r.strength)?;
            (s != info.probe).then_some((*col, s))
        })
        .collect();
    if !retake.is_empty() {
        let mut vars = vec![plan.variants[0].clone()];
        for &(col, s) in &retake {
            let v = &plan.variants[col + 1];
            let e = super::effects::find(candidates_of(&plan), &v.label)?;
            vars.push(Variant::of(
                &plan.variants[0].model,
                e,
                s,
                format!("{}@{s:.4}", v.label),
            )?);
        }
        let again = signatures::read_all(records, &vars, signature_seeds, dem)
            .context("the leading candidates' signatures at their fitted strengths")?;
        for (k, &(col, s)) in retake.iter().enumerate() {
            let probe = plan
                .candidates
                .iter()
                .find(|c| c.0 == col)
                .map_or(s, |c| c.1.probe);
            readings.retake(col + 1, &again, k + 1, probe, s);
        }
        problem = Problem::build(twins, &readings, signature_seeds.len());
        if let Some(r) = ranking::rank(&problem, &plan.base, &plan.candidates) {
            ranking = r;
        }
    }
    // the best and what it is confused with, at their fitted strengths
    let next = match (ranking.verdict.as_str(), ranking.ranking.first()) {
        ("nothing missing", _) | (_, None) => None,
        (_, Some(best)) => {
            let mut names = vec![best.effect.clone()];
            names.extend(best.confusable_with.iter().cloned());
            let chosen: Vec<(usize, EffectInfo, f64)> = names
                .iter()
                .filter_map(|n| {
                    let (col, info) = plan.candidates.iter().find(|(_, i)| i.name == n)?;
                    let r = ranking.ranking.iter().find(|r| &r.effect == n)?;
                    // a candidate fitted to zero would show nothing: take its probe
                    let s = if r.strength == 0.0 {
                        info.probe
                    } else {
                        r.strength
                    };
                    Some((col + 1, *info, s))
                })
                .collect();
            next::suggest(twins, &readings, &chosen)
        }
    };
    Ok(Ranked {
        plan,
        readings,
        problem,
        ranking,
        next,
    })
}

/// `model` with the base parameters changed by `changes` (in [`BASE`]'s order, those
/// given) and `effect` at `strength` added.
pub fn changed_model(
    model: &ModelFile,
    changes: &[Retuned],
    effect: Option<(&dyn Effect, f64)>,
) -> Result<ModelFile> {
    let mut m = model.clone();
    for c in changes {
        let Some(e) = BASE.iter().find(|e| e.info().name == c.parameter) else {
            bail!("no base parameter '{}'", c.parameter);
        };
        e.apply(&mut m, c.change)
            .with_context(|| format!("re-tuning {} by {:+.4}", c.parameter, c.change))?;
    }
    if let Some((e, s)) = effect {
        e.apply(&mut m, s)
            .with_context(|| format!("{} at strength {s}", e.info().name))?;
        m.name = format!("{}+{}", model.name, e.info().name);
    }
    m.notes = format!(
        "{}; refitted by vibrotwin diagnose: {}{}",
        model.notes,
        changes
            .iter()
            .map(|c| format!("{} {:+.4}", c.parameter, c.change))
            .collect::<Vec<_>>()
            .join(", "),
        effect.map_or(String::new(), |(e, s)| format!(
            ", {} {s:.5}",
            e.info().name
        ))
    );
    Ok(m)
}

/// The base parameters' changes of a fit, named.
pub fn retuned(base: &[(usize, EffectInfo)], f: &ranking::Fitted) -> Vec<Retuned> {
    base.iter()
        .zip(f.base.iter().zip(&f.base_sd))
        .map(|((_, i), (c, sd))| Retuned {
            parameter: i.name.into(),
            change: *c,
            sd: *sd,
        })
        .collect()
}

/// Calibrates the base parameters on a reference campaign's replay: the model with them
/// re-tuned (no candidate), and the changes.
pub fn calibrate(
    records: &[RunRecord],
    twins: &[RunTwin],
    model: &ModelFile,
    signature_seeds: &[u64],
    dem: &DemOptions,
) -> Result<(ModelFile, Vec<Retuned>)> {
    let plan = Plan::new(model, true, &[])?;
    let readings = signatures::read_all(records, &plan.variants, signature_seeds, dem)
        .context("the base parameters' signatures on the reference")?;
    let problem = Problem::build(twins, &readings, signature_seeds.len());
    let Some(f) = ranking::fit_with(&problem, &problem.y(), &plan.base, None) else {
        bail!("the reference's fit is singular");
    };
    let changes = retuned(&plan.base, &f);
    let m = changed_model(model, &changes, None)?;
    Ok((m, changes))
}

/// The whole diagnosis of replayable records: the twin's replay, where it fails, and
/// (with candidates) the ranking. The CLI's `diagnose` and the tests call this.
pub fn run(
    records: &[RunRecord],
    opts: &crate::twin::replay::ReplayOptions,
    candidates: &[&'static dyn Effect],
    retune: bool,
    signature_seeds: usize,
) -> Result<(Vec<RunTwin>, super::Diagnosis, Option<Ranked>)> {
    let twins = crate::twin::replay::replay(records, opts)?;
    let mut d = super::diagnose(&twins);
    if candidates.is_empty() {
        return Ok((twins, d, None));
    }
    let sig_seeds = seeds(&opts.model, signature_seeds.clamp(1, opts.seeds.max(1)));
    let plan = Plan::new(&opts.model, retune, candidates)?;
    let r = rank(records, &twins, plan, &sig_seeds, &opts.dem)?;
    d.verdict = r.ranking.verdict.clone();
    d.summary = r.ranking.summary.clone();
    d.candidates_tried = candidates
        .iter()
        .map(|c| c.info().name.to_string())
        .collect();
    d.ranking = r.ranking.ranking.clone();
    d.next_experiment = r.next.clone();
    d.fit = Some(r.ranking.clone());
    Ok((twins, d, Some(r)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info(probe: f64, bounds: (f64, f64)) -> EffectInfo {
        EffectInfo {
            name: "x",
            title: "x",
            mechanism: "x",
            strength: "x",
            probe,
            bounds,
            isolate: "x",
            prior_sd: None,
        }
    }

    #[test]
    fn retakes_land_on_the_probe_s_sqrt2_grid_within_bounds() {
        let i = info(0.1, (-1.0, 1.0));
        let at = |s: f64| retake_strength(&i, s).expect("a strength");
        // near the probe: the probe itself (no retake needed)
        assert_eq!(at(0.11), 0.1);
        // two nearby fits share one grid point, so one set of runs serves both
        assert_eq!(at(0.19), at(0.21));
        assert!((at(0.2) - 0.2).abs() < 1e-12);
        assert!((at(0.14) - 0.1 * 2f64.sqrt()).abs() < 1e-12);
        // the sign is the fit's, the grid point never more than sqrt(2) from the fit
        assert!((at(-0.05) + 0.05).abs() < 1e-12);
        for f in [0.013, 0.07, 0.33, 0.8, -0.4] {
            let r = at(f) / f;
            assert!(
                (2f64.powf(-0.25)..=2f64.powf(0.25)).contains(&r),
                "{f}: {r}"
            );
        }
        // bounds hold, zero has nothing to retake
        assert_eq!(at(5.0), 1.0);
        assert_eq!(retake_strength(&i, 0.0), None);
        assert_eq!(retake_strength(&info(0.1, (0.0, 1.0)), -0.3), None);
    }
}
