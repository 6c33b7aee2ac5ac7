//! How the particles and the pair list are shared among the threads of a step: contiguous
//! ranges of particles, one per thread, with bounds on cache lines that follow the threads'
//! measured times, and each thread's own and foreign pairs.

use crate::physics::contact::History;

/// How the particles and the pair list are shared among threads, each owning a contiguous
/// range of particles (chunk c: particles `bounds[c]..bounds[c + 1]`). The list is sorted
/// by (i, j) with i < j, so the pairs whose i is in chunk c are one stretch of it: chunk
/// c's own pairs, whose history it keeps. A pair whose j lies in a later chunk is
/// computed there too (a foreign pair of that chunk), from a copy of its history taken
/// before the stage, so that each thread adds outputs to its own particles only and no
/// thread reads a slot another writes. A particle's foreign pairs are listed under
/// earlier particles than its own, so each particle still sums its pairs in list order:
/// the same bits as one thread, wherever the bounds lie. A cross pair is computed twice;
/// in exchange no output goes through memory to be gathered back per particle.
#[derive(Debug, Default)]
pub struct Split {
    /// Particles it is planned for.
    pub(crate) n: usize,
    pub(crate) bounds: Vec<usize>,
    /// Chunk c's own pairs: `seg[c]..seg[c + 1]`.
    pub(crate) seg: Vec<usize>,
    /// Chunk c's foreign pairs (i in an earlier chunk, j in c), in list order.
    pub(crate) foreign: Vec<Vec<u32>>,
    /// The history of those that touched last step, by place in `foreign`, as the stage
    /// starts (the others have none).
    pub(crate) prev: Vec<Vec<(u32, History)>>,
    /// Made for the current pair list.
    made: bool,
}

impl Split {
    /// The pair list has changed: make the split again before its next use.
    pub fn invalidate(&mut self) {
        self.made = false;
    }

    /// Where chunk c's particles start (`bounds[c]`) and the last ends.
    pub fn bounds(&self) -> &[usize] {
        &self.bounds
    }

    /// Sets the bounds for `n` particles in `chunks` chunks: even ones when those change;
    /// otherwise, with `busy` (per parallel stage, the time each chunk took in it
    /// lately), moved towards the least time (see [`balanced`]). Results do not depend
    /// on the bounds, only the balance between the threads does.
    pub fn plan(&mut self, n: usize, chunks: usize, busy: Option<&[Vec<f64>]>) {
        let count = chunks.clamp(1, n.max(1));
        if self.n != n || self.bounds.len() != count + 1 {
            self.bounds.clear();
            self.bounds
                .extend((0..=count).map(|c| on_line(c * n / count, n)));
            self.made = false;
        } else if let Some(busy) = busy {
            let b = balanced(&self.bounds, busy);
            if b != self.bounds {
                self.bounds = b;
                self.made = false;
            }
        }
        self.n = n;
    }

    /// Shares `pairs` (sorted, i < j) among the chunks, unless done already for this
    /// list and these bounds.
    pub fn update(&mut self, pairs: &[[u32; 2]]) {
        if self.made {
            return;
        }
        let count = self.bounds.len().max(2) - 1;
        self.seg.clear();
        let bounds = &self.bounds;
        self.seg.extend(
            bounds
                .iter()
                .map(|&b| pairs.partition_point(|p| (p[0] as usize) < b)),
        );
        self.foreign.resize_with(count, Vec::new);
        self.prev.resize_with(count, Vec::new);
        self.foreign.iter_mut().for_each(Vec::clear);
        let chunk_of = |i: u32| bounds.partition_point(|&b| b <= i as usize).clamp(1, count) - 1;
        for (c, w) in self.seg.windows(2).enumerate() {
            for (k, &[_, j]) in pairs.iter().enumerate().take(w[1]).skip(w[0]) {
                if j as usize >= bounds[c + 1] {
                    self.foreign[chunk_of(j)].push(k as u32);
                }
            }
        }
        self.made = true;
    }

    /// Copies the history of the foreign pairs that touched last step, before the stage
    /// writes any slot.
    pub(crate) fn snapshot(&mut self, data: &[History], touching: &[bool]) {
        for (f, p) in self.foreign.iter().zip(&mut self.prev) {
            p.clear();
            p.extend(
                (0u32..)
                    .zip(f)
                    .filter(|&(_, &k)| touching[k as usize])
                    .map(|(m, &k)| (m, data[k as usize])),
            );
        }
    }

    /// Listed pairs that cross from one chunk to another.
    #[cfg(test)]
    pub fn cross_pairs(&self) -> usize {
        self.foreign.iter().map(Vec::len).sum()
    }
}

/// Particles per cache line of a particle array: bounds between threads are kept at
/// multiples of it, so that with the arrays on lines (see [`crate::speed::alloc`]) no two
/// threads write the same line.
pub const LINE_PARTICLES: usize = 8;

/// `b` moved to the nearest multiple of [`LINE_PARTICLES`] (or `n`, the end).
fn on_line(b: usize, n: usize) -> usize {
    if b >= n {
        n
    } else {
        ((b + LINE_PARTICLES / 2) / LINE_PARTICLES * LINE_PARTICLES).min(n)
    }
}

/// New bounds from the time each chunk took in each stage (`busy[s][c]`, for the
/// present `bounds`): a thread waits for the others at the end of every stage, so a step
/// takes the sum over the stages of the slowest chunk's time, and that is what the
/// bounds are chosen to make least, taking the time per particle as even within each chunk
/// and stage. Searched bound by bound on lines ([`on_line`]), twice over; taken only if
/// it gains at least [`MIN_GAIN`], so that noise in the times does not make the bounds
/// wander. Stages with fewer chunks than `bounds` (or none timed) leave it as it is.
pub fn balanced(bounds: &[usize], busy: &[Vec<f64>]) -> Vec<usize> {
    let count = bounds.len().max(2) - 1;
    let n = bounds[count];
    let stages: Vec<&[f64]> = busy
        .iter()
        .filter(|t| t.len() >= count && t.iter().all(|x| x.is_finite() && *x >= 0.0))
        .map(|t| &t[..count])
        .collect();
    if stages.is_empty() || count < 2 || stages.iter().all(|t| t.iter().sum::<f64>() <= 0.0) {
        return bounds.to_vec();
    }
    // time of stage s from particle 0 up to particle x, the time per particle even within
    // a chunk
    let upto = |s: &[f64], x: usize| -> f64 {
        let mut t = 0.0;
        for c in 0..count {
            let (a, b) = (bounds[c], bounds[c + 1]);
            if x >= b {
                t += s[c];
            } else {
                if x > a {
                    t += s[c] * (x - a) as f64 / (b - a) as f64;
                }
                break;
            }
        }
        t
    };
    let step_time = |b: &[usize]| -> f64 {
        stages
            .iter()
            .map(|s| {
                b.windows(2)
                    .map(|w| upto(s, w[1]) - upto(s, w[0]))
                    .fold(0.0, f64::max)
            })
            .sum()
    };
    let mut best = bounds.to_vec();
    for _ in 0..2 {
        for m in 1..count {
            let (lo, hi) = (best[m - 1], best[m + 1]);
            let mut pick = (step_time(&best), best[m]);
            let mut x = on_line(lo, n);
            while x <= hi {
                let mut b = best.clone();
                b[m] = x;
                let t = step_time(&b);
                if t < pick.0 {
                    pick = (t, x);
                }
                x += LINE_PARTICLES;
            }
            best[m] = pick.1;
        }
    }
    let out = best;
    // a move costs the threads their caches' hold on the particles that change hands, and
    // the times are noisy: move only for a gain worth it
    if step_time(&out) > (1.0 - MIN_GAIN) * step_time(bounds) {
        return bounds.to_vec();
    }
    out
}

/// Least gain in step time (as a fraction) for which the bounds move.
const MIN_GAIN: f64 = 0.02;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_gives_each_chunk_its_own_and_its_foreign_pairs() {
        let pairs = [
            [0, 1],
            [0, 17],
            [1, 33],
            [16, 17],
            [17, 32],
            [17, 40],
            [32, 33],
        ];
        let mut s = Split::default();
        s.plan(48, 3, None);
        s.update(&pairs);
        // 48 particles in three: 0-15, 16-31, 32-47
        assert_eq!(s.bounds(), [0, 16, 32, 48]);
        assert_eq!(s.seg, [0, 3, 6, 7]);
        assert_eq!(s.foreign, [vec![], vec![1], vec![2, 4, 5]]);
        assert_eq!(s.cross_pairs(), 4);
        // made again only when invalidated or planned anew
        s.update(&pairs[..2]);
        assert_eq!(s.seg, [0, 3, 6, 7]);
        s.plan(48, 3, Some(&[vec![1.0, 1.0, 1.0]]));
        s.update(&pairs[..2]);
        assert_eq!(s.seg, [0, 3, 6, 7]);
        s.invalidate();
        s.update(&pairs[..2]);
        assert_eq!((s.seg.as_slice(), s.cross_pairs()), (&[0, 2, 2, 2][..], 1));
        // chunk 0 took 9 times as long as each other: the bounds move to the least
        // time, and the pairs follow them
        s.plan(48, 3, Some(&[vec![9.0, 1.0, 1.0]]));
        s.update(&pairs);
        assert_eq!(s.bounds(), [0, 8, 16, 48]);
        assert_eq!(s.seg, [0, 3, 3, 7]);
        assert_eq!(s.foreign, [vec![], vec![], vec![1, 2]]);
        // another particle count: even again
        s.plan(40, 3, Some(&[vec![9.0, 1.0, 1.0]]));
        assert_eq!(s.bounds(), [0, 16, 24, 40]);
        s.plan(48, 1, Some(&[vec![3.0]]));
        s.update(&pairs);
        assert_eq!((s.seg.as_slice(), s.cross_pairs()), (&[0, 7][..], 0));
    }

    #[test]
    fn balanced_bounds_give_the_least_step_time() {
        // even times: nothing moves
        assert_eq!(balanced(&[0, 48, 100], &[vec![1.0, 1.0]]), [0, 48, 100]);
        // chunk 0 three times slower: equal times at 32
        assert_eq!(balanced(&[0, 48, 100], &[vec![3.0, 1.0]]), [0, 32, 100]);
        // on lines: equal at 33.3, best line 32
        assert_eq!(balanced(&[0, 50, 100], &[vec![3.0, 1.0]]), [0, 32, 100]);
        // a gain under MIN_GAIN: kept
        assert_eq!(balanced(&[0, 48, 100], &[vec![1.01, 1.0]]), [0, 48, 100]);
        // two stages: per particle the same in one, all in chunk 1 in the other; the
        // least sum of the slower chunks' times is at 72
        let two = [vec![1.0, 1.0], vec![0.0, 2.0]];
        assert_eq!(balanced(&[0, 48, 96], &two), [0, 72, 96]);
        // no time seen, or untimed stages: kept; where nothing is gained, kept too
        assert_eq!(balanced(&[0, 8, 16], &[vec![0.0, 0.0]]), [0, 8, 16]);
        assert_eq!(balanced(&[0, 8, 16], &[vec![1.0]]), [0, 8, 16]);
        assert_eq!(
            balanced(&[0, 8, 16, 17], &[vec![1e9, 0.0, 0.0]]),
            [0, 8, 16, 17]
        );
        assert_eq!(
            (on_line(3, 100), on_line(4, 100), on_line(99, 100)),
            (0, 8, 96)
        );
    }
}
