//! The ranking on problems made by hand, where the answer is known: a residual that is
//! one candidate's signature, one that re-tuning absorbs, one that is noise, one that no
//! candidate can make.

use super::{rank, Problem, Row};
use crate::diagnose::effects::EffectInfo;

fn info(name: &'static str, probe: f64, bounds: (f64, f64), prior_sd: Option<f64>) -> EffectInfo {
    EffectInfo {
        name,
        title: name,
        mechanism: "",
        strength: "",
        probe,
        bounds,
        isolate: "",
        prior_sd,
    }
}

/// 12 residuals (3 runs x 4 measures); columns: one base parameter, then three
/// candidates with distinct shapes, the third nearly the second.
/// Columns of a problem with their infos.
type Columns = Vec<(usize, EffectInfo)>;

fn problem(y: &[f64]) -> (Problem, Columns, Columns) {
    let n = y.len();
    let base: Vec<f64> = (0..n).map(|i| if i % 4 == 0 { 2.0 } else { 0.0 }).collect();
    let a: Vec<f64> = (0..n).map(|i| [0.0, 3.0, 3.0, 0.0][i % 4]).collect();
    let b: Vec<f64> = (0..n)
        .map(|i| [1.0, 0.0, 0.0, 4.0][i % 4] * (1 + i / 4) as f64)
        .collect();
    let c: Vec<f64> = b
        .iter()
        .enumerate()
        .map(|(i, v)| v * 1.02 + 0.05 * (i % 2) as f64)
        .collect();
    let rows = (0..n)
        .map(|i| Row {
            run: i / 4,
            run_id: format!("r{}", i / 4),
            measure: ["rc", "startup", "t90", "final_height"][i % 4],
            sigma: 1.0,
            z: y[i],
        })
        .collect();
    let pb = Problem {
        rows,
        columns: vec![base, a, b, c],
        noise: vec![vec![0.1; n]; 4],
        labels: vec!["mu_s".into(), "a".into(), "b".into(), "c".into()],
    };
    (
        pb,
        vec![(0, info("mu_s", -0.2, (-0.7, 0.4), Some(0.2)))],
        vec![
            (1, info("a", 1.0, (0.0, 10.0), None)),
            (2, info("b", 1.0, (-10.0, 10.0), None)),
            (3, info("c", 1.0, (-10.0, 10.0), None)),
        ],
    )
}

/// A fixed, small "noise" (deterministic, unit-ish scale, no structure).
fn noise(i: usize) -> f64 {
    [
        0.3, -0.5, 0.2, 0.4, -0.1, -0.6, 0.5, 0.1, -0.3, 0.6, -0.2, -0.4,
    ][i % 12]
}

#[test]
fn a_candidates_own_signature_is_ranked_first_with_its_strength() {
    let y: Vec<f64> = (0..12)
        .map(|i| 2.5 * [0.0, 3.0, 3.0, 0.0][i % 4] + noise(i))
        .collect();
    let (pb, base, cands) = problem(&y);
    let r = rank(&pb, &base, &cands).expect("fits");
    assert_eq!(r.verdict, "effect", "{}", r.summary);
    assert_eq!(r.ranking[0].effect, "a");
    assert!(
        (r.ranking[0].strength - 2.5).abs() < 0.2,
        "{:?}",
        r.ranking[0]
    );
    assert!(r.ranking[0].share_explained > 0.9);
    let [lo, hi] = r.ranking[0].interval;
    assert!(lo < 2.5 && 2.5 < hi);
    assert!(r.ranking[0].confusable_with.is_empty());
}

#[test]
fn nearly_equal_signatures_are_reported_as_confusable() {
    let y: Vec<f64> = (0..12)
        .map(|i| 1.5 * [1.0, 0.0, 0.0, 4.0][i % 4] * (1 + i / 4) as f64 + noise(i))
        .collect();
    let (pb, base, cands) = problem(&y);
    let r = rank(&pb, &base, &cands).expect("fits");
    assert_eq!(r.verdict, "effect", "{}", r.summary);
    let best = &r.ranking[0];
    assert!(best.effect == "b" || best.effect == "c");
    let other = if best.effect == "b" { "c" } else { "b" };
    assert_eq!(best.confusable_with, vec![other.to_string()]);
}

#[test]
fn what_re_tuning_absorbs_is_nothing_missing() {
    // a shift of the first measure only: the base parameter's shape
    let y: Vec<f64> = (0..12)
        .map(|i| if i % 4 == 0 { 1.6 } else { 0.0 } + 0.5 * noise(i))
        .collect();
    let (pb, base, cands) = problem(&y);
    let r = rank(&pb, &base, &cands).expect("fits");
    assert_eq!(r.verdict, "nothing missing", "{}", r.summary);
    assert!(r.chi2_retuned < r.chi2_as_is);
    assert!(
        (r.retuning[0].change - (-0.16)).abs() < 0.08,
        "{:?}",
        r.retuning
    );
}

#[test]
fn noise_alone_is_nothing_missing() {
    let y: Vec<f64> = (0..12).map(noise).collect();
    let (pb, base, cands) = problem(&y);
    assert_eq!(
        rank(&pb, &base, &cands).expect("fits").verdict,
        "nothing missing"
    );
}

#[test]
fn a_shape_no_candidate_makes_is_unexplained() {
    // alternating signs run to run on the timing measures: nothing in the library
    let y: Vec<f64> = (0..12)
        .map(|i| [0.0, 5.0, -5.0, 0.0][i % 4] * if (i / 4) % 2 == 0 { 1.0 } else { -1.0 })
        .collect();
    let (pb, base, cands) = problem(&y);
    let r = rank(&pb, &base, &cands).expect("fits");
    assert_eq!(r.verdict, "unexplained", "{}", r.summary);
    assert!(!r.left.is_empty());
}

#[test]
fn a_strength_past_its_bound_is_held_there() {
    // candidate a may not be negative: the residual is a's shape with the wrong sign
    let y: Vec<f64> = (0..12)
        .map(|i| -2.0 * [0.0, 3.0, 3.0, 0.0][i % 4])
        .collect();
    let (pb, base, cands) = problem(&y);
    let r = rank(&pb, &base, &cands).expect("fits");
    let a = r.ranking.iter().find(|c| c.effect == "a").expect("ranked");
    assert_eq!(a.strength, 0.0);
    assert!(a.at_bound && a.share_explained < 1e-9);
    assert_ne!(r.verdict, "effect");
}

#[test]
fn a_signature_inside_its_seed_noise_is_not_ranked() {
    let y: Vec<f64> = (0..12).map(noise).collect();
    let (mut pb, base, cands) = problem(&y);
    pb.columns[1] = vec![0.01; 12];
    let r = rank(&pb, &base, &cands).expect("fits");
    assert!(r.not_visible.contains(&"a".to_string()));
    assert!(r.ranking.iter().all(|c| c.effect != "a"));
}
