//! The drive stops by itself when the host dies: the real `vibrotwin bench run` binary
//! drives the simulated box, is killed with SIGKILL, and the box's comms-loss watchdog
//! must stop the drive within its timeout. The record it left reads back.

mod bench_support;

use std::process::Stdio;
use std::time::{Duration, Instant};

use vibrotwin::record::read_run;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn kill_9_host_box_watchdog_stops_the_drive() {
    let dir = tempfile::tempdir().expect("tmp");
    let (sim, bench) = bench_support::sim(&dir.path().join("links"));
    let out = dir.path().join("runs");
    let mut child = bench_support::spawn_binary_run(&bench, &out, Stdio::null());
    bench_support::wait_driving(&sim, Duration::from_secs(20)).await;
    // Let it ramp and record for a while (several 100 ms flushes).
    tokio::time::sleep(Duration::from_millis(800)).await;
    child.kill().expect("SIGKILL"); // std's kill() is SIGKILL on Unix
    let killed = Instant::now();
    let _ = child.wait();
    let watchdog = Duration::from_millis(bench.config.limits.watchdog_timeout_ms);
    while sim.exciter.state().running && killed.elapsed() < Duration::from_secs(3) {
        tokio::time::sleep(Duration::from_millis(1)).await;
    }
    let st = sim.exciter.state().clone();
    assert!(!st.running, "the box still drives 3 s after the host died");
    let (stopped_at, on, why) = *st.history.last().expect("history");
    assert!(!on);
    assert_eq!(
        why, "watchdog",
        "stopped by the watchdog, not by the dead host"
    );
    let after = stopped_at.saturating_duration_since(killed);
    eprintln!(
        "drive stopped {} ms after kill -9 (watchdog {} ms)",
        after.as_millis(),
        watchdog.as_millis()
    );
    // The watchdog counts from the last request, which came before the kill; 1 ms ticker.
    assert!(after <= watchdog + Duration::from_millis(50), "{after:?}");

    // Everything up to the last flush is there and valid; a kill inside a write may
    // have cut a file's last row short, which is left out and reported.
    let run = read_run(&out.join("paper-A0.30_f50")).expect("record readable after kill -9");
    for file in ["displacement.csv", "heap.csv", "events.csv"] {
        assert!(run.torn.iter().filter(|t| t.file == file).count() <= 1);
    }
    eprintln!("torn last lines: {:?}", run.torn);
    assert!(
        run.displacement.len() > 2000,
        "{} rows",
        run.displacement.len()
    );
    assert_eq!(
        run.events.first().map(|e| e.kind.as_str()),
        Some("drive_on")
    );
}
