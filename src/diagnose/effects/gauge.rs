//! The sensor chain between the heap in the silo and the number in the record: the heap
//! gauge's gain, offset and lag, and the silo's packing (eq. 8 takes it equal to the
//! fill's). None of them changes a bead's path, so their signatures cost no DEM run: the
//! twin's predicted heap is read through the model's `[sensors]` (twin::bench_model).
//! A gain and a packing change scale the heap alike; only weighing the silo tells them
//! apart.

use super::{Effect, EffectInfo};
use crate::twin::model::ModelFile;
use anyhow::{bail, Result};

fn checked(model: &ModelFile) -> Result<()> {
    model.sensors.check()
}

pub struct GaugeGain;
impl Effect for GaugeGain {
    fn info(&self) -> EffectInfo {
        EffectInfo {
            name: "gauge_gain",
            title: "heap-gauge gain",
            mechanism: "the gauge reads heights a fixed ratio off (a calibration error, a \
                        camera's scale)",
            strength: "relative gain error (0.1: reads 10 % high)",
            probe: 0.1,
            bounds: (-0.5, 0.5),
            isolate: "weigh the silo's contents after the run and compare with the reading",
            prior_sd: None,
        }
    }
    fn apply(&self, model: &mut ModelFile, strength: f64) -> Result<()> {
        model.sensors.heap_gain *= 1.0 + strength;
        checked(model)
    }
}

pub struct GaugeOffset;
impl Effect for GaugeOffset {
    fn info(&self) -> EffectInfo {
        EffectInfo {
            name: "gauge_offset",
            title: "heap-gauge offset",
            mechanism: "the gauge reads a height at an empty silo (a zero not taken)",
            strength: "reading at an empty silo (mm)",
            probe: 0.2,
            bounds: (-5.0, 5.0),
            isolate: "read the gauge over the empty silo before the run",
            prior_sd: None,
        }
    }
    fn apply(&self, model: &mut ModelFile, strength: f64) -> Result<()> {
        model.sensors.heap_offset_mm += strength;
        checked(model)
    }
}

pub struct GaugeLag;
impl Effect for GaugeLag {
    fn info(&self) -> EffectInfo {
        EffectInfo {
            name: "gauge_lag",
            title: "heap-gauge lag",
            mechanism: "the reading follows the heap through a first-order lag (a filter, \
                        a slow camera pipeline)",
            strength: "time constant (s)",
            probe: 0.1,
            bounds: (0.0, 2.0),
            isolate: "drop a known mass into the silo and time the reading's step",
            prior_sd: None,
        }
    }
    fn apply(&self, model: &mut ModelFile, strength: f64) -> Result<()> {
        let l = model.sensors.heap_lag_s + strength;
        if l < 0.0 {
            bail!("sensors.heap_lag_s would be {l}: must be zero or positive");
        }
        model.sensors.heap_lag_s = l;
        checked(model)
    }
}

pub struct SiloPacking;
impl Effect for SiloPacking {
    fn info(&self) -> EffectInfo {
        EffectInfo {
            name: "silo_packing",
            title: "silo packing unlike the fill's",
            mechanism: "the beads pack denser (or looser) in the thin silo than in the \
                        fill whose bulk volume eq. 8 uses, so the heap is lower (higher)",
            strength: "relative change of the silo's packing fraction",
            probe: 0.1,
            bounds: (-0.3, 0.5),
            isolate: "weigh the silo's contents after the run and compare with the reading",
            prior_sd: None,
        }
    }
    fn apply(&self, model: &mut ModelFile, strength: f64) -> Result<()> {
        let p = model.sensors.silo_packing_change + strength;
        if !(p > -0.5 && p < 1.0) {
            bail!("sensors.silo_packing_change would be {p}: must be between -0.5 and 1");
        }
        model.sensors.silo_packing_change = p;
        checked(model)
    }
}
