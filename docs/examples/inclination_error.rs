//! The trough's inclination as mounted differs from the record's: the stand was set up
//! by eye, or has settled. A steeper trough holds the beads back harder on every
//! cycle; the rate falls, more at the weaker drives.

use super::{Effect, EffectInfo};
use crate::twin::model::ModelFile;
use anyhow::{bail, Result};

pub struct InclinationError;

impl Effect for InclinationError {
    fn info(&self) -> EffectInfo {
        EffectInfo {
            name: "inclination_error",
            title: "inclination as mounted",
            mechanism: "the trough stands steeper (or shallower) than the record says \
                        (as_built.inclination_offset_deg)",
            strength: "inclination as mounted minus the record's (degrees)",
            probe: 2.0,
            bounds: (-10.0, 10.0),
            isolate: "a digital level on the trough's floor",
            prior_sd: None,
        }
    }

    fn apply(&self, model: &mut ModelFile, strength: f64) -> Result<()> {
        let d = model.as_built.inclination_offset_deg + strength;
        if d.abs() > 30.0 {
            bail!("as_built.inclination_offset_deg would be {d}: must be within +-30");
        }
        model.as_built.inclination_offset_deg = d;
        Ok(())
    }
}
