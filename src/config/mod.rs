//! Simulation configs: TOML with units in field names, parsed into typed structs that
//! refuse unknown keys, then checked as a whole (geometry that cannot be built, beads
//! larger than the teeth, a fill region outside the trough). Every error names the field.
//!
//! Command-line overrides (`--set drive.amplitude_mm=0.25`) are applied to the TOML tree
//! before parsing, so they are validated exactly like the file.

pub mod contact;
pub mod hopper;
mod inputs;
mod overrides;
mod schema;
mod validate;

pub use hopper::{gravity_m_s2, EnvironmentSection, HopperSection, STANDARD_GRAVITY};
pub use inputs::{input_files, InputFile};
pub use overrides::apply_override;
pub use schema::*;
pub use validate::validate;

use anyhow::{Context, Result};
use std::path::Path;

/// The built-in default case (the mini trough), for `vibrotwin sim` without a file.
pub const EMBEDDED_MINI: &str = include_str!("../../configs/mini.toml");

/// Parses and validates a config from TOML text, after applying `overrides`
/// (each `dotted.path=value`, the value in TOML syntax).
pub fn from_str(text: &str, origin: &str, overrides: &[String]) -> Result<SimConfig> {
    let mut tree: toml::Table =
        toml::from_str(text).with_context(|| format!("{origin}: not valid TOML"))?;
    for o in overrides {
        apply_override(&mut tree, o).with_context(|| format!("override '{o}'"))?;
    }
    hopper::fill_in_trough_case(&mut tree).with_context(|| format!("{origin}: [hopper]"))?;
    let cfg: SimConfig = toml::Value::Table(tree)
        .try_into()
        .map_err(|e: toml::de::Error| anyhow::anyhow!("{origin}: {}", e.message().trim()))?;
    validate(&cfg).with_context(|| format!("{origin}: invalid config"))?;
    Ok(cfg)
}

/// Reads, parses and validates a config file.
pub fn load(path: &Path, overrides: &[String]) -> Result<SimConfig> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read config {}", path.display()))?;
    from_str(&text, &path.display().to_string(), overrides)
}

#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_knobs;
