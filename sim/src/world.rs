//! The simulated world: particles, materials, walls and the bodies that move them,
//! gravity, time, and the sinks that take particles out (the open discharge end).

use crate::particles::Particles;
use crate::physics::material::MaterialTable;
use crate::physics::motion::WallMotion;
use crate::physics::wall::Wall;
use crate::Vec3;

/// A rigid body that carries walls, with its motion and current state.
#[derive(Debug)]
pub struct WallBody {
    pub name: String,
    pub motion: Box<dyn WallMotion>,
    /// Displacement and velocity at the current time.
    pub disp: Vec3,
    pub vel: Vec3,
}

/// Takes out the particles that are wholly past a plane of a body: those whose centre
/// satisfies (x - disp) . axis > beyond + r.
#[derive(Debug, Clone, PartialEq)]
pub struct Sink {
    pub name: String,
    pub body: usize,
    pub axis: Vec3,
    pub beyond: f64,
}

/// A particle a sink took out.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Removal {
    pub id: u64,
    pub time: f64,
    pub sink: usize,
}

/// All state the physics acts on.
#[derive(Debug)]
pub struct World {
    pub particles: Particles,
    pub materials: MaterialTable,
    pub walls: Vec<Wall>,
    pub bodies: Vec<WallBody>,
    pub gravity: Vec3,
    pub sinks: Vec<Sink>,
    /// Every removal so far, in order.
    pub removed: Vec<Removal>,
    pub dt: f64,
    pub time: f64,
    pub step: u64,
    pub(crate) next_id: u64,
}

impl World {
    /// Number of particles taken out by sink `sink`.
    pub fn removed_by(&self, sink: usize) -> usize {
        self.removed.iter().filter(|r| r.sink == sink).count()
    }

    /// Moves every body to its state at time t.
    pub(crate) fn move_bodies(&mut self, t: f64) {
        for b in &mut self.bodies {
            b.disp = b.motion.displacement(t);
            b.vel = b.motion.velocity(t);
        }
    }

    /// Gravitational potential energy relative to the origin (J).
    pub fn potential_energy(&self) -> f64 {
        let p = &self.particles;
        (0..p.len())
            .map(|i| -p.mass[i] * self.gravity.dot(&p.pos.get(i)))
            .sum()
    }
}
