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
    /// Steps to time per measurement, the same for every bed size: the beds are scaled
    /// copies of one another, so after the same steps they are in the same state (a bed
    /// timed for fewer steps would still be in its first, densest contact) and their
    /// costs compare per bead.
    #[arg(long, default_value_t = 1000)]
    pub steps: u64,
    /// Steps run before timing, the same for every bed size.
    #[arg(long, default_value_t = 200)]
    pub warmup_steps: u64,
    /// Times each measurement is made (from a fresh bed); the fastest is reported, since
    /// on a shared machine a slow run says more about the neighbours than about the code.
    #[arg(long, default_value_t = 3)]
    pub repeat: usize,
    /// Write the measurements as JSON here too.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

impl PerfCmd {
    pub fn run(self) -> Result<()> {
        let paper = config::load(&self.config, &[])?;
        let mut all = Vec::new();
        println!(
            "| beads | threads | steps | listed pairs | contacts p-p | contacts p-w | us/step | particle-steps/s | neighbour | pairs | pairs, ns per listed pair | walls + sums + kick 2 | kick 1 + drift + check | per-bead stages, ns per bead | other | threads' parts, µs |"
        );
        println!(
            "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|"
        );
        for &n in &self.beads {
            let cfg = perf::bed_config(&paper, n);
            for &t in &self.threads {
                let mut best: Option<perf::Measurement> = None;
                for _ in 0..self.repeat.max(1) {
                    let m = perf::measure(&cfg, n, t, self.warmup_steps, self.steps.max(1))?;
                    if best.as_ref().is_none_or(|b| m.us_per_step < b.us_per_step) {
                        best = Some(m);
                    }
                }
                let Some(m) = best else { continue };
                let st = |k: usize| m.stages.get(k).map_or(0.0, |(_, v)| *v);
                let per_pair = st(1) * 1e3 / m.pairs_listed.max(1.0);
                let per_bead = (st(2) + st(3)) * 1e3 / m.beads.max(1) as f64;
                println!(
                    "| {} | {} | {} | {:.0} | {:.0} | {:.0} | {:.2} | {:.3e} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {} |",
                    m.beads,
                    m.threads,
                    m.steps,
                    m.pairs_listed,
                    m.contacts_pp,
                    m.contacts_pw,
                    m.us_per_step,
                    m.particle_steps_per_s,
                    st(0),
                    st(1),
                    per_pair,
                    st(2),
                    st(3),
                    per_bead,
                    st(4),
                    m.parts_cell()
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
