//! `vibrotwin sim`: runs a trough simulation (or, for a config with `[hopper]`, the
//! angle-of-repose test) from a config and writes its time series and summary.

use crate::config;
use crate::runner::{self, RunOptions};
use crate::scenario;
use anyhow::Result;
use std::path::PathBuf;

/// Run a DEM simulation of the vibrating trough.
#[derive(Debug, clap::Args)]
pub struct SimCmd {
    /// Config file (TOML); without one, the embedded mini case runs.
    pub config: Option<PathBuf>,
    /// Output folder: config.toml, timeseries.csv, summary.json (and vtk/ with snapshots).
    #[arg(long, default_value = "out/sim")]
    pub out: PathBuf,
    /// Override a config value, e.g. --set drive.amplitude_mm=0.25 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Shorthand for --set time.vibration_s=SECONDS.
    #[arg(long, value_name = "SECONDS")]
    pub vibration_s: Option<f64>,
    /// Shorthand for --set run.threads=N.
    #[arg(long)]
    pub threads: Option<usize>,
    /// VTK snapshots for ParaView every SECONDS of simulated time, in OUT/vtk; shorthand
    /// for --set output.vtk_every_s=SECONDS.
    #[arg(long, value_name = "SECONDS")]
    pub vtk_every_s: Option<f64>,
    /// Save a rerun recording (.rrd) to FILE; needs a build with `--features rerun`.
    #[arg(long, value_name = "FILE")]
    pub rrd: Option<PathBuf>,
    /// Seconds of simulated time between bead frames in the rerun recording (default
    /// 0.01); shorthand for --set output.rrd_every_s=SECONDS.
    #[arg(long, value_name = "SECONDS")]
    pub rrd_every_s: Option<f64>,
    /// No progress bar (e.g. in CI logs).
    #[arg(long)]
    pub quiet: bool,
    /// Write DIR/checkpoint.bin every this many simulated seconds (a stop always writes
    /// one).
    #[arg(long, value_name = "SECONDS")]
    pub checkpoint_every_s: Option<f64>,
    /// Stop, with a checkpoint, when the simulated time reaches this.
    #[arg(long, value_name = "SECONDS")]
    pub stop_at_s: Option<f64>,
    /// Resume the run in --out from its checkpoint (bitwise as if never stopped; --threads
    /// may differ from the first run, results do not depend on it).
    #[arg(long, conflicts_with_all = ["config", "set", "vibration_s"])]
    pub resume: bool,
}

impl SimCmd {
    pub fn run(self) -> Result<()> {
        for (v, name) in [
            (self.checkpoint_every_s, "--checkpoint-every-s"),
            (self.stop_at_s, "--stop-at-s"),
        ] {
            if let Some(v) = v {
                if !(v > 0.0 && v.is_finite()) {
                    anyhow::bail!("{name} {v}: must be a positive number of seconds");
                }
            }
        }
        let stop = super::stop_flag()?;
        let opts = RunOptions {
            out: self.out.clone(),
            progress: !self.quiet,
            stop,
            checkpoint_every_s: self.checkpoint_every_s,
            stop_at_s: self.stop_at_s,
            rrd: self.rrd.clone(),
            resume_threads: if self.resume { self.threads } else { None },
        };
        if self.resume {
            eprintln!("resuming {}", self.out.display());
            if crate::hopper::run::is_hopper_checkpoint(&self.out) {
                let s = crate::hopper::run::resume(&opts)?;
                return report_hopper(&s, &self.out);
            }
            let outcome = runner::resume(&opts)?;
            return report(&outcome.summary, &self.out);
        }
        let mut overrides = self.set.clone();
        if let Some(v) = self.vibration_s {
            overrides.push(format!("time.vibration_s={v}"));
        }
        if let Some(n) = self.threads {
            overrides.push(format!("run.threads={n}"));
        }
        if let Some(v) = self.vtk_every_s {
            overrides.push(format!("output.vtk_every_s={v}"));
        }
        if let Some(v) = self.rrd_every_s {
            overrides.push(format!("output.rrd_every_s={v}"));
        }
        let cfg = match &self.config {
            Some(p) => config::load(p, &overrides)?,
            None => config::from_str(config::EMBEDDED_MINI, "embedded mini.toml", &overrides)?,
        };
        if cfg.hopper.is_some() {
            let s = crate::hopper::run::run(&cfg, &opts)?;
            return report_hopper(&s, &self.out);
        }
        let sc = scenario::build(&cfg)?;
        eprintln!(
            "{}: {} beads, dt {:.3e} s ({:.0} % of Rayleigh), {} threads, {:.2} s to simulate",
            cfg.run.name,
            sc.n_total,
            sc.sim.time_step().dt,
            100.0 * sc.sim.time_step().fraction,
            sc.sim.threads(),
            sc.end_time
        );
        let outcome = runner::run(&cfg, sc, &opts)?;
        report(&outcome.summary, &self.out)?;
        if let Some(rrd) = &self.rrd {
            println!("wrote {}", rrd.display());
        }
        Ok(())
    }
}

fn report_hopper(s: &crate::hopper::run::HopperSummary, out: &std::path::Path) -> Result<()> {
    if s.interrupted {
        eprintln!(
            "stopped: continue with `vibrotwin sim --resume --out {}`",
            out.display()
        );
    }
    println!(
        "hopper test: angle of repose {} (sectors' spread {}) | pile {} high | {} of {} beads \
         left in the hopper | {} steps in {:.1} s",
        s.aor_deg.map_or("n/a".into(), |a| format!("{a:.2} deg")),
        s.aor_spread_deg
            .map_or("n/a".into(), |a| format!("{a:.2} deg")),
        s.pile_height_mm
            .map_or("n/a".into(), |h| format!("{h:.2} mm")),
        s.in_hopper_final,
        s.n_total,
        s.steps,
        s.wall_s
    );
    if let Some(n) = &s.aor_note {
        println!("no angle: {n}");
    }
    println!("wrote {}", out.display());
    Ok(())
}

fn report(s: &runner::Summary, out: &std::path::Path) -> Result<()> {
    {
        if s.interrupted {
            eprintln!(
                "stopped: what was simulated so far is kept; continue with \
                 `vibrotwin sim --resume --out {}`",
                out.display()
            );
        }
        println!(
            "discharged {} of {} | R_c,s {} | v_cs {} | phi_a {:.2} | {} steps in {:.1} s ({:.1} us/step, real-time factor {:.4})",
            s.discharged_final,
            s.n_total,
            s.rc_per_s.map_or("n/a".into(), |r| format!("{r:.4} 1/s")),
            s.vcs_mm_per_s.map_or("n/a".into(), |v| format!("{v:.2} mm/s")),
            s.phi_a,
            s.steps,
            s.wall_s,
            s.us_per_step,
            s.real_time_factor
        );
        println!("wrote {}", out.display());
        Ok(())
    }
}
