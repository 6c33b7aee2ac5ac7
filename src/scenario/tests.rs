//! Short runs of the mini case with the engine knobs of the diagnosis's candidate
//! effects: each changes the run when on, and leaves it to the bit when off.

use crate::config::{from_str, SimConfig, EMBEDDED_MINI};

/// The mini case cut to 30 beads, 0.05 s of fill and 0.05 s of drive, with `set`.
fn short(set: &[&str]) -> SimConfig {
    let mut o: Vec<String> = [
        "fill.count=30",
        "time.generation_s=0.05",
        "time.vibration_s=0.05",
        "measures.coordination_times_s=[]",
    ]
    .map(String::from)
    .to_vec();
    o.extend(set.iter().map(|s| s.to_string()));
    from_str(EMBEDDED_MINI, "mini", &o).expect("valid")
}

/// The run's timeseries.csv and every bead's final position (bits).
fn run(c: &SimConfig) -> (String, Vec<u64>) {
    let dir = tempfile::tempdir().expect("tempdir");
    let opts = crate::runner::RunOptions {
        out: dir.path().to_path_buf(),
        progress: false,
        stop: Default::default(),
        checkpoint_every_s: None,
        stop_at_s: None,
        rrd: None,
        resume_threads: None,
    };
    let sc = super::build(c).expect("builds");
    crate::runner::run(c, sc, &opts).expect("runs");
    let ts = std::fs::read_to_string(dir.path().join("timeseries.csv")).expect("timeseries");
    let sc = {
        // the final state, from a second identical build run to the end
        let mut sc = super::build(c).expect("builds");
        sc.sim.run_until(sc.end_time).expect("runs");
        sc
    };
    let pos = sc
        .sim
        .world()
        .particles
        .pos
        .iter()
        .flat_map(|p| [p.x, p.y, p.z].map(f64::to_bits))
        .collect();
    (ts, pos)
}

#[test]
fn cross_axis_motion_moves_the_trough_across_and_changes_the_run() {
    let plain = run(&short(&[]));
    // fractions 0 with a phase: no section as far as the run goes
    let zero = short(&[
        "drive.cross_axis.normal_fraction=0.0",
        "drive.cross_axis.phase_deg=30.0",
    ]);
    assert_eq!(
        run(&zero),
        plain,
        "a zero cross-axis motion changed the run"
    );
    let tilted = short(&[
        "drive.cross_axis.normal_fraction=0.3",
        "drive.cross_axis.phase_deg=90.0",
    ]);
    // the trough's motion: z = 0.3 x(t - 5 ms), a quarter period late
    let sc = super::build(&tilted).expect("builds");
    let body = sc.sim.world().bodies.iter().find(|b| b.name == "trough");
    let m = &body.expect("a trough body").motion;
    let t = sc.vibration_start + 0.0123;
    let late = m.displacement(t - 0.005).x;
    assert!((m.displacement(t).z - 0.3 * late).abs() < 1e-15);
    assert!(late.abs() > 0.1e-3);
    assert_eq!(m.displacement(t).y, 0.0);
    let (ts, pos) = run(&tilted);
    assert_ne!(ts, plain.0, "the timeseries did not change");
    assert_ne!(pos, plain.1, "the beads ended where they did without it");
}

#[test]
fn side_wall_friction_changes_the_run_and_the_floor_s_values_change_nothing() {
    let plain = run(&short(&[]));
    // a third material with the _pw values: the same contacts to the bit
    let same = short(&["contact.side_walls.friction=0.8"]);
    assert_eq!(
        run(&same),
        plain,
        "side walls with the floor's values changed the run"
    );
    let slick = short(&["contact.side_walls.friction=0.05"]);
    let (ts, pos) = run(&slick);
    assert_ne!(ts, plain.0, "the timeseries did not change");
    assert_ne!(pos, plain.1, "the beads ended where they did without it");
}
