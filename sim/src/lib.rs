//! vibrotwin's DEM engine: soft spheres, contact physics composed of parts, walls (planes,
//! triangle meshes, the analytic finned trough floor), wall motion, insertion, and a step
//! made of named, timed stages.
//!
//! The engine works in SI units throughout and never parses files: the host turns configs
//! into the types here. Start with [`SimulationBuilder`].
//!
//! Three rooms, each a folder:
//! - [`physics`]: what the model is: contact parts, body-force effects, walls, wall
//!   motion, materials, the integrator's arithmetic, the time step. New physics goes here.
//! - [`stages`]: what one step does, stage by stage, in the order
//!   [`Simulation::step`] calls them (see [`stages::Stage`]).
//! - [`speed`]: how the stages are made fast without changing a bit: the thread pool, the
//!   particles' split among the threads, sleeping pairs, renumbering, the floor's segment
//!   lists and vector queries, instruction-set dispatch, struct-of-arrays storage.
//!
//! Around them: the set-up ([`builder`], [`world`], [`particles`], [`insertion`]), the
//! running simulation ([`simulation`]), its checkpoints, hooks and errors.

// The module docs map the design, internals included: read them with
// `cargo doc -p sim --document-private-items`.
#![allow(rustdoc::private_intra_doc_links)]

pub mod builder;
pub mod checkpoint;
pub mod error;
pub mod hooks;
pub mod insertion;
pub mod particles;
pub mod physics;
pub mod simulation;
pub mod speed;
pub mod stages;
#[cfg(test)]
mod testing;
pub mod world;

pub use builder::SimulationBuilder;
pub use error::SimError;
pub use simulation::Simulation;

/// The engine's vector type: three f64 components, SI units.
pub type Vec3 = nalgebra::Vector3<f64>;
