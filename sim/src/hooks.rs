//! Hooks into the step without editing the engine's loop (the habit of rapier's
//! `PhysicsHooks`): body forces that act on every particle, and observers that read the
//! world after each step. Physical effects that are not contact laws plug in here.

use crate::particles::Particles;
use crate::world::World;

/// A force on particles, added in the body-forces stage after gravity.
pub trait BodyForce: Send + Sync + std::fmt::Debug {
    fn name(&self) -> &str;
    /// Adds to `particles.force` and `particles.torque` at time `time`.
    fn apply(&self, time: f64, particles: &mut Particles);
}

/// Reads the world after each step (measures, recorders, live plots).
pub trait Observer: Send {
    fn name(&self) -> &str;
    fn observe(&mut self, world: &World);
}
