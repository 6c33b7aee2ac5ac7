//! What a model file says of the bench beyond its record: the trough as it was built
//! (`[as_built]`: tooth height and flank slopes against the drawing, the inclination as
//! mounted), how it really moves across its axis (`[trough_motion]`), and how the heap
//! gauge reads the silo (`[sensors]`: gain, offset, lag, and the silo's packing against
//! the fill's). Every value is neutral by default and left out of a written model file
//! when it is, so the paper's model reads and writes as before. These are the knobs the
//! diagnosis's candidate effects turn (`crate::diagnose::effects`); a user may also set
//! them by hand.

use crate::config::{CrossAxisSection, SimConfig};
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

/// The trough as built, relative to the record's drawing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AsBuilt {
    /// Tooth height as built over the drawing's.
    #[serde(default = "one")]
    pub asperity_height_scale: f64,
    /// Both flanks' slopes (tan alpha, tan beta) as built over the drawing's.
    #[serde(default = "one")]
    pub flank_slope_scale: f64,
    /// The inclination as mounted minus the record's (degrees).
    #[serde(default)]
    pub inclination_offset_deg: f64,
}

/// The trough's motion across its axis, locked to the axial motion the laser measures.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TroughMotion {
    /// Along the floor's normal, as a fraction of the axial displacement.
    #[serde(default)]
    pub normal_fraction: f64,
    /// Across the trough, likewise.
    #[serde(default)]
    pub lateral_fraction: f64,
    /// Their lag behind the axial motion (degrees of the drive's period).
    #[serde(default)]
    pub phase_deg: f64,
}

/// How the heap gauge reads the heap in the silo.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorModel {
    /// Reading over height.
    #[serde(default = "one")]
    pub heap_gain: f64,
    /// Reading at an empty silo (mm).
    #[serde(default)]
    pub heap_offset_mm: f64,
    /// The reading's first-order time constant (s).
    #[serde(default)]
    pub heap_lag_s: f64,
    /// The silo's packing fraction relative to the fill's (eq. 8 takes them equal): the
    /// heap is `1 / (1 + silo_packing_change)` times as high.
    #[serde(default)]
    pub silo_packing_change: f64,
}

fn one() -> f64 {
    1.0
}

impl Default for AsBuilt {
    fn default() -> Self {
        AsBuilt {
            asperity_height_scale: 1.0,
            flank_slope_scale: 1.0,
            inclination_offset_deg: 0.0,
        }
    }
}

impl Default for SensorModel {
    fn default() -> Self {
        SensorModel {
            heap_gain: 1.0,
            heap_offset_mm: 0.0,
            heap_lag_s: 0.0,
            silo_packing_change: 0.0,
        }
    }
}

impl AsBuilt {
    pub fn is_neutral(&self) -> bool {
        *self == AsBuilt::default()
    }

    pub fn check(&self) -> Result<()> {
        for (f, v) in [
            ("as_built.asperity_height_scale", self.asperity_height_scale),
            ("as_built.flank_slope_scale", self.flank_slope_scale),
        ] {
            if !(v.is_finite() && v > 0.2 && v < 5.0) {
                bail!("{f} = {v}: must be a scale between 0.2 and 5");
            }
        }
        let d = self.inclination_offset_deg;
        if !(d.is_finite() && d.abs() <= 30.0) {
            bail!("as_built.inclination_offset_deg = {d}: must be within +-30 degrees");
        }
        Ok(())
    }

    /// The record's trough in `cfg` turned into the one as built.
    pub fn apply(&self, cfg: &mut SimConfig) {
        if self.is_neutral() {
            return;
        }
        let t = &mut cfg.trough;
        t.asperity_height_mm = t.asperity_height_mm.map(|h| h * self.asperity_height_scale);
        t.tan_alpha = t.tan_alpha.map(|a| a * self.flank_slope_scale);
        t.tan_beta = t.tan_beta.map(|b| b * self.flank_slope_scale);
        t.inclination_deg += self.inclination_offset_deg;
    }
}

impl TroughMotion {
    pub fn is_neutral(&self) -> bool {
        self.normal_fraction == 0.0 && self.lateral_fraction == 0.0
    }

    pub fn check(&self) -> Result<()> {
        for (f, v) in [
            ("trough_motion.normal_fraction", self.normal_fraction),
            ("trough_motion.lateral_fraction", self.lateral_fraction),
        ] {
            if !(v.is_finite() && v.abs() <= 1.0) {
                bail!("{f} = {v}: must be a fraction within +-1");
            }
        }
        if !self.phase_deg.is_finite() {
            bail!(
                "trough_motion.phase_deg = {}: must be finite",
                self.phase_deg
            );
        }
        Ok(())
    }

    /// The cross-axis motion a case's drive gets (none when neutral).
    pub fn section(&self) -> Option<CrossAxisSection> {
        (!self.is_neutral()).then_some(CrossAxisSection {
            normal_fraction: self.normal_fraction,
            lateral_fraction: self.lateral_fraction,
            phase_deg: self.phase_deg,
        })
    }
}

impl SensorModel {
    pub fn is_neutral(&self) -> bool {
        *self == SensorModel::default()
    }

    pub fn check(&self) -> Result<()> {
        let g = self.heap_gain;
        if !(g.is_finite() && g > 0.1 && g < 10.0) {
            bail!("sensors.heap_gain = {g}: must be between 0.1 and 10");
        }
        if !self.heap_offset_mm.is_finite() {
            bail!(
                "sensors.heap_offset_mm = {}: must be finite",
                self.heap_offset_mm
            );
        }
        let l = self.heap_lag_s;
        if !(l.is_finite() && (0.0..=10.0).contains(&l)) {
            bail!("sensors.heap_lag_s = {l}: must be between 0 and 10 s");
        }
        let p = self.silo_packing_change;
        if !(p.is_finite() && p > -0.5 && p < 1.0) {
            bail!("sensors.silo_packing_change = {p}: must be between -0.5 and 1");
        }
        Ok(())
    }

    /// What the gauge reads of the heap `h` (mm) at times `t` (s, increasing): the
    /// silo's packing, then the gain, a first-order lag (exact for a reading that is
    /// linear between samples) and the offset. The identity when neutral.
    pub fn read(&self, t: &[f64], h: &[f64]) -> Vec<f64> {
        if self.is_neutral() {
            return h.to_vec();
        }
        let scale = self.heap_gain / (1.0 + self.silo_packing_change);
        let x: Vec<f64> = h.iter().map(|v| v * scale).collect();
        let mut y = x.clone();
        if self.heap_lag_s > 0.0 {
            let tau = self.heap_lag_s;
            for k in 1..x.len() {
                let dt = (t[k] - t[k - 1]).max(0.0);
                let a = (-dt / tau).exp();
                // exact response to an input ramping linearly from x[k-1] to x[k]
                let ramp = if dt > 0.0 {
                    (x[k] - x[k - 1]) * (1.0 - tau / dt * (1.0 - a))
                } else {
                    x[k] - x[k - 1]
                };
                y[k] = x[k - 1] + (y[k - 1] - x[k - 1]) * a + ramp;
            }
        }
        y.iter().map(|v| v + self.heap_offset_mm).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_neutral_gauge_reads_the_heap_as_it_is() {
        let t = [0.0, 0.1, 0.2];
        let h = [0.0, 1.0, 2.5];
        assert_eq!(SensorModel::default().read(&t, &h), h.to_vec());
    }

    #[test]
    fn gain_packing_and_offset_scale_and_shift_the_reading() {
        let s = SensorModel {
            heap_gain: 1.2,
            heap_offset_mm: 0.5,
            silo_packing_change: 0.2,
            ..SensorModel::default()
        };
        let y = s.read(&[0.0, 1.0], &[0.0, 3.0]);
        assert!(
            (y[0] - 0.5).abs() < 1e-12 && (y[1] - 3.5).abs() < 1e-12,
            "{y:?}"
        );
    }

    #[test]
    fn the_lag_follows_a_ramp_a_time_constant_behind() {
        // a ramp of slope 2 mm/s read through tau = 0.1 s trails it by 0.2 mm once the
        // transient has died (closed form: y = 2 (t - tau (1 - exp(-t / tau))))
        let s = SensorModel {
            heap_lag_s: 0.1,
            ..SensorModel::default()
        };
        let t: Vec<f64> = (0..=200).map(|k| k as f64 * 0.01).collect();
        let h: Vec<f64> = t.iter().map(|x| 2.0 * x).collect();
        let y = s.read(&t, &h);
        for (k, &tk) in t.iter().enumerate() {
            let exact = 2.0 * (tk - 0.1 * (1.0 - (-tk / 0.1).exp()));
            assert!((y[k] - exact).abs() < 1e-9, "t {tk}: {} vs {exact}", y[k]);
        }
    }

    #[test]
    fn out_of_range_values_are_refused_by_name() {
        let e = SensorModel {
            heap_gain: 0.0,
            ..SensorModel::default()
        }
        .check()
        .expect_err("gain 0");
        assert!(e.to_string().contains("sensors.heap_gain"), "{e}");
        let e = AsBuilt {
            inclination_offset_deg: 45.0,
            ..AsBuilt::default()
        }
        .check()
        .expect_err("45 deg");
        assert!(
            e.to_string().contains("as_built.inclination_offset_deg"),
            "{e}"
        );
        let e = TroughMotion {
            normal_fraction: 2.0,
            ..TroughMotion::default()
        }
        .check()
        .expect_err("fraction 2");
        assert!(
            e.to_string().contains("trough_motion.normal_fraction"),
            "{e}"
        );
    }
}
