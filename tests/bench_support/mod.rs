//! Shared set-up for the bench tests: a short recipe, fast limits, simulated devices.
#![allow(dead_code)]

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use vibrotwin::bench::config::{Recipe, Setpoint};
use vibrotwin::bench::simulated::{self, SimBench, SimOptions};
use vibrotwin::bench::{
    run_recipe, Bench, BenchError, FakeOperator, RecipeOutcome, RunOptions, StopControl,
};

pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

pub fn bench_template() -> Bench {
    let mut b =
        Bench::load(&root().join("configs/devices/bench.toml")).expect("shipped bench config");
    b.config.limits.ramp_rate_mm_per_s = 2.0; // 0.3 mm in 150 ms: short tests
    b
}

pub fn recipe(setpoints: &[(f64, f64, f64)]) -> Recipe {
    let limits = bench_template().config.limits;
    let mut r = Recipe::load(&root().join("configs/recipes/quick.toml"), &limits).expect("recipe");
    r.id_prefix = "test".into();
    r.setpoints = setpoints
        .iter()
        .map(|&(amplitude_mm, frequency_hz, duration_s)| Setpoint {
            amplitude_mm,
            frequency_hz,
            duration_s,
        })
        .collect();
    r
}

pub fn sim(dir: &Path) -> (SimBench, Bench) {
    sim_with(dir, SimOptions::default())
}

pub fn sim_with(dir: &Path, opts: SimOptions) -> (SimBench, Bench) {
    // warnings (reopened ports, gaps) in the output of a failing test
    let _ = tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env()
                .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn")),
        )
        .with_test_writer()
        .try_init();
    let t = bench_template();
    let sim = simulated::spawn(&t, dir, None, None, opts).expect("sim");
    let b = sim.bench(&t);
    (sim, b)
}

/// Options with the simulated operator of `sim` and no live sinks.
pub fn options(sim: &SimBench) -> RunOptions {
    RunOptions::new(Box::new(FakeOperator::new(sim.gateway.clone())))
}

/// Runs `recipe` with default options.
pub async fn run(
    sim: &SimBench,
    bench: &Bench,
    recipe: &Recipe,
    out: &Path,
) -> Result<RecipeOutcome, BenchError> {
    run_recipe(bench, recipe, out, options(sim)).await
}

/// Waits (up to `limit`) until the simulated box drives; returns when it started.
pub async fn wait_driving(sim: &SimBench, limit: Duration) -> Instant {
    let t0 = Instant::now();
    while t0.elapsed() < limit {
        if sim.exciter.state().running {
            return Instant::now();
        }
        tokio::time::sleep(Duration::from_millis(2)).await;
    }
    panic!("the box never started driving");
}

/// Starts `run_recipe` on the runtime with the simulated operator; returns its task and
/// its stop switch.
pub fn spawn_run(
    sim: &SimBench,
    bench: &Bench,
    recipe: &Recipe,
    out: &Path,
) -> (
    tokio::task::JoinHandle<Result<RecipeOutcome, BenchError>>,
    StopControl,
) {
    let opts = options(sim);
    let stop = opts.stop.clone();
    let (b, r, o) = (bench.clone(), recipe.clone(), out.to_path_buf());
    let task = tokio::spawn(async move { run_recipe(&b, &r, &o, opts).await });
    (task, stop)
}

/// The real binary running the paper recipe against `bench`'s (simulated) ports into
/// `out`, stdin and stdout closed, stderr as given.
pub fn spawn_binary_run(bench: &Bench, out: &Path, stderr: Stdio) -> Child {
    Command::new(env!("CARGO_BIN_EXE_vibrotwin"))
        .args(["bench", "run", "--quiet", "--recipe"])
        .arg(root().join("configs/recipes/paper.toml"))
        .arg("--bench")
        .arg(root().join("configs/devices/bench.toml"))
        .args(["--exciter-port", &bench.config.exciter.port])
        .args(["--gateway-port", &bench.config.gateway.port])
        .arg("--out")
        .arg(out)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(stderr)
        .spawn()
        .expect("spawn vibrotwin")
}
