//! `vibrotwin bench run` (record a recipe on the bench, or on simulated devices) and
//! `vibrotwin bench check` (validate run records).

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::Context;

use crate::bench::simulated::{self, SimOptions};
use crate::bench::{run_recipe, Bench, Recipe};
use crate::devices::hev50::Hev50;
use crate::devices::Exciter;

#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    #[command(subcommand)]
    pub command: BenchCommand,
}

#[derive(Debug, clap::Subcommand)]
pub enum BenchCommand {
    /// Run every setpoint of a recipe and write one run record per setpoint.
    Run(RunArgs),
    /// Validate run record folders against `vibrotwin-run/1` and report gaps.
    Check { runs: Vec<PathBuf> },
}

#[derive(Debug, clap::Args)]
pub struct RunArgs {
    #[arg(long)]
    pub recipe: PathBuf,
    #[arg(long, default_value = "runs")]
    pub out: PathBuf,
    #[arg(long, default_value = "configs/devices/bench.toml")]
    pub bench: PathBuf,
    /// Override the exciter port of the bench config.
    #[arg(long)]
    pub exciter_port: Option<String>,
    /// Override the gateway port of the bench config.
    #[arg(long)]
    pub gateway_port: Option<String>,
    /// Run against simulated devices started in this process on pty pairs.
    #[arg(long)]
    pub simulate: bool,
}

impl BenchArgs {
    pub fn run(self) -> anyhow::Result<()> {
        match self.command {
            BenchCommand::Run(a) => a.run(),
            BenchCommand::Check { runs } => check(&runs),
        }
    }
}

fn check(runs: &[PathBuf]) -> anyhow::Result<()> {
    anyhow::ensure!(!runs.is_empty(), "name at least one run folder");
    for dir in runs {
        let r = crate::record::read_run(dir)?;
        println!(
            "{}: ok ({}, {} displacement rows, {} heap rows, {} events, {} gap(s))",
            dir.display(),
            r.run.run.id,
            r.displacement.len(),
            r.heap.len(),
            r.events.len(),
            r.gaps.len()
        );
        for g in &r.gaps {
            println!(
                "  gap in {} (line {}): {:.6} s → {:.6} s",
                g.file, g.line, g.from_s, g.to_s
            );
        }
        for t in &r.torn {
            println!(
                "  {} line {}: `{}` has no newline (a writer stopped mid-row): left out",
                t.file, t.line, t.text
            );
        }
    }
    Ok(())
}

impl RunArgs {
    pub fn run(self) -> anyhow::Result<()> {
        let mut bench = Bench::load(&self.bench).with_context(|| "loading the bench config")?;
        let recipe = Recipe::load(&self.recipe, &bench.config.limits)
            .with_context(|| "loading the recipe")?;
        if let Some(p) = self.exciter_port {
            bench.config.exciter.port = p;
        }
        if let Some(p) = self.gateway_port {
            bench.config.gateway.port = p;
        }
        let rt = tokio::runtime::Builder::new_multi_thread()
            .enable_all()
            .build()?;
        rt.block_on(async move {
            let mut _sim_dir: Option<PathBuf> = None;
            let _sim;
            if self.simulate {
                let dir = tempfile_dir()?;
                let sim = simulated::spawn(&bench.map, &dir, None, None, SimOptions::default())
                    .with_context(|| "starting the simulated devices")?;
                bench = sim.bench(&bench);
                eprintln!(
                    "simulated devices: exciter {}, gateway {}",
                    sim.exciter_path.display(),
                    sim.gateway_path.display()
                );
                _sim = sim;
                _sim_dir = Some(dir);
            }
            let stop = Arc::new(AtomicBool::new(false));
            let flag = stop.clone();
            tokio::spawn(async move {
                if tokio::signal::ctrl_c().await.is_ok() {
                    flag.store(true, Ordering::SeqCst);
                }
            });
            let (b, r, out) = (bench.clone(), recipe.clone(), self.out.clone());
            let task = tokio::spawn(async move { run_recipe(&b, &r, &out, stop).await });
            let result = task.await;
            if let Some(dir) = &_sim_dir {
                let _ = std::fs::remove_dir_all(dir);
            }
            match result {
                Ok(Ok(runs)) => {
                    for s in runs {
                        let a = s
                            .measured_amplitude_mm
                            .map_or("-".to_string(), |a| format!("{a:.4} mm"));
                        println!(
                            "{}: {} samples, {} gap(s), measured amplitude {a}",
                            s.dir.display(),
                            s.samples,
                            s.gaps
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
        })
    }
}

fn tempfile_dir() -> anyhow::Result<PathBuf> {
    let dir = std::env::temp_dir().join(format!("vibrotwin-sim-{}", std::process::id()));
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    Ok(dir)
}
