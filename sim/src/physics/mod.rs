//! The physics of the model, each piece in a file of its own: contact parts
//! ([`contact`]), body-force effects ([`effects`]), walls and their shapes ([`wall`]), wall
//! motion ([`motion`]), materials ([`material`]), the integrator's arithmetic
//! ([`integrate`]), the time step's check against the Rayleigh time ([`timestep`]), and
//! how plug-ins declare their parameters ([`params`]).
//!
//! Nothing here knows about threads, chunks or the order of the stages: the stages
//! ([`crate::stages`]) call into it.

pub mod contact;
pub mod effects;
pub(crate) mod integrate;
pub mod material;
pub mod motion;
pub mod params;
pub mod timestep;
pub mod wall;
