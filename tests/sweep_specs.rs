//! The studies in configs/studies load and give valid configs with the intended points
//! (a spec that rots fails here, not at the start of a long study).

use std::path::Path;
use vibrotwin::sweep::spec::Study;

fn study(name: &str) -> anyhow::Result<Study> {
    Study::load(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("configs/studies")
            .join(name),
    )
}

#[test]
fn the_l16_study_sets_the_three_factors_per_row() {
    let s = study("orthogonal_L16.toml").expect("loads");
    let p = s.configs(&[]).expect("valid configs");
    assert_eq!(p.len(), 16);
    assert_eq!(p[13].id, "run14");
    let c = &p[13].config.contact;
    let v = |k: &str| c.pairs.get(k).and_then(|v| v.as_float());
    assert_eq!(
        (v("restitution_pw"), v("friction_pp"), v("friction_pw")),
        (Some(0.9), Some(0.9), Some(0.9))
    );
    assert_eq!(
        (v("rolling_friction_pp"), v("rolling_friction_pw")),
        (Some(0.10), Some(0.10))
    );
    assert_eq!(v("restitution_pp"), Some(0.9), "e_pp stays the base's");
    assert_eq!(p[13].config.time.vibration_s, 10.0);
    assert!(s.points[13]
        .inputs
        .contains(&("paper_rc_per_s".into(), "0.053".into())));
}

#[test]
fn the_trends_study_has_both_series() {
    let s = study("asperity_trends.toml").expect("loads");
    let p = s.configs(&[]).expect("valid configs");
    assert_eq!(p.len(), 8);
    let t = &p[3].config.trough;
    assert_eq!(
        (p[3].id.as_str(), t.asperity_height_mm, t.tan_alpha),
        ("yh0.8", Some(0.4), Some(0.2))
    );
    assert_eq!(p[7].config.trough.tan_alpha, Some(0.5));
    assert_eq!(p[7].config.time.vibration_s, 2.0);
}

#[test]
fn the_throughput_study_is_four_operating_points_by_two_seeds() {
    let s = study("throughput_mini.toml").expect("loads");
    let p = s.configs(&[]).expect("valid configs");
    assert_eq!(p.len(), 8);
    let ops: Vec<(f64, f64, u64)> = p
        .iter()
        .map(|x| {
            (
                x.config.drive.amplitude_mm,
                x.config.drive.frequency_hz,
                x.config.run.seed,
            )
        })
        .collect();
    assert_eq!(ops[0], (0.30, 50.0, 32452843));
    assert_eq!(ops[1], (0.30, 50.0, 15485867));
    assert_eq!(ops[7], (0.30, 40.0, 15485867));
    assert!(p
        .iter()
        .all(|x| x.config.time.vibration_s == 5.0 && x.config.fill.count == 300));
}

#[test]
fn the_liggghts_studies_compare_with_the_peer_curves() {
    let s = study("liggghts_mini.toml").expect("loads");
    assert_eq!(s.configs(&[]).expect("valid").len(), 1);
    let r = s.reference.expect("a reference");
    assert!(r.curve.len() > 10 && r.windows_s == [[1.0, 4.0]]);
    // the paper case's reference lies in shared/, beside the repository
    let shared = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/bench/liggghts/paper_case_discharge.csv");
    match study("liggghts_paper.toml") {
        Ok(s) => assert_eq!(s.reference.expect("a reference").windows_s.len(), 2),
        Err(e) => {
            assert!(!shared.exists(), "{e:#}");
            assert!(
                format!("{e:#}").contains("paper_case_discharge.csv"),
                "{e:#}"
            );
        }
    }
}
