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
    /// The lab notebook's lines (later keys the format allows; all optional, absent in
    /// older records): when and where the run was made and with what,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub provenance: Option<Provenance>,
    /// the devices as they identified themselves,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub devices: Option<Devices>,
    /// the safety limits in force,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limits: Option<crate::safety::Limits>,
    /// the sensor scalings that turned counts into millimetres,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scaling: Option<Scaling>,
    /// and where the run stands in its recipe.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub procedure: Option<ProcedureRecord>,
}

/// `[provenance]`: when, where and by what the run was made.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Provenance {
    /// When the drive was switched on, UTC, RFC 3339 (`2026-05-04T09:12:44Z`).
    pub started_utc: String,
    pub host: String,
    /// The tool and its version, e.g. `vibrotwin 0.1.0`.
    pub tool_version: String,
}

/// `[devices]`: each device's identity as read at connection.
#[derive(Debug, Clone, PartialEq, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Devices {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub exciter: Option<ExciterIdentity>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gateway: Option<GatewayIdentity>,
}

/// `[devices.exciter]`: the control box (identity registers where its map has them).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ExciterIdentity {
    pub port: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub firmware: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub device_id: Option<u32>,
}

/// `[devices.gateway]`: the sensor gateway's handshake.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GatewayIdentity {
    pub port: String,
    /// `major.minor.patch`.
    pub firmware: String,
    pub device_id: u32,
    pub protocol_version: u8,
    pub channel_count: u8,
    pub adc_bits: u8,
    pub full_scale_mv: u16,
    pub max_sample_rate_hz: u32,
}

/// `[scaling]`: how the gateway's counts became the recorded millimetres.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Scaling {
    pub sample_rate_hz: u32,
    /// `[scaling.laser]`
    pub laser: ChannelScaling,
    /// `[scaling.heap_gauge]`, absent on a bench without a gauge.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heap_gauge: Option<GaugeScaling>,
}

/// One analog channel: mm = (V − centre_volts) × mm_per_volt.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ChannelScaling {
    #[serde(default)]
    pub model: String,
    pub channel: u8,
    pub mm_per_volt: f64,
    pub centre_volts: f64,
    /// The readings the channel can give, from the ADC's rails.
    pub range_mm: [f64; 2],
}

/// The heap gauge: its scaling and the empty-silo reading `heap.csv` is measured from.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GaugeScaling {
    #[serde(default)]
    pub model: String,
    pub channel: u8,
    pub mm_per_volt: f64,
    pub centre_volts: f64,
    /// This run's own empty-silo reading (mm from the gauge's centre):
    /// `h_mm = empty_reading_mm − reading`.
    pub empty_reading_mm: f64,
    /// The empty reading in the device map.
    pub configured_empty_reading_mm: f64,
    /// The heap heights the gauge can read (from its range); a reading at either end is
    /// clipped.
    pub height_range_mm: [f64; 2],
}

/// `[procedure]`: the run's place in its recipe.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ProcedureRecord {
    #[serde(default)]
    pub recipe: String,
    /// 1-based position of this setpoint in the recipe.
    pub setpoint: u32,
    pub setpoints: u32,
    /// The operator emptied the silo and poured the fill again before this setpoint (the
    /// heap starts from zero); false: it holds what earlier setpoints brought.
    pub silo_emptied_before: bool,
}

/// The heap height the whole fill makes in the silo, V_tot / (π d0² / 4), in mm.
pub fn fill_height_mm(fill: &Fill, silo: &Silo) -> f64 {
    fill.bulk_volume_mm3 / (std::f64::consts::PI * silo.diameter_mm * silo.diameter_mm / 4.0)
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

impl Sensor {
    /// What a sine of `frequency_hz` reads as per unit of true amplitude: the static gain
    /// times the first-order lag's |H(f)|. Divide a measured amplitude by it to correct.
    pub fn amplitude_response(&self, frequency_hz: f64) -> f64 {
        self.displacement_gain * first_order_gain(self.displacement_time_constant_s, frequency_hz)
    }
}

/// |H| = 1 / sqrt(1 + (2π f τ)²) of a first-order lag.
pub fn first_order_gain(tau_s: f64, frequency_hz: f64) -> f64 {
    let wt = 2.0 * std::f64::consts::PI * frequency_hz * tau_s;
    1.0 / (1.0 + wt * wt).sqrt()
}

impl RunToml {
    /// A record's `run.toml` with the format's required tables and none of the optional
    /// ones (callers fill those in), so that a new optional table breaks no caller.
    pub fn new(run: RunInfo, drive: Drive, trough: Trough, fill: Fill, silo: Silo) -> Self {
        Self {
            format: FORMAT.into(),
            run,
            drive,
            trough,
            fill,
            silo,
            sensor: None,
            provenance: None,
            devices: None,
            limits: None,
            scaling: None,
            procedure: None,
        }
    }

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
        if let Some(l) = &self.limits {
            l.validate().map_err(|e| (e.field.to_string(), e.message))?;
        }
        if let Some(p) = &self.provenance {
            if humantime::parse_rfc3339(&p.started_utc).is_err() {
                return Err((
                    "provenance.started_utc".into(),
                    format!("`{}` is not an RFC 3339 UTC time", p.started_utc),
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

    #[test]
    fn the_notebook_tables_are_optional_known_and_checked() {
        let with = format!(
            "{BASE}[provenance]\nstarted_utc = \"2026-05-04T09:12:44Z\"\nhost = \"lab\"\ntool_version = \"vibrotwin 0.1.0\"\n\
             [devices.gateway]\nport = \"/dev/x\"\nfirmware = \"0.1.0\"\ndevice_id = 20817\nprotocol_version = 1\n\
             channel_count = 2\nadc_bits = 12\nfull_scale_mv = 5000\nmax_sample_rate_hz = 20000\n\
             [procedure]\nsetpoint = 2\nsetpoints = 3\nsilo_emptied_before = true\n"
        );
        let r: RunToml = toml::from_str(&with).expect("parses");
        r.check().expect("valid");
        assert_eq!(
            r.devices.and_then(|d| d.gateway).map(|g| g.device_id),
            Some(20817)
        );
        let typo = with.replace("host = ", "hostname = ");
        let e = toml::from_str::<RunToml>(&typo)
            .expect_err("typo")
            .to_string();
        assert!(e.contains("hostname"), "{e}");
        let bad = with.replace("2026-05-04T09:12:44Z", "yesterday");
        let r: RunToml = toml::from_str(&bad).expect("parses");
        assert_eq!(r.check().expect_err("time").0, "provenance.started_utc");
    }

    #[test]
    fn the_fill_makes_a_heap_of_its_volume_over_the_silo_section() {
        let r: RunToml = toml::from_str(BASE).expect("parses");
        // 34 mm³ over π 3² / 4 = 7.0686 mm²
        assert!((fill_height_mm(&r.fill, &r.silo) - 4.810).abs() < 1e-3);
    }
}
