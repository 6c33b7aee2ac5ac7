//! `vibrotwin bench run` (record a recipe on the bench, or on simulated devices; `--dry-run`
//! makes only the checks before driving), `vibrotwin bench check` (is each record whole
//! and valid) and `vibrotwin bench plot` (PNGs of records).

use std::path::{Path, PathBuf};

use anyhow::Context;

use crate::bench::live::{ChannelSink, LiveSink, TerminalStatus};
use crate::bench::simulated::{self, SimOptions};
use crate::bench::stop::StopLevel;
use crate::bench::{
    dry_run, run_recipe, Bench, FakeOperator, Operator, Recipe, RunOptions, StopControl,
    TerminalOperator,
};
use crate::devices::hev50::Hev50;
use crate::devices::Exciter;
use crate::record::check::{check_run, report, run_folders};
use crate::record::run_toml::fill_height_mm;
use crate::record::run_toml::{Drive, RunInfo};
use crate::record::RunToml;
use crate::twin::live::{LiveOptions, LiveOutcome, LiveTwin};
use crate::twin::model::ModelFile;
use crate::twin::wall_motion::{SensorResponse, Settings};

/// Where the bench config is looked for when `--bench` is not given.
pub const BENCH_CONFIG: &str = "configs/devices/bench.toml";

#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub command: BenchCommand,
}

#[derive(Debug, clap::Subcommand)]
pub enum BenchCommand {
    /// Run every setpoint of a recipe and write one run record per setpoint.
    Run(RunArgs),
    /// Check run records (run folders, or campaign folders of them): complete or how they
    /// ended, invalid stretches, amplitude against the setpoint. Fails if any is not ok.
    Check { runs: Vec<PathBuf> },
    /// Write PNGs of run records: displacement zoom, amplitude envelope, heap height.
    Plot(PlotArgs),
}

#[derive(Debug, clap::Args)]
pub struct RunArgs {
    #[arg(long)]
    pub recipe: PathBuf,
    /// The campaign folder: one run folder per setpoint goes into it.
    #[arg(long, default_value = "runs")]
    pub out: PathBuf,
    /// Bench config; without it `$VIBROTWIN_BENCH`, then `configs/devices/bench.toml` in
    /// the current folder or above it, then beside the executable or its source tree.
    #[arg(long)]
    pub bench: Option<PathBuf>,
    /// Override the exciter port of the bench config.
    #[arg(long)]
    pub exciter_port: Option<String>,
    /// Override the gateway port of the bench config.
    #[arg(long)]
    pub gateway_port: Option<String>,
    /// Run against simulated devices started in this process on pty pairs.
    #[arg(long)]
    pub simulate: bool,
    /// Make only the checks before driving (limits, run ids, output folders, device
    /// identities) and print the plan and its duration.
    #[arg(long)]
    pub dry_run: bool,
    /// Go on with a stopped recipe: setpoints whose folder exists are left out.
    #[arg(long)]
    pub resume: bool,
    /// Show the run live in the rerun viewer (needs a build with `--features rerun`).
    #[arg(long)]
    pub viewer: bool,
    /// No status line on stderr.
    #[arg(long)]
    pub quiet: bool,
    /// With --simulate, what makes the heap the gauge reads: `formula` (a hand-made heap
    /// model) or `dem` (a DEM run of the recipe's trough per setpoint, made or taken from
    /// the sweep cache before the bench starts).
    #[arg(long, value_enum, default_value_t = PlantKind::Formula)]
    pub plant: PlantKind,
    /// --plant dem: the truth model file; default: the paper's (built in).
    #[arg(long)]
    pub plant_model: Option<PathBuf>,
    /// --plant dem: override a truth-model value (physics the twin's model does not have),
    /// e.g. --plant-set 'contact.cohesion={ model = "sjkr", energy_density_j_per_m3 = 3e4 }'
    /// (repeatable).
    #[arg(long = "plant-set", value_name = "KEY=VALUE")]
    pub plant_set: Vec<String>,
    /// --plant dem: DEM runs at once (each on one thread); default: one per core.
    #[arg(long)]
    pub plant_jobs: Option<usize>,
    /// --plant dem: the run cache (default: the sweep's: $VIBROTWIN_SWEEP_CACHE, else
    /// ~/.cache/vibrotwin/sweep).
    #[arg(long)]
    pub cache: Option<PathBuf>,
    #[command(flatten)]
    pub twin: TwinFlags,
}

/// What the simulated heap gauge reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlantKind {
    /// `SimpleHeap`: the heap grows with Γ − 1 until the fill runs out.
    Formula,
    /// A DEM run of the recipe's trough (`plant::dem_heap`).
    Dem,
}

/// The live twin (docs/TWIN.md, "Live").
#[derive(Debug, clap::Args)]
pub struct TwinFlags {
    /// Run the DEM twin live beside the bench (one seed): it follows the measured trough
    /// motion and writes twin_live.csv, twin_live_motion.csv and twin_live.json (and,
    /// built with `--features rerun`, twin_live.rrd) into each run's folder.
    #[arg(long)]
    pub twin: bool,
    /// The twin's model file; default: the paper's calibrated set (built in).
    #[arg(long, requires = "twin")]
    pub model: Option<PathBuf>,
    /// When the bench closes a record, stop its twin there instead of finishing the
    /// simulation of the rest (the default, with a progress bar).
    #[arg(long, requires = "twin")]
    pub twin_no_finish: bool,
}

#[derive(Debug, clap::Args)]
pub struct PlotArgs {
    /// Run folders or campaign folders.
    pub runs: Vec<PathBuf>,
    /// Folder for the PNGs (one subfolder per run); default: `plots/` in each run folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

impl BenchArgs {
    pub fn run(self) -> anyhow::Result<()> {
        match self.command {
            BenchCommand::Run(a) => a.run(),
            BenchCommand::Check { runs } => check(&runs),
            BenchCommand::Plot(a) => plot(&a),
        }
    }
}

/// The bench config to use: the one named, or the first found where [`RunArgs::bench`]
/// says.
pub fn bench_config(given: Option<&Path>) -> anyhow::Result<PathBuf> {
    if let Some(p) = given {
        return Ok(p.to_path_buf());
    }
    if let Some(p) = std::env::var_os("VIBROTWIN_BENCH") {
        return Ok(PathBuf::from(p));
    }
    let mut tried = Vec::new();
    let mut roots: Vec<PathBuf> = Vec::new();
    if let Ok(cwd) = std::env::current_dir() {
        roots.extend(cwd.ancestors().map(Path::to_path_buf));
    }
    if let Ok(exe) = std::env::current_exe() {
        roots.extend(exe.ancestors().skip(1).map(Path::to_path_buf));
    }
    roots.push(PathBuf::from(env!("CARGO_MANIFEST_DIR")));
    for r in roots {
        let p = r.join(BENCH_CONFIG);
        if p.is_file() {
            tracing::info!("bench config {}", p.display());
            return Ok(p);
        }
        tried.push(r.display().to_string());
    }
    anyhow::bail!(
        "no bench config: give --bench FILE or set VIBROTWIN_BENCH (looked for {BENCH_CONFIG} in {})",
        tried.join(", ")
    )
}

fn check(paths: &[PathBuf]) -> anyhow::Result<()> {
    anyhow::ensure!(
        !paths.is_empty(),
        "name at least one run or campaign folder"
    );
    let runs = run_folders(paths).map_err(anyhow::Error::msg)?;
    let mut bad = 0;
    for dir in &runs {
        match crate::record::read_run(dir) {
            Ok(r) => {
                let c = check_run(&r);
                print!("{}", report(dir, &r, &c));
                if !c.ok() {
                    bad += 1;
                }
            }
            Err(e) => {
                println!("{}: NOT OK: unreadable: {e}", dir.display());
                bad += 1;
            }
        }
    }
    if runs.len() > 1 {
        println!("{} of {} run(s) ok", runs.len() - bad, runs.len());
    }
    anyhow::ensure!(bad == 0, "{bad} of {} run(s) not ok", runs.len());
    Ok(())
}

fn plot(a: &PlotArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        !a.runs.is_empty(),
        "name at least one run or campaign folder"
    );
    let runs = run_folders(&a.runs).map_err(anyhow::Error::msg)?;
    for dir in &runs {
        let r = crate::record::read_run(dir)?;
        let out = match &a.out {
            Some(o) => o.join(&r.run.run.id),
            None => dir.join("plots"),
        };
        for f in crate::bench::plot::plot_run(&r, &out)? {
            println!("{}", f.display());
        }
    }
    Ok(())
}

fn live_sinks(a: &RunArgs, twin: Option<&LiveTwin>) -> anyhow::Result<Vec<Box<dyn LiveSink>>> {
    let mut sinks: Vec<Box<dyn LiveSink>> = Vec::new();
    if !a.quiet {
        sinks.push(Box::new(match twin {
            Some(t) => TerminalStatus::with_extra(t.line.clone()),
            None => TerminalStatus::default(),
        }));
    }
    if a.viewer {
        #[cfg(feature = "rerun")]
        sinks.push(Box::new(crate::bench::viewer::Viewer::spawn()?));
        #[cfg(not(feature = "rerun"))]
        anyhow::bail!("--viewer: this build has no rerun viewer; build with `--features rerun`");
    }
    Ok(sinks)
}

impl RunArgs {
    pub fn run(self) -> anyhow::Result<()> {
        let bench_path = bench_config(self.bench.as_deref())?;
        let mut bench = Bench::load(&bench_path).with_context(|| "loading the bench config")?;
        let recipe = Recipe::load(&self.recipe, &bench.config.limits)
            .with_context(|| "loading the recipe")?;
        if let Some(p) = self.exciter_port.clone() {
            bench.config.exciter.port = p;
        }
        if let Some(p) = self.gateway_port.clone() {
            bench.config.gateway.port = p;
        }
        let mut plant = self.dem_plant(&bench, &recipe)?;
        let (twin, twin_sink) = match self.start_twin(&bench, &recipe)? {
            Some((t, s)) => (Some(t), Some(s)),
            None => (None, None),
        };
        let mut live = live_sinks(&self, twin.as_ref())?;
        live.extend(twin_sink.map(|s| Box::new(s) as Box<dyn LiveSink>));
        let rt = tokio::runtime::Builder::new_multi_thread()
            .enable_all()
            .build()?;
        rt.block_on(async move {
            let stop = StopControl::new();
            crate::bench::stop::on_signals(&stop)?;
            let mut sim_dir: Option<PathBuf> = None;
            let mut _sim = None;
            let mut operator: Box<dyn Operator> = Box::new(TerminalOperator);
            if self.simulate {
                let dir =
                    std::env::temp_dir().join(format!("vibrotwin-sim-{}", std::process::id()));
                let mut opts = SimOptions::with_fill(fill_height_mm(&recipe.fill, &recipe.silo));
                if let Some(h) = plant.clone() {
                    opts.heap = Box::new(h);
                }
                let sim = simulated::spawn(&bench, &dir, None, None, opts)
                    .with_context(|| "starting the simulated devices")?;
                bench = sim.bench(&bench);
                eprintln!(
                    "simulated devices: exciter {}, gateway {}",
                    sim.exciter_path.display(),
                    sim.gateway_path.display()
                );
                operator = Box::new(FakeOperator::new(sim.gateway.clone()));
                _sim = Some(sim);
                sim_dir = Some(dir);
            }
            if let Some(t) = &twin {
                wait_pour(t, &stop).await;
            }
            let result = self
                .drive(&bench, &recipe, stop.clone(), operator, live)
                .await;
            let twin = match twin {
                Some(t) => Some(wait_twin(t, &stop).await),
                None => None,
            };
            drop(_sim);
            if let Some(dir) = &sim_dir {
                let _ = std::fs::remove_dir_all(dir);
            }
            let mut twin_failed = 0;
            if let Some(outcome) = twin {
                let outcome = outcome?;
                for s in &outcome.runs {
                    println!("{}", s.line());
                    twin_failed += usize::from(s.ending.starts_with("failed"));
                }
                for e in &outcome.errors {
                    eprintln!("twin: {e}");
                }
                twin_failed += outcome.errors.len();
            }
            let result = match plant.take() {
                Some(h) => {
                    // beside whatever was recorded, stopped early or not
                    let written = h.write_truth(&self.out);
                    if let Err(e) = &written {
                        eprintln!("the DEM plant's truth was not written: {e:#}");
                    }
                    result.and(written.map(|_| ()))
                }
                None => result,
            };
            result?;
            anyhow::ensure!(
                twin_failed == 0,
                "the bench's records are whole, but the live twin failed on {twin_failed} of them (see above)"
            );
            Ok(())
        })
    }

    /// With `--plant dem`: the heap of the plan's DEM runs (`None` for a dry run, which
    /// only checks their cases). Every input is checked here, before the bench starts.
    fn dem_plant(
        &self,
        bench: &Bench,
        recipe: &Recipe,
    ) -> anyhow::Result<Option<crate::plant::dem_heap::DemHeap>> {
        use crate::plant::dem_heap::{self, PlantSettings};
        if self.plant == PlantKind::Formula {
            anyhow::ensure!(
                self.plant_model.is_none() && self.plant_set.is_empty(),
                "--plant-model and --plant-set choose the DEM plant's physics: give --plant dem"
            );
            return Ok(None);
        }
        anyhow::ensure!(
            self.simulate,
            "--plant dem stands in for the bench's heap: it needs --simulate"
        );
        let model =
            crate::twin::model::ModelFile::load(self.plant_model.as_deref(), &self.plant_set)
                .with_context(|| {
                    format!(
                        "the DEM plant's truth model ({}){}",
                        self.plant_model
                            .as_ref()
                            .map_or("--plant-model: the built-in paper model".into(), |p| {
                                format!("--plant-model {}", p.display())
                            }),
                        if self.plant_set.is_empty() {
                            String::new()
                        } else {
                            format!(" with --plant-set {}", self.plant_set.join(" --plant-set "))
                        }
                    )
                })?;
        let plan = crate::bench::run::plan(bench, recipe, &self.out, self.resume)
            .context("--plant dem: the recipe's plan")?;
        let settings = PlantSettings::new(model);
        let (runs, _) = dem_heap::layout(recipe, &plan, &settings);
        eprintln!(
            "DEM plant: {} run(s) of model '{}' ({}){}",
            runs.len(),
            settings.model.name,
            self.plant_model
                .as_ref()
                .map_or("built in".into(), |p| p.display().to_string()),
            if self.plant_set.is_empty() {
                String::new()
            } else {
                format!(", with {}", self.plant_set.join(", "))
            }
        );
        if self.dry_run {
            let scratch =
                std::env::temp_dir().join(format!("vibrotwin-plant-{}", std::process::id()));
            let cases = dem_heap::cases(&runs, &settings, &self.recipe, &scratch);
            std::fs::remove_dir_all(&scratch).ok();
            cases?;
            return Ok(None);
        }
        let dem = crate::twin::runs::DemOptions {
            jobs: self
                .plant_jobs
                .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
            cache_dir: match &self.cache {
                Some(c) => c.clone(),
                None => crate::cli::sweep::default_cache()?,
            },
            progress: !self.quiet,
            stop: Default::default(),
        };
        let started = std::time::Instant::now();
        let heap = dem_heap::precompute(recipe, &self.recipe, &plan, &settings, &dem)?;
        eprintln!(
            "DEM plant ready ({:.0} s; cache {})",
            started.elapsed().as_secs_f64(),
            dem.cache_dir.display()
        );
        Ok(Some(heap))
    }

    /// The live twin's thread and its sink, with `--twin` (and not `--dry-run`); a bad
    /// model file is refused before anything drives.
    fn start_twin(
        &self,
        bench: &Bench,
        recipe: &Recipe,
    ) -> anyhow::Result<Option<(LiveTwin, ChannelSink)>> {
        if !self.twin.twin {
            return Ok(None);
        }
        let model = ModelFile::load(self.twin.model.as_deref(), &[])?;
        if self.dry_run {
            return Ok(None);
        }
        let laser = &bench.config.laser;
        let opts = LiveOptions {
            model,
            sensor_default: SensorResponse {
                time_constant_s: laser.response_time_constant_s,
                gain: laser.gain,
            },
            motion: Settings::default(),
            out: self.out.clone(),
            finish: !self.twin.twin_no_finish,
            progress: !self.quiet,
            viewer: self.viewer,
            pour_ahead: recipe.setpoints.first().map(|sp| {
                RunToml::new(
                    RunInfo {
                        id: "recipe".into(),
                        notes: String::new(),
                    },
                    Drive {
                        amplitude_mm: sp.amplitude_mm,
                        frequency_hz: sp.frequency_hz,
                    },
                    recipe.trough.clone(),
                    recipe.fill.clone(),
                    recipe.silo.clone(),
                )
            }),
        };
        Ok(Some(LiveTwin::spawn(opts)?))
    }

    async fn drive(
        &self,
        bench: &Bench,
        recipe: &Recipe,
        stop: StopControl,
        operator: Box<dyn Operator>,
        live: Vec<Box<dyn LiveSink>>,
    ) -> anyhow::Result<()> {
        if self.dry_run {
            let plan = dry_run(bench, recipe, &self.out, self.resume)
                .await
                .context("dry run")?;
            println!(
                "plan: {} setpoint(s) of {} into {}",
                plan.setpoints.len(),
                self.recipe.display(),
                self.out.display()
            );
            print!("{}", plan.describe());
            println!("all checks passed; nothing was driven");
            return Ok(());
        }
        let opts = RunOptions {
            stop,
            operator,
            live,
            resume: self.resume,
            recipe_path: self.recipe.display().to_string(),
        };
        let (b, r, out) = (bench.clone(), recipe.clone(), self.out.clone());
        let task = tokio::spawn(async move { run_recipe(&b, &r, &out, opts).await });
        match task.await {
            Ok(Ok(outcome)) => {
                for s in &outcome.runs {
                    let a = s
                        .measured_amplitude_mm
                        .map_or("-".to_string(), |a| format!("{a:.4} mm"));
                    println!(
                        "{}: {} samples, {} gap(s), measured amplitude {a} (as read)",
                        s.dir.display(),
                        s.samples,
                        s.gaps
                    );
                }
                for id in &outcome.skipped {
                    println!("{id}: recorded before, left as it is");
                }
                if let Some(why) = &outcome.ended_early {
                    println!(
                        "recipe ended early ({why}); `--resume` goes on with the next setpoint"
                    );
                }
                Ok(())
            }
            Ok(Err(e)) => Err(anyhow::Error::new(e).context("bench run stopped")),
            Err(join) => {
                // A panic in the run: stop the drive over a fresh connection.
                let mut ex = Hev50::new(
                    bench.config.exciter.port.clone(),
                    bench.map.clone(),
                    bench.config.limits.clone(),
                );
                let stopped = ex.emergency_stop().await;
                anyhow::bail!("bench run panicked ({join}); emergency stop: {stopped:?}")
            }
        }
    }
}

/// Before the first drive, waits until the twin has poured its fill, so that it follows
/// the bench from the drive's start (a Ctrl-C ends the wait, and the recipe).
async fn wait_pour(twin: &LiveTwin, stop: &StopControl) {
    if twin.poured() {
        return;
    }
    eprintln!("the twin pours its fill before the drive starts (Ctrl-C ends the recipe here)");
    while !twin.poured() && !twin.is_finished() && stop.level() == StopLevel::None {
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
    }
}

/// Waits for the live twin after the bench: it finishes its records unless stopped (a
/// Ctrl-C now, or the bench's immediate stop), keeping everything it wrote.
async fn wait_twin(twin: LiveTwin, stop: &StopControl) -> anyhow::Result<LiveOutcome> {
    let at_end = stop.level();
    if !twin.is_finished() && at_end < StopLevel::Now {
        eprintln!(
            "the bench is done; the twin simulates the rest of its records (Ctrl-C stops it, keeping what it wrote)"
        );
    }
    while !twin.is_finished() {
        if at_end == StopLevel::Now || stop.level() > at_end {
            twin.stop();
        }
        tokio::time::sleep(std::time::Duration::from_millis(100)).await;
    }
    twin.join()
}
