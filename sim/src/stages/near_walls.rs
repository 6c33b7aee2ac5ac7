//! Which walls each particle may touch until the sets are made again (part of the
//! neighbour search): a particle looks only at those walls in the wall contacts stage,
//! and, where few of the particles near a sawtooth floor touch it, the floor segments
//! each could touch are listed ([`crate::speed::floor_lists`]). Skipping walls that
//! cannot be touched changes no result.

use crate::physics::wall::Wall;
use crate::speed::floor_lists::{self, SawList, WallLists};
use crate::speed::soa::Vec3s;
use crate::Vec3;

/// The near-wall sets and what is made with them.
#[derive(Debug)]
pub(crate) struct NearWalls {
    /// Per particle, the walls it may touch (bit w: wall w; walls from 32 on are always
    /// looked at).
    near: Vec<u32>,
    /// Per wall, the particles that may touch it, in increasing index ([`by_wall`]; none
    /// for a listed floor, whose particles are those its list's test finds a hit for).
    pub by_wall: Vec<Vec<u32>>,
    /// The sawtooth walls' segments listed per particle, made with the sets.
    pub floor_lists: Vec<SawList>,
    /// When the floors are listed.
    pub lists: WallLists,
    /// The bodies' displacements when the sets were made.
    made_at: Vec<Vec3>,
    /// Make the sets again at the next step (the pair list changed).
    pub dirty: bool,
    /// Look only at the walls a particle may touch (off: every wall for every particle).
    pub cull: bool,
}

impl Default for NearWalls {
    fn default() -> Self {
        NearWalls {
            near: Vec::new(),
            by_wall: Vec::new(),
            floor_lists: Vec::new(),
            lists: WallLists::Auto,
            made_at: Vec::new(),
            dirty: true,
            cull: true,
        }
    }
}

impl NearWalls {
    /// Forgets the sets, so that the next step makes them for the current setting.
    pub fn clear(&mut self) {
        self.near.clear();
    }

    /// Makes the sets again when due: after a change of the pair list, when a body has
    /// moved more than [`body_allowance`] since they were made, or when the particle
    /// count changed. `contacts`: wall contacts of the last step (whether to list the
    /// floors, [`WallLists::list`]).
    pub fn update(
        &mut self,
        pos: &Vec3s,
        radius: &[f64],
        walls: &[Wall],
        bodies: &[(Vec3, Vec3)],
        skin: f64,
        contacts: usize,
    ) {
        let n = pos.len();
        let allowance = body_allowance(skin);
        let body_moved = self.made_at.len() != bodies.len()
            || self
                .made_at
                .iter()
                .zip(bodies)
                .any(|(d0, (d, _))| (d - d0).norm_squared() > allowance * allowance);
        if !self.cull {
            // every particle looks at every wall: the sets change only with the count
            self.floor_lists.clear();
            if self.near.len() != n {
                self.near.clear();
                self.near.resize(n, u32::MAX);
                by_wall(&self.near, walls.len(), 0, &mut self.by_wall);
            }
        } else if self.dirty || body_moved || self.near.len() != n {
            near_walls(pos, radius, walls, bodies, skin + allowance, &mut self.near);
            floor_lists::make(
                self.lists,
                contacts,
                pos,
                radius,
                walls,
                bodies,
                &self.near,
                skin + allowance,
                &mut self.floor_lists,
            );
            self.made_at.clear();
            self.made_at.extend(bodies.iter().map(|(d, _)| *d));
            self.dirty = false;
            let listed = self.floor_lists.iter().fold(0u32, |m, l| m | 1 << l.wall);
            by_wall(&self.near, walls.len(), listed, &mut self.by_wall);
        }
    }
}

/// How far (m) a wall body may move before the near-wall sets are made again.
fn body_allowance(skin: f64) -> f64 {
    0.5 * skin
}

/// Makes each particle's set of walls it may touch before the sets are made again: those
/// whose clearance is within r + `margin`. The sets are made at every neighbour-list
/// build and whenever a body has moved more than [`body_allowance`] since the last time;
/// between two makings a particle moves at most one skin (half a skin from the list's
/// reference positions either way) and a body at most the allowance, so `margin` =
/// skin + allowance can never skip a wall a particle touches. Skipping walls that cannot be
/// touched changes no result.
fn near_walls(
    pos: &Vec3s,
    radius: &[f64],
    walls: &[Wall],
    bodies: &[(Vec3, Vec3)],
    margin: f64,
    out: &mut Vec<u32>,
) {
    out.clear();
    out.extend(pos.iter().zip(radius).map(|(x, &r)| {
        let mut m = 0u32;
        for (wi, wall) in walls.iter().enumerate().take(32) {
            let (disp, _) = bodies[wall.body];
            // a relative allowance on top covers rounding in the clearance
            if wall.shape.clearance(x - disp) <= (r + margin) * (1.0 + 1e-9) {
                m |= 1 << wi;
            }
        }
        m
    }));
}

/// Per wall, the particles that may touch it, in increasing index: below wall 32 those
/// whose set of near walls has it, from 32 on (no bit in the sets) every particle; none for
/// the walls of `skip` (bit w: wall w).
fn by_wall(near: &[u32], walls: usize, skip: u32, out: &mut Vec<Vec<u32>>) {
    out.resize_with(walls, Vec::new);
    for (w, particles) in out.iter_mut().enumerate() {
        particles.clear();
        let bit = if w < 32 { 1u32 << w } else { 0 };
        if skip & bit != 0 {
            continue;
        }
        particles.extend(
            (0u32..)
                .zip(near)
                .filter(|&(_, &m)| bit == 0 || m & bit != 0)
                .map(|(i, _)| i),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn by_wall_lists_each_wall_s_particles_and_skips_listed_walls() {
        // particle 0 near walls 0 and 2, particle 1 none, particle 2 wall 2, particle 3
        // walls 0 and 1
        let near = [0b101, 0, 0b100, 0b011];
        let mut by = vec![vec![9]; 7];
        by_wall(&near, 3, 0, &mut by);
        assert_eq!(by, vec![vec![0, 3], vec![3], vec![0, 2]]);
        by_wall(&near, 3, 0b001, &mut by);
        assert_eq!(by, vec![vec![], vec![3], vec![0, 2]]);
        // walls from 32 on have no bit in the sets: every particle looks at them
        by_wall(&near, 40, 0, &mut by);
        assert_eq!(by.len(), 40);
        assert!(by[5].is_empty());
        assert_eq!(by[35], vec![0, 1, 2, 3]);
    }
}
