//! vibrotwin's DEM engine: soft spheres, composed Hertz-Mindlin contact physics, walls
//! (planes, triangle meshes, the analytic finned trough floor), wall motion, insertion,
//! and a step pipeline of named, timed stages.
//!
//! The engine works in SI units throughout and never parses files: the host turns configs
//! into the types here. Start with [`SimulationBuilder`].

pub mod alloc;
pub mod bead_pass;
pub mod builder;
pub mod checkpoint;
mod closing;
pub mod contact;
pub mod effects;
pub mod error;
pub mod gather;
mod grid;
pub mod history;
pub mod hooks;
pub mod insertion;
pub mod integrate;
pub mod material;
pub mod motion;
pub mod neighbor;
pub mod pair_wake;
pub mod particles;
pub mod pipeline;
pub mod reorder;
pub mod sanity;
pub mod simulation;
pub mod soa;
pub mod split;
pub mod team;
#[cfg(test)]
mod testing;
pub mod timestep;
pub mod wall;
pub mod wall_list;
pub mod world;

pub use builder::SimulationBuilder;
pub use error::SimError;
pub use simulation::Simulation;

/// The engine's vector type: three f64 components, SI units.
pub type Vec3 = nalgebra::Vector3<f64>;
