//! Command-line interface: one file per subcommand, each a `clap::Args` struct with `run()`.

pub mod sim;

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
    Sim(sim::SimCmd),
}

impl Cli {
    /// Runs the chosen subcommand.
    pub fn run(self) -> anyhow::Result<()> {
        match self.command {
            Command::Sim(c) => c.run(),
        }
    }
}
