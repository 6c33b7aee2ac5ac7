//! Simulated bench devices speaking the real devices' bytes over pseudo-terminals, so
//! the whole host stack can be run and tested without hardware.

pub mod exciter_box;
pub mod faults;
pub mod gateway;
pub mod port;
pub mod truth;

pub use faults::Fault;
pub use port::{PortSpec, SimPort};
