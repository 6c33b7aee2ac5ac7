//! The pair-contact stage: over the Verlet list, find the touching pairs, run the contact
//! kernel on each, keep its history in the pair's slot and add its output to the two
//! particles' sums.
//!
//! Threads each own a contiguous range of particles ([`Split`]) and add outputs only to
//! their own particles, each particle's over its pairs in list order, as one thread does:
//! results are the same bits for any thread count (no float atomics, no order that
//! depends on timing).

use crate::particles::{Particles, ReadView, WriteView};
use crate::physics::contact::kernel::{Block, Kernel};
use crate::physics::contact::{Coefficients, Geometry, History, PartContext, MAX_HISTORY};
use crate::physics::material::{MaterialId, MaterialTable};
use crate::speed::isa::{widest, Isa};
use crate::speed::pool::{Pool, STAGE_PAIRS};
use crate::speed::sleeping_pairs::{self, PairWake};
use crate::speed::soa::{take_front, Vec3sMut, Vec3sRef};
use crate::speed::split::Split;
use crate::stages::contact_history::PairHistory;
use crate::stages::state_check::Worst;

/// The stage's own state from step to step: the listed pairs' history, which of them
/// sleep, and one reusable kernel block per thread.
#[derive(Debug)]
pub(crate) struct PairContacts {
    pub hist: PairHistory,
    /// Which listed pairs the stage may skip, made again with the list.
    pub wake: PairWake,
    /// Let pairs sleep (off: every listed pair is tested each step).
    pub sleep: bool,
    blocks: Vec<Box<Block>>,
}

impl PairContacts {
    pub fn new(stride: usize) -> Self {
        PairContacts {
            hist: PairHistory::new(stride),
            wake: PairWake::default(),
            sleep: true,
            blocks: Vec::new(),
        }
    }

    /// Adds the first half's drift to the sleeping pairs' travel: no particle moved more
    /// than `fastest` (its largest |vx| + |vy| + |vz|) times `dt`. With sleeping off, a
    /// travel of NaN wakes every pair.
    pub fn advance(&mut self, fastest: f64, dt: f64) {
        let fastest = if self.sleep { fastest } else { f64::NAN };
        self.wake.advance(fastest, dt);
    }

    /// Pairs that touched at the last evaluation.
    pub fn touching(&self) -> usize {
        self.hist.touching.iter().filter(|t| **t).count()
    }
}

/// What the stage reads.
struct PairInputs<'a> {
    read: ReadView<'a>,
    vel: Vec3sRef<'a>,
    omega: Vec3sRef<'a>,
    materials: &'a MaterialTable,
    coefficients: &'a [Coefficients],
    ctx: PartContext,
    pairs: &'a [[u32; 2]],
}

/// Per-particle sums the stage adds its outputs to (zeroed by the first half), each
/// particle's in list order.
struct Sums<'a> {
    force: Vec3sMut<'a>,
    torque: Vec3sMut<'a>,
    spin: &'a mut [f64],
}

/// The model's side of the stage: its kernel, coefficients and the step.
pub(crate) struct Physics<'a, K> {
    pub kernel: &'a K,
    pub materials: &'a MaterialTable,
    pub coefficients: &'a [Coefficients],
    pub ctx: PartContext,
}

/// Runs the kernel over every pair of `pairs` (the Verlet list) that touches and adds
/// its outputs to the particles' force sums; afterwards `state.hist.touching[k]` says
/// whether pair k touches this step. Sleeping pairs are not tested, and those tested and
/// found apart get a new wake-up. With `chunks` > 1 the particles are split as `split`
/// says (as planned, or evenly if not planned for these particles), one range per
/// thread of `pool`.
pub(crate) fn run<K: Kernel>(
    physics: &Physics<'_, K>,
    particles: &mut Particles,
    pairs: &[[u32; 2]],
    state: &mut PairContacts,
    split: &mut Split,
    pool: &Pool,
    chunks: usize,
) -> Worst {
    let (read, write) = particles.views();
    let WriteView {
        vel,
        omega,
        force,
        torque,
        spin,
    } = write;
    let inp = PairInputs {
        read,
        vel: vel.into_ref(),
        omega: omega.into_ref(),
        materials: physics.materials,
        coefficients: physics.coefficients,
        ctx: physics.ctx,
        pairs,
    };
    let sums = Sums {
        force,
        torque,
        spin,
    };
    let PairContacts {
        hist, wake, blocks, ..
    } = state;
    pair_contacts(
        physics.kernel,
        &inp,
        hist,
        wake,
        split,
        blocks,
        pool,
        chunks,
        sums,
    )
}

/// [`run`] on the stage's inputs; `blocks` holds one reusable block per chunk.
#[allow(clippy::too_many_arguments)]
fn pair_contacts<K: Kernel>(
    kernel: &K,
    inp: &PairInputs<'_>,
    hist: &mut PairHistory,
    wake: &mut PairWake,
    split: &mut Split,
    blocks: &mut Vec<Box<Block>>,
    pool: &Pool,
    chunks: usize,
    mut sums: Sums<'_>,
) -> Worst {
    let nb = inp.read.radius.len();
    let travel = wake.travel;
    if blocks.is_empty() {
        blocks.push(Block::new(hist.stride));
    }
    if chunks <= 1 {
        return pair_chunk(
            kernel,
            inp,
            0,
            (&mut hist.data, &mut hist.touching, &mut wake.wake),
            travel,
            &mut sums,
            0,
            &mut blocks[0],
        );
    }
    if split.n != nb || split.bounds.len() != chunks.clamp(1, nb.max(1)) + 1 {
        split.plan(nb, chunks, None);
    }
    split.update(inp.pairs);
    split.snapshot(&hist.data, &hist.touching);
    let count = split.seg.len() - 1;
    if blocks.len() < count {
        blocks.resize_with(count, || Block::new(hist.stride));
    }
    let mut parts = Vec::with_capacity(count);
    let mut blocks = blocks.iter_mut();
    let (mut data, mut touching) = (&mut hist.data[..], &mut hist.touching[..]);
    let mut wakes = &mut wake.wake[..];
    let Sums {
        mut force,
        mut torque,
        mut spin,
    } = sums;
    for c in 0..count {
        let w = split.seg[c + 1] - split.seg[c];
        let (d, t) = (take_front(&mut data, w), take_front(&mut touching, w));
        let wk = take_front(&mut wakes, w);
        let b = split.bounds[c + 1] - split.bounds[c];
        let s = Sums {
            force: force.take_front(b),
            torque: torque.take_front(b),
            spin: take_front(&mut spin, b),
        };
        parts.extend(blocks.next().map(|block| ((d, t, wk, s), block)));
    }
    let split = &*split;
    pool.map(STAGE_PAIRS, parts, &|c,
                                   (
        (data, touching, wk, mut s),
        block,
    ): (_, &mut Box<Block>)| {
        let lo = split.bounds[c];
        foreign_pairs(
            kernel,
            inp,
            &split.foreign[c],
            &split.prev[c],
            &mut s,
            lo,
            block,
        );
        pair_chunk(
            kernel,
            inp,
            split.seg[c],
            (data, touching, wk),
            travel,
            &mut s,
            lo,
            block,
        )
    })
    .into_iter()
    .fold(Worst::default(), Worst::then)
}

/// Runs the kernel over a full (or last) block of pairs listed from `first` on, keeps
/// their history and adds their outputs to the sums of particles `lo..lo + sums.spin.len()`
/// (i is always one of them; j where it is).
#[inline(always)]
fn flush<K: Kernel>(
    kernel: &K,
    ctx: &PartContext,
    b: &mut Block,
    data: &mut [History],
    first: usize,
    s: &mut Sums<'_>,
    lo: usize,
) {
    kernel.run(ctx, b);
    // cut to one length, so that each index is checked once
    let n = s.spin.len();
    let (mut force, mut torque) = (s.force.cut(n), s.torque.cut(n));
    let spin = &mut s.spin[..n];
    for q in 0..b.len {
        let o = b.output(q);
        let (i, j) = (b.i[q] as usize - lo, (b.j[q] as usize).wrapping_sub(lo));
        force.add(i, o.force);
        torque.add(i, o.torque_i);
        spin[i] += o.spin_i;
        // j > i, so j is below lo + n unless it belongs to a later chunk
        if j < n {
            force.sub(j, o.force);
            torque.add(j, o.torque_j);
            spin[j] += o.spin_j;
        }
        b.history_into(q, &mut data[b.slot[q] as usize - first]);
    }
    b.len = 0;
}

/// A chunk's foreign pairs (`ks`; `prev`: the history of those that touched last step, by
/// place in `ks`): those that touch get the kernel, and the j side of the output is added
/// to the chunk's particles (from `lo`); the history is kept by the chunk that owns the
/// pair.
fn foreign_pairs<K: Kernel>(
    kernel: &K,
    inp: &PairInputs<'_>,
    ks: &[u32],
    prev: &[(u32, History)],
    s: &mut Sums<'_>,
    lo: usize,
    block: &mut Block,
) {
    let params = inp.coefficients;
    let particles = PairArrays::of(inp);
    block.len = 0;
    let run = |b: &mut Block, s: &mut Sums<'_>| {
        kernel.run(&inp.ctx, b);
        for q in 0..b.len {
            let o = b.output(q);
            let j = b.j[q] as usize - lo;
            s.force.sub(j, o.force);
            s.torque.add(j, o.torque_j);
            s.spin[j] += o.spin_j;
        }
        b.len = 0;
    };
    let none = [0.0; MAX_HISTORY];
    let mut p = 0usize;
    for (m, &k) in (0u32..).zip(ks) {
        let [i, j] = inp.pairs[k as usize];
        if let Some(g) = touching_pair(&particles, inp.materials, i, j) {
            while p < prev.len() && prev[p].0 < m {
                p += 1;
            }
            let hist = match prev.get(p) {
                Some((q, h)) if *q == m => h,
                _ => &none,
            };
            block.push(m, &g, &params[g.pair as usize], hist);
            if block.is_full() {
                run(block, s);
            }
        }
    }
    run(block, s);
}

/// The per-particle arrays the pair loops read, each cut to the particle count, so that
/// each index is checked once.
#[derive(Clone, Copy)]
struct PairArrays<'a> {
    pos: Vec3sRef<'a>,
    vel: Vec3sRef<'a>,
    omega: Vec3sRef<'a>,
    radius: &'a [f64],
    mass: &'a [f64],
    material: &'a [MaterialId],
}

impl<'a> PairArrays<'a> {
    #[inline(always)]
    fn of(inp: &PairInputs<'a>) -> Self {
        let (r, nb) = (&inp.read, inp.read.radius.len());
        PairArrays {
            pos: r.pos.cut(nb),
            vel: inp.vel.cut(nb),
            omega: inp.omega.cut(nb),
            radius: &r.radius[..nb],
            mass: &r.mass[..nb],
            material: &r.material[..nb],
        }
    }
}

/// The contact geometry of pair (i, j) if it touches.
#[inline(always)]
fn touching_pair(
    b: &PairArrays<'_>,
    materials: &MaterialTable,
    i: u32,
    j: u32,
) -> Option<Geometry> {
    let (iu, ju) = (i as usize, j as usize);
    let d = b.pos.get(ju) - b.pos.get(iu);
    let (ri, rj) = (b.radius[iu], b.radius[ju]);
    let rs = ri + rj;
    let dist2 = d.norm_squared();
    if !(dist2 < rs * rs && dist2 > 0.0) {
        return None;
    }
    let dist = dist2.sqrt();
    let n = d * (1.0 / dist);
    let vrel =
        b.vel.get(iu) - b.vel.get(ju) + (b.omega.get(iu) * ri + b.omega.get(ju) * rj).cross(&n);
    let overlap = rs - dist;
    let (mi, mj) = (b.mass[iu], b.mass[ju]);
    let pair = materials.pair_index(b.material[iu], b.material[ju]);
    Some(Geometry::new(
        i,
        j,
        false,
        pair,
        n,
        overlap,
        ri * rj / rs,
        mi * mj / (mi + mj),
        ri,
        rj,
        vrel,
    ))
}

/// Listed pairs per pre-scan ([`awake_flags`]).
const SCAN: usize = 256;

widest! {
    /// [`awake_flags`] on `isa`.
    fn awake_flags_widest(
        touching: &[bool],
        wake: &[f64],
        travel: f64,
        out: &mut [u64; SCAN / 64],
    ) -> () = awake_flags
}

/// Which of the listed pairs (at most [`SCAN`]) the pair loop must visit, as bits (pair
/// q: bit q % 64 of word q / 64): those awake at `travel` ([`sleeping_pairs`]), and those
/// that touched last step (`touching`), whose history the loop clears if they no longer
/// touch. The loop reads two contiguous arrays and vectorises without gathers; the
/// pre-scan it replaced gathered eight coordinates a listed pair, and in a paper run
/// most listed pairs are asleep.
#[inline(always)]
fn awake_flags(touching: &[bool], wake: &[f64], travel: f64, out: &mut [u64; SCAN / 64]) {
    *out = [0; SCAN / 64];
    for ((word, touching), wake) in out.iter_mut().zip(touching.chunks(64)).zip(wake.chunks(64)) {
        let mut bits = 0u64;
        for (q, (&was, &w)) in touching.iter().zip(wake).enumerate() {
            bits |= u64::from(was | sleeping_pairs::awake(travel, w)) << q;
        }
        *word = bits;
    }
}

/// The wake-up travel of pair (i, j), tested at `travel` and found apart.
#[inline(always)]
fn wake_of(b: &PairArrays<'_>, i: u32, j: u32, travel: f64) -> f64 {
    let (iu, ju) = (i as usize, j as usize);
    let d = b.pos.get(ju) - b.pos.get(iu);
    sleeping_pairs::wake_at(travel, d.norm(), b.radius[iu] + b.radius[ju])
}

/// Pairs `first..first + data.len()` of the list, whose i are particles of the chunk that
/// starts at particle `lo` (with `sums`).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn pair_chunk<K: Kernel>(
    kernel: &K,
    inp: &PairInputs<'_>,
    first: usize,
    (data, touching, wake): (&mut [History], &mut [bool], &mut [f64]),
    travel: f64,
    sums: &mut Sums<'_>,
    lo: usize,
    block: &mut Block,
) -> Worst {
    let particles = PairArrays::of(inp);
    let id = &inp.read.id[..particles.radius.len()];
    let params = inp.coefficients;
    let mut worst = Worst::default();
    let pairs = &inp.pairs[first..first + data.len()];
    let (touching, wake) = (&mut touching[..pairs.len()], &mut wake[..pairs.len()]);
    block.len = 0;
    let isa = Isa::detected();
    let mut visit = [0u64; SCAN / 64];
    for base in (0..pairs.len()).step_by(SCAN) {
        let end = (base + SCAN).min(pairs.len());
        awake_flags_widest(
            isa,
            &touching[base..end],
            &wake[base..end],
            travel,
            &mut visit,
        );
        // only the pairs awake or touched: most listed pairs are asleep (in the drive
        // some 230 contacts of ~3000 listed)
        for (w, &word) in visit.iter().enumerate() {
            let mut word = word;
            while word != 0 {
                let k = base + 64 * w + word.trailing_zeros() as usize;
                word &= word - 1;
                let [i, j] = pairs[k];
                if let Some(g) = touching_pair(&particles, inp.materials, i, j) {
                    block.push((first + k) as u32, &g, &params[g.pair as usize], &data[k]);
                    touching[k] = true;
                    worst.see(g.overlap, g.r_i.min(g.r_j), id[i as usize]);
                    if block.is_full() {
                        flush(kernel, &inp.ctx, block, data, first, sums, lo);
                    }
                } else {
                    if touching[k] {
                        data[k] = [0.0; MAX_HISTORY];
                        touching[k] = false;
                    }
                    wake[k] = wake_of(&particles, i, j, travel);
                }
            }
        }
    }
    flush(kernel, &inp.ctx, block, data, first, sums, lo);
    worst
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn awake_flags_pick_the_awake_and_the_touched_at_every_width() {
        // wake-ups around the travel, some exactly at it (awake), some NaN (awake); a
        // tile not full
        let mut next = crate::testing::uniform(11);
        let n = SCAN - 56;
        let travel = 0.5;
        let mut wake: Vec<f64> = (0..n).map(|_| next()).collect();
        wake[3] = travel;
        wake[4] = f64::NAN;
        let touching: Vec<bool> = (0..n).map(|_| next() < 0.2).collect();
        let expect: Vec<bool> = touching
            .iter()
            .zip(&wake)
            .map(|(&was, &w)| was || sleeping_pairs::awake(travel, w))
            .collect();
        assert!(expect[3] && expect[4]);
        let asleep = expect.iter().filter(|&&e| !e).count();
        assert!(asleep > 50 && asleep < n - 50, "{asleep}");
        for isa in Isa::available() {
            let mut bits = [u64::MAX; SCAN / 64];
            awake_flags_widest(isa, &touching, &wake, travel, &mut bits);
            let got: Vec<bool> = (0..n).map(|q| bits[q / 64] >> (q % 64) & 1 == 1).collect();
            assert_eq!(got, expect, "{isa:?}");
            // nothing beyond the pairs given
            assert!((n..SCAN).all(|q| bits[q / 64] >> (q % 64) & 1 == 0));
        }
    }
}
