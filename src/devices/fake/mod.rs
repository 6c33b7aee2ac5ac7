//! Fake (simulated) bench devices speaking the real devices' bytes over pseudo-terminals,
//! so the whole host stack can be run and tested without hardware. (Named `fake`, not
//! `sim`: the `sim` crate is the DEM engine.)

pub mod exciter_box;
pub mod faults;
pub mod gateway;
pub mod port;
pub mod truth;

pub use faults::{FakeDevice, Fault, ScheduledFault};
pub use port::{PortSpec, SimPort};
