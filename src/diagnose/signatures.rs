//! Signatures: what each candidate effect (and each base parameter) does to the twin's
//! measures at every operating point of a campaign. For each run the twin is made at
//! the record's operating point as commanded (the commanded sine, not the measured
//! motion: `twin::case::nominal_config`), once as the model stands and once with each
//! effect at its probe strength, over the same seeds (common random numbers), and the
//! ensemble-mean measures are read on the record's own sample times exactly as the
//! replay reads them. A signature is the difference of two such readings.
//!
//! Taking them on the commanded drive makes them a property of the bench and its
//! operating points, not of one campaign's records: every run goes through the sweep's
//! cache, so a second campaign on the same bench at the same points reuses them all.
//! Variants that change only the gauge's reading (`[sensors]`) make the same DEM runs
//! as the model without them, and are run once.

use super::effects::Effect;
use crate::record::RunRecord;
use crate::twin::compare::{self, Curve};
use crate::twin::model::ModelFile;
use crate::twin::replay::gauge_curve;
use crate::twin::runs::{self, DemOptions};
use crate::twin::{case, curve};
use anyhow::{Context, Result};
use std::collections::HashMap;

/// The measures a signature holds, in order (the twin's `rc`, `startup`, `t90`,
/// `final_height`; the rms difference is not a signed measure).
pub const SIGNED: [&str; 4] = ["rc", "startup", "t90", "final_height"];

/// One model the signatures are taken on.
#[derive(Clone)]
pub struct Variant {
    /// `nominal`, an effect's name, or `<name>@<strength>` for a confirmation.
    pub label: String,
    pub model: ModelFile,
}

impl Variant {
    /// `base` with `effect` at `strength`.
    pub fn of(base: &ModelFile, effect: &dyn Effect, strength: f64, label: String) -> Result<Self> {
        let mut model = base.clone();
        effect
            .apply(&mut model, strength)
            .with_context(|| format!("effect {} at strength {strength}", effect.info().name))?;
        Ok(Variant { label, model })
    }
}

/// The ensemble-mean measures of one variant at one run, in [`SIGNED`]'s order.
pub type Reading = [Option<f64>; 4];

/// Every variant's reading at every run: `readings[variant][run]`.
#[derive(Debug, Clone)]
pub struct Readings {
    pub labels: Vec<String>,
    pub readings: Vec<Vec<Reading>>,
    /// Per variant: what its difference from the first is multiplied by to be per probe
    /// strength (1 when it was taken at the probe; probe / strength for a signature
    /// retaken at a fitted strength, a secant).
    pub scale: Vec<f64>,
    /// Whether a variant made exactly the first variant's DEM runs (it changes only the
    /// gauge's reading): its difference from the first then holds no seed noise.
    pub same_runs: Vec<bool>,
    /// DEM runs asked for and how many of them were distinct.
    pub dem_runs: usize,
    pub distinct_runs: usize,
}

/// The drive's span the twin of `rec` covers, rounded up to a tenth of a second so
/// that campaigns whose records end a few samples apart share their runs.
fn span_of(rec: &RunRecord) -> f64 {
    rounded_span(rec.heap.last().map_or(0.0, |h| h.0))
}

fn rounded_span(t_end: f64) -> f64 {
    (t_end * 10.0 - 1e-9).ceil() / 10.0
}

/// The measured heap of a record as the comparison reads it.
fn measured(rec: &RunRecord) -> Curve {
    Curve {
        t: rec.heap.iter().map(|h| h.0).collect(),
        h: rec.heap.iter().map(|h| h.1).collect(),
    }
}

/// The ensemble mean of each measure over the seeds' curves, read on the record's
/// times (None where a seed has none).
fn reading(rec: &RunRecord, curves: &[Curve]) -> Reading {
    let raw = compare::compare_run(&measured(rec), curves, case::full_heap_mm(rec));
    let mut out = [None; 4];
    for (k, slot) in out.iter_mut().enumerate() {
        let v: Vec<f64> = raw
            .seeds
            .iter()
            .filter_map(|f| feature(f, k))
            .filter(|x| x.is_finite())
            .collect();
        if !v.is_empty() && v.len() == raw.seeds.len() {
            *slot = Some(v.iter().sum::<f64>() / v.len() as f64);
        }
    }
    out
}

fn feature(f: &curve::Features, k: usize) -> Option<f64> {
    match k {
        0 => f.rc_per_s,
        1 => f.startup_s,
        2 => f.t90_s,
        _ => f.final_mm,
    }
}

/// Runs (or takes from the cache) every variant at every record's operating point over
/// `seeds`, and reads each.
pub fn read_all(
    records: &[RunRecord],
    variants: &[Variant],
    seeds: &[u64],
    dem: &DemOptions,
) -> Result<Readings> {
    // distinct configs only: the gauge's variants share the nominal's runs
    let mut index: HashMap<String, usize> = HashMap::new();
    let mut points: Vec<(String, crate::config::SimConfig)> = Vec::new();
    let mut which: Vec<Vec<Vec<usize>>> = Vec::new();
    let mut asked = 0;
    for v in variants {
        let mut per_run = Vec::new();
        for rec in records {
            let mut per_seed = Vec::new();
            for (k, &seed) in seeds.iter().enumerate() {
                let cfg = case::nominal_config(
                    &rec.run,
                    &rec.dir.join("run.toml"),
                    &v.model,
                    seed,
                    span_of(rec),
                )
                .with_context(|| format!("the signature of {}", v.label))?;
                let key = toml::to_string(&cfg).context("serialising a signature's config")?;
                let next = points.len();
                let at = *index.entry(key).or_insert(next);
                if at == next {
                    let id = format!("sig_{}_{}_seed{}", v.label, rec.run.run.id, k + 1);
                    points.push((id.replace(['@', '/', ' '], "_"), cfg));
                }
                per_seed.push(at);
                asked += 1;
            }
            per_run.push(per_seed);
        }
        which.push(per_run);
    }
    let distinct = points.len();
    let rows = runs::run_all(points, dem)?;
    let readings = variants
        .iter()
        .zip(&which)
        .map(|(v, per_run)| {
            records
                .iter()
                .zip(per_run)
                .map(|(rec, per_seed)| {
                    let curves: Vec<Curve> = per_seed
                        .iter()
                        .map(|&i| gauge_curve(&rows[i].0, &v.model))
                        .collect();
                    reading(rec, &curves)
                })
                .collect()
        })
        .collect();
    let same_runs = which.iter().map(|w| Some(w) == which.first()).collect();
    Ok(Readings {
        scale: vec![1.0; variants.len()],
        same_runs,
        labels: variants.iter().map(|v| v.label.clone()).collect(),
        readings,
        dem_runs: asked,
        distinct_runs: distinct,
    })
}

impl Readings {
    /// Variant `v`'s reading replaced by `other`'s variant `w`, taken at `strength`
    /// where the probe is `probe`: the signature becomes the secant to that strength.
    pub fn retake(&mut self, v: usize, other: &Readings, w: usize, probe: f64, strength: f64) {
        self.readings[v] = other.readings[w].clone();
        self.same_runs[v] = other.same_runs[w];
        self.scale[v] = probe / strength;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spans_round_up_to_a_tenth() {
        assert!((rounded_span(1.23) - 1.3).abs() < 1e-12);
        assert!((rounded_span(1.2) - 1.2).abs() < 1e-12);
        assert!((rounded_span(4.999) - 5.0).abs() < 1e-12);
    }
}
