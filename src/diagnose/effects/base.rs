//! The base contact parameters the paper's calibration sets (§3.2): the beads' restitution
//! on the trough e_pt, their sliding friction mu_s and rolling friction mu_r (on each
//! other and on the walls alike, as the paper takes them). They are written as effects
//! so that the diagnosis removes what re-tuning them could absorb before it ranks the
//! candidates; their prior spread says how far a re-tuning may take them from the
//! calibrated values.

use super::{pair_value, set_pair_value, Effect, EffectInfo};
use crate::twin::model::ModelFile;
use anyhow::{bail, Result};

/// The base parameters, in the order reported.
pub static BASE: &[&dyn Effect] = &[&WallRestitution, &SlidingFriction, &RollingFriction];

/// Adds `delta` to each of `keys`, refusing a result outside `range` by name.
fn shift(model: &mut ModelFile, keys: &[&str], delta: f64, range: (f64, f64)) -> Result<()> {
    if delta == 0.0 {
        return Ok(());
    }
    for k in keys {
        let v = pair_value(model, k)? + delta;
        if !(range.0..=range.1).contains(&v) {
            bail!(
                "contact.{k} would be {v:.4}: outside {}..{}",
                range.0,
                range.1
            );
        }
        set_pair_value(model, k, v);
    }
    Ok(())
}

pub struct WallRestitution;
impl Effect for WallRestitution {
    fn info(&self) -> EffectInfo {
        EffectInfo {
            name: "e_pt",
            title: "restitution of the beads on the trough",
            mechanism: "how much of a bead's normal speed survives a hit on the floor",
            strength: "change of contact.restitution_pw",
            probe: 0.1,
            bounds: (-0.25, 0.6),
            isolate: "drop tests of single beads on the trough's resin",
            prior_sd: Some(0.1),
        }
    }
    fn apply(&self, model: &mut ModelFile, strength: f64) -> Result<()> {
        shift(model, &["restitution_pw"], strength, (0.05, 0.95))
    }
}

pub struct SlidingFriction;
impl Effect for SlidingFriction {
    fn info(&self) -> EffectInfo {
        EffectInfo {
            name: "mu_s",
            title: "sliding friction of the beads",
            mechanism: "the Coulomb limit of the tangential force, bead on bead and on walls",
            strength: "change of contact.friction_pp and friction_pw",
            probe: -0.2,
            bounds: (-0.7, 0.4),
            isolate: "the angle of repose (vibrotwin sweep configs/studies/aor.toml)",
            prior_sd: Some(0.2),
        }
    }
    fn apply(&self, model: &mut ModelFile, strength: f64) -> Result<()> {
        shift(model, &["friction_pp", "friction_pw"], strength, (0.0, 1.5))
    }
}

pub struct RollingFriction;
impl Effect for RollingFriction {
    fn info(&self) -> EffectInfo {
        EffectInfo {
            name: "mu_r",
            title: "rolling friction of the beads",
            mechanism: "the torque resisting a bead's rolling (type A), on beads and walls",
            strength: "change of contact.rolling_friction_pp and rolling_friction_pw",
            probe: 0.02,
            bounds: (-0.029, 0.1),
            isolate: "the angle of repose at two hopper lift speeds",
            prior_sd: Some(0.015),
        }
    }
    fn apply(&self, model: &mut ModelFile, strength: f64) -> Result<()> {
        shift(
            model,
            &["rolling_friction_pp", "rolling_friction_pw"],
            strength,
            (0.0, 0.3),
        )
    }
}
