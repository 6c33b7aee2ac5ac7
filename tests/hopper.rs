//! The angle-of-repose test on a tiny hopper (250 beads, 0.65 s simulated, two runs side
//! by side): the hopper empties; with rolling friction 0.1 the pile comes to rest at an
//! angle; without rolling friction it is flatter (at this size the beads roll apart and
//! leave no flank at all).

use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use vibrotwin::hopper::run::{self, HopperSummary};
use vibrotwin::runner::RunOptions;

const AOR: &str = include_str!("../configs/aor.toml");

/// 250 beads poured in 0.04 s, 0.06 s to settle; the 0.45 s lift and 0.1 s after it.
fn run_tiny(out: &Path, rolling: f64) -> HopperSummary {
    let overrides: Vec<String> = [
        "fill.count=250".to_string(),
        "time.generation_s=0.1".into(),
        "time.vibration_s=0.55".into(),
        "run.threads=1".into(),
        format!("contact.rolling_friction_pp={rolling}"),
        format!("contact.rolling_friction_pw={rolling}"),
    ]
    .into();
    let cfg = vibrotwin::config::from_str(AOR, "aor.toml", &overrides).expect("valid config");
    let opts = RunOptions {
        out: out.to_path_buf(),
        progress: false,
        stop: Arc::new(AtomicBool::new(false)),
        rrd: None,
        checkpoint_every_s: None,
        stop_at_s: None,
        resume_threads: None,
    };
    run::run(&cfg, &opts).expect("the hopper test runs")
}

#[test]
fn the_hopper_empties_into_a_pile_whose_angle_follows_rolling_friction() {
    let dir = std::env::temp_dir().join(format!("vt-hopper-{}", std::process::id()));
    let (free, rolling) = std::thread::scope(|s| {
        let a = s.spawn(|| run_tiny(&dir.join("mu_r0"), 0.0));
        let b = s.spawn(|| run_tiny(&dir.join("mu_r0.1"), 0.1));
        (a.join().expect("mu_r 0"), b.join().expect("mu_r 0.1"))
    });
    for (s, name) in [(&free, "mu_r 0"), (&rolling, "mu_r 0.1")] {
        eprintln!(
            "{name}: angle {:?} deg, pile {:?} mm, {} left, emptied at {:?} s, {:.1} s",
            s.aor_deg, s.pile_height_mm, s.in_hopper_final, s.emptied_at_s, s.wall_s
        );
    }
    for (s, name) in [(&free, "mu_r 0"), (&rolling, "mu_r 0.1")] {
        assert_eq!(s.n_total, 250, "{name}");
        assert_eq!(s.in_hopper_final, 0, "{name}: the hopper must empty: {s:?}");
        assert!(s.emptied_at_s.is_some_and(|t| t > 0.0), "{name}: {s:?}");
    }
    // rolling friction holds a pile: a few beads high, at a few to a few tens of degrees,
    // at rest
    let a1 = rolling
        .aor_deg
        .unwrap_or_else(|| panic!("mu_r 0.1: no angle: {rolling:?}"));
    assert!((3.0..45.0).contains(&a1), "mu_r 0.1: angle {a1}");
    let h = rolling.pile_height_mm.expect("a height");
    assert!((1.0..5.0).contains(&h), "mu_r 0.1: pile {h} mm");
    assert!(
        rolling.mean_speed_final_mm_s < 5.0,
        "mu_r 0.1: not at rest: {rolling:?}"
    );
    // without it the beads roll apart on the floor: no flank, or a much flatter one
    // (at 250 beads on this machine: no flank, beads still rolling at 25 mm/s)
    if let Some(a0) = free.aor_deg {
        assert!(
            a1 > a0 + 3.0,
            "rolling friction 0.1 must steepen the pile: {a1:.1} against {a0:.1} deg at 0"
        );
    }
    // the files the run leaves
    let pile = std::fs::read_to_string(dir.join("mu_r0/pile.csv")).expect("pile.csv");
    assert_eq!(pile.lines().count(), 251, "a header and one line a bead");
    let summary = std::fs::read_to_string(dir.join("mu_r0/summary.json")).expect("summary");
    let v: serde_json::Value = serde_json::from_str(&summary).expect("json");
    assert_eq!(v["aor_deg"].as_f64(), free.aor_deg);
    assert_eq!(v["n_total"].as_u64(), Some(250));
    assert!(dir.join("mu_r0.1/flanks.csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
