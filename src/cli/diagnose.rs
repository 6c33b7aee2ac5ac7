//! `vibrotwin diagnose`: a campaign against its twin, where the model fails and over
//! which measures and phases (src/diagnose/). Runs the twin's replay (cached, one DEM run
//! per core) into OUT/twin/, then writes the report beside it.

use super::twin::TwinCmd;
use anyhow::Result;
use std::path::PathBuf;

/// Diagnose a campaign (a folder of run records, or one run) against the twin.
#[derive(Debug, clap::Args)]
pub struct DiagnoseCmd {
    /// A campaign folder of run folders, or one run folder.
    pub campaign: PathBuf,
    /// Model file; default: the paper's calibrated set (built in).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Override a model value (repeatable), e.g. --set contact.friction_pp=0.5.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Seeds in the ensemble; default: the model's (3).
    #[arg(long)]
    pub seeds: Option<usize>,
    /// Output folder: the report, and the twin's files in OUT/twin/.
    #[arg(long, default_value = "out/diagnose")]
    pub out: PathBuf,
    /// Where the JSON goes (default OUT/diagnosis.json).
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// DEM runs at once; default: one per core.
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Run cache (default: the sweep's).
    #[arg(long)]
    pub cache: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

impl DiagnoseCmd {
    pub fn run(self) -> Result<()> {
        let twin = TwinCmd {
            runs: self.campaign.clone(),
            model: self.model.clone(),
            set: self.set.clone(),
            seeds: self.seeds,
            out: self.out.join("twin"),
            jobs: self.jobs,
            max_gap_s: crate::twin::wall_motion::Settings::default().max_gap_s,
            laser_lag_s: 1.5e-3,
            cache: self.cache.clone(),
            quiet: self.quiet,
        };
        let (records, opts) = twin.prepare()?;
        let started = std::time::Instant::now();
        let twins = crate::twin::replay::replay(&records, &opts)?;
        super::twin::print_table(&twins);
        let d = crate::diagnose::diagnose(&twins);
        let json = self
            .json
            .clone()
            .unwrap_or_else(|| self.out.join("diagnosis.json"));
        if let Some(dir) = json.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)?;
        }
        crate::diagnose::report::write(&self.out, &d, &twins, &json)?;
        println!("\nverdict: {}\n{}", d.verdict, d.summary);
        println!(
            "wrote {} (diagnosis.md, diagnosis.html, heatmap.png) and {} ({:.0} s)",
            self.out.display(),
            json.display(),
            started.elapsed().as_secs_f64()
        );
        Ok(())
    }
}
