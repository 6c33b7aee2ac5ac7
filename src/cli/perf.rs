//! `vibrotwin perf`: the engine's speed benchmark (µs per step, particle-steps per second
//! and the time per pipeline stage, for several bed sizes and thread counts).

use crate::config;
use crate::perf;
use anyhow::Result;
use std::path::PathBuf;

/// Time the engine on packed, vibrated beds of the paper's trough.
#[derive(Debug, clap::Args)]
pub struct PerfCmd {
    /// Config whose materials, contacts, teeth and drive are used.
    #[arg(long, default_value = "configs/paper.toml")]
    pub config: PathBuf,
    /// Bed sizes (beads), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1500,15000,150000")]
    pub beads: Vec<usize>,
    /// Thread counts, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    pub threads: Vec<usize>,
    /// Particle-steps to time per measurement (steps = this / beads, at least 20).
    #[arg(long, default_value_t = 6_000_000)]
    pub particle_steps: u64,
    /// Write the measurements as JSON here too.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

impl PerfCmd {
    pub fn run(self) -> Result<()> {
        let paper = config::load(&self.config, &[])?;
        let mut all = Vec::new();
        println!(
            "| beads | threads | steps | contacts p-p | contacts p-w | us/step | particle-steps/s | neighbour | pairs | walls + sums + kick 2 | kick 1 + drift + check | other |"
        );
        println!("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
        for &n in &self.beads {
            let cfg = perf::bed_config(&paper, n);
            let steps = (self.particle_steps / n as u64).max(20);
            for &t in &self.threads {
                let m = perf::measure(&cfg, n, t, steps / 4 + 10, steps)?;
                let st: Vec<String> = m.stages.iter().map(|(_, v)| format!("{v:.2}")).collect();
                println!(
                    "| {} | {} | {} | {} | {} | {:.2} | {:.3e} | {} |",
                    m.beads,
                    m.threads,
                    m.steps,
                    m.contacts_pp,
                    m.contacts_pw,
                    m.us_per_step,
                    m.particle_steps_per_s,
                    st.join(" | ")
                );
                all.push(m);
            }
        }
        if let Some(p) = self.json {
            std::fs::write(&p, serde_json::to_string_pretty(&all)?)?;
        }
        Ok(())
    }
}
