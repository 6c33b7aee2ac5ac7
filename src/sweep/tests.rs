//! The sweep's contract: cache hits and misses, what enters the key, a stopped sweep
//! resumed, failures kept to their point, results of two engines kept apart, and specs
//! refused with the field named. Tiny runs (20 beads, hundredths of a second).

use super::cache::Cache;
use super::key::{content_key, key_for, EngineVersion};
use super::local::run_points_with;
use super::spec::Study;
use super::*;
use crate::config::{from_str, SimConfig, EMBEDDED_MINI};
use std::path::Path;
use std::sync::atomic::Ordering;

const TINY: &[&str] = &[
    "fill.count=20",
    "fill.rate_per_s=2000",
    "fill.batch_interval_s=0.002",
    "time.generation_s=0.02",
    "time.vibration_s=0.02",
    "measures.coordination_times_s=[0.01]",
];

fn tiny(extra: &[&str]) -> SimConfig {
    let o: Vec<String> = TINY.iter().chain(extra).map(|s| s.to_string()).collect();
    from_str(EMBEDDED_MINI, "mini", &o).expect("a valid tiny config")
}

fn point(id: &str, extra: &[&str]) -> Point {
    Point {
        id: id.into(),
        config: tiny(extra),
    }
}

fn opts(cache: &Path) -> SweepOptions {
    SweepOptions {
        jobs: 2,
        ..SweepOptions::new(cache)
    }
}

fn engine(tag: &str) -> EngineVersion {
    EngineVersion {
        crate_version: "0.1.0".into(),
        fingerprint: tag.repeat(64 / tag.len().max(1)),
    }
}

fn statuses(r: &[PointResult]) -> Vec<&'static str> {
    r.iter().map(|x| x.status.word()).collect()
}

#[test]
fn a_second_sweep_takes_every_point_from_the_cache() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let o = opts(&tmp.path().join("cache"));
    let pts = vec![point("a", &[]), point("b", &["drive.amplitude_mm=0.25"])];
    let first = run_points(pts.clone(), &o).expect("runs");
    assert_eq!(statuses(&first), ["ran", "ran"]);
    for r in &first {
        for f in [
            "config.toml",
            "timeseries.csv",
            "summary.json",
            "conveyance.csv",
            "point.json",
        ] {
            assert!(r.dir.join(f).is_file(), "{} has no {f}", r.dir.display());
        }
        assert!(r.wall_s.is_some_and(|w| w > 0.0));
        assert_eq!(
            r.key,
            cache_key(&tiny(if r.id == "a" {
                &[]
            } else {
                &["drive.amplitude_mm=0.25"]
            }))
            .expect("key")
        );
    }
    let series = std::fs::read_to_string(first[0].dir.join("timeseries.csv")).expect("series");
    // the same points again, in another order and one renamed: nothing runs
    let again = vec![
        point("b2", &["drive.amplitude_mm=0.25"]),
        point("a", &["run.threads=2"]),
    ];
    let second = run_points(again, &o).expect("runs");
    assert_eq!(statuses(&second), ["cached", "cached"]);
    assert_eq!(second[0].id, "b2", "input order and ids are kept");
    assert_eq!(second[0].dir, first[1].dir);
    assert_eq!(
        second[1].wall_s, first[0].wall_s,
        "the wall time of the run that made it"
    );
    assert_eq!(
        std::fs::read_to_string(second[1].dir.join("timeseries.csv")).expect("series"),
        series
    );
    // a changed point misses
    let third = run_points(vec![point("c", &["drive.frequency_hz=40"])], &o).expect("runs");
    assert_eq!(statuses(&third), ["ran"]);
    // each run was on one thread
    let s = third[0].summary().expect("summary");
    assert_eq!(s["threads"], 1);
}

#[test]
fn the_key_follows_results_not_threads_names_or_outputs() {
    let e = EngineVersion::current();
    let k = |c: &SimConfig| key_for(c, &e).expect("key");
    let base = tiny(&[]);
    assert_eq!(k(&base), k(&tiny(&["run.threads=2"])));
    assert_eq!(k(&base), k(&tiny(&["run.name=\"other\""])));
    assert_eq!(k(&base), k(&tiny(&["output.vtk_every_s=0.01"])));
    assert_eq!(
        k(&base),
        k(&tiny(&["drive.frequency_hz=50"])),
        "50 and 50.0 are one value"
    );
    assert_ne!(k(&base), k(&tiny(&["drive.amplitude_mm=0.25"])));
    assert_ne!(k(&base), k(&tiny(&["run.seed=7"])));
    assert_ne!(k(&base), k(&tiny(&["contact.friction_pw=0.7"])));
    // another engine: another key, the content key stays
    assert_ne!(k(&base), key_for(&base, &engine("1")).expect("key"));
    assert_ne!(
        key_for(&base, &engine("1")).expect("key"),
        key_for(&base, &engine("2")).expect("key")
    );
    let mut other_version = e.clone();
    other_version.crate_version = "9.9.9".into();
    assert_ne!(k(&base), key_for(&base, &other_version).expect("key"));
    assert_eq!(
        content_key(&base).expect("key"),
        content_key(&tiny(&["run.threads=2"])).expect("key")
    );
}

#[test]
fn the_key_hashes_input_files_by_content() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let (a, b) = (tmp.path().join("a.stl"), tmp.path().join("b.stl"));
    std::fs::write(&a, "solid one\nendsolid one\n").expect("write");
    std::fs::write(&b, "solid one\nendsolid one\n").expect("write");
    let with = |p: &Path| tiny(&[&format!("trough.mesh_stl=\"{}\"", p.display())]);
    let e = EngineVersion::current();
    let ka = key_for(&with(&a), &e).expect("key");
    assert_eq!(
        ka,
        key_for(&with(&b), &e).expect("key"),
        "same bytes, another path"
    );
    assert_ne!(ka, key_for(&tiny(&[]), &e).expect("key"));
    std::fs::write(&b, "solid two\nendsolid two\n").expect("write");
    assert_ne!(ka, key_for(&with(&b), &e).expect("key"), "changed bytes");
    let missing = key_for(&with(&tmp.path().join("none.stl")), &e).expect_err("no file");
    assert!(missing.to_string().contains("trough.mesh_stl"), "{missing}");
}

#[test]
fn the_compiled_fingerprint_is_that_of_the_sources() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let now = fingerprint::fingerprint(root, fingerprint::ENGINE_SOURCES).expect("fingerprint");
    assert_eq!(
        now,
        EngineVersion::current().fingerprint,
        "build.rs did not rerun after a change to an engine source"
    );
    // and it follows the content of a source
    let tmp = tempfile::tempdir().expect("tempdir");
    std::fs::create_dir_all(tmp.path().join("src")).expect("mkdir");
    std::fs::write(tmp.path().join("src/a.rs"), "fn a() {}").expect("write");
    let one = fingerprint::fingerprint(tmp.path(), &["src"]).expect("fp");
    std::fs::write(tmp.path().join("src/a.rs"), "fn a() { }").expect("write");
    assert_ne!(
        one,
        fingerprint::fingerprint(tmp.path(), &["src"]).expect("fp")
    );
    assert!(fingerprint::fingerprint(tmp.path(), &["gone"]).is_err());
}

#[test]
fn a_failed_point_does_not_stop_the_others() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let bad_mesh = tmp.path().join("bad.stl");
    std::fs::write(&bad_mesh, "not an stl at all").expect("write");
    let mut refused = tiny(&[]);
    refused.drive.frequency_hz = -5.0;
    let pts = vec![
        Point {
            id: "refused".into(),
            config: refused,
        },
        point("no-mesh", &["trough.mesh_stl=\"/nonexistent/t.stl\""]),
        point("good", &[]),
        point(
            "bad-mesh",
            &[&format!("trough.mesh_stl=\"{}\"", bad_mesh.display())],
        ),
    ];
    let r = run_points(pts, &opts(&tmp.path().join("cache"))).expect("runs");
    assert_eq!(statuses(&r), ["failed", "failed", "ran", "failed"]);
    let msg = |i: usize| match &r[i].status {
        PointStatus::Failed(m) => m.clone(),
        s => panic!("{s:?}"),
    };
    assert!(
        msg(0).starts_with("point refused:") && msg(0).contains("frequency_hz"),
        "{}",
        msg(0)
    );
    assert!(
        msg(1).starts_with("point no-mesh:") && msg(1).contains("trough.mesh_stl"),
        "{}",
        msg(1)
    );
    assert!(
        msg(3).starts_with("point bad-mesh:") && msg(3).contains("scenario"),
        "{}",
        msg(3)
    );
    // nothing of the failed run is left to be taken for a result
    let partial = r[2]
        .dir
        .parent()
        .and_then(Path::parent)
        .expect("engine dir")
        .join("partial");
    assert_eq!(std::fs::read_dir(partial).expect("partial").count(), 0);
}

#[test]
fn duplicate_ids_are_refused_and_equal_keys_run_once() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let o = opts(&tmp.path().join("cache"));
    let e = run_points(vec![point("a", &[]), point("a", &["run.seed=3"])], &o)
        .expect_err("two points named a");
    assert!(e.to_string().contains("'a'"), "{e}");
    assert!(
        run_points(vec![point("a/b", &[])], &o).is_err(),
        "not a folder name"
    );
    let r = run_points(vec![point("x", &[]), point("y", &["run.threads=3"])], &o).expect("runs");
    assert_eq!(statuses(&r), ["ran", "cached"]);
    assert_eq!(r[0].dir, r[1].dir);
    assert_eq!(r[1].id, "y");
}

#[test]
fn a_stopped_run_is_resumed_from_its_checkpoint() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let o = opts(&tmp.path().join("cache"));
    let cfg = tiny(&["run.threads=1"]);
    let e = EngineVersion::current();
    // a stop before any point starts: nothing runs, nothing enters the cache
    o.stop.store(true, Ordering::Relaxed);
    let r = run_points(vec![point("p", &[])], &o).expect("runs");
    assert_eq!(statuses(&r), ["stopped"]);
    assert!(!r[0].dir.exists());
    o.stop.store(false, Ordering::Relaxed);
    // a run stopped half way (as Ctrl-C leaves it), in the cache's partial folder
    let cache = Cache::open(&o.cache_dir, &e).expect("cache");
    let key = key_for(&cfg, &e).expect("key");
    let (work, resumed) = cache.work_dir(&key).expect("work dir");
    assert!(!resumed);
    let ropts = crate::runner::RunOptions {
        out: work.clone(),
        progress: false,
        stop: o.stop.clone(),
        checkpoint_every_s: None,
        stop_at_s: Some(0.03),
        rrd: None,
        resume_threads: None,
    };
    let half = crate::runner::run(&cfg, crate::scenario::build(&cfg).expect("builds"), &ropts)
        .expect("runs");
    assert!(half.summary.interrupted);
    assert!(
        cache.lookup(&key).is_none(),
        "a stopped run is not a result"
    );
    let r = run_points(vec![point("p", &[])], &o).expect("resumes");
    assert_eq!(statuses(&r), ["ran"]);
    assert!(
        !work.exists(),
        "the stopped run was taken over, not left beside a new one"
    );
    assert!(!r[0].dir.join("checkpoint.bin").exists());
    // bitwise the run that never stopped
    let straight = tmp.path().join("straight");
    let sopts = crate::runner::RunOptions {
        out: straight.clone(),
        stop_at_s: None,
        ..ropts
    };
    crate::runner::run(&cfg, crate::scenario::build(&cfg).expect("builds"), &sopts).expect("runs");
    assert_eq!(
        std::fs::read_to_string(straight.join("timeseries.csv")).expect("a"),
        std::fs::read_to_string(r[0].dir.join("timeseries.csv")).expect("b")
    );
}

#[test]
fn results_of_another_engine_are_kept_apart() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let o = opts(&tmp.path().join("cache"));
    let old = run_points_with(vec![point("p", &[])], &o, &engine("1")).expect("runs");
    assert_eq!(statuses(&old), ["ran"]);
    let new = run_points_with(vec![point("p", &[])], &o, &engine("2")).expect("runs");
    assert_eq!(
        statuses(&new),
        ["ran"],
        "not taken from the other engine's results"
    );
    assert_ne!(old[0].dir, new[0].dir);
    let c = Cache::open(&o.cache_dir, &engine("2")).expect("opens");
    assert_eq!(c.other_engines, vec![engine("1").id()]);
    assert_eq!(
        statuses(&run_points_with(vec![point("p", &[])], &o, &engine("1")).expect("runs")),
        ["cached"]
    );
    // an engine folder whose marker names another engine is refused
    let forged = o.cache_dir.join(engine("3").id());
    std::fs::create_dir_all(&forged).expect("mkdir");
    std::fs::copy(
        o.cache_dir.join(engine("1").id()).join("ENGINE.toml"),
        forged.join("ENGINE.toml"),
    )
    .expect("copy");
    let e = run_points_with(vec![point("p", &[])], &o, &engine("3")).expect_err("refused");
    assert!(format!("{e:#}").contains("not of this engine"), "{e:#}");
}

#[test]
fn a_cache_of_another_layout_or_no_cache_is_refused() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path().join("cache");
    std::fs::create_dir_all(&dir).expect("mkdir");
    std::fs::write(dir.join("CACHE.toml"), "layout = 2\n").expect("write");
    std::fs::write(dir.join("keep.txt"), "a result of the other version").expect("write");
    let e = run_points(vec![point("p", &[])], &opts(&dir)).expect_err("refused");
    let m = format!("{e:#}");
    assert!(m.contains("layout 2") && m.contains("layout 1"), "{m}");
    assert!(dir.join("keep.txt").is_file(), "nothing of it removed");
    let other = tmp.path().join("notes");
    std::fs::create_dir_all(&other).expect("mkdir");
    std::fs::write(other.join("a.txt"), "mine").expect("write");
    let e = run_points(vec![point("p", &[])], &opts(&other)).expect_err("refused");
    assert!(format!("{e:#}").contains("not a sweep cache"), "{e:#}");
}

#[test]
fn longest_first_by_the_kept_timings() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let e = EngineVersion::current();
    let cache = Cache::open(&tmp.path().join("cache"), &e).expect("cache");
    let cfgs = [
        tiny(&[]),
        tiny(&["run.seed=2"]),
        tiny(&["run.seed=3"]),
        tiny(&["fill.count=10"]),
    ];
    let ck: Vec<String> = cfgs.iter().map(|c| content_key(c).expect("key")).collect();
    cache.set_timing(&ck[0], 5.0).expect("timing");
    cache.set_timing(&ck[1], 50.0).expect("timing");
    let order = super::local::order_for_test(&cache, &cfgs);
    // the never timed first (larger work first), then by known time
    assert_eq!(order, vec![2, 3, 1, 0]);
}

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).expect("write");
    p
}

fn spec_err(text: &str) -> String {
    let tmp = tempfile::tempdir().expect("tempdir");
    let p = write(tmp.path(), "s.toml", text);
    format!("{:#}", Study::load(&p).expect_err("refused"))
}

const BASE: &str = "[base]\nconfig = \"/work/none.toml\"\n";

#[test]
fn specs_refuse_what_they_do_not_know() {
    let e = spec_err(&format!(
        "{BASE}[grid]\ndrive.amplitude_mm = [0.3]\ngird = 1\n"
    ));
    assert!(e.contains("gird"), "{e}");
    let e = spec_err(&format!(
        "grdi = 1\n{BASE}[grid]\ndrive.amplitude_mm = [0.3]\n"
    ));
    assert!(e.contains("unknown field `grdi`"), "{e}");
    let e = spec_err(&format!("{BASE}[grid]\n"));
    assert!(e.contains("empty grid"), "{e}");
    let e = spec_err(&format!("{BASE}[grid]\ndrive.amplitude_mm = []\n"));
    assert!(
        e.contains("grid.drive.amplitude_mm") && e.contains("empty"),
        "{e}"
    );
    let e = spec_err(&format!("{BASE}[grid]\ndrive.amplitude_mm = 0.3\n"));
    assert!(e.contains("grid.drive.amplitude_mm"), "{e}");
    let e = spec_err(BASE);
    assert!(e.contains("exactly one of"), "{e}");
    let e = spec_err(&format!(
        "seeds = []\n{BASE}[grid]\ndrive.amplitude_mm = [0.3]\n"
    ));
    assert!(e.contains("seeds: an empty list"), "{e}");
    let e = spec_err(&format!("point = []\n{BASE}"));
    assert!(e.contains("empty list"), "{e}");
    let e = spec_err(&format!(
        "{BASE}[[point]]\nid = \"a\"\n[[point]]\nid = \"a\"\nset = {{ run.seed = 2 }}\n"
    ));
    assert!(e.contains("'a'"), "{e}");
    let e = spec_err(&format!(
        "id = \"x{{nope}}\"\n{BASE}[grid]\ndrive.amplitude_mm = [0.3]\n"
    ));
    assert!(e.contains("'{nope}'") && e.contains("none of"), "{e}");
    let e = spec_err("[grid]\ndrive.amplitude_mm = [0.3]\n");
    assert!(e.contains("missing field `base`"), "{e}");
}

#[test]
fn specs_make_grids_lists_and_csv_rows_with_seeds() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let base = write(tmp.path(), "base.toml", EMBEDDED_MINI);
    let grid = write(
        tmp.path(),
        "grid.toml",
        "seeds = [1, 2]\n[base]\nconfig = \"base.toml\"\nset = [\"fill.count=20\"]\n\
         [grid]\ndrive.amplitude_mm = [0.25, 0.3]\n\"drive.frequency_hz\" = [40, 50]\n",
    );
    let s = Study::load(&grid).expect("loads");
    assert_eq!(s.base, spec::Base::Config { path: base.clone() });
    assert_eq!(s.points.len(), 8);
    assert_eq!(s.points[0].id, "amplitude_mm=0.25_frequency_hz=40_seed1");
    assert_eq!(
        s.input_columns,
        ["drive.amplitude_mm", "drive.frequency_hz", "run.seed"]
    );
    let pts = s
        .configs(&["time.vibration_s=0.5".into()])
        .expect("configs");
    assert_eq!(pts[1].config.run.seed, 2);
    assert_eq!(pts[7].config.drive.frequency_hz, 50.0);
    assert_eq!(pts[7].config.fill.count, 20);
    assert_eq!(pts[7].config.time.vibration_s, 0.5);

    write(
        tmp.path(),
        "rows.csv",
        "run,e,mu,note\n1,0.3,0.5,x\n2,0.5,0.7,y\n",
    );
    let csv = write(
        tmp.path(),
        "csv.toml",
        "id = \"run{run}\"\n[base]\nconfig = \"base.toml\"\n[csv]\npath = \"rows.csv\"\n\
         columns = { e = \"contact.restitution_pw\", mu = [\"contact.friction_pp\", \"contact.friction_pw\"] }\n",
    );
    let s = Study::load(&csv).expect("loads");
    let pts = s.configs(&[]).expect("configs");
    assert_eq!(pts[1].id, "run2");
    assert_eq!(
        pts[1].config.contact.pairs["restitution_pw"].as_float(),
        Some(0.5)
    );
    assert_eq!(
        pts[1].config.contact.pairs["friction_pw"].as_float(),
        Some(0.7)
    );
    assert_eq!(
        pts[1].config.contact.pairs["friction_pp"].as_float(),
        Some(0.7)
    );
    assert!(s.points[1].inputs.contains(&("note".into(), "y".into())));
    let bad = write(
        tmp.path(),
        "badcol.toml",
        "[base]\nconfig = \"base.toml\"\n[csv]\npath = \"rows.csv\"\ncolumns = { mu_x = \"contact.friction_pp\" }\n",
    );
    let e = format!("{:#}", Study::load(&bad).expect_err("no such column"));
    assert!(e.contains("csv.columns.mu_x"), "{e}");

    let list = write(
        tmp.path(),
        "list.toml",
        "[base]\nconfig = \"base.toml\"\n[[point]]\nid = \"ok\"\nset = { drive.amplitude_mm = 0.3 }\n\
         [[point]]\nid = \"refused\"\nset = { drive.amplitude_mm = \"much\" }\n\
         [[point]]\nid = \"also-refused\"\nset = { fill.count = 0 }\n",
    );
    let e = format!(
        "{:#}",
        Study::load(&list)
            .expect("loads")
            .configs(&[])
            .expect_err("refused")
    );
    assert!(e.contains("2 of 3 points refused"), "{e}");
    assert!(
        e.contains("point refused (drive.amplitude_mm=\"much\"):"),
        "{e}"
    );
    assert!(
        e.contains("point also-refused (fill.count=0):")
            && e.contains("fill.count = 0: at least one bead"),
        "{e}"
    );
}

#[test]
fn the_slurm_script_runs_each_point_as_an_array_task() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let o = opts(&tmp.path().join("cache"));
    let e = EngineVersion::current();
    let plan = slurm::plan(
        vec![
            point("a", &[]),
            point("b", &["run.seed=5"]),
            point("c", &["run.seed=6"]),
        ],
        &o,
        &e,
        true,
    )
    .expect("plan");
    assert!(!o.cache_dir.exists(), "a dry plan writes nothing");
    assert_eq!(plan.to_run, [0, 1, 2]);
    let mut s = slurm::SlurmOptions::new(tmp.path().join("slurm"), "my study").expect("opts");
    s.exe = "/opt/vt/vibrotwin".into();
    s.chdir = "/home/me/proj".into();
    s.max_running = Some(2);
    s.sbatch_args = vec!["--partition=short".into(), "--time=01:00:00".into()];
    let script = slurm::script(&plan.manifest, Path::new("/shared/out/slurm/7-1"), &s);
    for line in [
        "#!/bin/bash",
        "#SBATCH --job-name=vt-my_study",
        "#SBATCH --array=0-2%2",
        "#SBATCH --cpus-per-task=1",
        "#SBATCH --output=/shared/out/slurm/7-1/logs/%A_%a.out",
        "#SBATCH --chdir=/home/me/proj",
        "#SBATCH --partition=short",
        "#SBATCH --time=01:00:00",
        "exec '/opt/vt/vibrotwin' sweep --slurm-task '/shared/out/slurm/7-1/manifest.json' \
         --index \"${SLURM_ARRAY_TASK_ID:?not a Slurm array task}\"",
    ] {
        assert!(
            script.lines().any(|l| l == line),
            "no line {line:?} in\n{script}"
        );
    }
    // the manifest's configs give the same keys (what a task checks)
    for p in &plan.manifest.points {
        let c = from_str(&p.config_toml, "manifest", &[]).expect("parses");
        assert_eq!(key_for(&c, &e).expect("key"), p.key);
    }
}
