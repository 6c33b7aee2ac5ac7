//! `bench run --simulate --twin`: the live twin against the simulated devices, over real
//! pseudo-terminals, through the binary as a user runs it. A tiny trough (80 beads) and
//! a short setpoint keep it to seconds of DEM.

mod bench_support;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use vibrotwin::record::check::check_run;
use vibrotwin::record::read_run;

const RECIPE: &str = r#"
id_prefix = "live"
[[setpoint]]
amplitude_mm = 0.30
frequency_hz = 50.0
duration_s = 1.5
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

/// The shipped bench config with a fast ramp (0.3 mm in 0.15 s) and its map found.
fn bench_config(dir: &Path) -> std::path::PathBuf {
    let root = bench_support::root().join("configs/devices");
    let text = std::fs::read_to_string(root.join("bench.toml")).expect("bench.toml");
    let map = root.join("hev50.toml");
    let text = text
        .replace(
            "register_map = \"hev50.toml\"",
            &format!("register_map = {:?}", map.display().to_string()),
        )
        .replace("ramp_rate_mm_per_s = 0.5", "ramp_rate_mm_per_s = 2.0");
    assert!(
        text.contains("ramp_rate_mm_per_s = 2.0"),
        "bench.toml changed"
    );
    let p = dir.join("bench.toml");
    std::fs::write(&p, text).expect("write bench.toml");
    p
}

fn csv_rows(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).expect("csv");
    let head = r
        .headers()
        .expect("header")
        .iter()
        .map(String::from)
        .collect();
    let rows = r
        .records()
        .map(|x| x.expect("row").iter().map(String::from).collect())
        .collect();
    (head, rows)
}

fn column(head: &[String], rows: &[Vec<String>], name: &str) -> Vec<Option<f64>> {
    let k = head.iter().position(|h| h == name).expect(name);
    rows.iter().map(|r| r[k].parse::<f64>().ok()).collect()
}

/// Amplitude of the component at `f` Hz (least squares of offset, cos, sin).
fn amplitude(t: &[f64], x: &[f64], f: f64) -> f64 {
    let w = 2.0 * std::f64::consts::PI * f;
    let mut a = nalgebra::DMatrix::<f64>::zeros(t.len(), 3);
    for (i, &ti) in t.iter().enumerate() {
        a[(i, 0)] = 1.0;
        a[(i, 1)] = (w * ti).cos();
        a[(i, 2)] = (w * ti).sin();
    }
    let b = nalgebra::DVector::from_column_slice(x);
    let c = a.svd(true, true).solve(&b, 1e-12).expect("solve");
    c[1].hypot(c[2])
}

#[test]
fn the_live_twin_follows_a_simulated_bench_run() {
    let dir = tempfile::tempdir().expect("tmp");
    let bench = bench_config(dir.path());
    let recipe = dir.path().join("recipe.toml");
    std::fs::write(&recipe, RECIPE).expect("recipe");
    // the paper's model, settled for less time: the pour is the part before the drive
    let model = dir.path().join("model.toml");
    let paper = std::fs::read_to_string(bench_support::root().join("configs/models/paper.toml"))
        .expect("paper model");
    let quick = paper.replace("settle_s = 0.2 ", "settle_s = 0.1 ");
    assert_ne!(quick, paper, "paper.toml changed");
    std::fs::write(&model, quick).expect("model");
    let out = dir.path().join("runs");
    let started = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_vibrotwin"))
        .args(["bench", "run", "--simulate", "--twin", "--quiet", "--bench"])
        .arg(&bench)
        .arg("--model")
        .arg(&model)
        .arg("--recipe")
        .arg(&recipe)
        .arg("--out")
        .arg(&out)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn vibrotwin");
    while child.try_wait().expect("wait").is_none() {
        if started.elapsed() > Duration::from_secs(300) {
            let _ = child.kill();
            panic!("bench run --twin did not end in 300 s");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let o = child.wait_with_output().expect("output");
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert!(o.status.success(), "{stdout}\n{stderr}");
    assert!(
        stdout.contains("twin live-A0.30_f50: finished"),
        "{stdout}\n{stderr}"
    );

    // the bench's own record is whole, whatever the twin did
    let run_dir = out.join("live-A0.30_f50");
    let r = read_run(&run_dir).expect("the record");
    assert!(check_run(&r).ok(), "{:?}", check_run(&r));
    let heap_end = r.heap.last().expect("heap rows").0;

    // rows every 10 ms of record time, up to the record's end (the twin finished)
    let (head, rows) = csv_rows(&run_dir.join("twin_live.csv"));
    let t: Vec<f64> = column(&head, &rows, "t_s").into_iter().flatten().collect();
    assert_eq!(t.len(), rows.len(), "every row has its time");
    assert!(t.windows(2).all(|w| (w[1] - w[0] - 0.01).abs() < 1e-6));
    assert!(t[0].abs() < 1e-9, "from drive-on: {}", t[0]);
    assert!(
        *t.last().expect("rows") >= heap_end - 0.011,
        "the twin stops at {:?}, the record at {heap_end}",
        t.last()
    );
    let h_pred = column(&head, &rows, "h_predicted_mm");
    assert!(h_pred.iter().all(|h| h.is_some_and(f64::is_finite)));
    let full = 9.07 / (std::f64::consts::PI * 1.5 * 1.5 / 4.0);
    assert!(h_pred.iter().flatten().all(|&h| (0.0..=full).contains(&h)));
    let h_meas = column(&head, &rows, "h_measured_mm");
    assert!(h_meas.iter().flatten().count() > rows.len() / 2);
    let rtf: Vec<f64> = column(&head, &rows, "rtf").into_iter().flatten().collect();
    assert!(rtf.iter().any(|&r| r > 0.0));
    let behind: Vec<f64> = column(&head, &rows, "behind_s")
        .into_iter()
        .flatten()
        .collect();
    // at least a reconstruction chunk behind while the bench drives
    assert!(behind.iter().any(|&b| b > 0.1), "{behind:?}");

    // the motion the trough followed is the commanded one: the laser reads 0.3 mm at
    // 50 Hz 9.5 % low through its lag, which the twin undoes
    let on = r
        .events
        .iter()
        .find(|e| e.kind == "ramp_up_done")
        .expect("ramp done");
    let down = r
        .events
        .iter()
        .find(|e| e.kind == "ramp_down")
        .expect("ramp down");
    let (mh, mrows) = csv_rows(&run_dir.join("twin_live_motion.csv"));
    let mt = column(&mh, &mrows, "t_s");
    let mx = column(&mh, &mrows, "x_mm");
    let (ht, hx): (Vec<f64>, Vec<f64>) = mt
        .iter()
        .zip(&mx)
        .filter_map(|(t, x)| Some(((*t)?, (*x)?)))
        .filter(|(t, _)| *t > on.t_s + 0.05 && *t < down.t_s)
        .unzip();
    assert!(ht.len() > 500, "{} motion rows in the hold", ht.len());
    let a = amplitude(&ht, &hx, 50.0);
    assert!((a - 0.3).abs() < 0.3 * 0.03, "the wall moved {a} mm");
    let (lt, lx): (Vec<f64>, Vec<f64>) = r
        .displacement
        .iter()
        .copied()
        .filter(|(t, _)| *t > on.t_s + 0.05 && *t < down.t_s)
        .unzip();
    let read = amplitude(&lt, &lx, 50.0);
    assert!(read < 0.93 * a, "the laser read {read} mm, the twin {a} mm");

    let s: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(run_dir.join("twin_live.json")).expect("summary"),
    )
    .expect("json");
    assert_eq!(s["ending"], "finished", "{s}");
    assert!(s["rtf"].as_f64().expect("rtf") > 0.0, "{s}");
    let b = s["behind_at_bench_end_s"].as_f64().expect("behind");
    assert!(b.is_finite() && b > 0.0, "{s}");
    // live: the motion was reconstructed, and the DEM ran with it, while the bench drove
    // (the fill was poured ahead, while the bench connected and settled)
    assert!(s["chunks_while_recording"].as_u64() >= Some(2), "{s}");
    assert!(s["rows_while_recording"].as_u64() >= Some(1), "{s}");
    assert!(s["behind_max_s"].as_f64().expect("max") >= 0.1, "{s}");
    assert_eq!(s["dropped_messages"], 0, "{s}");
    let wa = s["wall_amplitude_mm"].as_f64().expect("wall amplitude");
    assert!((wa - 0.3).abs() < 0.3 * 0.03, "{s}");
    assert!(s["h_predicted_final_mm"]
        .as_f64()
        .is_some_and(f64::is_finite));
    assert_eq!(s["bead_count"], 80);
}
