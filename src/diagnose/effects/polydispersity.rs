//! Bead size distribution: real beads sold as 0.5 mm span a range of diameters. Mixed
//! sizes pack differently in the teeth's valleys and segregate as they are conveyed,
//! which changes how many beads each tooth lifts per cycle.

use super::{Effect, EffectInfo};
use crate::twin::model::ModelFile;
use anyhow::{bail, Result};

pub struct Polydispersity;

impl Effect for Polydispersity {
    fn info(&self) -> EffectInfo {
        EffectInfo {
            name: "polydispersity",
            title: "bead size distribution",
            mechanism: "diameters spread uniformly around the nominal one, so beads pack \
                        and climb the teeth unevenly",
            strength: "half-width of the diameters' spread, relative to the diameter",
            probe: 0.15,
            bounds: (0.0, 0.45),
            isolate: "a sieve analysis or microscope count of the beads' sizes",
            prior_sd: None,
        }
    }

    fn apply(&self, model: &mut ModelFile, strength: f64) -> Result<()> {
        let s = model.particles.diameter_spread + strength;
        if !(0.0..0.5).contains(&s) {
            bail!("particles.diameter_spread would be {s}: must be at least 0 and below 0.5");
        }
        model.particles.diameter_spread = s;
        Ok(())
    }
}
