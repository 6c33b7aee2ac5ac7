//! Device layer: traits for the exciter and the measurement sources, the drivers that
//! speak to the real bench over serial lines, and fake (simulated) devices that speak the
//! same bytes over pseudo-terminals (`fake`, so as not to be confused with the DEM engine,
//! the `sim` crate).
//!
//! Lifecycle (ros2_control habit): `Disconnected → Connected → Armed → Driving`. Only an
//! armed device may start driving, and only a driving one accepts amplitude setpoints;
//! the drivers check this on every call and refuse with [`ErrorKind::InvalidState`].

pub mod config;
pub mod error;
pub mod fake;
pub mod gateway;
pub mod hev50;
pub mod port;
pub mod regmap;
pub mod sensors;

pub use error::{DeviceError, ErrorKind};

/// Where a device is in its lifecycle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lifecycle {
    Disconnected,
    /// The port is open and the device answered.
    Connected,
    /// Safety settings (the box's watchdog) are in place; the drive may be started.
    Armed,
    /// The drive output is on.
    Driving,
}

/// What the exciter's box reports about itself.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExciterStatus {
    pub driving: bool,
    pub fault_code: u16,
    pub watchdog_tripped: bool,
    pub drive_current_a: f64,
}

/// An electrodynamic exciter behind a control box.
///
/// `async fn` in a public trait gives no `Send` bound on its futures; the bench drives
/// its devices from one task, so that is all it needs.
#[allow(async_fn_in_trait)]
pub trait Exciter {
    fn state(&self) -> Lifecycle;
    /// Opens the link and checks that the box answers.
    async fn connect(&mut self) -> Result<(), DeviceError>;
    /// Arms the box's comms-loss watchdog and zeroes the amplitude setpoint.
    async fn arm(&mut self) -> Result<(), DeviceError>;
    /// Switches the drive on at `frequency_hz` with zero amplitude; requires `Armed`.
    async fn start(&mut self, frequency_hz: f64) -> Result<(), DeviceError>;
    /// Sets the amplitude setpoint; requires `Driving`. Ramping is the caller's job.
    async fn set_amplitude(&mut self, amplitude_mm: f64) -> Result<(), DeviceError>;
    /// Reads status (and so also feeds the box's watchdog).
    async fn poll(&mut self) -> Result<ExciterStatus, DeviceError>;
    /// Switches the drive off; `Driving → Armed`.
    async fn stop(&mut self) -> Result<(), DeviceError>;
    /// Best effort: amplitude to zero and drive off whatever the state, for Ctrl-C and panics.
    async fn emergency_stop(&mut self) -> Result<(), DeviceError>;
}
