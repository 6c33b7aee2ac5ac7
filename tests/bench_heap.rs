//! The heap over the pseudo-terminals: a gauge driven to the end of its range and a heap
//! beyond what the fill can make are flagged (events, invalid stretches in `bench check`);
//! with a fill that runs out and the silo emptied between setpoints, each record starts
//! from its own empty-silo reading and checks ok, with the notebook's tables and the
//! amplitude corrected for the laser's response.

mod bench_support;

use std::sync::atomic::Ordering;

use vibrotwin::bench::simulated::SimOptions;
use vibrotwin::bench::{run_recipe, FakeOperator, RunOptions};
use vibrotwin::devices::fake::truth::{Harmonic, SimpleHeap};
use vibrotwin::record::check::check_run;
use vibrotwin::record::read_run;
use vibrotwin::record::run_toml::fill_height_mm;

/// One at a time: each spawns a host and two fake devices with 100 ms deadlines.
static ONE_AT_A_TIME: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_gauge_at_its_limit_and_a_heap_beyond_the_fill_are_flagged() {
    let _turn = ONE_AT_A_TIME.lock().await;
    let dir = tempfile::tempdir().expect("tmp");
    // A fill that never runs out and a fast heap: ~80 mm/s at 0.3 mm, 50 Hz, so the heap
    // passes the 24 mm the fill can make and the gauge's 65 mm within the hold.
    let opts = SimOptions {
        motion: Box::new(Harmonic::new(0.02, 0.01)),
        heap: Box::new(SimpleHeap::new(40.0, 10.0, 0.0)),
        seed: 3,
    };
    let (sim, bench) = bench_support::sim_with(&dir.path().join("links"), opts);
    let recipe = bench_support::recipe(&[(0.3, 50.0, 1.0)]);
    let out = dir.path().join("runs");
    bench_support::run(&sim, &bench, &recipe, &out)
        .await
        .expect("the run completes: a gauge at its limit does not stop the drive");
    let r = read_run(&out.join("test-A0.30_f50")).expect("record");
    let kinds: Vec<&str> = r.events.iter().map(|e| e.kind.as_str()).collect();
    assert!(kinds.contains(&"heap_beyond_fill"), "{kinds:?}");
    let oor = r
        .events
        .iter()
        .find(|e| e.kind == "out_of_range")
        .expect("the gauge's out-of-range is an event");
    assert!(oor.detail.starts_with("channel 1 (heap gauge)"), "{oor:?}");
    let c = check_run(&r);
    assert!(!c.ok(), "a pinned heap series is not ok");
    assert!(
        c.invalid.iter().any(|i| i.why.contains("out of range")),
        "{:?}",
        c.invalid
    );
    assert!(
        c.invalid
            .iter()
            .any(|i| i.why.contains("gauge's range limit")),
        "{:?}",
        c.invalid
    );
    assert!(
        c.invalid.iter().any(|i| i.why.contains("fill can make")),
        "{:?}",
        c.invalid
    );
    // The gauge's range caps the reading: never above its end.
    let range = r
        .run
        .scaling
        .as_ref()
        .and_then(|s| s.heap_gauge.as_ref())
        .expect("gauge scaling")
        .height_range_mm;
    let top = r.heap.iter().map(|h| h.1).fold(f64::MIN, f64::max);
    assert!(
        top <= range[1] + 0.01 && top > range[1] - 1.0,
        "{top} vs {range:?}"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn each_setpoint_starts_from_its_own_empty_silo_and_checks_ok() {
    let _turn = ONE_AT_A_TIME.lock().await;
    let dir = tempfile::tempdir().expect("tmp");
    let recipe = bench_support::recipe(&[(0.3, 50.0, 0.8), (0.3, 60.0, 0.8)]);
    assert!(recipe.procedure.empty_silo_between_setpoints);
    let cap = fill_height_mm(&recipe.fill, &recipe.silo);
    let opts = SimOptions {
        motion: Box::new(Harmonic::new(0.02, 0.01)),
        heap: Box::new(SimpleHeap::new(8.0, 10.0, 0.0).with_capacity(cap)),
        seed: 4,
    };
    let (sim, bench) = bench_support::sim_with(&dir.path().join("links"), opts);
    let out = dir.path().join("runs");
    let operator = FakeOperator::new(sim.gateway.clone());
    let asked = operator.asked.clone();
    let mut o = RunOptions::new(Box::new(operator));
    o.recipe_path = "quick.toml".into();
    let outcome = run_recipe(&bench, &recipe, &out, o).await.expect("run");
    assert_eq!(outcome.runs.len(), 2);
    assert_eq!(
        asked.load(Ordering::SeqCst),
        1,
        "asked between the setpoints"
    );
    let a = read_run(&out.join("test-A0.30_f50")).expect("first");
    let b = read_run(&out.join("test-A0.30_f60")).expect("second");
    let a_end = a.heap.last().expect("heap").1;
    assert!(a_end > 3.0, "the first setpoint made a heap: {a_end}");
    let b_start = b.heap.first().expect("heap").1;
    assert!(b_start.abs() < 0.3, "the second starts empty: {b_start}");
    for r in [&a, &b] {
        let c = check_run(r);
        assert!(c.ok(), "{}: {c:?}", r.run.run.id);
        let top = r.heap.iter().map(|h| h.1).fold(f64::MIN, f64::max);
        assert!(top <= cap * 1.01, "{top} <= {cap}");
        // The laser reads 9.5 % (50 Hz) and 13 % (60 Hz) low; corrected, it is the setpoint.
        let amp = c.amplitude.expect("amplitude");
        let measured_low = 1.0 - amp.measured_mm / amp.set_mm;
        assert!((0.07..0.16).contains(&measured_low), "{amp:?}");
        let corrected = amp.corrected_mm.expect("corrected");
        assert!((corrected / amp.set_mm - 1.0).abs() < 0.02, "{amp:?}");
        // The notebook's tables.
        let run = &r.run;
        let sensor = run.sensor.as_ref().expect("[sensor]");
        assert_eq!(sensor.displacement_time_constant_s, 0.0015);
        assert_eq!(sensor.displacement_gain, 1.0);
        assert_eq!(sensor.heap_interval_s, 0.02);
        let p = run.provenance.as_ref().expect("[provenance]");
        assert!(p.started_utc.ends_with('Z') && p.tool_version.starts_with("vibrotwin "));
        let d = run.devices.as_ref().expect("[devices]");
        assert_eq!(
            d.gateway.as_ref().map(|g| g.firmware.as_str()),
            Some("0.1.0")
        );
        assert_eq!(
            d.exciter.as_ref().and_then(|e| e.firmware.as_deref()),
            Some("1.2")
        );
        assert_eq!(run.limits.as_ref(), Some(&bench.config.limits));
        let g = run
            .scaling
            .as_ref()
            .and_then(|s| s.heap_gauge.as_ref())
            .expect("[scaling.heap_gauge]");
        assert!((g.empty_reading_mm - 30.0).abs() < 0.2, "{g:?}");
        assert_eq!(
            run.procedure.as_ref().map(|p| p.silo_emptied_before),
            Some(true)
        );
    }
    assert_eq!(b.run.procedure.as_ref().map(|p| p.setpoint), Some(2));
}
