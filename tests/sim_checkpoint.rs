//! A run stopped with a checkpoint and resumed writes exactly the time series of a run
//! that never stopped (the scenario issue's checkpoint/restart requirement).

use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use vibrotwin::runner::{self, RunOptions};

fn tiny() -> vibrotwin::config::SimConfig {
    let o: Vec<String> = [
        "fill.count=40",
        "fill.rate_per_s=2000",
        "fill.batch_interval_s=0.002",
        "time.generation_s=0.04",
        "time.vibration_s=0.03",
        "run.threads=1",
        "measures.coordination_times_s=[0.01]",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    vibrotwin::config::from_str(vibrotwin::config::EMBEDDED_MINI, "mini", &o).expect("valid")
}

fn opts(dir: &std::path::Path, stop_at: Option<f64>) -> RunOptions {
    RunOptions {
        out: dir.to_path_buf(),
        progress: false,
        stop: Arc::new(AtomicBool::new(false)),
        checkpoint_every_s: Some(0.01),
        stop_at_s: stop_at,
        rrd: None,
        resume_threads: None,
    }
}

#[test]
fn stopped_and_resumed_run_matches_the_straight_one() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let (a, b) = (tmp.path().join("straight"), tmp.path().join("stopped"));
    let cfg = tiny();
    let straight = runner::run(
        &cfg,
        vibrotwin::scenario::build(&cfg).expect("builds"),
        &opts(&a, None),
    )
    .expect("runs");
    assert!(!straight.summary.interrupted);

    // stop mid-drive (the drive starts at 0.04 s), then resume in a fresh process state
    let first = runner::run(
        &cfg,
        vibrotwin::scenario::build(&cfg).expect("builds"),
        &opts(&b, Some(0.055)),
    )
    .expect("runs");
    assert!(first.summary.interrupted);
    assert!(b.join("checkpoint.bin").exists());
    // resumed on two threads: the thread count changes no bit
    let mut two = opts(&b, None);
    two.resume_threads = Some(2);
    let resumed = runner::resume(&two).expect("resumes");
    assert!(!resumed.summary.interrupted);
    assert_eq!(resumed.summary.threads, 2);

    let ta = std::fs::read_to_string(a.join("timeseries.csv")).expect("a");
    let tb = std::fs::read_to_string(b.join("timeseries.csv")).expect("b");
    assert!(ta.lines().count() > 60, "a real series");
    assert_eq!(ta, tb, "resumed time series differs from the straight run");
    assert_eq!(straight.summary.steps, resumed.summary.steps);
    assert_eq!(
        straight.summary.coordination.len(),
        resumed.summary.coordination.len()
    );
}

#[test]
fn resume_without_checkpoint_says_why() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let err = runner::resume(&opts(tmp.path(), None)).expect_err("nothing to resume");
    assert!(format!("{err:#}").contains("checkpoint.bin"), "{err:#}");
}

#[test]
fn a_checkpoint_of_another_format_is_named_as_such() {
    // an earlier layout's file: its format string, then a body this build cannot read
    let tmp = tempfile::tempdir().expect("tempdir");
    let mut bytes = bincode::serialize("vibrotwin-checkpoint/1").expect("serialise");
    bytes.extend_from_slice(&[7u8; 64]);
    std::fs::write(tmp.path().join("checkpoint.bin"), bytes).expect("write");
    let err = runner::resume(&opts(tmp.path(), None)).expect_err("another format");
    let msg = format!("{err:#}");
    assert!(msg.contains("format 'vibrotwin-checkpoint/1'"), "{msg}");
    assert!(msg.contains("another version"), "{msg}");
    // and bytes that are no checkpoint at all are called damaged
    std::fs::write(tmp.path().join("checkpoint.bin"), [0xffu8; 3]).expect("write");
    let err = runner::resume(&opts(tmp.path(), None)).expect_err("damaged");
    assert!(format!("{err:#}").contains("or damaged"), "{err:#}");
}
