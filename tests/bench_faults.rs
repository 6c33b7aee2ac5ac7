//! Each injected fault during a bench run, over real ptys: recovered (the run completes)
//! or safely stopped (the box no longer drives), and in both cases written to the record.
//!
//! Faults are injected 150 ms into the hold phase of a 0.8 s hold. Trip checks use the
//! 100 ms sample timeout and the 200 ms watchdog; asserts only look at outcomes, not at
//! tight times, so a loaded machine does not make them flaky.

mod bench_support;

use std::time::Duration;

use vibrotwin::bench::{run_recipe, BenchError};
use vibrotwin::devices::fake::Fault;
use vibrotwin::record::{read_run, RunRecord};

enum Target {
    Exciter,
    Gateway,
}

/// One fault run at a time: each spawns a host and two simulated devices with 100 ms
/// deadlines, and eight of them at once on two cores can miss a deadline that the fault
/// did not cause.
static ONE_AT_A_TIME: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

/// Runs one setpoint with `fault` injected; returns the outcome and the record.
async fn run_with(target: Target, fault: Fault) -> (Result<(), BenchError>, RunRecord, bool) {
    let _turn = ONE_AT_A_TIME.lock().await;
    let dir = tempfile::tempdir().expect("tmp");
    let (sim, bench) = bench_support::sim(&dir.path().join("links"));
    let recipe = bench_support::recipe(&[(0.3, 50.0, 0.8)]);
    let out = dir.path().join("runs");
    let task = {
        let out = out.clone();
        let opts = bench_support::options(&sim);
        tokio::spawn(async move { run_recipe(&bench, &recipe, &out, opts).await.map(|_| ()) })
    };
    let started = std::time::Instant::now();
    while !sim.exciter.state().running {
        if task.is_finished() {
            panic!("the run ended before driving: {:?}", task.await);
        }
        assert!(started.elapsed() < Duration::from_secs(10), "never drove");
        tokio::time::sleep(Duration::from_millis(2)).await;
    }
    // Ramp up takes 150 ms; inject 150 ms into the hold.
    tokio::time::sleep(Duration::from_millis(300)).await;
    match target {
        Target::Exciter => sim.exciter.inject(fault),
        Target::Gateway => sim.gateway.inject(fault),
    }
    let res = tokio::time::timeout(Duration::from_secs(20), task)
        .await
        .expect("run ends")
        .expect("no panic");
    // Give the box's watchdog its time (200 ms) in case the host could not reach it.
    tokio::time::sleep(Duration::from_millis(400)).await;
    let running = sim.exciter.state().running;
    let rec = read_run(&out.join("test-A0.30_f50")).expect("record stays valid");
    (res, rec, running)
}

fn kinds(r: &RunRecord) -> Vec<String> {
    r.events.iter().map(|e| e.kind.clone()).collect()
}

fn assert_stopped(res: &Result<(), BenchError>, rec: &RunRecord, running: bool, kind: &str) {
    assert!(matches!(res, Err(BenchError::Tripped { .. })), "{res:?}");
    assert!(!running, "the box must not be driving after a trip");
    let k = kinds(rec);
    assert!(k.contains(&kind.to_string()), "events {k:?} lack {kind}");
    assert!(k.contains(&"estop".to_string()), "events {k:?} lack estop");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn gateway_garbage_is_recovered_and_noted() {
    let (res, rec, running) = run_with(Target::Gateway, Fault::Garbage { bytes: 300 }).await;
    res.expect("run completes");
    assert!(!running);
    assert!(
        kinds(&rec).contains(&"link_noise".into()),
        "{:?}",
        kinds(&rec)
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn gateway_crc_error_is_recovered_and_the_gap_recorded() {
    let (res, rec, _) = run_with(Target::Gateway, Fault::CorruptCrc).await;
    res.expect("run completes");
    assert!(kinds(&rec).contains(&"gap".into()), "{:?}", kinds(&rec));
    // The reader sees the hole in the series as well as the event.
    assert!(
        rec.gaps.iter().any(|g| g.file == "displacement.csv"),
        "{:?}",
        rec.gaps
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn gateway_stall_stops_the_drive() {
    let (res, rec, running) = run_with(Target::Gateway, Fault::Stall { for_ms: 400 }).await;
    assert_stopped(&res, &rec, running, "no_samples");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sensor_alarm_stops_the_drive() {
    let alarm = Fault::SensorAlarm {
        channel: 0,
        for_ms: 300,
    };
    let (res, rec, running) = run_with(Target::Gateway, alarm).await;
    assert_stopped(&res, &rec, running, "sensor_alarm");
}

/// The heap gauge's alarm does not stop the drive: it is an event at its start and its
/// end, and `bench check` calls the stretch between invalid.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn heap_gauge_alarm_is_recorded_as_an_invalid_stretch() {
    let alarm = Fault::SensorAlarm {
        channel: 1,
        for_ms: 200,
    };
    let (res, rec, running) = run_with(Target::Gateway, alarm).await;
    res.expect("run completes");
    assert!(!running);
    let k = kinds(&rec);
    assert!(
        k.contains(&"sensor_alarm".into()) && k.contains(&"alarm_cleared".into()),
        "{k:?}"
    );
    let c = vibrotwin::record::check::check_run(&rec);
    assert!(!c.ok());
    let stretch = c
        .invalid
        .iter()
        .find(|i| i.why.contains("sensor alarm"))
        .expect("an invalid stretch");
    assert_eq!(stretch.file, "heap.csv");
    let len = stretch.to_s - stretch.from_s;
    assert!((0.1..0.5).contains(&len), "{stretch:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn gateway_disconnect_stops_the_drive() {
    let (res, rec, running) = run_with(Target::Gateway, Fault::Disconnect { for_ms: 400 }).await;
    assert_stopped(&res, &rec, running, "no_samples");
    let disconnects = kinds(&rec)
        .iter()
        .filter(|k| *k == "gateway_disconnected")
        .count();
    assert_eq!(
        disconnects,
        1,
        "one disconnect, one event: {:?}",
        kinds(&rec)
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn gateway_reboot_stops_the_drive() {
    let (res, rec, running) = run_with(Target::Gateway, Fault::Reboot).await;
    assert!(matches!(res, Err(BenchError::Tripped { .. })), "{res:?}");
    assert!(!running);
    assert!(kinds(&rec).contains(&"estop".into()), "{:?}", kinds(&rec));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn exciter_crc_error_and_garbage_are_recovered() {
    for fault in [Fault::CorruptCrc, Fault::Garbage { bytes: 50 }] {
        let (res, rec, running) = run_with(Target::Exciter, fault).await;
        res.expect("run completes");
        assert!(!running);
        assert!(
            kinds(&rec).contains(&"exciter_link_recovered".into()),
            "{:?}",
            kinds(&rec)
        );
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn exciter_stall_disconnect_and_reboot_stop_the_drive() {
    for fault in [
        Fault::Stall { for_ms: 500 },
        Fault::Disconnect { for_ms: 500 },
        Fault::Reboot,
    ] {
        let (res, rec, running) = run_with(Target::Exciter, fault.clone()).await;
        assert_stopped(&res, &rec, running, "device_fault");
    }
}
