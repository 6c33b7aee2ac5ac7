//! The wall-contacts stage, which closes a step: each particle's wall contacts, wall by
//! wall over the particles near each (added to the pair contacts' sums), then gravity and
//! the second half kick with the state check ([`gravity_and_kick`]), over a thread's
//! range of particles in one pass. It also notes whether any particle is past a sink, so
//! the next step's exchange can skip its own pass over the particles when none is.
//!
//! Particles are independent here (each reads only its own state), so threads take the
//! same contiguous ranges as in the pair contacts; each range keeps its wall contacts
//! for its next pass, and they are joined in key order only when needed
//! ([`WallContacts`]): the result is the same bits for any number of ranges.

pub(crate) mod gravity_and_kick;

use crate::particles::{Particles, ReadView, WriteView};
use crate::physics::contact::kernel::{Block, Kernel, BLOCK};
use crate::physics::contact::{Coefficients, Geometry, History, PartContext, MAX_HISTORY};
use crate::physics::material::{MaterialId, MaterialTable};
use crate::physics::wall::{Shape, Wall, WallHit};
use crate::speed::floor_lanes::{floor_hits_widest, Lanes};
use crate::speed::floor_lists::{Hits, SawList};
use crate::speed::isa::Isa;
use crate::speed::pool::{Pool, STAGE_WALLS};
use crate::stages::contact_history::{WallCursor, WallHistory, WallKey};
use crate::stages::state_check::Worst;
use crate::world::Sink;
use crate::Vec3;

/// Particles whose floor hits are found in one call (the hits still in L1 when taken).
const FLOOR_BATCH: usize = 64;

/// What the stage reads besides the particles.
pub(crate) struct WallInputs<'a, K> {
    pub kernel: &'a K,
    pub ctx: PartContext,
    pub materials: &'a MaterialTable,
    pub coefficients: &'a [Coefficients],
    pub walls: &'a [Wall],
    /// Displacement and velocity of each body.
    pub bodies: &'a [(Vec3, Vec3)],
    pub sinks: &'a [Sink],
    pub gravity: Vec3,
    /// Per wall, the particles that may touch it, in increasing index (none for listed
    /// floors, whose particles are those the list's test finds a hit for).
    pub by_wall: &'a [Vec<u32>],
    /// The sawtooth walls' listed segments (none: those walls are queried particle by
    /// particle).
    pub saw: &'a [SawList],
    /// Half step and squared speed limit of the second half kick; `None` leaves the
    /// kick to a later stage (when body forces still have to act).
    pub kick: Option<(f64, f64)>,
}

/// A range's new wall contacts (keys and history), its contacts of the last pass (when
/// that ran in ranges), a hit buffer and a kernel block, reused from step to step. Each
/// on its own cache lines: the ranges' threads update these vectors' lengths at every
/// contact, and two of them sharing a line made two threads slower than one.
#[derive(Debug, Default)]
#[repr(align(128))]
struct ChunkScratch {
    keys: Vec<WallKey>,
    data: Vec<History>,
    old: WallHistory,
    hits: Vec<WallHit>,
    /// The floor's hits of a batch of particles, with their particles.
    floor: Vec<(u32, WallHit)>,
    block: Option<Box<Block>>,
    /// This step's tests of the listed sawtooth segments, one per list.
    saw: Vec<Hits>,
}

/// The wall contacts from one step to the next: one history, or, after a pass in
/// ranges, each range's in its scratch (`ChunkScratch::old`), so that no thread reads
/// contacts another thread wrote; joined only when the ranges change or the whole is
/// asked for. With them, the floors' segments four at a time ([`Lanes`]), per wall.
#[derive(Debug, Default)]
pub(crate) struct WallContacts {
    joined: WallHistory,
    /// The bounds of the ranges that hold the contacts, if they do.
    per_chunk: Option<Vec<usize>>,
    scratch: Vec<ChunkScratch>,
    /// Per wall, a sawtooth floor's lanes (made at the first pass).
    lanes: Vec<Option<Lanes>>,
}

impl WallContacts {
    pub fn new(stride: usize) -> Self {
        WallContacts {
            joined: WallHistory::new(stride),
            ..Default::default()
        }
    }

    /// All the contacts in one history (in particle order), to read or edit.
    pub fn join(&mut self) -> &mut WallHistory {
        if let Some(b) = self.per_chunk.take() {
            concat(&self.scratch[..b.len() - 1], &mut self.joined);
        }
        &mut self.joined
    }

    /// A copy of all the contacts in one history.
    pub fn to_history(&self) -> WallHistory {
        let mut w = self.joined.clone();
        if let Some(b) = &self.per_chunk {
            concat(&self.scratch[..b.len() - 1], &mut w);
        }
        w
    }

    /// How many contacts there are.
    pub fn len(&self) -> usize {
        match &self.per_chunk {
            Some(b) => self.scratch[..b.len() - 1]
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

    /// The floors' lanes are made again at the next pass (the walls may have changed).
    pub fn forget_walls(&mut self) {
        self.lanes.clear();
    }
}

/// The ranges' contacts in place of those of `into`, in key order (each range's are in
/// key order, by wall first, so the ranges' are interleaved).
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
pub(crate) struct Found {
    /// Largest wall overlap.
    pub worst: Worst,
    /// Some particle is not finite or too fast after the kick.
    pub bad: bool,
    /// Some particle is past a sink.
    pub past_sink: bool,
}

impl Found {
    /// With what gravity and the kick found: (past a sink, failed the state check).
    fn then_kick(&mut self, (past, bad): (bool, bool)) {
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

/// Runs the stage over `p` in the ranges that `bounds` gives (particles `bounds[c]..
/// bounds[c + 1]`, range c on thread c of `pool`; one range: on this thread), reading
/// last step's wall contacts from `walls` and leaving the new ones there.
pub(crate) fn run<K: Kernel>(
    inp: &WallInputs<'_, K>,
    p: &mut Particles,
    pool: &Pool,
    bounds: &[usize],
    walls: &mut WallContacts,
) -> Found {
    if walls.lanes.len() != inp.walls.len() {
        walls.lanes = inp
            .walls
            .iter()
            .map(|w| match &w.shape {
                Shape::Sawtooth(st) => Some(Lanes::of(st)),
                _ => None,
            })
            .collect();
    }
    let (read, write) = p.views();
    let n = read.pos.len();
    let count = bounds.len().max(2) - 1;
    let WallContacts {
        joined,
        per_chunk,
        scratch,
        lanes,
    } = walls;
    if scratch.len() < count {
        scratch.resize_with(count, ChunkScratch::default);
    }
    let lanes = &lanes[..];
    let stride = joined.stride;
    if count == 1 || bounds[count] != n {
        if let Some(b) = per_chunk.take() {
            concat(&scratch[..b.len() - 1], joined);
        }
        let sc = &mut scratch[0];
        let found = chunk(inp, lanes, &read, 0, write, sc, joined);
        std::mem::swap(&mut joined.keys, &mut sc.keys);
        std::mem::swap(&mut joined.data, &mut sc.data);
        return found;
    }
    // each range reads its own last contacts if it had the same particles then
    let own = per_chunk.as_deref() == Some(bounds);
    if !own {
        if let Some(b) = per_chunk.take() {
            concat(&scratch[..b.len() - 1], joined);
        }
    }
    let joined = &*joined;
    let parts: Vec<_> = write
        .into_chunks(bounds)
        .into_iter()
        .zip(scratch.iter_mut())
        .collect();
    let found = pool
        .map(STAGE_WALLS, parts, &|c, (m, sc)| {
            let found = if own {
                let old = std::mem::take(&mut sc.old);
                let f = chunk(inp, lanes, &read, bounds[c], m, sc, &old);
                sc.old = old;
                f
            } else {
                chunk(inp, lanes, &read, bounds[c], m, sc, joined)
            };
            std::mem::swap(&mut sc.keys, &mut sc.old.keys);
            std::mem::swap(&mut sc.data, &mut sc.old.data);
            sc.old.stride = stride;
            found
        })
        .into_iter()
        .fold(Found::default(), Found::then);
    *per_chunk = Some(bounds.to_vec());
    found
}

/// Runs the kernel over the block, keeps the history and adds each output to its particle
/// (in block order, which is the particles' and then the walls' order). Out of line: it
/// comes once a block, and inlined it made each contact's code too big to be inlined
/// into the walls' loops, so that every contact was a call.
#[inline(never)]
fn flush<K: Kernel>(
    kernel: &K,
    ctx: &PartContext,
    b: &mut Block,
    sc_data: &mut Vec<History>,
    first: usize,
    m: &mut WriteView<'_>,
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
    fn push(&mut self, key: WallKey, g: &Geometry, k: &Coefficients, hist: &History) {
        self.block.push(self.keys.len() as u32, g, k, hist);
        self.keys.push(key);
    }
}

/// The wall whose contacts are being taken, and the chunk's first particle.
struct WallEnv {
    wi: u32,
    bvel: Vec3,
    material: MaterialId,
    first: usize,
}

/// Particle i's contact `h` with the wall of `env`: its history from `cursor`, its geometry
/// into the block (the block run when full). Inlined into each wall loop.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn wall_contact<K: Kernel>(
    inp: &WallInputs<'_, K>,
    b: &ReadView<'_>,
    env: &WallEnv,
    cursor: &mut WallCursor<'_>,
    i: usize,
    h: &WallHit,
    out: &mut Out<'_>,
    m: &mut WriteView<'_>,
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
    out.push(key, &g, &inp.coefficients[pair as usize], hist);
    out.worst.see(h.overlap, r, b.id[i]);
    if out.block.is_full() {
        flush(inp.kernel, &inp.ctx, out.block, out.data, first, m);
    }
}

/// Particles `first..first + m.vel.len()`: per wall the contacts of its near particles, in
/// blocks, added to the pair stage's sums; then per particle gravity and the kick.
#[inline(always)]
fn chunk<K: Kernel>(
    inp: &WallInputs<'_, K>,
    lanes: &[Option<Lanes>],
    b: &ReadView<'_>,
    first: usize,
    mut whole: WriteView<'_>,
    sc: &mut ChunkScratch,
    old_walls: &WallHistory,
) -> Found {
    // every view cut to one length, so that each index is checked once
    let count = whole.len();
    let mut m = whole.cut(count);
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
    let isa = Isa::detected();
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
    // wall by wall over the particles near each: a particle's contacts are still summed
    // in increasing wall index (the same bits as particle by particle), and each wall's
    // loop is one shape, one body and one history run (particle by particle, the walk
    // over each particle's near walls was mispredicted)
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
            // listed segments: this step's test gives the particles with a hit
            let (h, list) = (&mut saw[l], &inp.saw[l]);
            h.test(list, list.range_of(first, end), b.pos, b.radius, inp.bodies);
            for (i, hit) in h.iter(list, b.radius) {
                wall_contact(inp, b, &env, &mut cursor, i, &hit, &mut out, &mut m);
            }
            continue;
        }
        let near = inp.by_wall.get(wi).map_or(&[][..], Vec::as_slice);
        let particles = &near[near.partition_point(|&k| (k as usize) < first)
            ..near.partition_point(|&k| (k as usize) < end)];
        match (&wall.shape, lanes.get(wi).and_then(Option::as_ref)) {
            (Shape::Plane(pl), _) => {
                for &k in particles {
                    let i = k as usize;
                    if let Some(h) = pl.hit(bpos.get(i) - disp, b.radius[i]) {
                        wall_contact(inp, b, &env, &mut cursor, i, &h, &mut out, &mut m);
                    }
                }
            }
            // the floor's own arm: its queries four segments at a time, a batch of
            // particles at a time ([`crate::speed::floor_lanes`]), the match of
            // `Shape::hits` left out
            (Shape::Sawtooth(st), Some(lanes)) => {
                for part in particles.chunks(FLOOR_BATCH) {
                    floor.clear();
                    floor_hits_widest(isa, st, lanes, part, bpos, disp, b.radius, floor);
                    for (k, hit) in floor.iter() {
                        let i = *k as usize;
                        wall_contact(inp, b, &env, &mut cursor, i, hit, &mut out, &mut m);
                    }
                }
            }
            (shape, _) => {
                for &k in particles {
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

    found.then_kick(gravity_and_kick::gravity_and_kick_widest(
        Isa::detected(),
        gravity_and_kick::KickInputs {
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
