//! The command line as a lab uses it, over pseudo-terminals: the dry run, the default
//! bench config from another folder, a port that does not exist, `devices identify` and
//! `read-gauge`, refused `--fault` schedules and a link folder in use.

mod bench_support;

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn vibrotwin(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vibrotwin"))
        .current_dir(cwd)
        .args(args)
        .env_remove("VIBROTWIN_BENCH")
        .stdin(Stdio::null())
        .output()
        .expect("run vibrotwin")
}

fn text(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn a_dry_run_checks_everything_drives_nothing_and_finds_the_bench_from_anywhere() {
    let dir = tempfile::tempdir().expect("tmp");
    let recipe = bench_support::root().join("configs/recipes/paper.toml");
    let recipe = recipe.to_str().expect("utf-8");
    // No --bench, run from a folder that has no configs/: the default is found.
    let o = vibrotwin(
        dir.path(),
        &[
            "bench",
            "run",
            "--dry-run",
            "--simulate",
            "--recipe",
            recipe,
            "--out",
            "c",
        ],
    );
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    for want in [
        "plan: 3 setpoint(s)",
        "paper-A0.30_f50",
        "paper-A0.40_f50: pause (empty the silo",
        "paper-A0.30_f60",
        "drive time 184.3 s",
        "plus 2 pause(s)",
        "exciter box on",
        "firmware 1.2",
        "gateway on",
        "firmware 0.1.0",
        "nothing was driven",
    ] {
        assert!(out.contains(want), "missing `{want}` in\n{out}");
    }
    assert!(!dir.path().join("c").exists(), "a dry run writes no record");
    // An output folder that exists is refused before driving.
    std::fs::create_dir_all(dir.path().join("c/paper-A0.40_f50")).expect("mkdir");
    let o = vibrotwin(
        dir.path(),
        &[
            "bench",
            "run",
            "--dry-run",
            "--simulate",
            "--recipe",
            recipe,
            "--out",
            "c",
        ],
    );
    let (_, err) = text(&o);
    assert!(!o.status.success());
    assert!(err.contains("paper-A0.40_f50 exists"), "{err}");
    // With --resume it is left out of the plan instead.
    let o = vibrotwin(
        dir.path(),
        &[
            "bench",
            "run",
            "--dry-run",
            "--resume",
            "--simulate",
            "--recipe",
            recipe,
            "--out",
            "c",
        ],
    );
    let (out, err) = text(&o);
    assert!(o.status.success(), "{err}");
    assert!(out.contains("paper-A0.40_f50: skipped"), "{out}");
}

#[test]
fn a_port_that_does_not_exist_is_an_open_error_and_no_emergency_stop() {
    let dir = tempfile::tempdir().expect("tmp");
    let root = bench_support::root();
    let o = vibrotwin(
        dir.path(),
        &[
            "bench",
            "run",
            "--recipe",
            root.join("configs/recipes/quick.toml")
                .to_str()
                .expect("utf-8"),
            "--bench",
            root.join("configs/devices/bench.toml")
                .to_str()
                .expect("utf-8"),
            "--exciter-port",
            "/nonexistent/hev50",
            "--gateway-port",
            "/nonexistent/gateway",
            "--out",
            "runs",
        ],
    );
    let (_, err) = text(&o);
    assert!(!o.status.success());
    assert!(err.contains("cannot open /nonexistent/hev50"), "{err}");
    assert!(!err.contains("emergency stop"), "nothing drove: {err}");
    assert!(!dir.path().join("runs").exists());
}

#[test]
fn fault_schedules_that_cannot_happen_are_refused() {
    let dir = tempfile::tempdir().expect("tmp");
    let bench = bench_support::root().join("configs/devices/bench.toml");
    let bench = bench.to_str().expect("utf-8");
    let links = dir.path().join("links");
    let links = links.to_str().expect("utf-8");
    for (fault, says) in [
        ("gateway:crc@-1", "time"),
        ("gateway:crc@nan", "time"),
        ("gateway:crc@inf", "time"),
        ("gateway:crc@1e30", "time"),
        ("exciter:alarm:300@1", "gateway fault"),
    ] {
        let t = Instant::now();
        let o = vibrotwin(
            dir.path(),
            &[
                "devices",
                "simulate",
                "--bench",
                bench,
                "--link-dir",
                links,
                "--fault",
                fault,
            ],
        );
        let (_, err) = text(&o);
        assert!(!o.status.success(), "{fault} accepted");
        assert!(err.contains(says) && err.contains(fault), "{fault}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(t.elapsed() < Duration::from_secs(10));
    }
}

#[test]
fn a_second_simulator_does_not_take_over_a_link_folder_in_use() {
    let dir = tempfile::tempdir().expect("tmp");
    let bench = bench_support::root().join("configs/devices/bench.toml");
    let links = dir.path().join("links");
    let mut first = Command::new(env!("CARGO_BIN_EXE_vibrotwin"))
        .args(["devices", "simulate", "--bench"])
        .arg(&bench)
        .arg("--link-dir")
        .arg(&links)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn");
    let t = Instant::now();
    while !links.join("gateway").exists() && t.elapsed() < Duration::from_secs(20) {
        std::thread::sleep(Duration::from_millis(20));
    }
    let target = std::fs::read_link(links.join("gateway")).expect("link");
    let o = Command::new(env!("CARGO_BIN_EXE_vibrotwin"))
        .args(["devices", "simulate", "--bench"])
        .arg(&bench)
        .arg("--link-dir")
        .arg(&links)
        .stdin(Stdio::null())
        .output()
        .expect("second");
    let (_, err) = text(&o);
    assert!(!o.status.success());
    assert!(
        err.contains("in use") && err.contains(&first.id().to_string()),
        "{err}"
    );
    assert_eq!(
        std::fs::read_link(links.join("gateway")).expect("link"),
        target,
        "untouched"
    );
    Command::new("kill")
        .args(["-TERM", &first.id().to_string()])
        .status()
        .expect("kill");
    let _ = first.wait();
    assert!(
        !links.join(".lock").exists(),
        "the lock goes with its holder"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn identify_and_read_gauge_talk_to_the_devices() {
    let dir = tempfile::tempdir().expect("tmp");
    let (_sim, bench) = bench_support::sim(&dir.path().join("links"));
    let root = bench_support::root();
    let args = |cmd: &str| {
        vec![
            "devices".to_string(),
            cmd.to_string(),
            "--bench".into(),
            root.join("configs/devices/bench.toml")
                .display()
                .to_string(),
            "--exciter-port".into(),
            bench.config.exciter.port.clone(),
            "--gateway-port".into(),
            bench.config.gateway.port.clone(),
        ]
    };
    let run = |a: Vec<String>| {
        Command::new(env!("CARGO_BIN_EXE_vibrotwin"))
            .args(a)
            .stdin(Stdio::null())
            .output()
            .expect("run")
    };
    let a = args("identify");
    let o = tokio::task::spawn_blocking(move || run(a))
        .await
        .expect("join");
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    assert!(
        out.contains("exciter box on") && out.contains("firmware 1.2"),
        "{out}"
    );
    assert!(
        out.contains("device id 20560") && out.contains("idle"),
        "{out}"
    );
    assert!(
        out.contains("firmware 0.1.0") && out.contains("0x5151"),
        "{out}"
    );
    assert!(
        out.contains("2 channel(s)") && out.contains("12-bit"),
        "{out}"
    );
    let mut a = args("read-gauge");
    a.extend(["--seconds".into(), "0.3".into()]);
    let o = tokio::task::spawn_blocking(move || run(a))
        .await
        .expect("join");
    let (out, err) = text(&o);
    assert!(o.status.success(), "{out}\n{err}");
    // The fake gauge reads 30 mm over its empty silo: (30/14 + 2.5) V of 5 V is 3802 counts.
    assert!(out.contains("raw 380") && out.contains("counts"), "{out}");
    let set = out
        .lines()
        .find_map(|l| {
            l.strip_prefix("over the empty silo floor, set heap_gauge.empty_reading_mm = ")
        })
        .expect("the line to set");
    let v: f64 = set.trim().parse().expect("number");
    assert!((v - 30.0).abs() < 0.1, "{v}");
}
