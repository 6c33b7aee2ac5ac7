//! The sensors on the gateway's channels as the device map (`configs/devices/bench.toml`)
//! describes them: how each analog output scales to millimetres, the laser's response
//! and gain, the heap gauge's empty reading. The host driver converts with these, the
//! simulated gateway models its sensors with the same numbers, and the bench writes them
//! into every run record, so no scaling lives in the code.

use std::path::Path;

use firmware_protocol::Calibration;
use serde::{Deserialize, Serialize};

use super::config::{check_range, ConfigError};
pub use crate::record::run_toml::first_order_gain;

/// Gateway channel of the laser on the trough.
pub const LASER_CHANNEL: u8 = 0;
/// Gateway channel of the heap gauge over the silo.
pub const GAUGE_CHANNEL: u8 = 1;

/// What a channel is, for messages and events.
pub fn channel_name(channel: u8) -> &'static str {
    match channel {
        LASER_CHANNEL => "laser",
        GAUGE_CHANNEL => "heap gauge",
        _ => "unwired channel",
    }
}

/// The displacement laser on the trough (HG-C1030 in the lab), gateway channel 0.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Laser {
    #[serde(default)]
    pub model: String,
    /// Analog scale: mm = (V − centre_volts) × mm_per_volt.
    pub mm_per_volt: f64,
    /// Output voltage at the measuring centre (0 mm).
    pub centre_volts: f64,
    /// The sensor's response-time setting, modelled as a first-order lag τ (s).
    pub response_time_constant_s: f64,
    /// Static gain: reading / true displacement (1 unless calibrated otherwise).
    #[serde(default = "unit")]
    pub gain: f64,
}

/// The heap gauge over the silo (HG-C1100 in the lab), gateway channel 1.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct HeapGauge {
    #[serde(default)]
    pub model: String,
    pub mm_per_volt: f64,
    pub centre_volts: f64,
    /// What the gauge reads (mm from its centre) over the empty silo floor; the heap
    /// height is this minus the reading. `vibrotwin devices read-gauge` tells it.
    pub empty_reading_mm: f64,
    /// `heap.csv` row interval: the gauge is averaged over it.
    pub interval_ms: u64,
}

fn unit() -> f64 {
    1.0
}

/// A channel's counts-to-mm map on an ADC of `adc_bits` whose full scale is
/// `full_scale_volts` of sensor output.
fn calibration(
    adc_bits: u8,
    full_scale_volts: f32,
    mm_per_volt: f64,
    centre_volts: f64,
) -> Calibration {
    Calibration::new(
        adc_bits,
        full_scale_volts,
        mm_per_volt as f32,
        centre_volts as f32,
    )
}

impl Laser {
    /// The laser's channel calibration on an ADC of `adc_bits` with `full_scale_volts`.
    pub fn calibration(&self, adc_bits: u8, full_scale_volts: f32) -> Calibration {
        calibration(
            adc_bits,
            full_scale_volts,
            self.mm_per_volt,
            self.centre_volts,
        )
    }

    /// |H(f)| of the first-order lag times the static gain: what a sine of frequency
    /// `f` reads as, per unit of true amplitude.
    pub fn amplitude_response(&self, frequency_hz: f64) -> f64 {
        self.gain * first_order_gain(self.response_time_constant_s, frequency_hz)
    }

    pub fn validate(&self, path: &Path) -> Result<(), ConfigError> {
        check_range(path, "laser.mm_per_volt", self.mm_per_volt, 1e-3, 1e3)?;
        check_range(path, "laser.centre_volts", self.centre_volts, -50.0, 50.0)?;
        check_range(
            path,
            "laser.response_time_constant_s",
            self.response_time_constant_s,
            0.0,
            1.0,
        )?;
        check_range(path, "laser.gain", self.gain, 0.1, 10.0)
    }
}

impl HeapGauge {
    pub fn calibration(&self, adc_bits: u8, full_scale_volts: f32) -> Calibration {
        calibration(
            adc_bits,
            full_scale_volts,
            self.mm_per_volt,
            self.centre_volts,
        )
    }

    /// Heap height for a gauge reading (mm from the gauge's centre).
    pub fn height_mm(&self, reading_mm: f64) -> f64 {
        self.empty_reading_mm - reading_mm
    }

    pub fn interval_s(&self) -> f64 {
        self.interval_ms as f64 * 1e-3
    }

    pub fn validate(&self, path: &Path) -> Result<(), ConfigError> {
        check_range(path, "heap_gauge.mm_per_volt", self.mm_per_volt, 1e-3, 1e3)?;
        check_range(
            path,
            "heap_gauge.centre_volts",
            self.centre_volts,
            -50.0,
            50.0,
        )?;
        check_range(
            path,
            "heap_gauge.empty_reading_mm",
            self.empty_reading_mm,
            -1e4,
            1e4,
        )?;
        check_range(
            path,
            "heap_gauge.interval_ms",
            self.interval_ms as f64,
            1.0,
            10_000.0,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_first_order_lag_attenuates_as_its_closed_form() {
        // 1.5 ms at 50 Hz: 2π·50·0.0015 = 0.4712, |H| = 0.9046; at 60 Hz 0.8704.
        assert!((first_order_gain(1.5e-3, 50.0) - 0.904_6).abs() < 1e-4);
        assert!((first_order_gain(1.5e-3, 60.0) - 0.870_4).abs() < 1e-4);
        assert_eq!(first_order_gain(0.0, 50.0), 1.0);
        let l = Laser {
            model: String::new(),
            mm_per_volt: 2.0,
            centre_volts: 2.5,
            response_time_constant_s: 1.5e-3,
            gain: 0.98,
        };
        assert!((l.amplitude_response(50.0) - 0.98 * 0.904_6).abs() < 1e-4);
        let c = l.calibration(12, 5.0);
        assert_eq!(c, Calibration::hg_c1030(12, 5.0));
    }
}
