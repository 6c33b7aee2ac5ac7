//! `vibrotwin synth`: writes a campaign of run records made by the plant (a DEM truth
//! model, a real exciter's motion, the bench's sensors) from a spec.

use crate::plant::synth::{synthesise, CampaignSpec};
use anyhow::{Context, Result};
use std::path::PathBuf;

/// Make a synthetic campaign of run records with a known truth.
#[derive(Debug, clap::Args)]
pub struct SynthCmd {
    /// Campaign spec (TOML), e.g. configs/campaigns/mini.toml.
    pub spec: PathBuf,
    /// The campaign folder to write (one run folder per operating point).
    #[arg(long)]
    pub out: PathBuf,
    /// DEM runs at once (each on one thread); default: one per core.
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Override a truth-model value, e.g. --set contact.restitution_pw=0.5 (after the
    /// spec's own `truth_set`; repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Where the runs' `truth_discharge_csv` files are (default: the spec's
    /// `campaign.truth_dir`, relative to the spec file).
    #[arg(long)]
    pub truth_dir: Option<PathBuf>,
    /// Run cache (default: the sweep's: $VIBROTWIN_SWEEP_CACHE, else
    /// ~/.cache/vibrotwin/sweep).
    #[arg(long)]
    pub cache: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

impl SynthCmd {
    pub fn run(self) -> Result<()> {
        let (mut spec, _) = CampaignSpec::load(&self.spec)?;
        spec.campaign.truth_set.extend(self.set.iter().cloned());
        let truth = {
            let base = self.spec.parent().unwrap_or(std::path::Path::new("."));
            let path = spec.campaign.truth_model.as_ref().map(|m| base.join(m));
            crate::twin::model::ModelFile::load(path.as_deref(), &spec.campaign.truth_set)
                .with_context(|| format!("{}: the truth model", self.spec.display()))?
        };
        let jobs = self
            .jobs
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
        let stop = super::stop_flag()?;
        eprintln!(
            "synth: {} run(s) of campaign '{}', {jobs} DEM runs at a time",
            spec.runs.len(),
            spec.campaign.name
        );
        let base = self.spec.parent().unwrap_or(std::path::Path::new("."));
        let truth_dir = self
            .truth_dir
            .clone()
            .unwrap_or_else(|| base.join(spec.campaign.truth_dir.as_deref().unwrap_or(".")));
        let dem = crate::twin::runs::DemOptions {
            jobs,
            cache_dir: match &self.cache {
                Some(c) => c.clone(),
                None => crate::cli::sweep::default_cache()?,
            },
            progress: !self.quiet,
            stop,
        };
        let dirs = synthesise(&spec, &truth, &truth_dir, &self.out, &dem)?;

        for d in &dirs {
            println!("wrote {}", d.display());
        }
        Ok(())
    }
}
