//! The simulated bench with the DEM plant (`bench run --simulate --plant dem`) over
//! pseudo-terminals, on a tiny trough (80 beads, 12 mm x 3 mm, 1 s of hold): the record's
//! heap follows the DEM run's discharged count by eq. 8 and not the formula plant's heap;
//! a bad truth-model key or a trough the engine refuses is named before anything is
//! written.

mod bench_support;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use bench_support::root;
use vibrotwin::record::read_run;

/// The micro campaign's trough, fill and silo (`configs/campaigns/micro.toml`) as a recipe.
fn micro_recipe(dir: &Path, region_x_mm: &str) -> PathBuf {
    let path = dir.join("micro.toml");
    let text = format!(
        r#"id_prefix = "micro"
[procedure]
empty_silo_between_setpoints = true
[[setpoint]]
amplitude_mm = 0.30
frequency_hz = 50.0
duration_s = 1.0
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
region_x_mm = {region_x_mm}
[silo]
diameter_mm = 1.5
"#
    );
    std::fs::write(&path, text).expect("write recipe");
    path
}

/// The test's own run cache (emptied by the test that runs the DEM, so it holds only the
/// run it makes).
fn cache() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join("plant_dem_cache")
}

fn bench_run(recipe: &Path, out: &Path, extra: &[&str]) -> Output {
    let bench = root().join("configs/devices/bench.toml");
    let mut args = vec![
        "bench",
        "run",
        "--simulate",
        "--quiet",
        "--bench",
        bench.to_str().expect("utf-8"),
        "--recipe",
        recipe.to_str().expect("utf-8"),
        "--out",
        out.to_str().expect("utf-8"),
    ];
    args.extend_from_slice(extra);
    Command::new(env!("CARGO_BIN_EXE_vibrotwin"))
        .args(&args)
        .env("VIBROTWIN_SWEEP_CACHE", cache())
        .env("RUST_BACKTRACE", "0")
        .stdin(Stdio::null())
        .output()
        .expect("run vibrotwin")
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Every `timeseries.csv` under `dir`.
fn timeseries(dir: &Path, found: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let p = e.path();
        if p.is_dir() {
            timeseries(&p, found);
        } else if p.file_name().is_some_and(|n| n == "timeseries.csv") {
            found.push(p);
        }
    }
}

/// Eq. 8 from a DEM run's own rows, read here and not through the plant: (t_s, h_mm) from
/// the drive's start, h = N_c / N_total * V_tot / (pi d0^2 / 4).
fn eq8_curve(timeseries: &Path) -> Vec<(f64, f64)> {
    let full = 9.07 / (std::f64::consts::PI * 1.5 * 1.5 / 4.0);
    let mut rdr = csv::Reader::from_path(timeseries).expect("timeseries.csv");
    let heads = rdr.headers().expect("header").clone();
    let col = |n: &str| heads.iter().position(|h| h == n).expect("column");
    let (t, n) = (col("t_s"), col("discharged"));
    rdr.records()
        .map(|r| {
            let r = r.expect("row");
            let v = |i: usize| r[i].parse::<f64>().expect("number");
            (v(t), v(n) / 80.0 * full)
        })
        .filter(|p| p.0 >= 0.0)
        .collect()
}

fn at(curve: &[(f64, f64)], t: f64) -> f64 {
    let i = curve
        .partition_point(|p| p.0 <= t)
        .clamp(1, curve.len() - 1);
    let ((t0, h0), (t1, h1)) = (curve[i - 1], curve[i]);
    if t <= t0 || t1 <= t0 {
        return if t <= t0 { h0 } else { h1 };
    }
    h0 + (h1 - h0) * ((t - t0) / (t1 - t0)).min(1.0)
}

/// The record's heap against a curve: the rms difference over the run, the curve shifted
/// by at most 100 ms (the record's time starts at the drive-on command, as the host
/// timed it; the trough moves, and the DEM's drive starts, when the box's output has
/// risen), and the mean difference over the last 100 ms (after the drive-off, where the
/// heap is at rest).
fn against(heap: &[(f64, f64)], curve: &[(f64, f64)]) -> (f64, f64) {
    let rms_at = |shift: f64| {
        (heap
            .iter()
            .map(|&(t, h)| (h - at(curve, t + shift)).powi(2))
            .sum::<f64>()
            / heap.len() as f64)
            .sqrt()
    };
    let rms = (-20..=20)
        .map(|k| rms_at(f64::from(k) * 0.005))
        .fold(f64::INFINITY, f64::min);
    let t_end = heap.last().expect("rows").0;
    let last: Vec<f64> = heap
        .iter()
        .filter(|p| p.0 > t_end - 0.1)
        .map(|&(t, h)| h - at(curve, t))
        .collect();
    (rms, last.iter().sum::<f64>() / last.len() as f64)
}

#[test]
fn the_recorded_heap_follows_the_dem_run_and_not_the_formula() {
    let dir = tempfile::tempdir().expect("tmp");
    let _ = std::fs::remove_dir_all(cache());
    let recipe = micro_recipe(dir.path(), "[3.0, 7.0]");
    let out = dir.path().join("dem");
    let o = bench_run(&recipe, &out, &["--plant", "dem"]);
    ok(&o);
    let run = out.join("micro-A0.30_f50");
    let r = read_run(&run).expect("a valid record");
    assert!(
        vibrotwin::record::check::check_run(&r).ok(),
        "the record checks ok"
    );

    let mut found = Vec::new();
    timeseries(&cache(), &mut found);
    assert_eq!(found.len(), 1, "one DEM run for one setpoint: {found:?}");
    let dem = eq8_curve(&found[0]);
    let final_dem = dem.last().expect("rows").1;
    assert!(
        final_dem > 0.5,
        "the DEM discharges within the run ({final_dem} mm)"
    );

    // The fake gauge's noise is 50 µm rms a sample; a heap row averages ~20 of them, and
    // the ADC's step is 17 µm.
    let (rms, last) = against(&r.heap, &dem);
    assert!(rms < 0.03, "rms {rms} mm from the DEM's eq. 8 heap");
    assert!(last.abs() < 0.05, "final height {last} mm from the DEM's");

    // The plant's truth beside the record is the same curve.
    let truth = std::fs::read_to_string(run.join("truth/heap_true.csv")).expect("truth");
    let t_last: (f64, f64) = truth
        .lines()
        .last()
        .and_then(|l| l.split_once(','))
        .map(|(t, h)| (t.parse().expect("t"), h.parse().expect("h")))
        .expect("a row");
    assert!((t_last.1 - at(&dem, t_last.0)).abs() < 1e-5, "{t_last:?}");

    // The formula plant's record of the same recipe is another heap.
    let formula = dir.path().join("formula");
    ok(&bench_run(&recipe, &formula, &[]));
    let f = read_run(&formula.join("micro-A0.30_f50")).expect("record");
    assert!(!formula.join("micro-A0.30_f50/truth").exists());
    let (rms_f, _) = against(&f.heap, &dem);
    eprintln!("DEM final {final_dem:.3} mm; DEM plant rms {rms:.4}, last {last:.4}; formula rms {rms_f:.3} mm");
    assert!(
        rms_f > 0.3,
        "the formula's heap is {rms_f} mm rms from the DEM's, the DEM plant's {rms}"
    );
}

#[test]
fn a_bad_truth_model_key_or_a_refused_trough_is_named_before_anything_is_written() {
    let dir = tempfile::tempdir().expect("tmp");
    let recipe = micro_recipe(dir.path(), "[3.0, 7.0]");
    let out = dir.path().join("runs");
    for (extra, wants) in [
        (
            vec!["--plant", "dem", "--plant-set", "contact.bogus_pw=1"],
            vec!["contact.bogus_pw", "no contact part"],
        ),
        (
            vec!["--plant", "dem", "--plant-set", "twin.pour_speed=1"],
            vec![
                "--plant-set twin.pour_speed=1",
                "unknown field `pour_speed`",
            ],
        ),
        (
            vec!["--plant-set", "contact.friction_pw=0.5"],
            vec!["give --plant dem"],
        ),
    ] {
        let o = bench_run(&recipe, &out, &extra);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{extra:?} must fail");
        for w in wants {
            assert!(err.contains(w), "{extra:?}: `{w}` missing in\n{err}");
        }
        assert!(
            !err.contains("simulated devices"),
            "refused before the bench starts: {err}"
        );
        assert!(!out.exists(), "{extra:?}: nothing written");
    }
    // a fill region past the trough's end: the engine refuses the case, naming the recipe
    let bad = micro_recipe(dir.path(), "[3.0, 20.0]");
    let o = bench_run(&bad, &out, &["--plant", "dem"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        err.contains("micro.toml") && err.contains("the engine refuses"),
        "{err}"
    );
    assert!(err.contains("region_x_mm"), "{err}");
    assert!(!out.exists(), "nothing written");
}
