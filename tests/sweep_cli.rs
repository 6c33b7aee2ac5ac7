//! `vibrotwin sweep` end to end: a tiny study run, rerun from the cache, stopped with
//! Ctrl-C and resumed, with a failing point, and through a Slurm job array (the printed
//! script, and a stand-in `sbatch` that runs the array's tasks here).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BASE_SET: &str = "set = [\"fill.count=20\", \"fill.rate_per_s=2000\", \
    \"fill.batch_interval_s=0.002\", \"time.generation_s=0.02\", \"time.vibration_s=0.02\", \
    \"measures.coordination_times_s=[0.01]\"]";

fn vt() -> Command {
    Command::new(env!("CARGO_BIN_EXE_vibrotwin"))
}

fn mini() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/mini.toml")
}

fn spec(dir: &Path, points: &str) -> PathBuf {
    let p = dir.join("study.toml");
    let text = format!(
        "name = \"tiny\"\n[base]\nconfig = \"{}\"\n{BASE_SET}\n{points}",
        mini().display()
    );
    std::fs::write(&p, text).expect("write spec");
    p
}

fn sweep(spec: &Path, out: &Path, cache: &Path, extra: &[&str]) -> Output {
    vt().arg("sweep")
        .arg(spec)
        .arg("--out")
        .arg(out)
        .arg("--cache")
        .arg(cache)
        .arg("--quiet")
        .args(extra)
        .output()
        .expect("runs vibrotwin")
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn rows(out: &Path) -> Vec<csv::StringRecord> {
    let mut r = csv::Reader::from_path(out.join("results.csv")).expect("results.csv");
    r.records().map(|x| x.expect("row")).collect()
}

#[test]
fn a_study_runs_then_comes_from_the_cache() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let s2 = tmp.path().join("grid.toml");
    std::fs::write(
        &s2,
        format!(
            "seeds = [1, 2]\n[base]\nconfig = \"{}\"\n{BASE_SET}\n[grid]\ndrive.amplitude_mm = [0.25, 0.3]\n",
            mini().display()
        ),
    )
    .expect("write");
    let (out, cache) = (tmp.path().join("out"), tmp.path().join("cache"));
    let o = sweep(&s2, &out, &cache, &["--jobs", "2"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("4 points: 4 ran, 0 cached"),
        "{}",
        text(&o)
    );
    let r = rows(&out);
    assert_eq!(r.len(), 4);
    assert_eq!(&r[0][0], "amplitude_mm=0.25_seed1");
    for id in ["amplitude_mm=0.25_seed1", "amplitude_mm=0.3_seed2"] {
        assert!(out.join("points").join(id).join("summary.json").is_file());
    }
    let md = std::fs::read_to_string(out.join("results.md")).expect("md");
    assert!(
        md.contains("| amplitude_mm=0.3_seed2 | ran | 0.3 | 2 |"),
        "{md}"
    );
    let o = sweep(&s2, &out, &cache, &[]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("4 points: 0 ran, 4 cached"),
        "{}",
        text(&o)
    );
    // the dry run names what is cached and writes nothing new
    let o = sweep(
        &s2,
        &out,
        &cache,
        &["--dry-run", "--set", "drive.frequency_hz=40"],
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("0 in the cache, 4 to run"),
        "{}",
        text(&o)
    );
}

#[test]
fn a_failed_point_is_reported_and_the_others_kept() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let s = spec(
        tmp.path(),
        "[[point]]\nid = \"good\"\n[[point]]\nid = \"no-mesh\"\nset = { trough.mesh_stl = \"/nonexistent/t.stl\" }\n",
    );
    let (out, cache) = (tmp.path().join("out"), tmp.path().join("cache"));
    let o = sweep(&s, &out, &cache, &[]);
    assert!(!o.status.success());
    let t = text(&o);
    assert!(t.contains("1 ran, 0 cached, 1 failed"), "{t}");
    assert!(
        t.contains("point no-mesh: trough.mesh_stl: cannot read"),
        "{t}"
    );
    let r = rows(&out);
    assert_eq!((&r[0][1], &r[1][1]), ("ran", "failed"));
    assert!(out.join("points/good/timeseries.csv").is_file());
    // a refused point stops the sweep before anything runs, naming point and field
    let bad = spec(
        tmp.path(),
        "[[point]]\nid = \"fast\"\nset = { drive.frequency_hz = -50 }\n",
    );
    let o = sweep(&bad, &tmp.path().join("out2"), &cache, &[]);
    assert!(!o.status.success());
    let t = text(&o);
    assert!(t.contains("point fast (drive.frequency_hz=-50)"), "{t}");
    assert!(t.contains("frequency_hz"), "{t}");
    assert!(!tmp.path().join("out2/results.csv").exists());
}

#[test]
fn ctrl_c_keeps_finished_points_and_the_same_command_resumes() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let s = spec(
        tmp.path(),
        "[[point]]\nid = \"a\"\nset = { time.vibration_s = 0.4 }\n\
         [[point]]\nid = \"b\"\nset = { time.vibration_s = 0.4, run.seed = 2 }\n\
         [[point]]\nid = \"c\"\nset = { time.vibration_s = 0.4, run.seed = 3 }\n",
    );
    let (out, cache) = (tmp.path().join("out"), tmp.path().join("cache"));
    let child = vt()
        .arg("sweep")
        .arg(&s)
        .arg("--out")
        .arg(&out)
        .arg("--cache")
        .arg(&cache)
        .args(["--quiet", "--jobs", "1"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("starts");
    // Ctrl-C once the first point is in the cache
    let finished = || -> usize {
        std::fs::read_dir(&cache)
            .into_iter()
            .flatten()
            .flatten()
            .filter(|e| e.path().join("ENGINE.toml").is_file())
            .filter_map(|e| std::fs::read_dir(e.path().join("points")).ok())
            .map(|d| d.count())
            .sum()
    };
    let t0 = std::time::Instant::now();
    while finished() == 0 {
        assert!(t0.elapsed().as_secs() < 120, "no point finished");
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    let pid = child.id().to_string();
    let k = Command::new("kill")
        .args(["-INT", &pid])
        .status()
        .expect("kill");
    assert!(k.success());
    let o = child.wait_with_output().expect("waits");
    let t = text(&o);
    assert!(!o.status.success(), "{t}");
    assert!(t.contains("not finished"), "{t}");
    let first = rows(&out);
    let done: Vec<String> = first
        .iter()
        .filter(|r| &r[1] == "ran")
        .map(|r| r[0].to_string())
        .collect();
    assert!(!done.is_empty() && done.len() < 3, "{t}");
    // the same command: the finished points come from the cache, the rest run
    let o = sweep(&s, &out, &cache, &["--jobs", "1"]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(
        t.contains(&format!("{} ran, {} cached", 3 - done.len(), done.len())),
        "{t}"
    );
    for r in rows(&out) {
        let expect = if done.contains(&r[0].to_string()) {
            "cached"
        } else {
            "ran"
        };
        assert_eq!(&r[1], expect);
    }
}

#[test]
fn slurm_dry_run_prints_the_job_array() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let s = spec(
        tmp.path(),
        "[[point]]\nid = \"a\"\n[[point]]\nid = \"b\"\nset = { run.seed = 2 }\n",
    );
    let (out, cache) = (tmp.path().join("out"), tmp.path().join("cache"));
    let o = sweep(
        &s,
        &out,
        &cache,
        &[
            "--slurm",
            "--dry-run",
            "--sbatch-arg=--partition=short",
            "--max-running",
            "4",
        ],
    );
    let t = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(o.status.success(), "{}", text(&o));
    assert!(t.starts_with("#!/bin/bash\n"), "{t}");
    for l in [
        "#SBATCH --array=0-1%4",
        "#SBATCH --partition=short",
        "#SBATCH --cpus-per-task=1",
    ] {
        assert!(t.lines().any(|x| x == l), "no {l} in\n{t}");
    }
    assert!(t.contains("sweep --slurm-task '"), "{t}");
    assert!(
        t.contains(&format!("#SBATCH --output={}", out.join("slurm").display())),
        "{t}"
    );
    assert!(!cache.exists() && !out.exists(), "a dry run writes nothing");
}

#[test]
fn slurm_array_tasks_fill_the_cache_and_the_sweep_collects_them() {
    let tmp = tempfile::tempdir().expect("tempdir");
    // a stand-in for `sbatch --parsable --wait`: prints a job id, runs every task here
    let fake = tmp.path().join("sbatch");
    std::fs::write(
        &fake,
        "#!/bin/bash\nfor a in \"$@\"; do script=$a; done\n\
         read -r lo hi < <(sed -n 's/^#SBATCH --array=\\([0-9]*\\)-\\([0-9]*\\).*/\\1 \\2/p' \"$script\")\n\
         echo 4242\nrc=0\n\
         for i in $(seq \"$lo\" \"$hi\"); do [ \"$i\" = \"${SKIP_TASK:-}\" ] && continue; \
         SLURM_ARRAY_TASK_ID=$i bash \"$script\" >\"$script.$i.log\" 2>&1 || rc=1; done\n\
         exit $rc\n",
    )
    .expect("write");
    let ok = Command::new("chmod")
        .arg("+x")
        .arg(&fake)
        .status()
        .expect("chmod");
    assert!(ok.success());
    let s = spec(
        tmp.path(),
        "[[point]]\nid = \"a\"\n[[point]]\nid = \"b\"\nset = { run.seed = 2 }\n\
         [[point]]\nid = \"broken\"\nset = { trough.mesh_stl = \"/nonexistent/t.stl\" }\n",
    );
    let (out, cache) = (tmp.path().join("out"), tmp.path().join("cache"));
    let run = || {
        vt().arg("sweep")
            .arg(&s)
            .arg("--out")
            .arg(&out)
            .arg("--cache")
            .arg(&cache)
            .args(["--quiet", "--slurm"])
            .env("VIBROTWIN_SBATCH", &fake)
            .output()
            .expect("runs")
    };
    let o = run();
    let t = text(&o);
    assert!(t.contains("submitted Slurm job 4242"), "{t}");
    assert!(t.contains("3 points: 2 ran, 0 cached, 1 failed"), "{t}");
    assert!(t.contains("point broken: trough.mesh_stl"), "{t}");
    assert_eq!(rows(&out).len(), 3);
    assert!(out.join("points/b/summary.json").is_file());
    // the same results as a local run of the same points
    let local = tmp.path().join("local");
    let o2 = sweep(&s, &local, &tmp.path().join("cache2"), &[]);
    assert!(text(&o2).contains("2 ran"), "{}", text(&o2));
    assert_eq!(
        std::fs::read_to_string(out.join("points/b/timeseries.csv")).expect("a"),
        std::fs::read_to_string(local.join("points/b/timeseries.csv")).expect("b")
    );
    // again: nothing to submit (the broken point is refused before submission)
    let o = run();
    let t = text(&o);
    assert!(t.contains("2 cached, 0 to submit"), "{t}");
    assert!(!t.contains("submitted"), "{t}");
    // a task killed outright (here: never run) leaves no status: failed, its log named
    let o = vt()
        .arg("sweep")
        .arg(&s)
        .arg("--out")
        .arg(tmp.path().join("out3"))
        .arg("--cache")
        .arg(tmp.path().join("cache3"))
        .args(["--quiet", "--slurm", "--set", "drive.frequency_hz=40"])
        .env("VIBROTWIN_SBATCH", &fake)
        .env("SKIP_TASK", "1")
        .output()
        .expect("runs");
    let t = text(&o);
    assert!(t.contains("1 ran, 0 cached, 2 failed"), "{t}");
    assert!(
        t.contains("point b: its Slurm task left no result and no status; see ")
            && t.contains("/logs/4242_1.out"),
        "{t}"
    );
}

#[test]
fn a_reference_curve_adds_its_rates_and_the_largest_difference() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let reference = tmp.path().join("ref.csv");
    // beads out in the reference at vibration times 0, 0.01, 0.02 s; the tiny run has none
    std::fs::write(&reference, "t_s,discharged\n0,0\n0.01,1\n0.02,3\n").expect("write");
    let s = tmp.path().join("ref.toml");
    std::fs::write(
        &s,
        format!(
            "table_columns = [\"discharged_final\"]\n[base]\nconfig = \"{}\"\n{BASE_SET}\n\
             [[point]]\nid = \"p\"\n[reference]\ncsv = \"ref.csv\"\nwindows_s = [[0.0, 0.02]]\n",
            mini().display()
        ),
    )
    .expect("write");
    let out = tmp.path().join("out");
    let o = sweep(&s, &out, &tmp.path().join("cache"), &[]);
    assert!(o.status.success(), "{}", text(&o));
    let mut r = csv::Reader::from_path(out.join("results.csv")).expect("csv");
    let h = r.headers().expect("header").clone();
    let row = r.records().next().expect("a row").expect("row");
    let col = |name: &str| {
        let i = h
            .iter()
            .position(|x| x == name)
            .unwrap_or_else(|| panic!("no {name} in {h:?}"));
        row[i].to_string()
    };
    assert_eq!(col("discharged_final"), "0");
    assert_eq!(col("max_abs_diff_discharged"), "3");
    // the reference's least-squares slope over 0-0.02 s: 150 beads/s of 20
    let ref_rate: f64 = col("ref_rc_0-0.02s_per_s").parse().expect("a number");
    assert!((ref_rate - 7.5).abs() < 1e-6, "{ref_rate}");
    assert_eq!(
        col("rc_0-0.02s_per_s").parse::<f64>().expect("a number"),
        0.0
    );
    let md = std::fs::read_to_string(out.join("results.md")).expect("md");
    assert!(
        md.contains("| id | status | discharged_final | ref_rc_per_s |"),
        "{md}"
    );
}
