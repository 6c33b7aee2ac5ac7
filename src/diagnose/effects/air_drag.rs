//! The drag of the air on each bead (Stokes, the engine's `air_drag` body force). For
//! 0.5 mm glass beads at conveying speeds it is about half a per cent of their weight:
//! the library holds it so that the diagnosis can say so, and for finer powders (or
//! regolith dust) where it is not.

use super::{Effect, EffectInfo};
use crate::config::EffectSection;
use crate::twin::model::ModelFile;
use anyhow::Result;

pub struct AirDrag;

/// Air's dynamic viscosity at 20 °C (Pa s).
const AIR: f64 = 1.81e-5;
const KEY: &str = "viscosity_pa_s";

impl Effect for AirDrag {
    fn info(&self) -> EffectInfo {
        EffectInfo {
            name: "air_drag",
            title: "air drag",
            mechanism: "Stokes drag of the surrounding air on each bead, against its \
                        velocity",
            strength: "the gas's viscosity over air's at 20 °C (1: air)",
            probe: 1.0,
            bounds: (0.0, 100.0),
            isolate: "the same run in a vacuum chamber, or with a finer powder",
            prior_sd: None,
        }
    }

    fn apply(&self, model: &mut ModelFile, strength: f64) -> Result<()> {
        if strength == 0.0 {
            return Ok(());
        }
        let add = strength * AIR;
        match model.effects.iter_mut().find(|e| e.name == "air_drag") {
            Some(e) => {
                let v = e.params.get(KEY).copied().unwrap_or(AIR) + add;
                e.params.insert(KEY.into(), v.max(0.0));
            }
            None => model.effects.push(EffectSection {
                name: "air_drag".into(),
                params: [(KEY.to_string(), add.max(0.0))].into_iter().collect(),
            }),
        }
        Ok(())
    }
}
