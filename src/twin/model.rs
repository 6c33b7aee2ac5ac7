//! A model file (`configs/models/*.toml`): the physics the twin runs a record with.
//! Materials, the contact set and the physical effects, in the same sections and keys as
//! a simulation config, plus `[twin]`, how the twin recreates a run's initial packing
//! and how many seeds it runs. A model file is what a user edits to change the physics;
//! a run record never holds model parameters, and a model file holds no geometry.

pub use super::bench_model::{AsBuilt, SensorModel, TroughMotion};
use crate::config::{ContactSection, EffectSection, WallMaterialSection};
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The paper's calibrated set, built in: the default model.
pub const EMBEDDED_PAPER: &str = include_str!("../../configs/models/paper.toml");

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelFile {
    #[serde(default = "default_name")]
    pub name: String,
    #[serde(default)]
    pub notes: String,
    /// The beads' material; their diameter and count come from the record.
    pub particles: BeadMaterial,
    pub wall_material: WallMaterialSection,
    pub contact: ContactSection,
    #[serde(default)]
    pub effects: Vec<EffectSection>,
    /// The trough as built against the record's drawing (neutral by default).
    #[serde(default, skip_serializing_if = "AsBuilt::is_neutral")]
    pub as_built: AsBuilt,
    /// The trough's motion across its axis (none by default).
    #[serde(default, skip_serializing_if = "TroughMotion::is_neutral")]
    pub trough_motion: TroughMotion,
    /// How the heap gauge reads the silo (exactly by default).
    #[serde(default, skip_serializing_if = "SensorModel::is_neutral")]
    pub sensors: SensorModel,
    #[serde(default)]
    pub twin: TwinSettings,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BeadMaterial {
    pub density_kg_m3: f64,
    pub shear_modulus_pa: f64,
    pub poisson_ratio: f64,
    /// Polydispersity: diameters drawn uniformly within the record's `bead_diameter_mm
    /// * (1 +- diameter_spread)`; 0, one size, by default.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub diameter_spread: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// How the twin recreates a run (numerics and procedure, not physics).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TwinSettings {
    /// Fixed time step (s); otherwise `rayleigh_fraction` of the Rayleigh time.
    #[serde(default)]
    pub dt_s: Option<f64>,
    #[serde(default)]
    pub rayleigh_fraction: Option<f64>,
    /// The beads are poured over the record's `fill.region_x_mm` at this rate...
    #[serde(default = "default_pour_rate")]
    pub pour_rate_per_s: f64,
    /// ...in batches this far apart...
    #[serde(default = "default_batch")]
    pub pour_batch_interval_s: f64,
    /// ...from this height band above the valleys...
    #[serde(default = "default_pour_z")]
    pub pour_region_z_mm: [f64; 2],
    /// ...this far from the side walls...
    #[serde(default = "default_margin")]
    pub pour_wall_margin_mm: f64,
    /// ...at this velocity, and left to settle this long before the drive starts.
    #[serde(default = "default_pour_velocity")]
    pub pour_velocity_mm_s: [f64; 3],
    #[serde(default = "default_settle")]
    pub settle_s: f64,
    /// Time between two rows of the DEM's own series.
    #[serde(default = "default_record")]
    pub record_every_s: f64,
    /// Seeds of the ensemble: the first `--seeds N` of the sequence made from this one,
    /// the same for every run of a campaign (common random numbers).
    #[serde(default = "default_seed")]
    pub seed: u64,
    #[serde(default = "default_seeds")]
    pub seeds: usize,
    /// What the seed-to-seed spread of each measure is known to be, before the seeds at
    /// hand say (see `twin::compare`).
    #[serde(default)]
    pub spread_prior: SpreadPriorSection,
}

/// A prior for the seed-to-seed spread of the twin's measures, measured once on an
/// ensemble of many seeds (docs/VALIDATION.md says how), and its weight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpreadPriorSection {
    /// Standard deviation of R_c over seeds, relative to R_c.
    pub rc_relative: f64,
    /// Of the start-up delay and the tail time (s).
    pub startup_s: f64,
    pub t90_s: f64,
    /// Of the final height, relative to it.
    pub final_height_relative: f64,
    /// Of one packing's rms heap difference from an ensemble mean (mm).
    pub rmse_mm: f64,
    /// The fill it was measured on: relative spreads scale as 1 / sqrt(beads).
    pub measured_on_beads: f64,
    /// Its weight, in degrees of freedom (0: seeds alone).
    pub dof: f64,
}

impl Default for SpreadPriorSection {
    /// None: the seeds alone.
    fn default() -> Self {
        SpreadPriorSection {
            rc_relative: 0.0,
            startup_s: 0.0,
            t90_s: 0.0,
            final_height_relative: 0.0,
            rmse_mm: 0.0,
            measured_on_beads: 1.0,
            dof: 0.0,
        }
    }
}

fn default_name() -> String {
    "model".into()
}
fn default_pour_rate() -> f64 {
    1500.0
}
fn default_batch() -> f64 {
    0.01
}
fn default_pour_z() -> [f64; 2] {
    [0.6, 5.0]
}
fn default_margin() -> f64 {
    0.3
}
fn default_pour_velocity() -> [f64; 3] {
    [0.0, 0.0, -50.0]
}
fn default_settle() -> f64 {
    0.2
}
fn default_record() -> f64 {
    0.001
}
fn default_seed() -> u64 {
    32452843
}
fn default_seeds() -> usize {
    3
}

impl Default for TwinSettings {
    fn default() -> Self {
        TwinSettings {
            dt_s: None,
            rayleigh_fraction: None,
            pour_rate_per_s: default_pour_rate(),
            pour_batch_interval_s: default_batch(),
            pour_region_z_mm: default_pour_z(),
            pour_wall_margin_mm: default_margin(),
            pour_velocity_mm_s: default_pour_velocity(),
            settle_s: default_settle(),
            record_every_s: default_record(),
            seed: default_seed(),
            seeds: default_seeds(),
            spread_prior: SpreadPriorSection::default(),
        }
    }
}

impl TwinSettings {
    /// The k-th seed of the ensemble (splitmix64 of the base seed and k), so that
    /// ensembles of different sizes share their first members. Kept to 63 bits: a
    /// config's seed is a TOML integer.
    pub fn seed_k(&self, k: usize) -> u64 {
        let mut z = self
            .seed
            .wrapping_add((k as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        (z ^ (z >> 31)) >> 1
    }
}

impl ModelFile {
    /// Parses a model from TOML text after applying `overrides` (`dotted.key=value`, as
    /// `vibrotwin sim --set`), and checks what the engine will not check itself.
    pub fn from_str(text: &str, origin: &str, overrides: &[String]) -> Result<Self> {
        let mut tree: toml::Table =
            toml::from_str(text).with_context(|| format!("{origin}: not valid TOML"))?;
        for o in overrides {
            crate::config::apply_override(&mut tree, o)
                .with_context(|| format!("{origin}: override '{o}'"))?;
        }
        let m: ModelFile = toml::Value::Table(tree)
            .try_into()
            .map_err(|e: toml::de::Error| anyhow::anyhow!("{origin}: {}", e.message().trim()))?;
        m.check()
            .with_context(|| format!("{origin}: invalid model"))?;
        Ok(m)
    }

    /// Reads a model file; `None` gives the built-in paper model.
    pub fn load(path: Option<&Path>, overrides: &[String]) -> Result<Self> {
        match path {
            None => Self::from_str(EMBEDDED_PAPER, "the built-in paper model", overrides),
            Some(p) => {
                let text = std::fs::read_to_string(p)
                    .with_context(|| format!("cannot read model {}", p.display()))?;
                Self::from_str(&text, &p.display().to_string(), overrides)
            }
        }
    }

    fn check(&self) -> Result<()> {
        // the contact set is refused here, by field, rather than when a case is built
        let m = |d: f64, g: f64, nu: f64| {
            sim::physics::material::Material::from_shear_modulus(d, g, nu)
        };
        let (p, w) = (&self.particles, &self.wall_material);
        crate::config::contact::check_section(
            &self.contact,
            m(p.density_kg_m3, p.shear_modulus_pa, p.poisson_ratio),
            m(w.density_kg_m3, w.shear_modulus_pa, w.poisson_ratio),
        )?;
        let t = &self.twin;
        let positive = [
            ("twin.pour_rate_per_s", t.pour_rate_per_s),
            ("twin.pour_batch_interval_s", t.pour_batch_interval_s),
            ("twin.record_every_s", t.record_every_s),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                bail!("{field} = {v}: must be a positive number");
            }
        }
        if !(t.settle_s.is_finite() && t.settle_s >= 0.0) {
            bail!("twin.settle_s = {}: must be zero or positive", t.settle_s);
        }
        if !(t.pour_wall_margin_mm.is_finite() && t.pour_wall_margin_mm >= 0.0) {
            bail!(
                "twin.pour_wall_margin_mm = {}: must be zero or positive",
                t.pour_wall_margin_mm
            );
        }
        self.as_built.check()?;
        self.trough_motion.check()?;
        self.sensors.check()?;
        let s = self.particles.diameter_spread;
        if !(s.is_finite() && (0.0..0.5).contains(&s)) {
            bail!("particles.diameter_spread = {s}: must be at least 0 and below 0.5");
        }
        if t.seeds == 0 {
            bail!("twin.seeds = 0: the ensemble needs at least one seed");
        }
        let p = &t.spread_prior;
        let spreads = [
            ("twin.spread_prior.rc_relative", p.rc_relative),
            ("twin.spread_prior.startup_s", p.startup_s),
            ("twin.spread_prior.t90_s", p.t90_s),
            (
                "twin.spread_prior.final_height_relative",
                p.final_height_relative,
            ),
            ("twin.spread_prior.rmse_mm", p.rmse_mm),
            ("twin.spread_prior.dof", p.dof),
        ];
        for (field, v) in spreads {
            if !(v.is_finite() && v >= 0.0) {
                bail!("{field} = {v}: must be zero or positive");
            }
        }
        if !(p.measured_on_beads.is_finite() && p.measured_on_beads > 0.0) {
            bail!(
                "twin.spread_prior.measured_on_beads = {}: must be a positive number",
                p.measured_on_beads
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_built_in_model_is_the_papers_calibrated_set() {
        let m = ModelFile::load(None, &[]).expect("parses");
        let v = |k: &str| m.contact.pairs.get(k).and_then(|v| v.as_float());
        assert_eq!(v("restitution_pw"), Some(0.3));
        assert_eq!(v("friction_pp"), Some(0.8));
        assert_eq!(v("rolling_friction_pw"), Some(0.03));
        assert_eq!(m.particles.shear_modulus_pa, 5.0e7);
        assert_eq!(m.twin.seeds, 3);
    }

    #[test]
    fn overrides_and_bad_keys_are_named() {
        let m = ModelFile::load(None, &["contact.friction_pp=0.5".into()]).expect("override");
        assert_eq!(
            m.contact
                .pairs
                .get("friction_pp")
                .and_then(|v| v.as_float()),
            Some(0.5)
        );
        let err = format!(
            "{:#}",
            ModelFile::load(None, &["contact.tangential=\"slip\"".into()]).expect_err("part")
        );
        assert!(err.contains("slip"), "{err}");
        let err = format!(
            "{:#}",
            ModelFile::load(None, &["twin.seeds=0".into()]).expect_err("zero seeds")
        );
        assert!(err.contains("twin.seeds"), "{err}");
        let err = format!(
            "{:#}",
            ModelFile::load(None, &["twin.pour_speed=1".into()]).expect_err("unknown")
        );
        assert!(err.contains("pour_speed"), "{err}");
        let err = format!(
            "{:#}",
            ModelFile::load(None, &["trough.length_mm=1".into()]).expect_err("geometry")
        );
        assert!(err.contains("trough"), "{err}");
    }

    #[test]
    fn ensembles_of_any_size_share_their_first_seeds() {
        let t = TwinSettings::default();
        let a: Vec<u64> = (0..3).map(|k| t.seed_k(k)).collect();
        let b: Vec<u64> = (0..5).map(|k| t.seed_k(k)).collect();
        assert_eq!(a[..], b[..3]);
        assert!(a[0] != a[1] && a[1] != a[2]);
        assert!(b.iter().all(|&s| s <= i64::MAX as u64));

        assert!(b.iter().all(|&s| s <= i64::MAX as u64));
    }
}
