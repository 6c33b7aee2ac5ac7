//! The diagnosis on campaigns with a known truth (configs/campaigns/hidden/, the micro
//! trough at three operating points): each hidden effect of the library is ranked first
//! (or in the first's confusable set) and applying it cuts the held-out error by half
//! (a gauge gain, a gauge lag, cross-axis motion, the silo's packing); a
//! campaign with nothing hidden, or with an effect too weak to matter, gives `nothing
//! missing`; one with an effect outside the library gives `unexplained`; and campaigns
//! made by LIGGGHTS (tests/fixtures/liggghts_micro), not by this engine, are diagnosed
//! alike; and with a known-good reference campaign, what differs from it is found. The
//! campaigns share one bench, so the first test's signatures serve them all:
//! the tests take turns (a lock) on one cache.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;

static TURN: Mutex<()> = Mutex::new(());

fn tmp() -> &'static Path {
    static DIR: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    DIR.get_or_init(|| {
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("diagnose_hidden");
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("tmp");
        dir
    })
}

fn run_ok(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_vibrotwin"))
        .env("VIBROTWIN_SWEEP_CACHE", tmp().join("cache"))
        .args(args)
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "vibrotwin {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The records of the campaign `name`, synthesised on first use.
fn records(name: &str) -> PathBuf {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let spec = root.join(format!("configs/campaigns/hidden/{name}.toml"));
    let records = tmp().join(name);
    if !records.exists() {
        run_ok(&[
            "synth",
            spec.to_str().expect("path"),
            "--out",
            records.to_str().expect("path"),
            "--quiet",
        ]);
    }
    records
}

/// Synthesises the campaign `name` and diagnoses it (with `extra` arguments); returns
/// the JSON and what was printed.
fn diagnose(name: &str, extra: &[&str]) -> (serde_json::Value, String) {
    let records = records(name);
    let out = tmp().join(format!(
        "{name}_diagnosis{}",
        extra.join("").replace(['-', ',', '/', '.'], "_")
    ));
    let mut args = vec![
        "diagnose",
        records.to_str().expect("path"),
        "--out",
        out.to_str().expect("path"),
        "--quiet",
    ];
    args.extend_from_slice(extra);
    let printed = run_ok(&args);
    let text = std::fs::read_to_string(out.join("diagnosis.json")).expect("diagnosis.json");
    (serde_json::from_str(&text).expect("json"), printed)
}

/// The hidden effect is ranked first, or is in the first's confusable set.
fn found(d: &serde_json::Value, effect: &str) -> bool {
    let Some(best) = d["ranking"].get(0) else {
        return false;
    };
    best["effect"] == effect
        || best["confusable_with"]
            .as_array()
            .is_some_and(|c| c.iter().any(|e| e == effect))
}

fn check_found_and_applied(name: &str, effect: &str) {
    let _turn = TURN.lock().unwrap_or_else(|e| e.into_inner());
    let (d, printed) = diagnose(name, &["--apply", effect]);
    assert_eq!(d["verdict"], "effect", "{name}: {printed}\n{:#}", d["fit"]);
    assert!(
        found(&d, effect),
        "{name}: {effect} not first: {:#}",
        d["ranking"]
    );
    let before = d["held_out_before"].as_f64().expect("held_out_before");
    let after = d["held_out_after"].as_f64().expect("held_out_after");
    assert!(
        after <= 0.5 * before,
        "{name}: applying {effect} took the held-out error from {before:.2} to {after:.2} only"
    );
    assert!(
        d["next_experiment"].is_object(),
        "{name}: {:#}",
        d["next_experiment"]
    );
    let model = d["apply"]["model_file"].as_str().expect("model file");
    assert!(Path::new(model).is_file());
}

#[test]
fn a_hidden_gauge_gain_is_found_and_applying_it_cuts_the_error() {
    check_found_and_applied("micro_gauge_gain", "gauge_gain");
}

#[test]
fn a_hidden_gauge_lag_is_found_and_applying_it_cuts_the_error() {
    check_found_and_applied("micro_gauge_lag", "gauge_lag");
}

#[test]
fn a_hidden_cross_axis_motion_is_found_and_applying_it_cuts_the_error() {
    check_found_and_applied("micro_cross_axis", "cross_axis_motion");
}

#[test]
fn a_hidden_silo_packing_is_found_and_applying_it_cuts_the_error() {
    check_found_and_applied("micro_silo_packing", "silo_packing");
}

#[test]
fn nothing_hidden_and_too_weak_to_matter_are_nothing_missing() {
    let _turn = TURN.lock().unwrap_or_else(|e| e.into_inner());
    for name in ["micro_none", "micro_weak"] {
        let (d, printed) = diagnose(name, &[]);
        assert_eq!(d["verdict"], "nothing missing", "{name}: {printed}");
    }
}

/// A known-good reference campaign (nothing hidden) fixes the base parameters first; the
/// campaign diagnosed against it is told what differs from it (the silo's packing), with
/// no re-tuning left to absorb it.
#[test]
fn a_reference_campaign_fixes_the_base_and_what_differs_is_found() {
    let _turn = TURN.lock().unwrap_or_else(|e| e.into_inner());
    let reference = records("micro_none");
    let (d, printed) = diagnose(
        "micro_silo_packing",
        &[
            "--reference",
            reference.to_str().expect("path"),
            "--candidates",
            "gauge_gain,gauge_offset,gauge_lag,silo_packing",
        ],
    );
    assert!(printed.contains("calibrated on"), "{printed}");
    let r = &d["reference"];
    let changed: Vec<&str> = r["calibrated"]
        .as_array()
        .expect("calibrated")
        .iter()
        .filter_map(|c| c["parameter"].as_str())
        .collect();
    assert_eq!(changed.len(), 3, "{r:#}");
    let model = r["model_file"].as_str().expect("model file");
    vibrotwin::twin::model::ModelFile::load(Some(Path::new(model)), &[])
        .expect("the calibrated model loads");
    assert!(
        d["fit"]["retuning"]
            .as_array()
            .is_some_and(|a| a.is_empty()),
        "held, not re-tuned: {:#}",
        d["fit"]["retuning"]
    );
    assert_eq!(d["verdict"], "effect", "{printed}");
    assert!(found(&d, "silo_packing"), "{:#}", d["ranking"]);
}

// docs/ADDING-AN-EFFECT.md's worked example, compiled as the page shows it: its file
// is included as a child of this file, which gives it the names it takes from
// `super` and `crate` in the library (`Effect`, `EffectInfo`, `crate::twin`).
mod twin {
    pub use vibrotwin::twin::*;
}
use vibrotwin::diagnose::effects::{Effect, EffectInfo};
#[path = "../docs/examples/inclination_error.rs"]
mod inclination_error;

/// The tutorial's steps: a campaign with the trough 6 degrees steeper than recorded is
/// `unexplained` by the library; the page's code is the file compiled here; with the new
/// effect added, the diagnosis tries it as one of its candidates.
#[test]
fn an_effect_outside_the_library_is_unexplained_until_it_is_added() {
    use vibrotwin::diagnose::{campaign, effects::LIBRARY};
    let _turn = TURN.lock().unwrap_or_else(|e| e.into_inner());
    let (d, printed) = diagnose("micro_inclination", &[]);
    assert_eq!(d["verdict"], "unexplained", "{printed}\n{:#}", d["fit"]);

    // the page's code block is the file compiled here
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let page = std::fs::read_to_string(root.join("docs/ADDING-AN-EFFECT.md")).expect("page");
    let file =
        std::fs::read_to_string(root.join("docs/examples/inclination_error.rs")).expect("example");
    assert!(
        page.contains(&format!("```rust\n{file}```")),
        "the page's code is not the file"
    );

    // the registry line: the library and the new effect
    static ADDED: inclination_error::InclinationError = inclination_error::InclinationError;
    let mut library: Vec<&'static dyn Effect> = LIBRARY.to_vec();
    library.push(&ADDED);
    let records: Vec<_> = vibrotwin::twin::replay::find_runs(&tmp().join("micro_inclination"))
        .expect("runs")
        .iter()
        .map(|r| vibrotwin::record::read_run(r).expect("record"))
        .collect();
    let model = vibrotwin::twin::model::ModelFile::load(None, &[]).expect("paper");
    let opts = vibrotwin::twin::replay::ReplayOptions {
        seeds: model.twin.seeds,
        model,
        model_origin: "paper".into(),
        out: tmp().join("tutorial"),
        motion: vibrotwin::twin::wall_motion::Settings::default(),
        sensor_default: None,
        dem: vibrotwin::twin::runs::DemOptions {
            jobs: std::thread::available_parallelism().map_or(1, |n| n.get()),
            cache_dir: tmp().join("cache"),
            progress: false,
            stop: std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false)),
        },
    };
    let (_, d, ranked) = campaign::run(&records, &opts, &library, true, 2).expect("diagnosis");
    assert!(ranked.is_some());
    // the new effect is tried like the library's: its signature taken, and ranked (or
    // reported as not visible). On this micro campaign it is not yet ranked first
    // (docs/ADDING-AN-EFFECT.md, "What the worked example shows"), so that is not
    // asserted here.
    assert!(d.candidates_tried.iter().any(|c| c == "inclination_error"));
    let fit = d.fit.as_ref().expect("fit");
    assert!(
        d.ranking.iter().any(|r| r.effect == "inclination_error")
            || fit.not_visible.iter().any(|c| c == "inclination_error"),
        "{:#?}",
        d.ranking
    );
}

#[test]
fn peer_made_campaigns_are_diagnosed_past_a_base_model_that_is_not_the_plant() {
    let turn = TURN.lock().unwrap_or_else(|e| e.into_inner());
    let (d, printed) = diagnose("liggghts_micro", &[]);
    assert_eq!(d["verdict"], "nothing missing", "LIGGGHTS alone: {printed}");
    drop(turn);
    check_found_and_applied("liggghts_micro_gauge_lag", "gauge_lag");
}
