//! A tiny trough run through the library, checking the files it leaves for viewers: VTK
//! snapshots whose bead counts agree with `timeseries.csv`, the `.pvd` collections that
//! index them, and the time series and summary beside them.

use std::path::Path;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use vibrotwin::runner::{self, RunOptions};

/// 30 beads poured in 0.03 s, 0.02 s more to settle, 0.02 s of drive: ~46 000 steps of a
/// few beads, a few seconds at the test profile's opt-level.
const OVERRIDES: [&str; 6] = [
    "fill.count=30",
    "fill.rate_per_s=1000",
    "time.generation_s=0.05",
    "time.vibration_s=0.02",
    "output.vtk_every_s=0.01",
    "run.threads=1",
];

fn run_tiny(out: &Path, rrd: Option<&Path>) -> anyhow::Result<runner::Outcome> {
    let overrides: Vec<String> = OVERRIDES.iter().map(|s| s.to_string()).collect();
    let cfg = vibrotwin::config::from_str(vibrotwin::config::EMBEDDED_MINI, "mini", &overrides)?;
    let sc = vibrotwin::scenario::build(&cfg)?;
    let opts = RunOptions {
        out: out.to_path_buf(),
        progress: false,
        stop: Arc::new(AtomicBool::new(false)),
        rrd: rrd.map(Path::to_path_buf),
        checkpoint_every_s: None,
        stop_at_s: None,
        resume_threads: None,
    };
    runner::run(&cfg, sc, &opts)
}

/// The `POINTS n` count of a legacy VTK file, after checking its header.
fn vtk_points(path: &Path) -> usize {
    let text = std::fs::read_to_string(path).expect("read vtk");
    let mut lines = text.lines();
    let first = lines.next().expect("header line");
    assert!(
        first.starts_with("# vtk DataFile Version"),
        "{}: {first}",
        path.display()
    );
    assert_eq!(lines.nth(1), Some("ASCII"), "{}", path.display());
    assert_eq!(lines.next(), Some("DATASET POLYDATA"), "{}", path.display());
    let points = lines
        .find_map(|l| l.strip_prefix("POINTS "))
        .expect("POINTS line");
    let n: usize = points
        .split_whitespace()
        .next()
        .and_then(|s| s.parse().ok())
        .expect("point count");
    // Every point line has three finite numbers.
    let coords: Vec<Vec<f64>> = text
        .lines()
        .skip_while(|l| !l.starts_with("POINTS "))
        .skip(1)
        .take(n)
        .map(|l| {
            l.split_whitespace()
                .map(|x| x.parse().expect("float"))
                .collect()
        })
        .collect();
    assert_eq!(coords.len(), n);
    assert!(coords
        .iter()
        .all(|c| c.len() == 3 && c.iter().all(|x| x.is_finite())));
    n
}

/// (timestep, file) of each `<DataSet>` of a `.pvd` collection.
fn pvd_entries(path: &Path) -> Vec<(f64, String)> {
    let text = std::fs::read_to_string(path).expect("read pvd");
    assert!(text.contains("<VTKFile type=\"Collection\""), "{text}");
    assert!(text.contains("</Collection>") && text.contains("</VTKFile>"));
    let attr = |line: &str, name: &str| -> String {
        let start = line.find(&format!("{name}=\"")).expect("attribute") + name.len() + 2;
        let len = line[start..].find('"').expect("closing quote");
        line[start..start + len].to_string()
    };
    text.lines()
        .filter(|l| l.trim_start().starts_with("<DataSet"))
        .map(|l| {
            let t: f64 = attr(l, "timestep").parse().expect("timestep");
            (t, attr(l, "file"))
        })
        .collect()
}

#[test]
fn tiny_run_writes_vtk_snapshots_and_collections() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("run");
    let outcome = run_tiny(&out, None).expect("run");
    for f in ["config.toml", "timeseries.csv", "summary.json"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).expect("read"))
            .expect("summary parses");
    assert_eq!(summary["n_total"], 30);
    // one thread: never crowded, and no stage split among threads
    assert_eq!(summary["crowded_steps"], 0);
    assert_eq!(summary["thread_parts"], serde_json::json!({}));
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).expect("read csv");
    assert!(csv.starts_with("t_s,discharged,in_trough,"), "{csv:.80}");

    let vtk = out.join("vtk");
    let beads = pvd_entries(&vtk.join("particles.pvd"));
    let trough = pvd_entries(&vtk.join("trough.pvd"));
    // World times 0, 0.01, ..., 0.07: 8 snapshots (give or take the end's rounding).
    assert!((7..=8).contains(&beads.len()), "{beads:?}");
    assert_eq!(beads.len(), trough.len());
    let mut last_t = f64::NEG_INFINITY;
    for ((t, bead_file), (t2, trough_file)) in beads.iter().zip(&trough) {
        assert_eq!(t, t2);
        assert!(*t > last_t, "timesteps increase");
        last_t = *t;
        // Snapshots fall on record steps, so the CSV has a row at the same time whose
        // bead count the file must have.
        let row = outcome
            .rows
            .iter()
            .find(|r| (r.t_s - t).abs() < 1e-9)
            .unwrap_or_else(|| panic!("no row at t = {t}"));
        assert_eq!(
            vtk_points(&vtk.join(bead_file)),
            row.in_trough,
            "{bead_file}"
        );
        // The mini trough: 128 triangles, three points each.
        assert_eq!(vtk_points(&vtk.join(trough_file)), 3 * 128, "{trough_file}");
    }
    // The first snapshot is at the start of the pour (t_s = -0.05), before any bead; the
    // last ones have all 30 in.
    assert!((beads[0].0 + 0.05).abs() < 1e-9, "{beads:?}");
    let last = &beads[beads.len() - 1].1;
    assert!(vtk_points(&vtk.join(last)) > 0);
    // Every snapshot file on disk is listed, and no temporary file is left.
    let on_disk = std::fs::read_dir(&vtk).expect("ls vtk").count();
    assert_eq!(on_disk, 2 * beads.len() + 2);
}

#[cfg(not(feature = "rerun"))]
#[test]
fn rrd_without_the_feature_is_a_clear_error() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("run");
    let e = run_tiny(&out, Some(&dir.path().join("x.rrd"))).expect_err("no rerun");
    assert!(format!("{e:#}").contains("--features rerun"), "{e:#}");
    assert!(!out.exists(), "nothing is written before the refusal");
}

#[cfg(feature = "rerun")]
#[test]
fn tiny_run_saves_a_rerun_recording() {
    let dir = tempfile::tempdir().expect("tempdir");
    let rrd = dir.path().join("x.rrd");
    run_tiny(&dir.path().join("run"), Some(&rrd)).expect("run");
    let len = std::fs::metadata(&rrd).expect("rrd exists").len();
    assert!(len > 1000, "{len} bytes");
}
