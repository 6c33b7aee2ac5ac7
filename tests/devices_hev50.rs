//! The HEV-50 driver against the simulated box, over real pseudo-terminals with the real
//! serial and Modbus stacks: lifecycle, watchdog, and each injected line fault.
//!
//! Timing margins: the box's watchdog is 200 ms here and checks are done with at least
//! 2× margin, so a loaded 2-core machine does not make them flaky.

use std::time::{Duration, Instant};

use vibrotwin::devices::fake::{exciter_box, Fault, PortSpec, SimPort};
use vibrotwin::devices::hev50::Hev50;
use vibrotwin::devices::regmap::RegisterMap;
use vibrotwin::devices::{ErrorKind, Exciter, Lifecycle};
use vibrotwin::safety::Limits;

/// One at a time: five fake boxes and hosts with 100 ms deadlines at once on a loaded
/// two-core machine miss deadlines no fault caused.
static ONE_AT_A_TIME: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

fn limits() -> Limits {
    Limits {
        max_amplitude_mm: 1.0,
        min_frequency_hz: 10.0,
        max_frequency_hz: 100.0,
        max_acceleration_m_s2: 100.0,
        ramp_rate_mm_per_s: 2.0,
        watchdog_timeout_ms: 200,
        sample_timeout_ms: 100,
        overamplitude_factor: 1.5,
        amplitude_noise_floor_mm: 0.05,
    }
}

fn setup(dir: &tempfile::TempDir) -> (exciter_box::BoxHandle, Hev50) {
    let map = RegisterMap::default_map().expect("map");
    let port = SimPort::open(PortSpec::Pty {
        link: Some(dir.path().join("hev50")),
    })
    .expect("pty");
    let sim = exciter_box::spawn(port, map.clone()).expect("box");
    let host = Hev50::new(sim.host_path(), map, limits());
    (sim, host)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn only_an_armed_exciter_may_drive() {
    let _turn = ONE_AT_A_TIME.lock().await;
    let dir = tempfile::tempdir().expect("tmp");
    let (sim, mut ex) = setup(&dir);
    let e = ex.start(50.0).await.expect_err("disconnected");
    assert_eq!(e.kind(), ErrorKind::InvalidState);
    ex.connect().await.expect("connect");
    assert_eq!(ex.state(), Lifecycle::Connected);
    let e = ex.start(50.0).await.expect_err("not armed");
    assert_eq!(e.kind(), ErrorKind::InvalidState);
    let e = ex.set_amplitude(0.1).await.expect_err("not driving");
    assert_eq!(e.kind(), ErrorKind::InvalidState);
    assert!(
        !sim.state().running,
        "a refused start must not reach the box"
    );

    ex.arm().await.expect("arm");
    assert_eq!(sim.state().watchdog_ms, 200);
    ex.start(50.0).await.expect("start");
    assert_eq!(ex.state(), Lifecycle::Driving);
    ex.set_amplitude(0.3).await.expect("amplitude");
    // 1.2 mm is above max_amplitude_mm: refused before anything is sent.
    let e = ex.set_amplitude(1.2).await.expect_err("over the limit");
    assert_eq!(e.kind(), ErrorKind::OutOfRange);
    tokio::time::sleep(Duration::from_millis(150)).await;
    let st = ex.poll().await.expect("poll");
    assert!(st.driving);
    let a = sim.state().amplitude_mm;
    assert!((a - 0.3).abs() < 0.03, "first-order response reached {a}");
    ex.stop().await.expect("stop");
    assert_eq!(ex.state(), Lifecycle::Armed);
    assert!(!sim.state().running);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn watchdog_stops_the_box_when_the_host_goes_quiet() {
    let _turn = ONE_AT_A_TIME.lock().await;
    let dir = tempfile::tempdir().expect("tmp");
    let (sim, mut ex) = setup(&dir);
    ex.connect().await.expect("connect");
    ex.arm().await.expect("arm");
    ex.start(50.0).await.expect("start");
    let quiet_since = Instant::now();
    // Host goes quiet: no polls. The box must stop within the watchdog (200 ms) plus margin.
    tokio::time::sleep(Duration::from_millis(600)).await;
    let st = sim.state().clone();
    assert!(!st.running && st.watchdog_tripped);
    let (at, on, why) = *st.history.last().expect("history");
    assert!(!on && why == "watchdog");
    let after = at.duration_since(quiet_since);
    assert!(
        after >= Duration::from_millis(190) && after < Duration::from_millis(450),
        "{after:?}"
    );
    // The host notices on its next poll and drops back to Connected.
    let e = ex.poll().await.expect_err("box stopped");
    assert_eq!(e.kind(), ErrorKind::DeviceFault);
    assert_eq!(ex.state(), Lifecycle::Connected);
}

async fn driving(dir: &tempfile::TempDir) -> (exciter_box::BoxHandle, Hev50) {
    let (sim, mut ex) = setup(dir);
    ex.connect().await.expect("connect");
    ex.arm().await.expect("arm");
    ex.start(50.0).await.expect("start");
    ex.set_amplitude(0.2).await.expect("amplitude");
    (sim, ex)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn crc_errors_and_garbage_are_recovered_by_reopening() {
    let _turn = ONE_AT_A_TIME.lock().await;
    let dir = tempfile::tempdir().expect("tmp");
    let (sim, mut ex) = driving(&dir).await;
    for fault in [Fault::CorruptCrc, Fault::Garbage { bytes: 40 }] {
        sim.inject(fault.clone());
        tokio::time::sleep(Duration::from_millis(20)).await;
        for _ in 0..3 {
            if let Err(e) = ex.poll().await {
                panic!("{fault:?} not recovered: {e}");
            }
        }
    }
    assert!(
        ex.reconnects() >= 2,
        "each fault cost one reopen: {}",
        ex.reconnects()
    );
    assert!(sim.state().running, "the drive kept going");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn short_disconnect_is_bridged_long_one_is_reported() {
    let _turn = ONE_AT_A_TIME.lock().await;
    let dir = tempfile::tempdir().expect("tmp");
    let (sim, mut ex) = driving(&dir).await;
    // 40 ms is within the reconnect budget (half the 200 ms watchdog).
    sim.inject(Fault::Disconnect { for_ms: 40 });
    tokio::time::sleep(Duration::from_millis(10)).await;
    ex.poll().await.expect("short disconnect bridged");
    assert!(sim.state().running);

    sim.inject(Fault::Disconnect { for_ms: 600 });
    tokio::time::sleep(Duration::from_millis(10)).await;
    let e = ex.poll().await.expect_err("long disconnect");
    assert!(
        matches!(e.kind(), ErrorKind::Disconnected | ErrorKind::Timeout),
        "{e}"
    );
    // Meanwhile the box's own watchdog stopped the drive.
    tokio::time::sleep(Duration::from_millis(700)).await;
    assert!(!sim.state().running);
    let e = ex.poll().await.expect_err("box stopped");
    assert_eq!(e.kind(), ErrorKind::DeviceFault, "{e}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stall_and_reboot_end_in_a_stopped_drive_that_the_host_sees() {
    let _turn = ONE_AT_A_TIME.lock().await;
    let dir = tempfile::tempdir().expect("tmp");
    let (sim, mut ex) = driving(&dir).await;
    sim.inject(Fault::Reboot);
    tokio::time::sleep(Duration::from_millis(300)).await;
    let e = ex.poll().await.expect_err("rebooted box is not driving");
    assert_eq!(e.kind(), ErrorKind::DeviceFault, "{e}");
    assert_eq!(
        sim.state().watchdog_ms,
        0,
        "reboot restored power-on registers"
    );
    // The host re-arms and drives again.
    ex.arm().await.expect("re-arm");
    ex.start(50.0).await.expect("restart");

    sim.inject(Fault::Stall { for_ms: 150 });
    tokio::time::sleep(Duration::from_millis(5)).await;
    let e = ex.poll().await.expect_err("stalled box");
    assert!(
        matches!(e.kind(), ErrorKind::Timeout | ErrorKind::Disconnected),
        "{e}"
    );
    tokio::time::sleep(Duration::from_millis(300)).await;
    ex.emergency_stop()
        .await
        .expect("after the stall the box answers again");
    assert!(!sim.state().running);
}
