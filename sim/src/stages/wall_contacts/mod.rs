//! The per-bead stage that closes a step: find and compute the beads' wall contacts, wall
//! by wall over the beads near each (adding them to the pair stage's sums), then add
//! gravity and give the second half kick with the state check ([`crate::stages::wall_contacts::gravity_and_kick`]). It
//! also notes whether any bead is past a sink, so the next step's exchange can skip its
//! own pass over the beads when none is.
//!
//! Beads are independent here (each reads only its own state), so threads take the same
//! contiguous chunks of beads as in the pair stage; each chunk keeps its wall contacts
//! for its next pass, and they are joined in key order only when needed
//! ([`WallContacts`]): the result is the same bits for any number of chunks.

pub(crate) mod gravity_and_kick;

use crate::particles::Particles;
use crate::physics::contact::kernel::{Block, Geometry, Kernel, BLOCK};
use crate::physics::contact::{PartContext, MAX_HISTORY};
use crate::physics::material::MaterialTable;
use crate::physics::wall::{Shape, Wall, WallHit};
use crate::speed::floor_lanes::floor_hits_widest;
use crate::speed::floor_lists::{Hits, SawList};
use crate::speed::pool::Team;
use crate::speed::soa::{Vec3s, Vec3sMut, Vec3sRef};
use crate::stages::contact_history::{History, WallCursor, WallHistory, WallKey};
use crate::stages::pair_contacts::Worst;
use crate::world::Sink;
use crate::Vec3;

/// Beads whose floor hits are found in one call (the hits still in L1 when taken).
const FLOOR_BATCH: usize = 64;

/// What the pass reads besides the beads.
pub struct BeadInputs<'a, K> {
    pub kernel: &'a K,
    pub ctx: PartContext<'a>,
    pub materials: &'a MaterialTable,
    pub walls: &'a [Wall],
    /// Displacement and velocity of each body.
    pub bodies: &'a [(Vec3, Vec3)],
    pub sinks: &'a [Sink],
    pub gravity: Vec3,
    /// Per wall, the beads that may touch it, in increasing index ([`beads_by_wall`] of
    /// the sets of [`near_walls`]; every bead for walls from 32 on; none for listed
    /// sawtooth walls, whose beads are those the list's test finds a hit for).
    pub by_wall: &'a [Vec<u32>],
    /// The sawtooth walls' listed segments, made with `near` (none: those walls are
    /// queried bead by bead).
    pub saw: &'a [SawList],
    /// Half step and squared speed limit of the second half kick; `None` leaves the
    /// kick to a later stage (when body forces still have to act).
    pub kick: Option<(f64, f64)>,
}

/// A chunk's new wall contacts (keys and history), its contacts of the last pass (when
/// that ran in chunks), a hit buffer and a kernel block, reused from step to step. Each
/// on its own cache lines: the chunks' threads update these vectors' lengths at every
/// contact, and two of them sharing a line made two threads slower than one.
#[derive(Debug, Default)]
#[repr(align(128))]
pub struct ChunkScratch {
    keys: Vec<WallKey>,
    data: Vec<History>,
    old: WallHistory,
    hits: Vec<WallHit>,
    /// The floor's hits of a batch of beads, with their beads.
    floor: Vec<(u32, WallHit)>,
    block: Option<Box<Block>>,
    /// This step's tests of the listed sawtooth segments, one per list.
    saw: Vec<Hits>,
}

/// The wall contacts from one step to the next: one history, or, after a pass in chunks,
/// each chunk's in its scratch (`ChunkScratch::old`), so that no thread reads contacts
/// another thread wrote; joined only when the chunks change or the whole is asked for.
#[derive(Debug, Default)]
pub struct WallContacts {
    joined: WallHistory,
    /// The bounds of the chunks that hold the contacts, if they do.
    per_chunk: Option<Vec<usize>>,
}

impl WallContacts {
    pub fn new(stride: usize) -> Self {
        WallContacts {
            joined: WallHistory::new(stride),
            per_chunk: None,
        }
    }

    /// All the contacts in one history (in bead order), to read or edit.
    pub fn join(&mut self, scratch: &[ChunkScratch]) -> &mut WallHistory {
        if let Some(b) = self.per_chunk.take() {
            concat(&scratch[..b.len() - 1], &mut self.joined);
        }
        &mut self.joined
    }

    /// A copy of all the contacts in one history.
    pub fn to_history(&self, scratch: &[ChunkScratch]) -> WallHistory {
        let mut w = self.joined.clone();
        if let Some(b) = &self.per_chunk {
            concat(&scratch[..b.len() - 1], &mut w);
        }
        w
    }

    /// How many contacts there are.
    pub fn len(&self, scratch: &[ChunkScratch]) -> usize {
        match &self.per_chunk {
            Some(b) => scratch[..b.len() - 1]
                .iter()
                .map(|s| s.old.keys.len())
                .sum(),
            None => self.joined.keys.len(),
        }
    }

    /// Replaces them all.
    pub fn set(&mut self, h: WallHistory) {
        self.joined = h;
        self.per_chunk = None;
    }
}

/// The chunks' contacts in place of those of `into`, in key order (each chunk's are in
/// key order, by wall first, so the chunks' are interleaved).
fn concat(chunks: &[ChunkScratch], into: &mut WallHistory) {
    into.keys.clear();
    into.data.clear();
    for sc in chunks {
        into.keys.extend_from_slice(&sc.old.keys);
        into.data.extend_from_slice(&sc.old.data);
    }
    into.sort();
}

/// What a pass found.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Found {
    /// Largest wall overlap.
    pub worst: Worst,
    /// Some bead is not finite or too fast after the kick.
    pub bad: bool,
    /// Some bead is past a sink.
    pub past_sink: bool,
}

impl Found {
    /// With what closing the step found: (past a sink, failed the state check).
    fn then_close(&mut self, (past, bad): (bool, bool)) {
        self.past_sink |= past;
        self.bad |= bad;
    }

    fn then(self, b: Found) -> Found {
        Found {
            worst: self.worst.then(b.worst),
            bad: self.bad || b.bad,
            past_sink: self.past_sink || b.past_sink,
        }
    }
}

/// The beads' fields the pass only reads.
pub(crate) struct Fixed<'a> {
    pub id: &'a [u64],
    pub pos: Vec3sRef<'a>,
    pub radius: &'a [f64],
    pub mass: &'a [f64],
    pub inv_mass: &'a [f64],
    pub inv_inertia: &'a [f64],
    pub material: &'a [crate::physics::material::MaterialId],
}

/// The beads' fields the pass writes, for one chunk.
pub(crate) struct Moving<'a> {
    pub vel: Vec3sMut<'a>,
    pub omega: Vec3sMut<'a>,
    pub force: Vec3sMut<'a>,
    pub torque: Vec3sMut<'a>,
    pub spin: &'a mut [f64],
}

/// Runs the pass over `p` in the chunks that `bounds` gives (beads `bounds[c]..bounds[c +
/// 1]`, chunk c on thread c; one chunk: on this thread), reading last step's wall
/// contacts from `walls` and leaving the new ones there.
pub fn run<K: Kernel>(
    inp: &BeadInputs<'_, K>,
    p: &mut Particles,
    scratch: &mut Vec<ChunkScratch>,
    team: &Team,
    bounds: &[usize],
    walls: &mut WallContacts,
) -> Found {
    let Particles {
        id,
        pos,
        vel,
        omega,
        force,
        torque,
        spin_resist,
        radius,
        mass,
        inv_mass,
        inv_inertia,
        material,
    } = p;
    let fixed = Fixed {
        id,
        pos: pos.view(),
        radius,
        mass,
        inv_mass,
        inv_inertia,
        material,
    };
    let n = fixed.pos.len();
    let count = bounds.len().max(2) - 1;
    if scratch.len() < count {
        scratch.resize_with(count, ChunkScratch::default);
    }
    let stride = walls.joined.stride;
    if count == 1 || bounds[count] != n {
        walls.join(scratch);
        let m = Moving {
            vel: vel.view_mut(),
            omega: omega.view_mut(),
            force: force.view_mut(),
            torque: torque.view_mut(),
            spin: spin_resist,
        };
        let sc = &mut scratch[0];
        let found = chunk(inp, &fixed, 0, m, sc, &walls.joined);
        std::mem::swap(&mut walls.joined.keys, &mut sc.keys);
        std::mem::swap(&mut walls.joined.data, &mut sc.data);
        return found;
    }
    // each chunk reads its own last contacts if it had the same beads then
    let own = walls.per_chunk.as_deref() == Some(bounds);
    if !own {
        walls.join(scratch);
    }
    let joined = &walls.joined;
    let mut parts = Vec::with_capacity(count);
    let (mut vel, mut omega, mut force, mut torque) = (
        vel.view_mut(),
        omega.view_mut(),
        force.view_mut(),
        torque.view_mut(),
    );
    let mut spin = &mut spin_resist[..];
    for (w, sc) in bounds.windows(2).zip(scratch.iter_mut()) {
        let len = w[1] - w[0];
        parts.push((
            (
                vel.take_front(len),
                omega.take_front(len),
                force.take_front(len),
                torque.take_front(len),
            ),
            crate::speed::soa::take_front(&mut spin, len),
            sc,
        ));
    }
    let found = team
        .map(crate::speed::pool::STAGE_BEADS, parts, &|c,
                                                       (
            (vel, omega, force, torque),
            spin,
            sc,
        )| {
            let m = Moving {
                vel,
                omega,
                force,
                torque,
                spin,
            };
            let found = if own {
                let old = std::mem::take(&mut sc.old);
                let f = chunk(inp, &fixed, bounds[c], m, sc, &old);
                sc.old = old;
                f
            } else {
                chunk(inp, &fixed, bounds[c], m, sc, joined)
            };
            std::mem::swap(&mut sc.keys, &mut sc.old.keys);
            std::mem::swap(&mut sc.data, &mut sc.old.data);
            sc.old.stride = stride;
            found
        })
        .into_iter()
        .fold(Found::default(), Found::then);
    walls.per_chunk = Some(bounds.to_vec());
    found
}

/// How far (m) a wall body may move before the near-wall sets are made again.
pub fn body_allowance(skin: f64) -> f64 {
    0.5 * skin
}

/// Makes each bead's set of walls it may touch before the sets are made again: those
/// whose clearance is within r + `margin`. The sets are made at every neighbour-list
/// build and whenever a body has moved more than [`body_allowance`] since the last time;
/// between two makings a bead moves at most one skin (half a skin from the list's
/// reference positions either way) and a body at most the allowance, so `margin` =
/// skin + allowance can never skip a wall a bead touches. Skipping walls that cannot be
/// touched changes no result.
pub fn near_walls(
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

/// Per wall, the beads that may touch it, in increasing index: below wall 32 those
/// whose set of near walls has it, from 32 on (no bit in the sets) every bead; none for
/// the walls of `skip` (bit w: wall w).
pub fn beads_by_wall(near: &[u32], walls: usize, skip: u32, out: &mut Vec<Vec<u32>>) {
    out.resize_with(walls, Vec::new);
    for (w, beads) in out.iter_mut().enumerate() {
        beads.clear();
        let bit = if w < 32 { 1u32 << w } else { 0 };
        if skip & bit != 0 {
            continue;
        }
        beads.extend(
            (0u32..)
                .zip(near)
                .filter(|&(_, &m)| bit == 0 || m & bit != 0)
                .map(|(i, _)| i),
        );
    }
}

/// Runs the kernel over the block, keeps the history and adds each output to its bead
/// (in block order, which is the beads' and then the walls' order). Out of line: it
/// comes once a block, and inlined it made each contact's code too big to be inlined
/// into the walls' loops, so that every contact was a call.
#[inline(never)]
fn flush<K: Kernel>(
    kernel: &K,
    ctx: &PartContext<'_>,
    b: &mut Block,
    sc_data: &mut Vec<History>,
    first: usize,
    m: &mut Moving<'_>,
) {
    kernel.run(ctx, b);
    // the block's contacts are the next of `sc_data`, in order: their slots are made
    // here, all at once, rather than each pushed with its old history as it comes
    let base = sc_data.len();
    sc_data.resize(base + b.len.min(BLOCK), [0.0; MAX_HISTORY]);
    for (q, h) in sc_data[base..].iter_mut().enumerate() {
        b.history_into(q, h);
        let li = b.i[q] as usize - first;
        m.force
            .add(li, Vec3::new(b.force[0][q], b.force[1][q], b.force[2][q]));
        m.torque.add(
            li,
            Vec3::new(b.torque_i[0][q], b.torque_i[1][q], b.torque_i[2][q]),
        );
        m.spin[li] += b.spin_i[q];
    }
    b.len = 0;
}

/// Where a chunk's wall contacts go: their keys and history (in contact order; the
/// history's slots made and filled by the kernel's flush, a block at a time), the
/// kernel's block, and the largest overlap.
struct Out<'a> {
    keys: &'a mut Vec<WallKey>,
    data: &'a mut Vec<History>,
    block: &'a mut Block,
    worst: Worst,
}

impl Out<'_> {
    /// Adds a contact (with its last history) to the block, its slot the next of `keys`.
    #[inline(always)]
    fn push(
        &mut self,
        key: WallKey,
        g: &Geometry,
        p: &crate::physics::material::PairParams,
        hist: &History,
    ) {
        self.block.push(self.keys.len() as u32, g, p, hist);
        self.keys.push(key);
    }
}

/// The wall whose contacts are being taken, and the chunk's first bead.
struct WallEnv {
    wi: u32,
    bvel: Vec3,
    material: crate::physics::material::MaterialId,
    first: usize,
}

/// Bead i's contact `h` with the wall of `env`: its history from `cursor`, its geometry
/// into the block (the block run when full). Inlined into each wall loop.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn wall_contact<K: Kernel>(
    inp: &BeadInputs<'_, K>,
    b: &Fixed<'_>,
    env: &WallEnv,
    cursor: &mut WallCursor<'_>,
    i: usize,
    h: &WallHit,
    out: &mut Out<'_>,
    m: &mut Moving<'_>,
) {
    let first = env.first;
    let r = b.radius[i];
    let (v, w) = (m.vel.get(i - first), m.omega.get(i - first));
    let vrel = v - env.bvel + (w * r).cross(&h.normal);
    let key = WallKey {
        particle: i as u32,
        wall: env.wi,
        feature: h.feature,
    };
    const NONE: History = [0.0; MAX_HISTORY];
    let hist = cursor.find(key).unwrap_or(&NONE);
    let pair = inp.materials.pair_index(b.material[i], env.material);
    let g = Geometry::new(
        i as u32, env.wi, true, pair, h.normal, h.overlap, r, b.mass[i], r, 0.0, vrel,
    );
    out.push(key, &g, &inp.ctx.pairs[pair as usize], hist);
    out.worst.see(h.overlap, r, b.id[i]);
    if out.block.is_full() {
        flush(inp.kernel, &inp.ctx, out.block, out.data, first, m);
    }
}

/// Beads `first..first + m.vel.len()`: per wall the contacts of its near beads, in
/// blocks, added to the pair stage's sums; then per bead gravity and the kick.
#[inline(always)]
fn chunk<K: Kernel>(
    inp: &BeadInputs<'_, K>,
    b: &Fixed<'_>,
    first: usize,
    m: Moving<'_>,
    sc: &mut ChunkScratch,
    old_walls: &WallHistory,
) -> Found {
    // every view cut to one length, so that each index is checked once
    let count = m.spin.len();
    let Moving {
        mut vel,
        mut omega,
        mut force,
        mut torque,
        spin,
    } = m;
    let mut m = Moving {
        vel: vel.cut(count),
        omega: omega.cut(count),
        force: force.cut(count),
        torque: torque.cut(count),
        spin: &mut spin[..count],
    };
    let bpos = b.pos.cut(b.radius.len());
    let ChunkScratch {
        keys,
        data,
        hits,
        floor,
        block,
        saw,
        ..
    } = sc;
    let isa = crate::speed::isa::Isa::detected();
    keys.clear();
    data.clear();
    let block = block.get_or_insert_with(|| Block::new(old_walls.stride));
    block.stride = old_walls.stride.min(MAX_HISTORY);
    block.len = 0;
    let mut out = Out {
        keys,
        data,
        block,
        worst: Worst::default(),
    };
    saw.resize_with(inp.saw.len(), Hits::default);
    let end = first + count;
    // wall by wall over the beads near each: a bead's contacts are still summed in
    // increasing wall index (the same bits as bead by bead), and each wall's loop is
    // one shape, one body and one history run (bead by bead, the walk over each bead's
    // near walls was mispredicted)
    for (wi, wall) in inp.walls.iter().enumerate() {
        let (disp, bvel) = inp.bodies[wall.body];
        let mut cursor = WallCursor::for_wall(old_walls, wi as u32, first as u32);
        let env = WallEnv {
            wi: wi as u32,
            bvel,
            material: wall.material,
            first,
        };
        if let Some(l) = inp.saw.iter().position(|l| l.wall == wi) {
            // listed segments: this step's test gives the beads with a hit
            let (h, list) = (&mut saw[l], &inp.saw[l]);
            h.test(list, list.range_of(first, end), b.pos, b.radius, inp.bodies);
            for (i, hit) in h.iter(list, b.radius) {
                wall_contact(inp, b, &env, &mut cursor, i, &hit, &mut out, &mut m);
            }
            continue;
        }
        let near = inp.by_wall.get(wi).map_or(&[][..], Vec::as_slice);
        let beads = &near[near.partition_point(|&k| (k as usize) < first)
            ..near.partition_point(|&k| (k as usize) < end)];
        match &wall.shape {
            Shape::Plane(pl) => {
                for &k in beads {
                    let i = k as usize;
                    if let Some(h) = pl.hit(bpos.get(i) - disp, b.radius[i]) {
                        wall_contact(inp, b, &env, &mut cursor, i, &h, &mut out, &mut m);
                    }
                }
            }
            // the floor's own arm: its queries four segments at a time, a batch of beads
            // at a time (`saw_lanes`), the match of `Shape::hits` left out
            Shape::Sawtooth(st) => {
                for part in beads.chunks(FLOOR_BATCH) {
                    floor.clear();
                    floor_hits_widest(isa, st, part, bpos, disp, b.radius, floor);
                    for (k, hit) in floor.iter() {
                        let i = *k as usize;
                        wall_contact(inp, b, &env, &mut cursor, i, hit, &mut out, &mut m);
                    }
                }
            }
            shape => {
                for &k in beads {
                    let i = k as usize;
                    hits.clear();
                    shape.hits(bpos.get(i) - disp, b.radius[i], hits);
                    for hit in hits.iter() {
                        wall_contact(inp, b, &env, &mut cursor, i, hit, &mut out, &mut m);
                    }
                }
            }
        }
    }
    flush(inp.kernel, &inp.ctx, out.block, out.data, first, &mut m);
    let mut found = Found {
        worst: out.worst,
        ..Found::default()
    };

    found.then_close(
        crate::stages::wall_contacts::gravity_and_kick::close_widest(
            crate::speed::isa::Isa::detected(),
            crate::stages::wall_contacts::gravity_and_kick::Closing {
                gravity: inp.gravity,
                sinks: inp.sinks,
                bodies: inp.bodies,
                kick: inp.kick,
            },
            b,
            first,
            &mut m,
        ),
    );
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn beads_by_wall_lists_each_wall_s_beads_and_skips_listed_walls() {
        // bead 0 near walls 0 and 2, bead 1 none, bead 2 wall 2, bead 3 walls 0 and 1
        let near = [0b101, 0, 0b100, 0b011];
        let mut by = vec![vec![9]; 7];
        beads_by_wall(&near, 3, 0, &mut by);
        assert_eq!(by, vec![vec![0, 3], vec![3], vec![0, 2]]);
        beads_by_wall(&near, 3, 0b001, &mut by);
        assert_eq!(by, vec![vec![], vec![3], vec![0, 2]]);
        // walls from 32 on have no bit in the sets: every bead looks at them
        beads_by_wall(&near, 40, 0, &mut by);
        assert_eq!(by.len(), 40);
        assert!(by[5].is_empty());
        assert_eq!(by[35], vec![0, 1, 2, 3]);
    }
}
