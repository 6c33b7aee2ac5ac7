//! Cohesion between beads and with the walls: liquid bridges in humid air, or electrostatic
//! charge, as SJKR's attraction proportional to the contact area (`sjkr`, LIGGGHTS's
//! `cohesion sjkr`). Cohesion binds the beads into clumps that ride the teeth together,
//! delays the start of the flow and steepens the heap's tail.

use super::{Effect, EffectInfo};
use crate::twin::model::ModelFile;
use anyhow::{bail, Result};

pub struct Cohesion;

const KEY: &str = "energy_density_j_per_m3";

impl Effect for Cohesion {
    fn info(&self) -> EffectInfo {
        EffectInfo {
            name: "cohesion",
            title: "cohesion (SJKR)",
            mechanism: "an attraction of energy density k times the contact area at every \
                        contact: humid beads, liquid bridges, charge",
            strength: "cohesion energy density k (J/m^3)",
            probe: 3.0e5,
            bounds: (0.0, 5.0e6),
            isolate: "the angle of repose of the same beads (cohesion raises it sharply); \
                      the air's humidity",
            prior_sd: None,
        }
    }

    fn apply(&self, model: &mut ModelFile, strength: f64) -> Result<()> {
        if strength == 0.0 {
            return Ok(());
        }
        let c = &mut model.contact.cohesion;
        let had = match c {
            None => 0.0,
            Some(toml::Value::Table(t))
                if t.get("model").and_then(|m| m.as_str()) == Some("sjkr") =>
            {
                t.get(KEY)
                    .and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64)))
                    .unwrap_or(0.0)
            }
            Some(other) => bail!(
                "contact.cohesion = {other}: the cohesion effect adds SJKR cohesion, and the \
                 model already has another"
            ),
        };
        let k = had + strength;
        if k < 0.0 {
            bail!("contact.cohesion.{KEY} would be {k}: must be zero or positive");
        }
        let mut t = toml::Table::new();
        t.insert("model".into(), toml::Value::String("sjkr".into()));
        t.insert(KEY.into(), toml::Value::Float(k));
        *c = Some(toml::Value::Table(t));
        Ok(())
    }
}
