//! Host side of vibrotwin: configs, drivers, bench control, the twin, and the CLI.
//!
//! The engine lives in the `sim` crate and the sensor-gateway wire format in
//! `firmware-protocol`; this crate joins them to files, serial ports and people.

pub mod bench;
pub mod cli;
pub mod config;
pub mod devices;
pub mod diagnose;
pub mod geometry;
pub mod hopper;
pub mod measures;
pub mod output;
pub mod perf;
pub mod plant;
pub mod plot;
pub mod record;
pub mod runner;
pub mod safety;
pub mod scenario;
pub mod sweep;
pub mod twin;
