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
    /// How the sensors respond (from the bench's device map), so that a reader can undo
    /// it: optional, absent in records made before it was written.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensor: Option<Sensor>,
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

/// The sensors' response as recorded: the laser on the trough read through a first-order
/// lag and a static gain (reading = gain x true, lagged by tau), the heap gauge averaged
/// over an interval.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Sensor {
    /// Time constant tau of the laser's first-order response (s); 0 for none.
    pub displacement_time_constant_s: f64,
    /// Static gain of the laser reading (reading / true displacement).
    #[serde(default = "unit_gain")]
    pub displacement_gain: f64,
    /// Interval the heap gauge is averaged over per `heap.csv` row (s); 0 if unknown.
    #[serde(default)]
    pub heap_interval_s: f64,
}

fn unit_gain() -> f64 {
    1.0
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
        if let Some(sn) = &self.sensor {
            let checks = [
                (
                    "sensor.displacement_time_constant_s",
                    sn.displacement_time_constant_s,
                ),
                ("sensor.heap_interval_s", sn.heap_interval_s),
            ];
            for (field, v) in checks {
                if !(v.is_finite() && v >= 0.0) {
                    return Err((field.into(), format!("{v} must be a number >= 0")));
                }
            }
            if !(sn.displacement_gain.is_finite() && sn.displacement_gain > 0.0) {
                return Err((
                    "sensor.displacement_gain".into(),
                    format!("{} must be a positive number", sn.displacement_gain),
                ));
            }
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

#[cfg(test)]
mod tests {
    use super::*;

    const BASE: &str = r#"
format = "vibrotwin-run/1"
[run]
id = "a"
[drive]
amplitude_mm = 0.3
frequency_hz = 50.0
[trough]
length_mm = 30.0
width_mm = 5.0
inclination_deg = 10.0
asperity_height_mm = 0.3
tan_alpha = 0.352941
tan_beta = 2.0
cover_height_mm = 6.0
[fill]
bead_diameter_mm = 0.5
bead_count = 300
bulk_volume_mm3 = 34.0
region_x_mm = [10.5, 19.5]
[silo]
diameter_mm = 3.0
"#;

    #[test]
    fn the_sensor_table_is_optional_and_checked() {
        let r: RunToml = toml::from_str(BASE).expect("parses");
        assert_eq!(r.sensor, None);
        r.check().expect("valid");
        let with = format!("{BASE}[sensor]\ndisplacement_time_constant_s = 0.0015\n");
        let r: RunToml = toml::from_str(&with).expect("parses");
        let sn = r.sensor.clone().expect("present");
        assert_eq!(sn.displacement_gain, 1.0);
        assert_eq!(sn.displacement_time_constant_s, 0.0015);
        r.check().expect("valid");
        let bad = format!("{BASE}[sensor]\ndisplacement_time_constant_s = -1.0\n");
        let r: RunToml = toml::from_str(&bad).expect("parses");
        let (field, _) = r.check().expect_err("negative lag");
        assert_eq!(field, "sensor.displacement_time_constant_s");
        let typo = format!("{BASE}[sensor]\ndisplacement_lag_s = 0.0015\n");
        assert!(toml::from_str::<RunToml>(&typo).is_err());
    }
}
