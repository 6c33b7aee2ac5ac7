//! Cross-axis trough motion: an exciter's mount is never perfectly stiff, so the trough
//! also moves along the floor's normal (and across), locked to the drive. A normal
//! component in phase with the axial one throws the beads up the teeth on the forward
//! stroke (as a conveyor's inclined drive does) and changes the rate sharply, while the
//! single axial laser does not see it.

use super::{Effect, EffectInfo};
use crate::twin::model::ModelFile;
use anyhow::{bail, Result};

pub struct CrossAxisMotion;

impl Effect for CrossAxisMotion {
    fn info(&self) -> EffectInfo {
        EffectInfo {
            name: "cross_axis_motion",
            title: "cross-axis trough motion (along the floor's normal)",
            mechanism: "the trough moves along the floor's normal by a fraction of its \
                        axial displacement, at the model's trough_motion.phase_deg (0: in \
                        phase); lateral motion is set by trough_motion.lateral_fraction",
            strength: "normal displacement over axial displacement",
            probe: 0.15,
            bounds: (-0.6, 0.6),
            isolate: "a second laser (or accelerometer) on the trough's normal axis",
            prior_sd: None,
        }
    }

    fn apply(&self, model: &mut ModelFile, strength: f64) -> Result<()> {
        let f = model.trough_motion.normal_fraction + strength;
        if f.abs() > 1.0 {
            bail!("trough_motion.normal_fraction would be {f}: must be within +-1");
        }
        model.trough_motion.normal_fraction = f;
        Ok(())
    }
}
