//! The asperities as built against the drawing: a tooth height off by the workshop's
//! tolerance (or worn), and flanks steeper or shallower than drawn. The paper's Figs.
//! 16-18 show the rate turning on both (its Y_h, Y_a, Y_b), so small errors matter.

use super::{Effect, EffectInfo};
use crate::twin::model::ModelFile;
use anyhow::{bail, Result};

pub struct ToothHeight;

impl Effect for ToothHeight {
    fn info(&self) -> EffectInfo {
        EffectInfo {
            name: "tooth_height",
            title: "tooth height as built",
            mechanism: "the asperities are higher or lower than the record's drawing \
                        (as_built.asperity_height_scale)",
            strength: "relative tooth-height error (0.1: 10 % higher)",
            probe: -0.2,
            bounds: (-0.5, 0.5),
            isolate: "a profilometer trace of the trough's floor",
            prior_sd: None,
        }
    }

    fn apply(&self, model: &mut ModelFile, strength: f64) -> Result<()> {
        let s = model.as_built.asperity_height_scale * (1.0 + strength);
        if !(s > 0.2 && s < 5.0) {
            bail!("as_built.asperity_height_scale would be {s}: must be between 0.2 and 5");
        }
        model.as_built.asperity_height_scale = s;
        Ok(())
    }
}

pub struct FlankSlopes;

impl Effect for FlankSlopes {
    fn info(&self) -> EffectInfo {
        EffectInfo {
            name: "flank_slopes",
            title: "tooth flank angles as built",
            mechanism: "both flanks' slopes (tan alpha, tan beta) steeper or shallower than \
                        drawn, at the drawn height (as_built.flank_slope_scale)",
            strength: "relative slope error of both flanks (0.1: 10 % steeper)",
            probe: 0.25,
            bounds: (-0.5, 0.5),
            isolate: "a profilometer trace of the trough's floor",
            prior_sd: None,
        }
    }

    fn apply(&self, model: &mut ModelFile, strength: f64) -> Result<()> {
        let s = model.as_built.flank_slope_scale * (1.0 + strength);
        if !(s > 0.2 && s < 5.0) {
            bail!("as_built.flank_slope_scale would be {s}: must be between 0.2 and 5");
        }
        model.as_built.flank_slope_scale = s;
        Ok(())
    }
}
