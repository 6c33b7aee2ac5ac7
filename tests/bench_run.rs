//! A full recorded bench run against the simulated devices, over real ptys with the
//! real serial, Modbus and gateway stacks, read back with the run-record reader.

mod bench_support;

use vibrotwin::record::check::{check_run, Ending};
use vibrotwin::record::read_run;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn full_run_records_every_setpoint() {
    let dir = tempfile::tempdir().expect("tmp");
    let (sim, bench) = bench_support::sim(&dir.path().join("links"));
    let recipe = bench_support::recipe(&[(0.3, 50.0, 0.6), (0.2, 60.0, 0.3)]);
    let out = dir.path().join("runs");
    let outcome = bench_support::run(&sim, &bench, &recipe, &out)
        .await
        .expect("run");
    assert_eq!(outcome.runs.len(), 2);
    assert_eq!(outcome.ended_early, None);
    assert!(!sim.exciter.state().running, "drive off at the end");

    let r = read_run(&out.join("test-A0.30_f50")).expect("valid record");
    assert_eq!(r.run.drive.amplitude_mm, 0.3);
    assert!(r.gaps.is_empty(), "no gaps: {:?}", r.gaps);
    let kinds: Vec<&str> = r.events.iter().map(|e| e.kind.as_str()).collect();
    assert_eq!(
        kinds,
        ["drive_on", "ramp_up_done", "ramp_down", "drive_off"]
    );
    // 5 kHz for ramp up (0.15 s) + hold (0.6 s) + ramp down (0.15 s), with slack for ticks.
    let n = r.displacement.len();
    assert!((4000..6500).contains(&n), "{n} displacement rows");
    // Amplitude in the hold: 0.3 mm seen through the 1.5 ms sensor lag (×0.905 at 50 Hz).
    let hold_from = r.events[1].t_s + 0.05;
    let hold_to = r.events[2].t_s;
    let xs: Vec<f64> = r
        .displacement
        .iter()
        .filter(|(t, _)| (hold_from..hold_to).contains(t))
        .map(|&(_, x)| x)
        .collect();
    let (lo, hi) = xs
        .iter()
        .fold((f64::MAX, f64::MIN), |(l, h), &x| (l.min(x), h.max(x)));
    let a = 0.5 * (hi - lo);
    assert!((0.25..0.31).contains(&a), "measured amplitude {a} mm");
    // The heap grows while driving (Γ = 1.0 g·… > 1 at 0.3 mm, 50 Hz).
    let h_first = r.heap.first().expect("heap").1;
    let h_last = r.heap.last().expect("heap").1;
    assert!(h_last > h_first + 0.5, "heap {h_first} → {h_last}");
    assert!(r.heap.len() > 30, "heap rows at 50 Hz: {}", r.heap.len());
    let c = check_run(&r);
    assert!(c.ok(), "{c:?}");
    assert!(matches!(c.ending, Ending::Complete { .. }));
    read_run(&out.join("test-A0.20_f60")).expect("second record");
}
