//! Errors the engine reports: bad set-up (named by field) and runs that went unstable.

use thiserror::Error;

/// Everything the engine can refuse or fail with.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SimError {
    /// A set-up value is out of its allowed range; `field` names it as the user wrote it.
    #[error("invalid {field}: {reason}")]
    Invalid { field: String, reason: String },

    /// A contact part name that is not in the registry.
    #[error("unknown {category} contact part '{name}' (known: {known})")]
    UnknownPart {
        category: &'static str,
        name: String,
        known: String,
    },

    /// The time step is larger than the Rayleigh time: the contacts cannot be resolved.
    #[error(
        "time step {dt:.3e} s is {percent:.0} % of the Rayleigh time {rayleigh:.3e} s \
         (particle radius {radius:.3e} m); it must be at most 100 % (30 % or less is advised)"
    )]
    TimeStepTooLarge {
        dt: f64,
        rayleigh: f64,
        percent: f64,
        radius: f64,
    },

    /// The state became non-finite or exploded.
    #[error(
        "run became unstable at step {step} (t = {time:.6} s): particle {particle} {what}; \
         likely cause: {cause}"
    )]
    Unstable {
        step: u64,
        time: f64,
        particle: u64,
        what: String,
        cause: String,
    },
}

impl SimError {
    pub(crate) fn invalid(field: impl Into<String>, reason: impl Into<String>) -> Self {
        SimError::Invalid {
            field: field.into(),
            reason: reason.into(),
        }
    }
}
