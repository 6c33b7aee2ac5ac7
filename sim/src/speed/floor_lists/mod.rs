//! The sawtooth floor's candidate segments per particle, made with the near-wall sets,
//! and their test for a whole chunk of particles in one vectorised loop.
//!
//! A sawtooth query ([`Sawtooth::hits`]) walks two to four segments with a branch at each
//! test, which the CPU mispredicts for particles that bounce or roll over the teeth: in
//! the drive it was a fifth of a step. Here the segments a particle's query could test
//! before the sets are made again are listed once (as the pair list lists pairs), and
//! each step one loop runs the query's own tests on every listed segment, branch-free:
//! the same tests in the same order (the segments a query would not test are masked out
//! exactly as it decides them), so the same hits with the same bits. The wall contacts
//! stage then reads the hits in list order instead of querying ([`Hits::iter`]).
//!
//! [`Sawtooth::hits`]: crate::physics::wall::Sawtooth::hits

mod hits;

pub use hits::Hits;

use crate::physics::wall::{Shape, Wall};
use crate::speed::soa::Vec3s;
use crate::Vec3;

/// When the sawtooth floors are tested through lists ([`make`], [`Hits`]) instead of a
/// query per particle. Results are the same bits either way; only the speed differs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WallLists {
    /// Where few of the particles near a floor touch it (a bed thrown by the drive): there
    /// the query's branches are mispredicted and the lists are faster. Where most touch
    /// (a settled bed) the query's branches are predicted and it is faster (measured:
    /// the drive 8-9 % faster with the lists, the late fill 4-7 % slower).
    #[default]
    Auto,
    Always,
    Never,
}

/// Below this many wall contacts per particle near a floor, [`WallLists::Auto`] lists.
pub const LIST_BELOW: f64 = 0.5;

impl WallLists {
    /// Whether to list, with `contacts` wall contacts last step and `near` particles near a
    /// sawtooth floor.
    pub fn list(self, contacts: usize, near: usize) -> bool {
        match self {
            WallLists::Auto => (contacts as f64) < LIST_BELOW * near as f64,
            WallLists::Always => true,
            WallLists::Never => false,
        }
    }
}

/// The listed segments of one sawtooth wall, in increasing (particle, segment), with what
/// the query tests of each (struct-of-arrays, one entry per listed segment).
#[derive(Debug, Clone, Default)]
pub struct SawList {
    /// The wall's index.
    pub wall: usize,
    /// The body the wall is on.
    body: usize,
    /// (height, length, 1 / period, widening) of the query's first tests.
    bounds: (f64, f64, f64, f64),
    pub particle: Vec<u32>,
    seg: Vec<u32>,
    tooth: Vec<f64>,
    x0: Vec<f64>,
    z0: Vec<f64>,
    dx: Vec<f64>,
    dz: Vec<f64>,
    len: Vec<f64>,
    vx: Vec<f64>,
    vz: Vec<f64>,
    /// 1 where the vertex ending the segment is convex, else 0.
    convex: Vec<f64>,
    next_dx: Vec<f64>,
    next_dz: Vec<f64>,
}

impl SawList {
    fn clear(&mut self) {
        self.particle.clear();
        self.seg.clear();
        let SawList {
            tooth,
            x0,
            z0,
            dx,
            dz,
            len,
            vx,
            vz,
            convex,
            next_dx,
            next_dz,
            ..
        } = self;
        for v in [tooth, x0, z0, dx, dz, len, vx, vz, convex, next_dx, next_dz] {
            v.clear();
        }
    }

    /// How many segments are listed.
    #[cfg(test)]
    pub fn len(&self) -> usize {
        self.particle.len()
    }

    /// The listed segments of particles `lo..hi`, as a range of the list.
    pub fn range_of(&self, lo: usize, hi: usize) -> std::ops::Range<usize> {
        let a = self.particle.partition_point(|&b| (b as usize) < lo);
        let b = self.particle.partition_point(|&b| (b as usize) < hi);
        a..b
    }
}

/// Lists, for every sawtooth wall among the first 32 (those the near-wall sets cover),
/// the segments each particle near it could test while it stays within `margin` of where
/// it is now (relative to the wall's body at `bodies`), reusing `lists`' storage; or
/// none, where `mode` says not to with `contacts` wall contacts last step. The caller
/// makes them whenever it makes the near-wall sets (`near`), with the same margin.
#[allow(clippy::too_many_arguments)]
pub fn make(
    mode: WallLists,
    contacts: usize,
    pos: &Vec3s,
    radius: &[f64],
    walls: &[Wall],
    bodies: &[(Vec3, Vec3)],
    near: &[u32],
    margin: f64,
    lists: &mut Vec<SawList>,
) {
    let saws = walls
        .iter()
        .take(32)
        .filter(|w| matches!(w.shape, Shape::Sawtooth(_)))
        .count();
    let mask = walls
        .iter()
        .take(32)
        .enumerate()
        .filter(|(_, w)| matches!(w.shape, Shape::Sawtooth(_)))
        .fold(0u32, |m, (wi, _)| m | 1 << wi);
    let near_floor = near.iter().filter(|&&m| m & mask != 0).count();
    if saws == 0 || !mode.list(contacts, near_floor) {
        lists.clear();
        return;
    }
    lists.resize_with(saws, SawList::default);
    // a relative allowance on top covers rounding, as in the near-wall sets
    let margin = margin * (1.0 + 1e-6);
    let mut lists_it = lists.iter_mut();
    for (wi, wall) in walls.iter().enumerate().take(32) {
        let Shape::Sawtooth(st) = &wall.shape else {
            continue;
        };
        let Some(l) = lists_it.next() else {
            break;
        };
        l.clear();
        l.wall = wi;
        l.body = wall.body;
        l.bounds = st.query_bounds();
        let disp = bodies[wall.body].0;
        for (i, (&m, &r)) in near.iter().zip(radius).enumerate() {
            if m & (1 << wi) == 0 {
                continue;
            }
            let p = pos.get(i) - disp;
            let (x, z) = (p.x, p.z);
            let slack = margin + 1e-12 * st.period();
            st.segments_near(x, r, slack, |s| {
                let g = st.segment(s);
                // a segment (with the vertex ending it) farther than r + margin cannot be
                // touched before the lists are made again: the test's roundings are
                // far below the slack
                let t = ((x - g.x0) * g.dx + (z - g.z0) * g.dz).clamp(0.0, g.len);
                let (ex, ez) = (x - (g.x0 + t * g.dx), z - (g.z0 + t * g.dz));
                let reach = r + slack;
                if ex * ex + ez * ez > reach * reach {
                    return;
                }
                // what the test takes from the other fields (see `test_all`)
                debug_assert!(g.nx == -g.dz && g.nz == g.dx);
                debug_assert!(
                    (g.next_x0 == g.vx && g.next_z0 == g.vz)
                        || (g.next_dx == 0.0 && g.next_dz == 0.0)
                );
                l.particle.push(i as u32);
                l.seg.push(s as u32);
                l.tooth.push(g.tooth);
                l.x0.push(g.x0);
                l.z0.push(g.z0);
                l.dx.push(g.dx);
                l.dz.push(g.dz);
                l.len.push(g.len);
                l.vx.push(g.vx);
                l.vz.push(g.vz);
                l.convex.push(if g.convex_end { 1.0 } else { 0.0 });
                l.next_dx.push(g.next_dx);
                l.next_dz.push(g.next_dz);
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_lists_where_few_touch() {
        assert!(WallLists::Auto.list(100, 900));
        assert!(!WallLists::Auto.list(1100, 980));
        assert!(WallLists::Always.list(1100, 980));
        assert!(!WallLists::Never.list(0, 980));
    }
}
