//! The twin's thread on messages made here (no devices): what it does with a record the
//! bench closes at once, with and without finishing, and with a geometry it refuses.

use super::*;
use crate::bench::live::LiveSink;
use std::f64::consts::PI;

const MICRO: &str = r#"
format = "vibrotwin-run/1"
[run]
id = "t-A0.30_f50"
[drive]
amplitude_mm = 0.3
frequency_hz = 50.0
[trough]
length_mm = 12.0
width_mm = 3.0
inclination_deg = 10.0
asperity_height_mm = 0.3
tan_alpha = 0.35294117647
tan_beta = 2.0
cover_height_mm = 6.0
[fill]
bead_diameter_mm = 0.5
bead_count = 80
bulk_volume_mm3 = 9.07
region_x_mm = [3.0, 7.0]
[silo]
diameter_mm = 1.5
"#;

fn options(out: &std::path::Path, finish: bool) -> LiveOptions {
    LiveOptions {
        model: ModelFile::load(None, &[]).expect("built-in model"),
        sensor_default: SensorResponse::NONE,
        motion: Settings::default(),
        out: out.to_path_buf(),
        finish,
        progress: false,
        viewer: false,
        pour_ahead: None,
    }
}

/// Begin, 0.4 s of samples and heap rows, End, as the bench sends them.
fn feed(sink: &mut ChannelSink, run: &RunToml) {
    sink.begin(run);
    for block in 0..40 {
        let s: Vec<(f64, f64)> = (0..50)
            .map(|i| {
                let t = f64::from(block * 50 + i) / 5000.0;
                (t, 0.3 * (2.0 * PI * 50.0 * t).sin())
            })
            .collect();
        sink.displacement(&s);
        sink.heap(&[(f64::from(block) * 0.01, 0.0)]);
    }
    sink.end(&run.run.id);
}

#[test]
fn without_finishing_the_twin_stops_where_the_bench_closed_the_record() {
    let dir = tempfile::tempdir().expect("tmp");
    let run: RunToml = toml::from_str(MICRO).expect("run.toml");
    std::fs::create_dir_all(dir.path().join(&run.run.id)).expect("run folder");
    let (twin, mut sink) = LiveTwin::spawn(options(dir.path(), false)).expect("spawn");
    feed(&mut sink, &run);
    drop(sink);
    let out = twin.join().expect("joins");
    assert!(out.errors.is_empty(), "{:?}", out.errors);
    let s = &out.runs[0];
    assert_eq!(s.ending, "stopped at the bench's end", "{s:?}");
    assert!(s.simulated_to_s < 0.4, "{s:?}");
    assert!(s.behind_at_bench_end_s > 0.3, "{s:?}");
    let summary = dir.path().join(&run.run.id).join(SUMMARY);
    let text = std::fs::read_to_string(summary).expect("summary written");
    assert!(text.contains("stopped at the bench's end"), "{text}");
}

#[test]
fn a_record_the_engine_refuses_is_an_error_and_the_rest_goes_on() {
    let dir = tempfile::tempdir().expect("tmp");
    let mut run: RunToml = toml::from_str(MICRO).expect("run.toml");
    // a silo of no width: eq. 8 has no height
    run.silo.diameter_mm = 0.0;
    std::fs::create_dir_all(dir.path().join(&run.run.id)).expect("run folder");
    let (twin, mut sink) = LiveTwin::spawn(options(dir.path(), true)).expect("spawn");
    feed(&mut sink, &run);
    drop(sink);
    let out = twin.join().expect("joins");
    assert!(out.runs.is_empty());
    assert_eq!(out.errors.len(), 1, "{:?}", out.errors);
    assert!(
        out.errors[0].starts_with("t-A0.30_f50:"),
        "{:?}",
        out.errors
    );
}
