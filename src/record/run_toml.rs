//! `run.toml` of a run record, format `vibrotwin-run/1` (see `docs/RUN_RECORD.md`).

use serde::{Deserialize, Serialize};

/// The one format version this crate reads and writes.
pub const FORMAT: &str = "vibrotwin-run/1";

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RunToml {
    pub format: String,
    pub run: RunInfo,
    pub drive: Drive,
    pub trough: Trough,
    pub fill: Fill,
    pub silo: Silo,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RunInfo {
    pub id: String,
    #[serde(default)]
    pub notes: String,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Drive {
    pub amplitude_mm: f64,
    pub frequency_hz: f64,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Trough {
    pub length_mm: f64,
    pub width_mm: f64,
    pub inclination_deg: f64,
    pub asperity_height_mm: f64,
    pub tan_alpha: f64,
    pub tan_beta: f64,
    pub cover_height_mm: f64,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Fill {
    pub bead_diameter_mm: f64,
    pub bead_count: u64,
    pub bulk_volume_mm3: f64,
    pub region_x_mm: [f64; 2],
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Silo {
    pub diameter_mm: f64,
}

impl RunToml {
    /// Field-level checks beyond what the types enforce; returns (field, problem).
    pub fn check(&self) -> Result<(), (String, String)> {
        if self.format != FORMAT {
            return Err((
                "format".into(),
                format!(
                    "is \"{}\"; this reader accepts exactly \"{FORMAT}\"",
                    self.format
                ),
            ));
        }
        if self.run.id.trim().is_empty() {
            return Err(("run.id".into(), "must not be empty".into()));
        }
        let positive = [
            ("drive.frequency_hz", self.drive.frequency_hz),
            ("trough.length_mm", self.trough.length_mm),
            ("trough.width_mm", self.trough.width_mm),
            ("trough.asperity_height_mm", self.trough.asperity_height_mm),
            ("trough.tan_alpha", self.trough.tan_alpha),
            ("trough.tan_beta", self.trough.tan_beta),
            ("trough.cover_height_mm", self.trough.cover_height_mm),
            ("fill.bead_diameter_mm", self.fill.bead_diameter_mm),
            ("fill.bulk_volume_mm3", self.fill.bulk_volume_mm3),
            ("silo.diameter_mm", self.silo.diameter_mm),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err((field.into(), format!("{v} must be a positive number")));
            }
        }
        if !(self.drive.amplitude_mm.is_finite() && self.drive.amplitude_mm >= 0.0) {
            return Err((
                "drive.amplitude_mm".into(),
                "must be a non-negative number".into(),
            ));
        }
        if !(-90.0..=90.0).contains(&self.trough.inclination_deg) {
            return Err((
                "trough.inclination_deg".into(),
                "must be within ±90°".into(),
            ));
        }
        let [a, b] = self.fill.region_x_mm;
        if !(a.is_finite() && b.is_finite() && a < b) {
            return Err((
                "fill.region_x_mm".into(),
                format!("[{a}, {b}] must be increasing"),
            ));
        }
        Ok(())
    }
}
