//! `vibrotwin diagnose`: a campaign against its twin, where the model fails, which
//! candidate effect explains it (src/diagnose/), and with `--apply` the effect added and
//! the error before and after. Runs the twin's replay (cached, one DEM run per core)
//! into OUT/twin/, the signatures through the same cache, then writes the report.

use super::twin::TwinCmd;
use crate::diagnose::campaign::{self, Plan};
use crate::diagnose::effects::{self, LIBRARY};
use anyhow::{bail, Context, Result};
use std::path::PathBuf;

/// Diagnose a campaign (a folder of run records, or one run) against the twin.
#[derive(Debug, clap::Args)]
pub struct DiagnoseCmd {
    /// A campaign folder of run folders, or one run folder.
    pub campaign: PathBuf,
    /// A campaign at a known-good condition: the base parameters are calibrated on it
    /// first, and the diagnosis speaks of what differs from it.
    #[arg(long)]
    pub reference: Option<PathBuf>,
    /// Model file; default: the paper's calibrated set (built in).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Override a model value (repeatable), e.g. --set contact.friction_pp=0.5.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Seeds in the twin's ensemble; default: the model's (3).
    #[arg(long)]
    pub seeds: Option<usize>,
    /// Seeds of each signature (the ensemble's first ones).
    #[arg(long, default_value_t = 2)]
    pub signature_seeds: usize,
    /// Candidate effects to try: `all` (the library), `none` (compare only), or a
    /// comma-separated list of names.
    #[arg(long, default_value = "all")]
    pub candidates: String,
    /// Enable this effect, refit it with the base parameters, rerun and show the error
    /// before and after (on every run and held out); writes OUT/model_<EFFECT>.toml.
    #[arg(long, value_name = "EFFECT")]
    pub apply: Option<String>,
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

/// Seconds of one DEM run per bead and simulated second on one core of this machine
/// (docs/PERFORMANCE.md: 300 beads over 5.5 s in about 45 s), for the cost line.
const SECONDS_PER_BEAD_SECOND: f64 = 0.027;

impl DiagnoseCmd {
    fn twin(&self, runs: PathBuf, out: PathBuf) -> TwinCmd {
        TwinCmd {
            runs,
            model: self.model.clone(),
            set: self.set.clone(),
            seeds: self.seeds,
            out,
            jobs: self.jobs,
            max_gap_s: crate::twin::wall_motion::Settings::default().max_gap_s,
            laser_lag_s: 1.5e-3,
            cache: self.cache.clone(),
            quiet: self.quiet,
        }
    }

    pub fn run(self) -> Result<()> {
        let candidates = match self.candidates.trim() {
            "all" => LIBRARY.to_vec(),
            "none" => Vec::new(),
            list => effects::select(LIBRARY, list).context("--candidates")?,
        };
        if self.signature_seeds == 0 {
            bail!("--signature-seeds must be at least 1");
        }
        let applied = match &self.apply {
            None => None,
            Some(name) => {
                let e = effects::find(LIBRARY, name).context("--apply")?;
                if !candidates.iter().any(|c| c.info().name == name) {
                    bail!("--apply {name}: not among --candidates {}", self.candidates);
                }
                Some(e)
            }
        };
        let started = std::time::Instant::now();
        let (records, mut opts) = self
            .twin(self.campaign.clone(), self.out.join("twin"))
            .prepare()?;
        let sig_seeds = campaign::seeds(&opts.model, self.signature_seeds.min(opts.seeds.max(1)));

        // a reference campaign fixes the base parameters; else re-tuning is set aside
        let retune = self.reference.is_none();
        let mut calibrated = None;
        if let Some(reference) = &self.reference {
            let (ref_records, ref_opts) = self
                .twin(reference.clone(), self.out.join("reference/twin"))
                .prepare()?;
            let ref_twins = crate::twin::replay::replay(&ref_records, &ref_opts)
                .context("the reference campaign's twin")?;
            let (m, changes) =
                campaign::calibrate(&ref_records, &ref_twins, &opts.model, &sig_seeds, &opts.dem)?;
            let file = self.out.join("model_reference.toml");
            crate::twin::report::write_whole(
                &file,
                &toml::to_string(&m).context("serialising the calibrated model")?,
            )?;
            println!(
                "calibrated on {}: {} (written to {})",
                reference.display(),
                changes
                    .iter()
                    .map(|c| format!("{} {:+.4} ± {:.4}", c.parameter, c.change, c.sd))
                    .collect::<Vec<_>>()
                    .join(", "),
                file.display()
            );
            opts.model = m;
            opts.model_origin = format!("{} (calibrated on the reference)", opts.model_origin);
            calibrated = Some(crate::diagnose::Reference {
                campaign: reference.display().to_string(),
                calibrated: changes,
                model_file: file.display().to_string(),
            });
        }
        let plan = Plan::new(&opts.model, retune, &candidates)?;
        let beads_seconds: f64 = records
            .iter()
            .map(|r| {
                let t = r.heap.last().map_or(0.0, |h| h.0) + 0.4;
                r.run.fill.bead_count as f64 * t
            })
            .sum::<f64>()
            / records.len().max(1) as f64;
        let sig_runs = if candidates.is_empty() && retune {
            0
        } else {
            plan.dem_runs(records.len(), sig_seeds.len())
        };
        let apply_runs = applied.map_or(0, |_| 2 * records.len() * opts.seeds);
        let total = records.len() * opts.seeds + sig_runs + apply_runs;
        let jobs = opts.dem.jobs.max(1) as f64;
        eprintln!(
            "diagnose: {} DEM runs at most (twin {}, signatures {} of {} candidates{}, apply {}); \
             about {:.0} min from a cold cache at {} at a time, seconds for each run the cache holds",
            total,
            records.len() * opts.seeds,
            sig_runs,
            candidates.len(),
            if retune { " and 3 base parameters" } else { "" },
            apply_runs,
            total as f64 * beads_seconds * SECONDS_PER_BEAD_SECOND / jobs / 60.0,
            jobs
        );

        let (twins, mut d, ranked) =
            campaign::run(&records, &opts, &candidates, retune, self.signature_seeds)?;
        d.reference = calibrated;
        super::twin::print_table(&twins);
        if let (Some(e), Some(r)) = (applied, &ranked) {
            let a = crate::diagnose::apply::apply(
                e,
                r,
                &records,
                &twins,
                &opts.model,
                &opts,
                &self.out,
            )?;
            println!(
                "\napplied {} at strength {:.5} ± {:.5}: error {:.2} -> {:.2}, held out {:.2} -> {:.2} (RMS z); model written to {}",
                a.effect, a.strength, a.strength_sd, a.error_before, a.error_after,
                a.held_out_before, a.held_out_after, a.model_file
            );
            a.record_into(&mut d);
        }
        let json = self
            .json
            .clone()
            .unwrap_or_else(|| self.out.join("diagnosis.json"));
        if let Some(dir) = json.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)?;
        }
        crate::diagnose::report::write(&self.out, &d, &twins, ranked.as_ref(), &json)?;
        if let Some(r) = &ranked {
            println!(
                "\n{:<20} {:>8} {:>12}  {:<24} confusable with",
                "effect", "share", "strength", "95 % interval"
            );
            for c in &r.ranking.ranking {
                println!(
                    "{:<20} {:>7.0}% {:>12.5}  [{:.5}, {:.5}]{} {}",
                    c.effect,
                    100.0 * c.share_explained,
                    c.strength,
                    c.interval[0],
                    c.interval[1],
                    if c.significant { " *" } else { "  " },
                    c.confusable_with.join(", ")
                );
            }
            if !r.ranking.not_visible.is_empty() {
                println!(
                    "not visible on this campaign: {}",
                    r.ranking.not_visible.join(", ")
                );
            }
            if let Some(n) = &r.next {
                println!(
                    "next experiment: A {:.2} mm, f {:.0} Hz (Γ {:.2}), expected separation {:.1} σ ({})",
                    n.amplitude_mm, n.frequency_hz, n.gamma, n.expected_separation_sigma, n.tells_apart.join(" vs ")
                );
            }
        }
        println!("\nverdict: {}\n{}", d.verdict, d.summary);
        println!(
            "wrote {} (diagnosis.md, diagnosis.html, heatmap.png{}) and {} ({:.0} s)",
            self.out.display(),
            if ranked.is_some() {
                ", signatures.png"
            } else {
                ""
            },
            json.display(),
            started.elapsed().as_secs_f64()
        );
        Ok(())
    }
}
