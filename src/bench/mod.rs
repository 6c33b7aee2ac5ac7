//! Bench runs: configs and recipes, the checks before driving, the per-setpoint run
//! procedure, what a run shows while it drives, plots of records, and a one-command
//! simulated bench for trying it all without hardware.

mod acquire;
pub mod config;
pub mod live;
pub mod notebook;
pub mod plot;
pub mod run;
mod setpoint;
pub mod simulated;
pub mod stop;
#[cfg(feature = "rerun")]
pub mod viewer;

pub use config::{Bench, Recipe};
pub use live::{ChannelSink, LiveMessage, LiveSink, LiveStatus, TerminalStatus};
pub use run::{
    dry_run, run_recipe, BenchError, FakeOperator, Operator, Plan, RecipeOutcome, RunOptions,
    RunSummary, TerminalOperator,
};
pub use stop::{StopControl, StopLevel};
