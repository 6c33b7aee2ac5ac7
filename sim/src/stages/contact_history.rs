//! Per-contact history storage and its carry-over. Pair history lives beside the Verlet
//! list (one slot per listed pair); wall history is keyed by (wall, particle, feature).
//! Both are kept sorted, so carrying history across a list rebuild or a particle removal
//! is a linear merge: no hashing, no allocation once warm. Each slot is a fixed-size
//! array, so moving history to and from a contact is one copy of 64 bytes.

use crate::physics::contact::{History, MAX_HISTORY};

/// History of the pairs of the Verlet list, one slot per pair.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct PairHistory {
    /// Entries of each slot the model uses.
    pub stride: usize,
    pub data: Vec<History>,
    pub touching: Vec<bool>,
}

impl PairHistory {
    pub fn new(stride: usize) -> Self {
        PairHistory {
            stride,
            ..Default::default()
        }
    }

    /// Moves history from `old_pairs` to `new_pairs` (both sorted), keeping it for the
    /// pairs in both and starting the new ones empty.
    pub fn carry(&mut self, old_pairs: &[[u32; 2]], new_pairs: &[[u32; 2]], spare: &mut Self) {
        spare.stride = self.stride;
        spare.data.clear();
        spare.data.resize(new_pairs.len(), [0.0; MAX_HISTORY]);
        spare.touching.clear();
        spare.touching.resize(new_pairs.len(), false);
        let mut k = 0usize;
        for (m, p) in new_pairs.iter().enumerate() {
            while k < old_pairs.len() && old_pairs[k] < *p {
                k += 1;
            }
            if k < old_pairs.len() && old_pairs[k] == *p && self.touching[k] {
                spare.data[m] = self.data[k];
                spare.touching[m] = true;
            }
        }
        std::mem::swap(self, spare);
    }
}

/// Renumbers pairs after particles were removed (`map[old] = new`, `u32::MAX` for
/// removed), dropping pairs with a removed particle and their history. The map is
/// monotone, so the list stays sorted.
pub fn remap_pairs(pairs: &mut Vec<[u32; 2]>, hist: &mut PairHistory, map: &[u32]) {
    let mut w = 0usize;
    for k in 0..pairs.len() {
        let [i, j] = pairs[k];
        let (a, b) = (map[i as usize], map[j as usize]);
        if a != u32::MAX && b != u32::MAX {
            pairs[w] = [a, b];
            if w != k {
                hist.data[w] = hist.data[k];
                hist.touching[w] = hist.touching[k];
            }
            w += 1;
        }
    }
    pairs.truncate(w);
    hist.data.truncate(w);
    hist.touching.truncate(w);
}

/// Renumbers pairs after the particles were put in a new order (`map[old] = new`, any
/// permutation), keeping only the touching pairs (the only ones whose history is
/// carried). A pair whose particles swap order is stored the other way round, its
/// history rewritten by `mirror`; the list ends sorted again.
pub fn renumber_pairs(
    pairs: &mut Vec<[u32; 2]>,
    hist: &mut PairHistory,
    map: &[u32],
    mirror: impl Fn(&mut History),
) {
    let mut kept: Vec<([u32; 2], History)> = pairs
        .iter()
        .zip(&hist.data)
        .zip(&hist.touching)
        .filter(|(_, &t)| t)
        .map(|((&[i, j], h), _)| {
            let (a, b) = (map[i as usize], map[j as usize]);
            let mut h = *h;
            if a > b {
                mirror(&mut h);
                ([b, a], h)
            } else {
                ([a, b], h)
            }
        })
        .collect();
    kept.sort_unstable_by_key(|(p, _)| *p);
    pairs.clear();
    pairs.extend(kept.iter().map(|(p, _)| *p));
    hist.data.clear();
    hist.data.extend(kept.iter().map(|(_, h)| *h));
    hist.touching.clear();
    hist.touching.resize(pairs.len(), true);
}

/// Identity of a wall contact. Ordered by wall, then particle, then feature: the wall
/// contacts stage goes wall by wall, so each wall's contacts are one run of the history.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct WallKey {
    pub particle: u32,
    pub wall: u32,
    pub feature: u32,
}

impl Ord for WallKey {
    #[inline(always)]
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        (self.wall, self.particle, self.feature).cmp(&(o.wall, o.particle, o.feature))
    }
}

impl PartialOrd for WallKey {
    #[inline(always)]
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}

/// History of the wall contacts of the last step, sorted by key ([`WallKey`]'s order).
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct WallHistory {
    pub stride: usize,
    pub keys: Vec<WallKey>,
    pub data: Vec<History>,
}

impl WallHistory {
    pub fn new(stride: usize) -> Self {
        WallHistory {
            stride,
            ..Default::default()
        }
    }

    /// Puts the contacts in key order (a history saved before the keys were ordered by
    /// wall first, or joined from chunks).
    pub fn sort(&mut self) {
        if self.keys.is_sorted() {
            return;
        }
        let mut kept: Vec<(WallKey, History)> = self
            .keys
            .iter()
            .copied()
            .zip(self.data.iter().copied())
            .collect();
        kept.sort_unstable_by_key(|(k, _)| *k);
        self.keys.clear();
        self.keys.extend(kept.iter().map(|(k, _)| *k));
        self.data.clear();
        self.data.extend(kept.iter().map(|(_, h)| *h));
    }

    /// Renumbers particles after a removal and drops the removed ones' contacts.
    pub fn remap(&mut self, map: &[u32]) {
        let mut w = 0usize;
        for k in 0..self.keys.len() {
            let m = map[self.keys[k].particle as usize];
            if m != u32::MAX {
                self.keys[w] = WallKey {
                    particle: m,
                    ..self.keys[k]
                };
                self.data[w] = self.data[k];
                w += 1;
            }
        }
        self.keys.truncate(w);
        self.data.truncate(w);
    }
}

impl WallHistory {
    /// Renumbers particles after they were put in a new order (`map[old] = new`, any
    /// permutation) and sorts the contacts again.
    pub fn renumber(&mut self, map: &[u32]) {
        for k in &mut self.keys {
            k.particle = map[k.particle as usize];
        }
        self.sort();
    }
}

/// Walks a sorted [`WallHistory`] alongside keys generated in increasing order.
pub struct WallCursor<'a> {
    hist: &'a WallHistory,
    k: usize,
}

impl<'a> WallCursor<'a> {
    /// A cursor for the keys of wall `wall` and particles `first` and above.
    pub fn for_wall(hist: &'a WallHistory, wall: u32, first: u32) -> Self {
        let k = hist
            .keys
            .partition_point(|key| (key.wall, key.particle) < (wall, first));
        WallCursor { hist, k }
    }

    /// The stored history of `key`, if it was in contact last step.
    pub fn find(&mut self, key: WallKey) -> Option<&'a History> {
        let keys = &self.hist.keys;
        while self.k < keys.len() && keys[self.k] < key {
            self.k += 1;
        }
        if self.k < keys.len() && keys[self.k] == key {
            Some(&self.hist.data[self.k])
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn carry_keeps_touching_pairs_only() {
        let mut h = PairHistory::new(2);
        let old = [[0, 1], [0, 2], [1, 2]];
        let slot = |a: f64| {
            let mut x = [0.0; MAX_HISTORY];
            x[0] = a;
            x
        };
        h.data = vec![slot(1.0), slot(2.0), slot(3.0)];
        h.touching = vec![true, false, true];
        let new = [[0, 1], [0, 3], [1, 2]];
        let mut spare = PairHistory::default();
        h.carry(&old, &new, &mut spare);
        assert_eq!(h.data, vec![slot(1.0), slot(0.0), slot(3.0)]);
        assert_eq!(h.touching, vec![true, false, true]);
    }

    #[test]
    fn remap_drops_removed_particles() {
        let mut pairs = vec![[0, 1], [0, 2], [1, 2]];
        let mut h = PairHistory::new(1);
        let slot = |a: f64| {
            let mut x = [0.0; MAX_HISTORY];
            x[0] = a;
            x
        };
        h.data = vec![slot(1.0), slot(2.0), slot(3.0)];
        h.touching = vec![true, true, true];
        remap_pairs(&mut pairs, &mut h, &[0, u32::MAX, 1]);
        assert_eq!(pairs, vec![[0, 1]]);
        assert_eq!(h.data, vec![slot(2.0)]);
    }

    #[test]
    fn wall_keys_order_by_wall_first_and_sort_keeps_each_history() {
        let key = |particle, wall, feature| WallKey {
            particle,
            wall,
            feature,
        };
        let slot = |a: f64| {
            let mut x = [0.0; MAX_HISTORY];
            x[0] = a;
            x
        };
        // as a build that ordered by particle first saved them
        let mut h = WallHistory::new(1);
        h.keys = vec![
            key(0, 1, 0),
            key(0, 2, 4),
            key(1, 0, 0),
            key(1, 2, 2),
            key(1, 2, 3),
        ];
        h.data = (0..5).map(|k| slot(k as f64)).collect();
        h.sort();
        assert_eq!(
            h.keys,
            vec![
                key(1, 0, 0),
                key(0, 1, 0),
                key(0, 2, 4),
                key(1, 2, 2),
                key(1, 2, 3)
            ]
        );
        assert_eq!(h.data, [2.0, 0.0, 1.0, 3.0, 4.0].map(slot).to_vec());
        // a cursor for wall 2 from particle 1 finds that wall's contacts of particle 1 only
        let mut c = WallCursor::for_wall(&h, 2, 1);
        assert_eq!(c.find(key(0, 2, 4)), None);
        assert_eq!(c.find(key(1, 2, 3)), Some(&slot(4.0)));
    }
}
