//! The digital twin: a bench run's record (`shared/spec/run-record.md`) becomes a DEM
//! scenario whose trough moves as the laser measured it, an ensemble of seeds predicts
//! the heap height in the record's own silo, and prediction and measurement are compared
//! with the uncertainty of both.

pub mod bench_model;
pub mod case;
pub mod compare;
pub mod curve;
pub mod live;
pub mod model;
pub mod motion_file;
pub mod outcome;
mod plot;
pub mod replay;
pub mod report;
pub mod runs;
pub mod wall_motion;
