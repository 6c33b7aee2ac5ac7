//! What a run's twin is: the run, its seeds' DEM runs, what the motion's reconstruction
//! found and the comparison, as the replay makes it and the report and plots read it.
//! Kept apart from the replay so that the writers need not import it.

use super::compare::{self, Comparison};
use super::wall_motion;
use serde::Serialize;
use std::path::PathBuf;

/// What the reconstruction of a run's motion found, for the report.
#[derive(Debug, Clone, Serialize)]
pub struct MotionSummary {
    pub frequency_hz: f64,
    pub commanded_amplitude_mm: f64,
    pub amplitude_mm: f64,
    pub read_amplitude_mm: f64,
    pub harmonic_ratios: Vec<(usize, f64)>,
    pub noise_rms_mm: f64,
    pub sensor_time_constant_s: f64,
    pub sensor_gain: f64,
    /// Where the sensor's response came from: "record", "device map" or "none".
    pub sensor_from: String,
    pub gaps_bridged: Vec<wall_motion::BridgedGap>,
    pub span_s: (f64, f64),
}

/// One run's twin.
#[derive(Debug, Clone, Serialize)]
pub struct RunTwin {
    pub id: String,
    pub record: PathBuf,
    pub out: PathBuf,
    pub model: String,
    pub drive_amplitude_mm: f64,
    pub drive_frequency_hz: f64,
    pub seeds: Vec<u64>,
    /// Each seed's DEM run: its folder in the run cache (config, time series, summary).
    pub dem_runs: Vec<PathBuf>,
    pub motion: MotionSummary,

    pub comparison: Comparison,
    #[serde(skip)]
    pub band: compare::Band,
}

/// Peak acceleration of the drive in units of g: A (2 pi f)^2 / g.
pub fn gamma(amplitude_mm: f64, frequency_hz: f64) -> f64 {
    let w = 2.0 * std::f64::consts::PI * frequency_hz;
    amplitude_mm * 1e-3 * w * w / crate::scenario::G
}
