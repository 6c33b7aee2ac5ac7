//! Checkpoints: the complete dynamic state of a simulation, so that a run stopped and
//! resumed gives bitwise the same result as one that never stopped. The static set-up
//! (materials, walls, motions, model) is not in it: a checkpoint is restored into a
//! simulation freshly built from the same config, and refuses one that does not match.

use crate::error::SimError;
use crate::insertion::Inserter;
use crate::particles::Particles;
use crate::stages::contact_history::{PairHistory, WallHistory};
use crate::stages::neighbor_list::NeighborList;
use crate::world::Removal;
use crate::Vec3;
use serde::{Deserialize, Serialize};

/// Everything that changes while a simulation runs.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct State {
    pub(crate) particles: Particles,
    pub(crate) removed: Vec<Removal>,
    pub(crate) time: f64,
    pub(crate) step: u64,
    pub(crate) next_id: u64,
    pub(crate) dt: f64,
    /// (displacement, velocity) of each wall body.
    pub(crate) bodies: Vec<(Vec3, Vec3)>,
    pub(crate) neighbors: NeighborList,
    pub(crate) pair_history: PairHistory,
    pub(crate) wall_history: WallHistory,
    pub(crate) inserters: Vec<Inserter>,
}

impl State {
    /// Checks that this state fits a simulation with the given shape.
    pub(crate) fn check_fits(
        &self,
        dt: f64,
        bodies: usize,
        inserters: &[Inserter],
        stride: usize,
    ) -> Result<(), SimError> {
        let bad = |what: &str| SimError::invalid("checkpoint", what.to_string());
        if self.dt.to_bits() != dt.to_bits() {
            return Err(bad(&format!(
                "was written with dt = {:e} s, the config gives {dt:e} s",
                self.dt
            )));
        }
        if self.bodies.len() != bodies {
            return Err(bad("has a different number of wall bodies than the config"));
        }
        if self.inserters.len() != inserters.len()
            || self
                .inserters
                .iter()
                .zip(inserters)
                .any(|(a, b)| a.spec != b.spec)
        {
            return Err(bad("was written with a different fill"));
        }
        if self.pair_history.stride != stride || self.wall_history.stride != stride {
            return Err(bad("was written with a different contact model"));
        }
        let n = self.particles.len();
        let p = &self.particles;
        let lens = [
            p.pos.len(),
            p.vel.len(),
            p.omega.len(),
            p.force.len(),
            p.torque.len(),
            p.spin_resist.len(),
            p.radius.len(),
            p.mass.len(),
            p.inv_mass.len(),
            p.inv_inertia.len(),
            p.material.len(),
        ];
        if p.id.len() != n || lens.iter().any(|&l| l != n) {
            return Err(bad("has particle arrays of unequal length"));
        }
        if self.pair_history.touching.len() != self.neighbors.pairs.len()
            || self.pair_history.data.len() != self.neighbors.pairs.len()
            || self.wall_history.data.len() != self.wall_history.keys.len()
        {
            return Err(bad("has contact history that does not match its lists"));
        }
        if self
            .neighbors
            .pairs
            .iter()
            .any(|&[i, j]| i as usize >= n || j as usize >= n)
            || self
                .wall_history
                .keys
                .iter()
                .any(|k| k.particle as usize >= n)
        {
            return Err(bad("refers to particles it does not hold"));
        }
        Ok(())
    }
}
