//! Side-wall and cover-plate friction different from the floor's: the side walls and the
//! cover are often another material, or smoother, than the machined teeth. Friction on
//! the side walls drags on the beads climbing along them; the floor's friction is what
//! the teeth need to lift them.

use super::{pair_value, Effect, EffectInfo};
use crate::twin::model::ModelFile;
use anyhow::{bail, Result};

pub struct SideWallFriction;

impl Effect for SideWallFriction {
    fn info(&self) -> EffectInfo {
        EffectInfo {
            name: "side_wall_friction",
            title: "side-wall and cover friction unlike the floor's",
            mechanism: "the beads' sliding friction on the side walls and cover differs \
                        from that on the toothed floor (contact.side_walls.friction)",
            strength: "side-wall friction minus the floor's (friction_pw)",
            probe: -0.5,
            bounds: (-0.8, 0.5),
            isolate: "an inclined-plane test of a bead on a side-wall offcut",
            prior_sd: None,
        }
    }

    fn apply(&self, model: &mut ModelFile, strength: f64) -> Result<()> {
        if strength == 0.0 {
            return Ok(());
        }
        let floor = pair_value(model, "friction_pw")?;
        let walls = model
            .contact
            .side_walls
            .get_or_insert_with(toml::Table::new);
        let had = walls
            .get("friction")
            .and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64)))
            .unwrap_or(floor);
        let mu = had + strength;
        if !(0.0..=1.5).contains(&mu) {
            bail!("contact.side_walls.friction would be {mu:.3}: must be within 0..1.5");
        }
        walls.insert("friction".into(), toml::Value::Float(mu));
        Ok(())
    }
}
