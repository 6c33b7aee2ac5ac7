//! The per-bead stage that closes a step, one pass over the beads doing what used to be
//! three: find and compute each bead's wall contacts (adding them to the pair stage's
//! sums), add gravity, and give the second half kick with the state check. It also notes
//! whether any bead is past a sink, so the next step's exchange can skip its own pass
//! over the beads when none is.
//!
//! Beads are independent here (each reads only its own state), so threads take the same
//! contiguous chunks of beads as in the pair stage; each chunk keeps its wall contacts
//! for its next pass, and they are joined in chunk order only when needed
//! ([`WallContacts`]): the result is the same bits for any number of chunks.

use crate::contact::kernel::{Block, Geometry, Kernel, BLOCK};
use crate::contact::{PartContext, MAX_HISTORY};
use crate::gather::Worst;
use crate::history::{History, WallCursor, WallHistory, WallKey};
use crate::material::MaterialTable;
use crate::particles::Particles;
use crate::soa::{Vec3s, Vec3sMut, Vec3sRef};
use crate::team::Team;
use crate::wall::{Shape, Wall, WallHit};
use crate::wall_list::{Hits, SawList};
use crate::world::Sink;
use crate::Vec3;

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
    /// Per bead, the walls it may touch (bit w for wall w; walls from 32 on are always
    /// looked at). See [`near_walls`].
    pub near: &'a [u32],
    /// The beads that may touch a wall, in increasing index ([`beads_near`]), leaving
    /// out those near only listed sawtooth walls (`saw`), which are visited where the
    /// list's test finds a hit.
    pub near_beads: &'a [u32],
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
    block: Option<Box<Block>>,
    /// This step's tests of the listed sawtooth segments, one per list.
    saw: Vec<Hits>,
    /// The beads this pass visits, and scratch for making that list.
    visit: Vec<u32>,
    spare: Vec<u32>,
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

/// The chunks' contacts, in chunk order, in place of those of `into`.
fn concat(chunks: &[ChunkScratch], into: &mut WallHistory) {
    into.keys.clear();
    into.data.clear();
    for sc in chunks {
        into.keys.extend_from_slice(&sc.old.keys);
        into.data.extend_from_slice(&sc.old.data);
    }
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
    pub material: &'a [crate::material::MaterialId],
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
            crate::soa::take_front(&mut spin, len),
            sc,
        ));
    }
    let found = team
        .map(crate::team::STAGE_BEADS, parts, &|c,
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

/// The beads whose set of near walls is not empty (all of them when there are walls
/// from 32 on, which are always looked at), leaving out the walls of `skip` (bit w:
/// wall w), in increasing index.
pub fn beads_near(near: &[u32], walls: usize, skip: u32, out: &mut Vec<u32>) {
    let valid = if walls >= 32 {
        u32::MAX
    } else {
        (1u32 << walls) - 1
    } & !skip;
    out.clear();
    out.extend(
        (0u32..)
            .zip(near)
            .filter(|&(_, &m)| m & valid != 0 || walls > 32)
            .map(|(i, _)| i),
    );
}

/// Runs the kernel over the block, keeps the history and adds each output to its bead
/// (in block order, which is the beads' and then the walls' order).
#[inline(always)]
fn flush<K: Kernel>(
    kernel: &K,
    ctx: &PartContext<'_>,
    b: &mut Block,
    sc_data: &mut [History],
    first: usize,
    m: &mut Moving<'_>,
) {
    kernel.run(ctx, b);
    for q in 0..b.len.min(BLOCK) {
        b.history_into(q, &mut sc_data[b.slot[q] as usize]);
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

/// Beads `first..first + m.vel.len()`: per bead its wall contacts, in blocks, added to
/// the pair stage's sums; then per bead gravity and the kick.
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
    sc.keys.clear();
    sc.data.clear();
    let mut found = Found::default();
    let mut cursor = WallCursor::starting_at(old_walls, first as u32);
    let block = sc.block.get_or_insert_with(|| Block::new(old_walls.stride));
    block.stride = old_walls.stride.min(MAX_HISTORY);
    block.len = 0;
    let params = inp.ctx.pairs;
    let nw = inp.walls.len();
    let valid = if nw >= 32 { u32::MAX } else { (1u32 << nw) - 1 };
    // only the beads that may touch a wall: most beads of a bed touch none, and a test
    // per bead of whether it does was mispredicted about one bead in two
    let beads = inp.near_beads;
    let (lo, hi) = (
        beads.partition_point(|&k| (k as usize) < first),
        beads.partition_point(|&k| (k as usize) < first + count),
    );
    // with listed sawtooth segments, the beads near other walls and those with a hit
    sc.saw.resize_with(inp.saw.len(), Hits::default);
    // (without lists, the near beads as they are: no copy on every step)
    let mut visit = std::mem::take(&mut sc.visit);
    visit.clear();
    if !inp.saw.is_empty() {
        visit.extend_from_slice(&beads[lo..hi]);
    }
    for (h, list) in sc.saw.iter_mut().zip(inp.saw) {
        let range = list.range_of(first, first + count);
        h.test(list, range, b.pos, b.radius, inp.bodies);
        crate::wall_list::merge_beads(&mut visit, h.beads(), &mut sc.spare);
    }
    let visited = if inp.saw.is_empty() {
        &beads[lo..hi]
    } else {
        &visit[..]
    };
    for &k in visited {
        let (i, li) = (k as usize, k as usize - first);
        let (x, r) = (bpos.get(i), b.radius[i]);
        let (v, w) = (m.vel.get(li), m.omega.get(li));
        let mut near = inp.near[i] & valid;
        let far = inp.walls.len() > 32;
        let mut wi = 0usize;
        loop {
            // the near walls in increasing index (bit w: wall w), then any from 32 on
            if near != 0 {
                wi = near.trailing_zeros() as usize;
                near &= near - 1;
            } else if far && wi < inp.walls.len() {
                wi = wi.max(31) + 1;
                if wi >= inp.walls.len() {
                    break;
                }
            } else {
                break;
            }
            let wall = &inp.walls[wi];
            let (disp, bvel) = inp.bodies[wall.body];
            sc.hits.clear();
            match &wall.shape {
                Shape::Plane(pl) => sc.hits.extend(pl.hit(x - disp, r)),
                Shape::Sawtooth(st) => match inp.saw.iter().position(|l| l.wall == wi) {
                    Some(l) => sc.saw[l].take(&inp.saw[l], k, r, &mut sc.hits),
                    None => st.hits(x - disp, r, &mut sc.hits),
                },
                shape => shape.hits(x - disp, r, &mut sc.hits),
            }
            for h in &sc.hits {
                let n = h.normal;
                let vrel = v - bvel + (w * r).cross(&n);
                let key = WallKey {
                    particle: i as u32,
                    wall: wi as u32,
                    feature: h.feature,
                };
                let hist = cursor.find(key).copied().unwrap_or([0.0; MAX_HISTORY]);
                let pair = inp.materials.pair_index(b.material[i], wall.material);
                let g = Geometry::new(
                    i as u32, wi as u32, true, pair, n, h.overlap, r, b.mass[i], r, 0.0, vrel,
                );
                block.push(sc.keys.len() as u32, &g, &params[pair as usize], &hist);
                sc.keys.push(key);
                sc.data.push(hist);
                found.worst.see(h.overlap, r, b.id[i]);
                if block.is_full() {
                    flush(inp.kernel, &inp.ctx, block, &mut sc.data, first, &mut m);
                }
            }
        }
    }
    flush(inp.kernel, &inp.ctx, block, &mut sc.data, first, &mut m);
    sc.visit = visit;

    found.then_close(crate::closing::close_widest(
        crate::contact::isa::Isa::detected(),
        crate::closing::Closing {
            gravity: inp.gravity,
            sinks: inp.sinks,
            bodies: inp.bodies,
            kick: inp.kick,
        },
        b,
        first,
        &mut m,
    ));
    found
}
