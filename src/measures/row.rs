//! One sample of a run's measures: a row of its `timeseries.csv`, written by the runner
//! and read by the viewer outputs, `vibrotwin compare` and the studies.

use serde::{Deserialize, Serialize};

/// One sample of the measures. Times are from the start of the drive (negative while
/// filling); lengths in mm, as the column names say.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Row {
    pub t_s: f64,
    pub discharged: usize,
    pub in_trough: usize,
    pub heap_height_mm: f64,
    pub trough_x_mm: f64,
    pub trough_vx_mm_s: f64,
    pub mean_vx_mm_s: f64,
    /// The selected set (SP): its mean x-velocity and the contact force on it along x.
    pub set_count: usize,
    pub set_mean_vx_mm_s: f64,
    pub set_fx_n: f64,
    pub contacts_pp: usize,
    pub contacts_pw: usize,
}
