//! The wall-motion stage: every wall body moves to its state at the step's end, and
//! the stages after it read the bodies' displacements and velocities from one list.

use crate::world::World;
use crate::Vec3;

/// Moves every body of `world` to time `t` and lists each one's (displacement,
/// velocity) in `bodies`.
pub(crate) fn run(world: &mut World, t: f64, bodies: &mut Vec<(Vec3, Vec3)>) {
    world.move_bodies(t);
    bodies.clear();
    bodies.extend(world.bodies.iter().map(|b| (b.disp, b.vel)));
}
