//! Stops over the pseudo-terminals: the graceful stop finishes the setpoint under way and
//! ramps down; a stopped recipe resumes from the next setpoint into the same campaign
//! folder; the immediate stop is the host's e-stop; SIGTERM and SIGHUP to the real binary
//! get the same immediate stop, with the record flushed.

mod bench_support;

use std::process::{Command, Stdio};
use std::sync::atomic::Ordering;
use std::time::Duration;

use vibrotwin::bench::{run_recipe, BenchError, FakeOperator, RunOptions, StopLevel};
use vibrotwin::record::check::{check_run, Ending};
use vibrotwin::record::read_run;

static ONE_AT_A_TIME: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_graceful_stop_finishes_the_setpoint_and_a_resume_goes_on_with_the_next() {
    let _turn = ONE_AT_A_TIME.lock().await;
    let dir = tempfile::tempdir().expect("tmp");
    let (sim, bench) = bench_support::sim(&dir.path().join("links"));
    let recipe = bench_support::recipe(&[(0.3, 50.0, 0.6), (0.2, 50.0, 0.3), (0.2, 60.0, 0.3)]);
    let out = dir.path().join("runs");
    let (task, stop) = bench_support::spawn_run(&sim, &bench, &recipe, &out);
    bench_support::wait_driving(&sim, Duration::from_secs(5)).await;
    tokio::time::sleep(Duration::from_millis(100)).await; // in the ramp up
    assert_eq!(stop.interrupt("Ctrl-C"), StopLevel::Finish);
    let outcome = task
        .await
        .expect("no panic")
        .expect("a graceful stop is no error");
    assert_eq!(outcome.runs.len(), 1);
    assert!(outcome
        .ended_early
        .as_deref()
        .is_some_and(|w| w.contains("Ctrl-C")));
    let first = read_run(&out.join("test-A0.30_f50")).expect("first");
    let kinds: Vec<&str> = first.events.iter().map(|e| e.kind.as_str()).collect();
    assert_eq!(
        kinds,
        ["drive_on", "ramp_up_done", "ramp_down", "drive_off"]
    );
    // The whole hold was recorded, and the drive ramped down (not stepped). Event times
    // are those of the newest sample in (blocks arrive a few ms late), hence the slack.
    let hold = first.events[2].t_s - first.events[1].t_s;
    assert!(hold >= 0.5, "hold {hold} s of 0.6 s");
    let ramp_down = first.events[3].t_s - first.events[2].t_s;
    assert!(ramp_down >= 0.1, "ramp down {ramp_down} s of 0.15 s");
    assert!(matches!(check_run(&first).ending, Ending::Complete { .. }));
    assert!(!out.join("test-A0.20_f50").exists());

    // Without --resume the existing folder is refused before anything moves.
    let e = bench_support::run(&sim, &bench, &recipe, &out)
        .await
        .expect_err("exists");
    assert!(
        matches!(e, BenchError::Preflight(ref m) if m.contains("exists")),
        "{e}"
    );
    // With it, the rest of the recipe is recorded, after the operator emptied the silo.
    let operator = FakeOperator::new(sim.gateway.clone());
    let asked = operator.asked.clone();
    let mut o = RunOptions::new(Box::new(operator));
    o.resume = true;
    let outcome = run_recipe(&bench, &recipe, &out, o).await.expect("resume");
    assert_eq!(outcome.skipped, ["test-A0.30_f50"]);
    assert_eq!(outcome.runs.len(), 2);
    assert_eq!(
        asked.load(Ordering::SeqCst),
        2,
        "before each resumed setpoint"
    );
    let again = read_run(&out.join("test-A0.30_f50")).expect("first");
    assert_eq!(
        again.displacement.len(),
        first.displacement.len(),
        "untouched"
    );
    for id in ["test-A0.20_f50", "test-A0.20_f60"] {
        let r = read_run(&out.join(id)).expect("resumed");
        assert!(check_run(&r).ok(), "{id}");
        assert!(
            r.heap.first().expect("heap").1.abs() < 0.3,
            "{id} starts empty"
        );
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_second_interrupt_is_the_immediate_stop() {
    let _turn = ONE_AT_A_TIME.lock().await;
    let dir = tempfile::tempdir().expect("tmp");
    let (sim, bench) = bench_support::sim(&dir.path().join("links"));
    let recipe = bench_support::recipe(&[(0.3, 50.0, 5.0)]);
    let out = dir.path().join("runs");
    let (task, stop) = bench_support::spawn_run(&sim, &bench, &recipe, &out);
    bench_support::wait_driving(&sim, Duration::from_secs(5)).await;
    tokio::time::sleep(Duration::from_millis(300)).await;
    stop.interrupt("Ctrl-C");
    tokio::time::sleep(Duration::from_millis(100)).await;
    assert!(
        sim.exciter.state().running,
        "the first Ctrl-C lets the hold go on"
    );
    stop.interrupt("Ctrl-C");
    let res = tokio::time::timeout(Duration::from_secs(3), task)
        .await
        .expect("stops at once")
        .expect("no panic");
    assert!(matches!(res, Err(BenchError::Tripped { .. })), "{res:?}");
    assert!(!sim.exciter.state().running);
    let r = read_run(&out.join("test-A0.30_f50")).expect("record");
    match check_run(&r).ending {
        Ending::Stopped { reason, .. } => assert_eq!(reason, "interrupted"),
        e => panic!("{e:?}"),
    }
}

/// SIGTERM or SIGHUP to `vibrotwin bench run`: e-stop event, records flushed and synced,
/// the drive stopped by the host (not left to the box's watchdog).
async fn signal_stops_the_run(signal: &str) {
    let _turn = ONE_AT_A_TIME.lock().await;
    let dir = tempfile::tempdir().expect("tmp");
    let (sim, bench) = bench_support::sim(&dir.path().join("links"));
    let out = dir.path().join("runs");
    let child = bench_support::spawn_binary_run(&bench, &out, Stdio::piped());
    bench_support::wait_driving(&sim, Duration::from_secs(20)).await;
    tokio::time::sleep(Duration::from_millis(400)).await;
    let sent = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(sent.success());
    let output = child.wait_with_output().expect("exits");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success(), "a stopped run is an error exit");
    assert!(stderr.contains(signal), "{stderr}");
    let st = sim.exciter.state().clone();
    assert!(!st.running);
    let (_, on, why) = *st.history.last().expect("history");
    assert!(
        !on && why == "host",
        "stopped by the host, not the watchdog: {why}"
    );
    let r = read_run(&out.join("paper-A0.30_f50")).expect("record");
    assert!(r.torn.is_empty(), "flushed whole: {:?}", r.torn);
    let kinds: Vec<&str> = r.events.iter().map(|e| e.kind.as_str()).collect();
    assert_eq!(kinds.last(), Some(&"estop"), "{kinds:?}");
    assert!(kinds.contains(&"interrupted"), "{kinds:?}");
    let e = r.events.iter().find(|e| e.kind == "estop").expect("estop");
    assert!(e.detail.contains(signal), "{e:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sigterm_is_the_host_stop() {
    signal_stops_the_run("TERM").await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sighup_is_the_host_stop() {
    signal_stops_the_run("HUP").await;
}
