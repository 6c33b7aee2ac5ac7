//! Measures of a conveyance run, as pure functions over plain slices.
//!
//! Nothing here knows the engine or the bench: the same functions turn a simulated
//! discharge count, a measured heap height, a sampled mean velocity or a snapshot of bead
//! positions into the quantities of the seed paper (conveyance rate, eqs. 8-9; conveyance
//! velocity, eq. 13; coordination numbers, eq. 14; trough-axis force, eq. 12) and a
//! pile's angle of repose (§3.2, [`repose`]).
//! All quantities are SI (seconds, metres, kilograms, newtons).

pub mod conveyance;
pub mod coordination;
pub mod fit;
pub mod force;
pub mod heap;
pub mod rate;
pub mod repose;
mod row;

pub use row::Row;

use thiserror::Error;

/// Why a measure could not be computed from the data given.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum MeasureError {
    #[error("{what}: {a} values against {b} times")]
    LengthMismatch {
        what: &'static str,
        a: usize,
        b: usize,
    },
    #[error("{what}: need at least {needed} samples, got {got}")]
    TooFewSamples {
        what: &'static str,
        needed: usize,
        got: usize,
    },
    #[error("{what}: sample {index} is not finite")]
    NonFinite { what: &'static str, index: usize },
    #[error("time is not strictly increasing at sample {index}")]
    NotIncreasing { index: usize },
    #[error("parameter {name} = {value} is out of range ({why})")]
    InvalidParameter {
        name: &'static str,
        value: f64,
        why: &'static str,
    },
    #[error("the curve never rises above its first value")]
    NoRise,
    #[error(
        "no linear part: the last window tried, {t_start:.4} s to {t_end:.4} s, has r = {r:.4} \
         and end thirds off the window slope by {slope_change:.1} %, and a shorter one would be \
         under {min_duration:.4} s or {min_points} samples"
    )]
    NotLinear {
        t_start: f64,
        t_end: f64,
        r: f64,
        slope_change: f64,
        min_duration: f64,
        min_points: usize,
    },
    #[error("window {t0} s to {t1} s holds {n} samples with distinct times; a fit needs 2")]
    EmptyWindow { t0: f64, t1: f64, n: usize },
}

/// Checks that `t` and `y` are the same length, finite, and `t` strictly increasing.
pub(crate) fn check_series(
    what: &'static str,
    t: &[f64],
    y: &[f64],
    min_len: usize,
) -> Result<(), MeasureError> {
    if t.len() != y.len() {
        return Err(MeasureError::LengthMismatch {
            what,
            a: y.len(),
            b: t.len(),
        });
    }
    if t.len() < min_len {
        return Err(MeasureError::TooFewSamples {
            what,
            needed: min_len,
            got: t.len(),
        });
    }
    for (i, (a, b)) in t.iter().zip(y).enumerate() {
        if !a.is_finite() || !b.is_finite() {
            return Err(MeasureError::NonFinite { what, index: i });
        }
    }
    if let Some(i) = t.windows(2).position(|w| w[1] <= w[0]) {
        return Err(MeasureError::NotIncreasing { index: i + 1 });
    }
    Ok(())
}

/// Checks that a parameter is finite and strictly positive.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64, MeasureError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(MeasureError::InvalidParameter {
            name,
            value,
            why: "must be finite and > 0",
        })
    }
}
