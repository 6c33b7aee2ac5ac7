//! The neighbour-search stage: the Verlet list is built again when a particle has moved
//! more than half the skin since its last build (or the particles changed), the
//! particles renumbered in space order just before ([`crate::speed::reorder`]) and the
//! pairs' history carried over; whenever the list changed, the sleeping pairs start
//! awake and the threads' share of it is made again; and the walls each particle may
//! touch are made again when due ([`NearWalls`]).

use crate::physics::contact::ContactModel;
use crate::speed::reorder;
use crate::speed::split::Split;
use crate::stages::contact_history::{renumber_pairs, PairHistory};
use crate::stages::near_walls::NearWalls;
use crate::stages::neighbor_list::NeighborList;
use crate::stages::pair_contacts::PairContacts;
use crate::stages::wall_contacts::WallContacts;
use crate::world::World;
use crate::Vec3;

/// The stage's state from step to step.
#[derive(Debug)]
pub(crate) struct NeighborSearch {
    pub list: NeighborList,
    /// The pair list has changed since the sleeping pairs, the near-wall sets and the
    /// split were made.
    pub pairs_dirty: bool,
    pub near: NearWalls,
    /// Renumber the particles in space order at each build (and the model can).
    pub spatial_sort: bool,
    /// The last list and a spare history, reused for the carry-over.
    old_pairs: Vec<[u32; 2]>,
    spare: PairHistory,
    /// New order, its inverse and the sort's cell counts, reused.
    order: Vec<u32>,
    order_map: Vec<u32>,
    order_cells: Vec<u32>,
}

/// What the stage changes besides its own state.
pub(crate) struct Touches<'a> {
    pub world: &'a mut World,
    pub pairs: &'a mut PairContacts,
    pub walls: &'a mut WallContacts,
    pub split: &'a mut Split,
}

impl NeighborSearch {
    pub fn new(skin: f64, stride: usize) -> Self {
        NeighborSearch {
            list: NeighborList::new(skin),
            pairs_dirty: true,
            near: NearWalls::default(),
            spatial_sort: false,
            old_pairs: Vec::new(),
            spare: PairHistory::new(stride),
            order: Vec::new(),
            order_map: Vec::new(),
            order_cells: Vec::new(),
        }
    }

    /// Runs the stage; `past_limit`: the first half found a particle past the list's
    /// limit; `bodies`: each wall body's (displacement, velocity) at the step's end.
    pub fn run(
        &mut self,
        past_limit: bool,
        t: Touches<'_>,
        bodies: &[(Vec3, Vec3)],
        model: &ContactModel,
    ) {
        let n = t.world.particles.len();
        if past_limit || self.list.must_rebuild(n) {
            if self.spatial_sort {
                self.renumber(t.world, t.pairs, t.walls, model);
            }
            self.old_pairs.clear();
            self.old_pairs.extend_from_slice(&self.list.pairs);
            let p = &t.world.particles;
            self.list.build(&p.pos, &p.radius);
            t.pairs
                .hist
                .carry(&self.old_pairs, &self.list.pairs, &mut self.spare);
            self.pairs_dirty = true;
        }
        if self.pairs_dirty || !t.pairs.wake.fits(self.list.pairs.len()) {
            t.pairs.wake.reset(
                self.list.pairs.len(),
                t.world.particles.pos.view(),
                self.list.skin,
            );
            t.split.invalidate();
            self.pairs_dirty = false;
            self.near.dirty = true;
        }
        let p = &t.world.particles;
        self.near.update(
            &p.pos,
            &p.radius,
            &t.world.walls,
            bodies,
            self.list.skin,
            t.walls.len(),
        );
    }

    /// Puts the particles in space order (see [`crate::speed::reorder`]), renumbering
    /// the histories with them. Called just before a build, which makes the pair list,
    /// the split and the near-wall sets afresh for the new numbers.
    fn renumber(
        &mut self,
        world: &mut World,
        pairs: &mut PairContacts,
        walls: &mut WallContacts,
        model: &ContactModel,
    ) {
        let p = &mut world.particles;
        let rmax = p.radius.iter().cloned().fold(0.0, f64::max);
        let cell = 2.0 * rmax + self.list.skin;
        if !reorder::spatial_order(&p.pos, cell, &mut self.order, &mut self.order_cells) {
            return;
        }
        p.permute(&self.order);
        reorder::inverse(&self.order, &mut self.order_map);
        renumber_pairs(
            &mut self.list.pairs,
            &mut pairs.hist,
            &self.order_map,
            |h| {
                model.mirror_history(h);
            },
        );
        walls.join().renumber(&self.order_map);
        self.pairs_dirty = true;
    }
}
