//! The run-record reader: a written record reads back; each kind of damage is reported
//! with the file, line and field; gaps are found and reported.

use std::path::Path;

use vibrotwin::bench::Recipe;
use vibrotwin::record::run_toml::{Drive, RunInfo, RunToml, FORMAT};
use vibrotwin::record::{read_run, RecordWriter};

fn run_toml() -> RunToml {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let limits = vibrotwin::bench::Bench::load(&root.join("configs/devices/bench.toml"))
        .expect("bench")
        .config
        .limits;
    let r = Recipe::load(&root.join("configs/recipes/paper.toml"), &limits).expect("recipe");
    RunToml::new(
        RunInfo {
            id: "t".into(),
            notes: "a, \"quoted\" note".into(),
        },
        Drive {
            amplitude_mm: 0.3,
            frequency_hz: 50.0,
        },
        r.trough,
        r.fill,
        r.silo,
    )
}

fn write_record(dir: &Path, skip: Option<std::ops::Range<u32>>) {
    let (w, rec) = RecordWriter::create(dir, &run_toml()).expect("create");
    let mut pushed = 1; // the event below
    for i in 0..1000u32 {
        if skip.as_ref().is_some_and(|s| s.contains(&i)) {
            continue;
        }
        pushed += 1 + u64::from(i % 20 == 0);
        let t = f64::from(i) * 1e-3;
        rec.displacement(t, (t * 300.0).sin() * 0.3).expect("push");
        if i % 20 == 0 {
            rec.heap(t, t * 2.0).expect("push");
        }
    }
    rec.event(0.5, "note", "commas, and \"quotes\" survive")
        .expect("push");
    drop(rec);
    assert_eq!(
        w.finish().expect("finish"),
        pushed,
        "every pushed item written"
    );
}

#[test]
fn written_record_reads_back_and_gaps_are_found() {
    let dir = tempfile::tempdir().expect("tmp");
    let a = dir.path().join("a");
    write_record(&a, None);
    let r = read_run(&a).expect("valid");
    assert_eq!(r.run, run_toml());
    assert_eq!(r.displacement.len(), 1000);
    assert_eq!(r.heap.len(), 50);
    assert_eq!(r.events[0].detail, "commas, and \"quotes\" survive");
    assert!(r.gaps.is_empty());

    let b = dir.path().join("b");
    write_record(&b, Some(400..420));
    let r = read_run(&b).expect("valid, with a gap");
    assert_eq!(r.gaps.len(), 1, "{:?}", r.gaps);
    let g = &r.gaps[0];
    assert_eq!(g.file, "displacement.csv");
    assert_eq!(g.line, 402); // header on line 1, sample 420 is row 401 → line 402
    assert!((g.from_s - 0.399).abs() < 1e-9 && (g.to_s - 0.420).abs() < 1e-9);
    assert!(
        RecordWriter::create(&b, &run_toml()).is_err(),
        "an existing run is never overwritten"
    );
}

fn damaged(file: &str, edit: impl Fn(&str) -> String) -> String {
    let dir = tempfile::tempdir().expect("tmp");
    let d = dir.path().join("r");
    write_record(&d, None);
    let p = d.join(file);
    let text = std::fs::read_to_string(&p).expect("read");
    std::fs::write(&p, edit(&text)).expect("write");
    read_run(&d).expect_err("damaged").to_string()
}

#[test]
fn damage_is_reported_with_file_line_and_field() {
    let e = damaged("run.toml", |t| t.replace(FORMAT, "vibrotwin-run/2"));
    assert!(
        e.contains("run.toml") && e.contains("`format`") && e.contains("vibrotwin-run/2"),
        "{e}"
    );
    let e = damaged("run.toml", |t| {
        t.replace("diameter_mm = 3.0", "diameter = 3.0")
    });
    assert!(e.contains("run.toml") && e.contains("diameter"), "{e}");
    let e = damaged("run.toml", |t| {
        t.replace("tan_beta = 2.0", "tan_beta = 0.0")
    });
    assert!(e.contains("trough.tan_beta"), "{e}");
    let e = damaged("displacement.csv", |t| t.replacen("t_s,x_mm", "t,x", 1));
    assert!(
        e.contains("displacement.csv:1") && e.contains("header"),
        "{e}"
    );
    let e = damaged("displacement.csv", |t| {
        let mut lines: Vec<String> = t.lines().map(String::from).collect();
        lines[10] = "0.0090000,abc".into();
        lines.join("\n") + "\n"
    });
    assert!(
        e.contains("displacement.csv:11") && e.contains("`x_mm`") && e.contains("abc"),
        "{e}"
    );
    let e = damaged("heap.csv", |t| {
        let mut lines: Vec<String> = t.lines().map(String::from).collect();
        lines.swap(5, 6);
        lines.join("\n") + "\n"
    });
    assert!(
        e.contains("heap.csv:7") && e.contains("`t_s`") && e.contains("does not increase"),
        "{e}"
    );
}

/// A writer killed mid-`write` leaves the last line without its newline, perhaps cut
/// inside a number: that line is left out and reported, in every file; the same text
/// with its newline, or an open line that is not the last, is read as usual.
#[test]
fn a_last_line_cut_short_is_left_out_and_reported() {
    let dir = tempfile::tempdir().expect("tmp");
    let d = dir.path().join("r");
    write_record(&d, None);
    let cut = |file: &str, tail: &str| {
        let p = d.join(file);
        let mut text = std::fs::read_to_string(&p).expect("read");
        text.push_str(tail);
        std::fs::write(&p, text).expect("write");
    };
    // a valid-looking row whose value was cut ("0.123456" written as "0.12")
    cut("displacement.csv", "1.0000000,0.12");
    cut("heap.csv", "1.00");
    cut("events.csv", "0.9,dri");
    let r = read_run(&d).expect("readable with torn tails");
    assert_eq!(r.displacement.len(), 1000, "the cut row is not a sample");
    assert_eq!(r.heap.len(), 50);
    assert_eq!(r.events.len(), 1);
    let torn: Vec<(&str, u64, &str)> = r
        .torn
        .iter()
        .map(|t| (t.file, t.line, t.text.as_str()))
        .collect();
    assert_eq!(
        torn,
        [
            ("displacement.csv", 1002, "1.0000000,0.12"),
            ("heap.csv", 52, "1.00"),
            ("events.csv", 3, "0.9,dri"),
        ]
    );
    // the same damage with its newline is an error that names the line
    let e = damaged("heap.csv", |t| t.to_string() + "1.00\n");
    assert!(
        e.contains("heap.csv:52") && e.contains("expected 2 columns"),
        "{e}"
    );
    // a complete record reports nothing torn
    let clean = dir.path().join("c");
    write_record(&clean, None);
    assert!(read_run(&clean).expect("valid").torn.is_empty());
}

/// A record with the given events (and the sine of the other tests), for `bench check`.
fn record_with(dir: &Path, events: &[(f64, &str, &str)], samples: u32) {
    let (w, rec) = RecordWriter::create(dir, &run_toml()).expect("create");
    for i in 0..samples {
        let t = f64::from(i) * 1e-3;
        rec.displacement(t, 0.3 * (2.0 * std::f64::consts::PI * 50.0 * t).sin())
            .expect("push");
        if i % 20 == 0 {
            rec.heap(t, t * 2.0).expect("push");
        }
    }
    for &(t, k, d) in events {
        rec.event(t, k, d).expect("push");
    }
    drop(rec);
    w.finish().expect("finish");
}

#[test]
fn check_tells_whole_runs_from_stopped_cut_off_and_empty_ones() {
    use vibrotwin::record::check::{check_run, run_folders, Ending};
    let dir = tempfile::tempdir().expect("tmp");
    let c = dir.path().join("campaign");
    let whole = [
        (0.0, "drive_on", "50 Hz"),
        (0.1, "ramp_up_done", "0.3 mm"),
        (0.9, "ramp_down", ""),
        (0.99, "drive_off", "end of setpoint"),
    ];
    record_with(&c.join("a-whole"), &whole, 1000);
    record_with(
        &c.join("b-estop"),
        &[
            (0.0, "drive_on", ""),
            (0.5, "no_samples", "no displacement samples for 104 ms"),
            (
                0.5,
                "estop",
                "no displacement samples for 104 ms; drive stopped by the host",
            ),
        ],
        600,
    );
    record_with(&c.join("c-killed"), &[(0.0, "drive_on", "")], 700);
    record_with(&c.join("d-empty"), &whole, 0);
    record_with(&c.join("e-no-events"), &whole, 1000);
    std::fs::remove_file(c.join("e-no-events/events.csv")).expect("rm");
    let runs = run_folders(std::slice::from_ref(&c)).expect("a campaign folder");
    assert_eq!(runs.len(), 5);
    let checks: Vec<_> = runs
        .iter()
        .map(|d| check_run(&read_run(d).expect("readable")))
        .collect();
    assert!(checks[0].ok(), "{:?}", checks[0]);
    assert!(
        matches!(checks[0].ending, Ending::Complete { drive_off_s, .. } if (drive_off_s - 0.99).abs() < 1e-9)
    );
    // the amplitude is fitted over the hold; no [sensor] table, so nothing corrects it
    let a = checks[0].amplitude.clone().expect("hold");
    assert!(
        (a.measured_mm - 0.3).abs() < 1e-3 && a.corrected_mm.is_none(),
        "{a:?}"
    );
    assert!(
        matches!(&checks[1].ending, Ending::Stopped { reason, t_s, .. } if reason == "no_samples" && *t_s == 0.5)
    );
    assert!(matches!(checks[2].ending, Ending::CutOff { last_t_s } if last_t_s > 0.69));
    assert!(!checks[3].ok() && checks[3].problems.iter().any(|p| p.contains("no rows")));
    assert!(!checks[4].ok() && matches!(checks[4].ending, Ending::Unknown));
    assert!(checks[4]
        .problems
        .iter()
        .any(|p| p.contains("no events.csv")));
    // The heap (2 mm/s for 1 s) stays under the 24 mm the fill makes; pushed past it, it
    // is an invalid stretch.
    assert!(checks[0].invalid.is_empty());

    // The command: one line per run, a failing exit when any is not ok.
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_vibrotwin"))
        .args(["bench", "check"])
        .arg(&c)
        .output()
        .expect("run");
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(!o.status.success());
    assert!(out.contains("a-whole: ok: complete run"), "{out}");
    assert!(
        out.contains("b-estop: NOT OK: ended by e-stop at 0.500 s: no_samples"),
        "{out}"
    );
    assert!(out.contains("c-killed: NOT OK: cut off"), "{out}");
    assert!(out.contains("1 of 5 run(s) ok"), "{out}");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_vibrotwin"))
        .args(["bench", "check"])
        .arg(c.join("a-whole"))
        .output()
        .expect("run");
    assert!(o.status.success());
}

#[test]
fn a_heap_beyond_the_fill_is_an_invalid_stretch_even_in_an_old_record() {
    use vibrotwin::record::check::check_run;
    let dir = tempfile::tempdir().expect("tmp");
    let d = dir.path().join("r");
    let (w, rec) = RecordWriter::create(&d, &run_toml()).expect("create");
    rec.event(0.0, "drive_on", "").expect("push");
    for i in 0..100u32 {
        let t = f64::from(i) * 0.1;
        // pinned at 65 mm from t = 5 s, as the old simulator's gauge did
        rec.heap(t, (t * 13.0).min(65.0)).expect("push");
        rec.displacement(t, 0.0).expect("push");
    }
    rec.event(9.9, "drive_off", "end of setpoint")
        .expect("push");
    drop(rec);
    w.finish().expect("finish");
    let c = check_run(&read_run(&d).expect("read"));
    assert!(!c.ok());
    let s = c
        .invalid
        .iter()
        .find(|i| i.why.contains("fill can make"))
        .expect("flagged");
    // 24.05 mm × 1.05 = 25.3 mm is passed at t = 2.0 s (26 mm)
    assert!(
        (s.from_s - 2.0).abs() < 1e-9 && (s.to_s - 9.9).abs() < 1e-9,
        "{s:?}"
    );
}

#[test]
fn plots_are_pngs_with_their_text() {
    let dir = tempfile::tempdir().expect("tmp");
    let d = dir.path().join("r");
    record_with(
        &d,
        &[
            (0.0, "drive_on", ""),
            (0.1, "ramp_up_done", ""),
            (0.9, "ramp_down", ""),
            (0.99, "drive_off", ""),
        ],
        1000,
    );
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_vibrotwin"))
        .args(["bench", "plot"])
        .arg(&d)
        .env("FONTCONFIG_FILE", "/nonexistent")
        .output()
        .expect("run");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "displacement_zoom.png",
        "amplitude_envelope.png",
        "heap.png",
    ] {
        let bytes = std::fs::read(d.join("plots").join(f)).expect(f);
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{f}");
        assert!(bytes.len() > 5000, "{f}: {} bytes", bytes.len());
    }
    assert!(
        read_run(&d).is_ok(),
        "the plots folder does not disturb the record"
    );
}
