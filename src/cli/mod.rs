//! Command-line interface: one file per subcommand, each a `clap::Args` struct with `run()`.

pub mod bench;
pub mod compare;
pub mod devices;
pub mod diagnose;
pub mod perf;
pub mod sim;
pub mod sweep;
pub mod synth;
pub mod twin;

use clap::{Parser, Subcommand};

/// vibrotwin: controller and digital twin of a finned vibratory conveyor.
#[derive(Debug, Parser)]
#[command(name = "vibrotwin", version, about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a DEM simulation of the vibrating trough.
    Sim(sim::SimCmd),
    /// Compare a run's discharge curve with a reference (the peer code's).
    Compare(compare::CompareCmd),
    /// Time the engine (µs per step, per stage) on packed vibrated beds.
    Perf(perf::PerfCmd),
    /// Simulated bench devices.
    Devices(devices::DevicesArgs),
    /// Bench runs and run records.
    Bench(bench::BenchArgs),
    /// Replay run records through the DEM twin: predicted against measured heap and R_c.
    Twin(twin::TwinCmd),
    /// A campaign against its twin: where the model fails, per run, measure and phase.
    Diagnose(diagnose::DiagnoseCmd),
    /// Write a synthetic campaign of run records from a DEM truth model and sensor models.
    Synth(synth::SynthCmd),
    /// Many runs at once: a study spec on every core or on Slurm, cached and resumable.
    Sweep(sweep::SweepCmd),
}

impl Cli {
    /// Runs the chosen subcommand.
    pub fn run(self) -> anyhow::Result<()> {
        match self.command {
            Command::Sim(c) => c.run(),
            Command::Perf(c) => c.run(),
            Command::Compare(c) => c.run(),
            Command::Devices(a) => a.run(),
            Command::Bench(a) => a.run(),
            Command::Twin(c) => c.run(),
            Command::Diagnose(c) => c.run(),
            Command::Synth(c) => c.run(),
            Command::Sweep(c) => c.run(),
        }
    }
}

/// The flag a Ctrl-C raises: the run loops stop at their next check and keep what they
/// finished. Installed on first use and shared after, since a command may prepare
/// several runs (`diagnose --reference` replays two campaigns) and the handler can be
/// installed only once per process.
pub fn stop_flag() -> anyhow::Result<std::sync::Arc<std::sync::atomic::AtomicBool>> {
    use anyhow::Context as _;
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::{Arc, OnceLock};
    static STOP: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    if let Some(s) = STOP.get() {
        return Ok(s.clone());
    }
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed))
        .context("installing the Ctrl-C handler")?;
    Ok(STOP.get_or_init(|| stop).clone())
}
