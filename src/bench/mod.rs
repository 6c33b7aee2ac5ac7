//! Bench runs: configs and recipes, the per-setpoint run procedure, and a one-command
//! simulated bench for trying it without hardware.

pub mod config;
pub mod run;
pub mod simulated;

pub use config::{Bench, Recipe};
pub use run::{run_recipe, BenchError, RunSummary};
