//! The pair-contact stage: over the Verlet list, find the touching pairs, run the
//! contact kernel on each and keep its output in the pair's slot; and the per-particle
//! index ([`Adjacency`]) through which the bead pass later sums those outputs.
//!
//! Threads split the pair list into chunks, each writing only its own slots, and a
//! particle's sum runs over its pairs in list order whatever the chunks were: results are
//! the same bits for any thread count (no float atomics, no order that depends on timing).

use crate::contact::kernel::{Block, Geometry, Kernel, Output};
use crate::contact::PartContext;
use crate::history::{History, PairHistory};
use crate::material::{MaterialId, MaterialTable};
use crate::particles::Particles;
use crate::soa::{Vec3sMut, Vec3sRef};
use rayon::prelude::*;

/// Default pairs per parallel chunk. Results do not depend on it.
pub const DEFAULT_BATCH: usize = 2048;

/// Largest overlap / radius seen, and which particle (by id); the first one in stage
/// order wins ties, so it does not depend on threads.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Worst {
    pub fraction: f64,
    pub id: u64,
}

impl Worst {
    /// Notes an overlap of a particle of radius `r`; divides only when it is a new
    /// worst, so the common case costs a multiply.
    #[inline(always)]
    pub fn see(&mut self, overlap: f64, r: f64, id: u64) {
        if overlap > self.fraction * r {
            let fraction = overlap / r;
            if fraction > self.fraction {
                *self = Worst { fraction, id };
            }
        }
    }

    /// Combines with a later stage or chunk.
    pub fn then(self, later: Worst) -> Worst {
        if later.fraction > self.fraction {
            later
        } else {
            self
        }
    }
}

/// For each particle, its entries in the pair list, in list order: `(k << 1) | second`,
/// where `second` is 1 if the particle is the pair's j.
#[derive(Debug, Clone, Default)]
pub struct Adjacency {
    pub start: Vec<u32>,
    pub entries: Vec<u32>,
    count: Vec<u32>,
}

impl Adjacency {
    /// Rebuilds the index for `n` particles from a pair list.
    pub fn build(&mut self, n: usize, pairs: &[[u32; 2]]) {
        self.count.clear();
        self.count.resize(n + 1, 0);
        for &[i, j] in pairs {
            self.count[i as usize + 1] += 1;
            self.count[j as usize + 1] += 1;
        }
        for k in 0..n {
            self.count[k + 1] += self.count[k];
        }
        self.start.clear();
        self.start.extend_from_slice(&self.count);
        self.entries.clear();
        self.entries.resize(2 * pairs.len(), 0);
        // filling in increasing k keeps each particle's entries in list order
        for (k, &[i, j]) in pairs.iter().enumerate() {
            let e = (k as u32) << 1;
            let (i, j) = (i as usize, j as usize);
            self.entries[self.count[i] as usize] = e;
            self.count[i] += 1;
            self.entries[self.count[j] as usize] = e | 1;
            self.count[j] += 1;
        }
    }

    /// The entries of particle i.
    #[inline(always)]
    pub fn of(&self, i: usize) -> &[u32] {
        &self.entries[self.start[i] as usize..self.start[i + 1] as usize]
    }
}

/// What the pair stage reads.
pub struct PairInputs<'a> {
    pub id: &'a [u64],
    pub pos: Vec3sRef<'a>,
    pub vel: Vec3sRef<'a>,
    pub omega: Vec3sRef<'a>,
    pub radius: &'a [f64],
    pub mass: &'a [f64],
    pub material: &'a [MaterialId],
    pub materials: &'a MaterialTable,
    pub ctx: PartContext<'a>,
    pub pairs: &'a [[u32; 2]],
}

/// Per-particle sums the serial pair stage adds its outputs to directly (zeroed by the
/// caller), in list order: the same sums, bit for bit, as the bead pass forms from
/// [`Adjacency`] when the stage runs in chunks.
pub struct Sums<'a> {
    pub force: Vec3sMut<'a>,
    pub torque: Vec3sMut<'a>,
    pub spin: &'a mut [f64],
}

impl<'a> PairInputs<'a> {
    /// Splits the particles into what the stage reads and the sums it may add to.
    pub fn split(
        p: &'a mut Particles,
        materials: &'a MaterialTable,
        ctx: PartContext<'a>,
        pairs: &'a [[u32; 2]],
    ) -> (Self, Sums<'a>) {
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
            material,
            ..
        } = p;
        (
            PairInputs {
                id,
                pos: pos.view(),
                vel: vel.view(),
                omega: omega.view(),
                radius,
                mass,
                material,
                materials,
                ctx,
                pairs,
            },
            Sums {
                force: force.view_mut(),
                torque: torque.view_mut(),
                spin: spin_resist,
            },
        )
    }
}

/// Runs the kernel over every listed pair; afterwards `hist.touching[k]` says whether
/// pair k touches this step. With `sums` (one thread) the outputs are added to them;
/// without, the list runs in chunks of `batch` pairs and `out[k]` holds pair k's output
/// for the bead pass to sum. `blocks` holds one reusable block per chunk.
#[allow(clippy::too_many_arguments)]
pub fn pair_contacts<K: Kernel>(
    kernel: &K,
    inp: &PairInputs<'_>,
    hist: &mut PairHistory,
    out: &mut Vec<Output>,
    blocks: &mut Vec<Box<Block>>,
    batch: usize,
    sums: Option<Sums<'_>>,
) -> Worst {
    let n = inp.pairs.len();
    if blocks.is_empty() {
        blocks.push(Block::new(hist.stride));
    }
    if let Some(mut sums) = sums {
        return pair_chunk(
            kernel,
            inp,
            0,
            &mut hist.data,
            &mut hist.touching,
            Target::Sums(&mut sums),
            &mut blocks[0],
        );
    }
    if out.len() != n {
        out.resize(n, Output::default());
    }
    let batch = batch.max(1);
    let chunks = n.div_ceil(batch).max(1);
    if blocks.len() < chunks {
        blocks.resize_with(chunks, || Block::new(hist.stride));
    }
    hist.data
        .par_chunks_mut(batch)
        .zip(hist.touching.par_chunks_mut(batch))
        .zip(out.par_chunks_mut(batch))
        .zip(blocks.par_iter_mut())
        .enumerate()
        .map(|(c, (((data, touching), out), block))| {
            pair_chunk(
                kernel,
                inp,
                c * batch,
                data,
                touching,
                Target::Slots(out),
                block,
            )
        })
        .collect::<Vec<_>>()
        .into_iter()
        .fold(Worst::default(), Worst::then)
}

/// Where a chunk's outputs go.
enum Target<'s, 'a> {
    /// Added to the particles' sums (one chunk only).
    Sums(&'s mut Sums<'a>),
    /// Kept per pair, indexed like the chunk's slice of the list.
    Slots(&'s mut [Output]),
}

/// Runs the kernel over a full (or last) block and stores its results.
#[inline(always)]
fn flush<K: Kernel>(
    kernel: &K,
    ctx: &PartContext<'_>,
    b: &mut Block,
    data: &mut [History],
    out: &mut Target<'_, '_>,
) {
    kernel.run(ctx, b);
    match out {
        Target::Sums(s) => {
            // cut to one length, so that each index is checked once
            let n = s.spin.len();
            let (mut force, mut torque) = (s.force.cut(n), s.torque.cut(n));
            let spin = &mut s.spin[..n];
            for q in 0..b.len {
                let o = b.output(q);
                let (i, j) = (b.i[q] as usize, b.j[q] as usize);
                force.add(i, o.force);
                force.sub(j, o.force);
                torque.add(i, o.torque_i);
                torque.add(j, o.torque_j);
                spin[i] += o.spin_i;
                spin[j] += o.spin_j;
                b.history_into(q, &mut data[b.slot[q] as usize]);
            }
        }
        Target::Slots(slots) => {
            for q in 0..b.len {
                let k = b.slot[q] as usize;
                slots[k] = b.output(q);
                b.history_into(q, &mut data[k]);
            }
        }
    }
    b.len = 0;
}

/// Listed pairs per pre-scan ([`touch_flags`]).
const SCAN: usize = 256;

crate::integrate::widest! {
    /// [`touch_flags`] on `isa`.
    fn touch_flags_widest(
        pairs: &[[u32; 2]],
        touching: &[bool],
        pos: Vec3sRef<'_>,
        radius: &[f64],
        out: &mut [u64; SCAN / 64],
    ) -> () = touch_flags
}

/// Which of `pairs` (at most [`SCAN`]) the pair loop must visit, as bits (pair q: bit
/// q % 64 of word q / 64): those that touch, by the pair loop's own test (the same
/// operations, so the same answer), and those that touched last step (`touching`), whose
/// history it clears. One loop over the pairs, which the compiler vectorises with
/// gathers; in a paper run most listed pairs need no visit, and the scalar loop spent
/// its loads and tests on each of them.
#[inline(always)]
fn touch_flags(
    pairs: &[[u32; 2]],
    touching: &[bool],
    pos: Vec3sRef<'_>,
    radius: &[f64],
    out: &mut [u64; SCAN / 64],
) {
    *out = [0; SCAN / 64];
    let n = radius
        .len()
        .min(pos.x.len())
        .min(pos.y.len())
        .min(pos.z.len());
    let Some(last) = n.checked_sub(1) else {
        return;
    };
    let (px, py, pz, radius) = (&pos.x[..n], &pos.y[..n], &pos.z[..n], &radius[..n]);
    for ((word, pairs), touching) in out
        .iter_mut()
        .zip(pairs.chunks(64))
        .zip(touching.chunks(64))
    {
        let mut bits = 0u64;
        for (q, (&[i, j], &was)) in pairs.iter().zip(touching).enumerate() {
            // listed indices are in range; the clamp only lets the compiler drop its checks
            let (i, j) = ((i as usize).min(last), (j as usize).min(last));
            let (dx, dy, dz) = (px[j] - px[i], py[j] - py[i], pz[j] - pz[i]);
            let rs = radius[i] + radius[j];
            // Vec3::norm_squared's sum, in its order
            let dist2 = (dx * dx + dy * dy) + dz * dz;
            let visit = (dist2 < rs * rs && dist2 > 0.0) | was;
            bits |= u64::from(visit) << q;
        }
        *word = bits;
    }
}

/// Pairs `first..first + data.len()` of the list.
#[inline(always)]
fn pair_chunk<K: Kernel>(
    kernel: &K,
    inp: &PairInputs<'_>,
    first: usize,
    data: &mut [History],
    touching: &mut [bool],
    mut out: Target<'_, '_>,
    block: &mut Block,
) -> Worst {
    // every per-bead array cut to one length, so that each index is checked once
    let nb = inp.radius.len();
    let (pos, vel, omega) = (inp.pos.cut(nb), inp.vel.cut(nb), inp.omega.cut(nb));
    let (radius, mass) = (&inp.radius[..nb], &inp.mass[..nb]);
    let (material, id) = (&inp.material[..nb], &inp.id[..nb]);
    let params = inp.ctx.pairs;
    let mut worst = Worst::default();
    let pairs = &inp.pairs[first..first + data.len()];
    block.len = 0;
    let isa = crate::contact::isa::Isa::detected();
    let mut visit = [0u64; SCAN / 64];
    for base in (0..pairs.len()).step_by(SCAN) {
        let end = (base + SCAN).min(pairs.len());
        touch_flags_widest(
            isa,
            &pairs[base..end],
            &touching[base..end],
            pos,
            radius,
            &mut visit,
        );
        // only the pairs that touch or touched: most listed pairs do not (in the drive
        // some 230 contacts of ~4000 listed)
        for (w, &word) in visit.iter().enumerate() {
            let mut word = word;
            while word != 0 {
                let k = base + 64 * w + word.trailing_zeros() as usize;
                word &= word - 1;
                let [i, j] = pairs[k];
                let (iu, ju) = (i as usize, j as usize);
                let d = pos.get(ju) - pos.get(iu);
                let (ri, rj) = (radius[iu], radius[ju]);
                let rs = ri + rj;
                let dist2 = d.norm_squared();
                if dist2 < rs * rs && dist2 > 0.0 {
                    let dist = dist2.sqrt();
                    let n = d * (1.0 / dist);
                    let vrel = vel.get(iu) - vel.get(ju)
                        + (omega.get(iu) * ri + omega.get(ju) * rj).cross(&n);
                    let overlap = rs - dist;
                    let (mi, mj) = (mass[iu], mass[ju]);
                    let pair = inp.materials.pair_index(material[iu], material[ju]);
                    let g = Geometry::new(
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
                    );
                    block.push(k as u32, &g, &params[pair as usize], &data[k]);
                    touching[k] = true;
                    worst.see(overlap, ri.min(rj), id[iu]);
                    if block.is_full() {
                        flush(kernel, &inp.ctx, block, data, &mut out);
                    }
                } else {
                    // touched last step (else it would not be visited)
                    data[k] = [0.0; crate::contact::MAX_HISTORY];
                    touching[k] = false;
                }
            }
        }
    }
    flush(kernel, &inp.ctx, block, data, &mut out);
    worst
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn adjacency_lists_each_particles_pairs_in_list_order() {
        let pairs = [[0, 1], [0, 3], [1, 2], [1, 3], [2, 3]];
        let mut a = Adjacency::default();
        a.build(4, &pairs);
        // entry = pair index * 2, plus 1 where the particle is the pair's j
        assert_eq!(a.of(0), &[0, 2]);
        assert_eq!(a.of(1), &[1, 4, 6]);
        assert_eq!(a.of(3), &[3, 7, 9]);
        let mut none = Adjacency::default();
        none.build(3, &[]);
        assert!(none.of(2).is_empty());
    }

    #[test]
    fn touch_flags_pick_the_touching_and_the_touched_at_every_width() {
        // beads on a jittered line, some overlapping their neighbours; one pair of
        // coincident beads (distance 0: not a contact); a tile not full
        let mut seed = 11u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let n = 300;
        let mut pos = crate::soa::Vec3s::new();
        let radius: Vec<f64> = (0..n).map(|_| 0.5 + 0.1 * next()).collect();
        for i in 0..n {
            pos.push(crate::Vec3::new(
                i as f64 + 0.3 * next(),
                0.2 * next(),
                0.2 * next(),
            ));
        }
        pos.set(7, pos.get(6));
        let pairs: Vec<[u32; 2]> = (0..n as u32)
            .flat_map(|i| (i + 1..(i + 3).min(n as u32)).map(move |j| [i, j]))
            .take(SCAN - 56)
            .collect();
        let touching: Vec<bool> = (0..pairs.len()).map(|_| next() < 0.2).collect();
        let expect: Vec<bool> = pairs
            .iter()
            .zip(&touching)
            .map(|(&[i, j], &was)| {
                let (i, j) = (i as usize, j as usize);
                let d = pos.get(j) - pos.get(i);
                let rs = radius[i] + radius[j];
                (d.norm_squared() < rs * rs && d.norm_squared() > 0.0) || was
            })
            .collect();
        let touch = expect
            .iter()
            .zip(&touching)
            .filter(|(&e, &w)| e && !w)
            .count();
        assert!(touch > 20 && expect.iter().any(|&e| !e), "{touch}");
        for isa in crate::contact::isa::Isa::available() {
            let mut bits = [u64::MAX; SCAN / 64];
            touch_flags_widest(isa, &pairs, &touching, pos.view(), &radius, &mut bits);
            let got: Vec<bool> = (0..pairs.len())
                .map(|q| bits[q / 64] >> (q % 64) & 1 == 1)
                .collect();
            assert_eq!(got, expect, "{isa:?}");
            // nothing beyond the pairs given
            assert!((pairs.len()..SCAN).all(|q| bits[q / 64] >> (q % 64) & 1 == 0));
        }
    }

    #[test]
    fn worst_keeps_the_first_of_equal_overlaps() {
        let mut w = Worst::default();
        w.see(0.1, 1.0, 5);
        w.see(0.2, 2.0, 6);
        assert_eq!(w.id, 5);
        assert_eq!(
            w.then(Worst {
                fraction: 0.1,
                id: 9
            })
            .id,
            5
        );
        assert_eq!(
            w.then(Worst {
                fraction: 0.2,
                id: 9
            })
            .id,
            9
        );
    }
}
