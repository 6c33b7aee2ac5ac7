//! The twin on records with a known truth: the plant's campaigns (configs/campaigns/
//! micro.toml, 80 beads, 1.2 s of drive) replayed through `vibrotwin twin`. A campaign
//! made with the twin's own model agrees within the band; one made with a strong
//! cohesion the twin's model lacks is flagged as different. And every kind of damage to
//! a record is refused with the file, line and field, before anything is written.

use std::path::{Path, PathBuf};
use std::process::Command;

/// The DEM runs' cache of this test binary: its own, emptied when the binary starts, so
/// that a user's cache neither feeds the tests nor grows from them, and every run is run.
fn cache() -> &'static Path {
    static DIR: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    DIR.get_or_init(|| {
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("twin_replay_cache");
        let _ = std::fs::remove_dir_all(&dir);
        dir
    })
}

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_vibrotwin"));
    c.env("VIBROTWIN_SWEEP_CACHE", cache());
    c
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Runs the binary; returns stdout, or panics with stderr.
fn run_ok(args: &[&str]) -> String {
    let out = bin().args(args).output().expect("runs");
    assert!(
        out.status.success(),
        "vibrotwin {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Runs the binary expecting failure; returns stderr.
fn run_err(args: &[&str]) -> String {
    let out = bin().args(args).output().expect("runs");
    assert!(
        !out.status.success(),
        "vibrotwin {args:?} should have failed"
    );
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn synth(out: &Path, extra: &[&str]) {
    let spec = root().join("configs/campaigns/micro.toml");
    let mut args = vec![
        "synth",
        spec.to_str().expect("path"),
        "--out",
        out.to_str().expect("path"),
        "--quiet",
    ];
    args.extend_from_slice(extra);
    run_ok(&args);
}

fn comparison(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("comparison.json")).expect("comparison.json");
    serde_json::from_str(&text).expect("json")
}

#[test]
fn a_campaign_of_the_twin_s_own_physics_agrees_and_a_hidden_cohesion_is_flagged() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let same = tmp.path().join("same");
    synth(&same, &[]);
    let out = tmp.path().join("twin_same");
    let printed = run_ok(&[
        "twin",
        same.to_str().expect("path"),
        "--out",
        out.to_str().expect("path"),
        "--quiet",
    ]);
    assert!(printed.contains("A0.30_f50"), "{printed}");
    for id in ["A0.30_f50", "A0.35_f50"] {
        let c = comparison(&out.join(id));
        assert_eq!(
            c["comparison"]["verdict"]["verdict"], "agrees",
            "{id}: {:#}",
            c["comparison"]
        );
        // the motion was reconstructed through the recorded lag
        let m = &c["motion"];
        assert_eq!(m["sensor_from"], "record");
        let amp = m["amplitude_mm"].as_f64().expect("amplitude");
        let want = if id == "A0.30_f50" { 0.30 } else { 0.35 };
        assert!((amp - want).abs() < 0.01 * want, "{id}: {amp}");
        for f in ["twin.csv", "twin.png", "wall_motion.csv"] {
            assert!(out.join(id).join(f).is_file(), "{id}/{f}");
        }
    }
    for f in ["campaign.csv", "campaign.md", "campaign.png"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    // the comparison half of the diagnosis (no candidates): its DEM runs are the
    // replay's, from the cache (tests/diagnose_hidden.rs tries the candidates)
    let diag = tmp.path().join("diag_same");
    let json = tmp.path().join("same.json");
    run_ok(&[
        "diagnose",
        same.to_str().expect("path"),
        "--out",
        diag.to_str().expect("path"),
        "--json",
        json.to_str().expect("path"),
        "--candidates",
        "none",
        "--quiet",
    ]);
    let d: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("parse");
    assert_eq!(d["verdict"], "nothing missing", "{d:#}");
    for f in [
        "diagnosis.md",
        "diagnosis.html",
        "heatmap.png",
        "twin/campaign.md",
    ] {
        assert!(diag.join(f).is_file(), "{f}");
    }

    // The same campaign with SJKR cohesion of 2e6 J/m^3 in the truth: the beads cling
    // to each other and to the teeth, and the twin without it predicts far too much heap.
    let sticky = tmp.path().join("sticky");
    synth(
        &sticky,
        &[
            "--set",
            "contact.cohesion.model=\"sjkr\"",
            "--set",
            "contact.cohesion.energy_density_j_per_m3=2e6",
        ],
    );
    let out = tmp.path().join("twin_sticky");
    run_ok(&[
        "twin",
        sticky.to_str().expect("path"),
        "--out",
        out.to_str().expect("path"),
        "--quiet",
    ]);
    let flagged = ["A0.30_f50", "A0.35_f50"]
        .iter()
        .filter(|id| comparison(&out.join(id))["comparison"]["verdict"]["verdict"] == "differs")
        .count();
    assert_eq!(flagged, 2, "both runs of the cohesive campaign differ");

    let diag = tmp.path().join("diag_sticky");
    run_ok(&[
        "diagnose",
        sticky.to_str().expect("path"),
        "--out",
        diag.to_str().expect("path"),
        "--candidates",
        "none",
        "--quiet",
    ]);
    let d: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(diag.join("diagnosis.json")).expect("json"))
            .expect("parse");
    assert_eq!(d["verdict"], "unexplained", "{d:#}");
    let findings = d["findings"].as_array().expect("findings");
    assert!(
        findings
            .iter()
            .any(|f| f["measure"] == "final_height" || f["measure"] == "rmse"),
        "{d:#}"
    );
    // where it fails: the heap sits below the band in some phase of some run
    let outside = d["runs"]
        .as_array()
        .expect("runs")
        .iter()
        .flat_map(|r| r["phases"].as_array().expect("phases").clone())
        .filter(|p| p["outside"] == true)
        .count();
    assert!(outside > 0, "{d:#}");
    assert!(d["ranking"].as_array().is_some_and(|r| r.is_empty()));
    let html = std::fs::read_to_string(diag.join("diagnosis.html")).expect("html");
    assert!(html.contains("data:image/png;base64,"));
}

/// A valid record to damage: one run of the micro campaign.
fn one_record(tmp: &Path) -> PathBuf {
    let camp = tmp.join("camp");
    synth(&camp, &[]);
    camp.join("A0.30_f50")
}

fn damaged(src: &Path, dst: &Path, file: &str, edit: impl Fn(String) -> String) -> PathBuf {
    std::fs::create_dir_all(dst).expect("mkdir");
    for f in ["run.toml", "displacement.csv", "heap.csv", "events.csv"] {
        std::fs::copy(src.join(f), dst.join(f)).expect("copy");
    }
    let text = std::fs::read_to_string(dst.join(file)).expect("read");
    std::fs::write(dst.join(file), edit(text)).expect("write");
    dst.to_path_buf()
}

/// Replaces line `n` (1 = header) of a CSV.
fn set_line(text: String, n: usize, line: &str) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    lines[n - 1] = line.to_string();
    lines.join("\n") + "\n"
}

#[test]
fn damaged_records_are_refused_by_file_line_and_field_and_nothing_is_written() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let good = one_record(tmp.path());
    let cases: Vec<(&str, PathBuf, &str)> = vec![
        (
            "missing file",
            {
                let d = damaged(&good, &tmp.path().join("nofile"), "heap.csv", |t| t);
                std::fs::remove_file(d.join("heap.csv")).expect("rm");
                d
            },
            "heap.csv",
        ),
        (
            "wrong column",
            damaged(&good, &tmp.path().join("col"), "heap.csv", |t| {
                t.replacen("t_s,h_mm", "t_s,height_mm", 1)
            }),
            "heap.csv:1: column `header`",
        ),
        (
            "time not increasing",
            damaged(&good, &tmp.path().join("time"), "displacement.csv", |t| {
                set_line(t, 11, "0.001000,0.0")
            }),
            "displacement.csv:11: column `t_s`",
        ),
        (
            "duplicated time",
            damaged(&good, &tmp.path().join("dup"), "heap.csv", |t| {
                let l3 = t.lines().nth(2).expect("line").to_string();
                set_line(t, 4, &l3)
            }),
            "heap.csv:4: column `t_s`",
        ),
        (
            "NaN",
            damaged(&good, &tmp.path().join("nan"), "displacement.csv", |t| {
                set_line(t, 21, "0.009500,NaN")
            }),
            "displacement.csv:21: column `x_mm`",
        ),
        (
            "unknown format version",
            damaged(&good, &tmp.path().join("fmt"), "run.toml", |t| {
                t.replacen("vibrotwin-run/1", "vibrotwin-run/9", 1)
            }),
            "field `format`",
        ),
        (
            "gap over the limit",
            damaged(&good, &tmp.path().join("gap"), "displacement.csv", |t| {
                let lines: Vec<&str> = t.lines().collect();
                // drop 0.5-0.6 s (rows at 2 kHz: lines 1002-1201)
                let kept: Vec<&str> = lines
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| !(1001..1201).contains(i))
                    .map(|(_, l)| *l)
                    .collect();
                kept.join("\n") + "\n"
            }),
            "to 0.6000 s: a gap of",
        ),
        (
            "geometry the engine refuses",
            damaged(&good, &tmp.path().join("geom"), "run.toml", |t| {
                t.replacen("region_x_mm = [3.0, 7.0]", "region_x_mm = [3.0, 17.0]", 1)
            }),
            "fill.region_x_mm",
        ),
    ];
    for (what, dir, want) in cases {
        let out = tmp.path().join(format!("out_{}", what.replace(' ', "_")));
        let err = run_err(&[
            "twin",
            dir.to_str().expect("path"),
            "--out",
            out.to_str().expect("path"),
            "--quiet",
        ]);
        assert!(err.contains(want), "{what}: expected '{want}' in:\n{err}");
        assert!(!out.exists(), "{what}: {} was written", out.display());
    }
}

/// The last row's value of column `col` in a CSV.
fn last_value(path: &Path, col: usize) -> f64 {
    let text = std::fs::read_to_string(path).expect("csv");
    let last = text.lines().last().expect("a row");
    last.split(',')
        .nth(col)
        .expect("column")
        .parse()
        .expect("number")
}

#[test]
fn a_peer_code_s_discharge_curves_become_records_with_that_truth() {
    // configs/campaigns/liggghts_mini.toml: LIGGGHTS's four mini runs (fixtures) read
    // through the bench-like sensors; no DEM of this engine runs
    let tmp = tempfile::tempdir().expect("tempdir");
    let out = tmp.path().join("lig");
    let spec = root().join("configs/campaigns/liggghts_mini.toml");
    run_ok(&[
        "synth",
        spec.to_str().expect("path"),
        "--out",
        out.to_str().expect("path"),
        "--quiet",
    ]);
    // eq. 8 in the mini silo: the whole fill (34 mm^3) in a 3 mm silo
    let full = 34.0 / (std::f64::consts::PI * 9.0 / 4.0);
    for (id, discharged) in [
        ("A0.30_f50", 300.0),
        ("A0.25_f50", 148.0),
        ("A0.30_f40", 196.0),
    ] {
        let fixture = root().join(format!("tests/fixtures/liggghts_mini/{id}.csv"));
        assert_eq!(last_value(&fixture, 1), discharged, "{id}: fixture");
        let want = discharged / 300.0 * full;
        let truth = last_value(&out.join(id).join("truth/heap_true.csv"), 1);
        assert!((truth - want).abs() < 1e-9, "{id}: truth {truth} vs {want}");
        // the gauge: 20 um rms, 10 um steps
        let read = last_value(&out.join(id).join("heap.csv"), 1);
        assert!((read - want).abs() < 0.1, "{id}: gauge {read} vs {want}");
        let source = std::fs::read_to_string(out.join(id).join("truth/source.txt")).expect("src");
        assert!(source.contains(&format!("{id}.csv")), "{source}");
        assert!(!out.join(id).join("truth/model.toml").exists());
    }
    // a curve that ends before the record would is refused, naming the file
    let short = tmp.path().join("short.toml");
    let text = std::fs::read_to_string(&spec).expect("spec");
    let text = text.replace("hold_s = 5.0", "hold_s = 6.0").replace(
        "../../tests/fixtures",
        &root().join("tests/fixtures").display().to_string(),
    );
    std::fs::write(&short, text).expect("write");
    let err = run_err(&[
        "synth",
        short.to_str().expect("path"),
        "--out",
        tmp.path().join("short").to_str().expect("path"),
        "--quiet",
    ]);
    assert!(
        err.contains("A0.30_f50.csv") && err.contains("ends at"),
        "{err}"
    );
}
