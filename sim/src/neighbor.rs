//! Neighbour search: a cell grid builds a Verlet list of particle pairs within
//! r_i + r_j + skin; the list is rebuilt only when some particle has moved more than half
//! the skin since the last build (so no pair can come into contact unseen).
//!
//! Pairs are kept sorted by (i, j), i < j: the order contact forces are summed in then
//! depends only on the particle order, never on when the list was rebuilt or on threads.

use crate::soa::Vec3s;
use crate::Vec3;

#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct NeighborList {
    pub skin: f64,
    pub pairs: Vec<[u32; 2]>,
    /// Number of builds so far.
    pub builds: u64,
    ref_pos: Vec3s,
    forced: bool,
    #[serde(skip)]
    cell_of: Vec<u32>,
    #[serde(skip)]
    cell_start: Vec<u32>,
    #[serde(skip)]
    sorted: Vec<u32>,
    #[serde(skip)]
    row: Vec<u32>,
}

/// Cells beyond this count make the grid coarser (particles flung far apart).
const MAX_CELLS: f64 = 8e6;

impl NeighborList {
    pub fn new(skin: f64) -> Self {
        NeighborList {
            skin,
            forced: true,
            ..Default::default()
        }
    }

    /// Forces a rebuild at the next check (particles were added or removed).
    pub fn invalidate(&mut self) {
        self.forced = true;
    }

    /// Positions at the last build.
    pub fn ref_pos(&self) -> &Vec3s {
        &self.ref_pos
    }

    /// Squared distance a particle may move before the list must be rebuilt.
    pub fn move_limit2(&self) -> f64 {
        0.25 * self.skin * self.skin
    }

    /// Whether a rebuild is due whatever the particles did (forced, or the count changed).
    pub fn must_rebuild(&self, n: usize) -> bool {
        self.forced || n != self.ref_pos.len()
    }

    /// Whether some particle has moved more than skin/2 since the last build.
    pub fn needs_rebuild(&self, pos: &Vec3s) -> bool {
        if self.forced || pos.len() != self.ref_pos.len() {
            return true;
        }
        let lim2 = self.move_limit2();
        pos.iter()
            .zip(self.ref_pos.iter())
            .any(|(p, q)| (p - q).norm_squared() > lim2)
    }

    /// Rebuilds the pair list.
    pub fn build(&mut self, pos: &Vec3s, radius: &[f64]) {
        self.builds += 1;
        self.forced = false;
        self.ref_pos.copy_from(pos);
        self.pairs.clear();
        let n = pos.len();
        if n < 2 {
            return;
        }
        let rmax = radius.iter().cloned().fold(0.0, f64::max);
        let mut lo = Vec3::repeat(f64::INFINITY);
        let mut hi = Vec3::repeat(f64::NEG_INFINITY);
        for p in pos.iter() {
            lo = lo.inf(&p);
            hi = hi.sup(&p);
        }
        let ext = hi - lo;
        let mut cell = 2.0 * rmax + self.skin;
        while (ext.x / cell + 1.0) * (ext.y / cell + 1.0) * (ext.z / cell + 1.0) > MAX_CELLS {
            cell *= 2.0;
        }
        let dims = [
            (ext.x / cell) as usize + 1,
            (ext.y / cell) as usize + 1,
            (ext.z / cell) as usize + 1,
        ];
        let coord = |p: &Vec3| {
            [
                (((p.x - lo.x) / cell) as usize).min(dims[0] - 1),
                (((p.y - lo.y) / cell) as usize).min(dims[1] - 1),
                (((p.z - lo.z) / cell) as usize).min(dims[2] - 1),
            ]
        };
        let ncell = dims[0] * dims[1] * dims[2];
        // counting sort of particles by cell: deterministic, no hashing
        self.cell_of.clear();
        self.cell_start.clear();
        self.cell_start.resize(ncell + 1, 0);
        for p in pos.iter() {
            let c = coord(&p);
            let id = (c[2] * dims[1] + c[1]) * dims[0] + c[0];
            self.cell_of.push(id as u32);
            self.cell_start[id + 1] += 1;
        }
        for k in 0..ncell {
            self.cell_start[k + 1] += self.cell_start[k];
        }
        self.sorted.clear();
        self.sorted.resize(n, 0);
        let mut fill = self.cell_start.clone();
        for (i, &c) in self.cell_of.iter().enumerate() {
            self.sorted[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
        for i in 0..n {
            let pi = pos.get(i);
            let c = coord(&pi);
            let ri = radius[i] + self.skin;
            self.row.clear();
            for dz in -1i64..=1 {
                let z = c[2] as i64 + dz;
                if z < 0 || z >= dims[2] as i64 {
                    continue;
                }
                for dy in -1i64..=1 {
                    let y = c[1] as i64 + dy;
                    if y < 0 || y >= dims[1] as i64 {
                        continue;
                    }
                    for dx in -1i64..=1 {
                        let x = c[0] as i64 + dx;
                        if x < 0 || x >= dims[0] as i64 {
                            continue;
                        }
                        let id = ((z as usize * dims[1]) + y as usize) * dims[0] + x as usize;
                        let (a, b) = (self.cell_start[id], self.cell_start[id + 1]);
                        for &j in &self.sorted[a as usize..b as usize] {
                            if j as usize <= i {
                                continue;
                            }
                            let cut = ri + radius[j as usize];
                            if (pos.get(j as usize) - pi).norm_squared() < cut * cut {
                                self.row.push(j);
                            }
                        }
                    }
                }
            }
            self.row.sort_unstable();
            for &j in &self.row {
                self.pairs.push([i as u32, j]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_exactly_the_pairs_within_reach() {
        // a lattice with random-ish jitter; compare with brute force
        let mut pos = Vec::new();
        let mut next = crate::testing::uniform(12345);
        for _ in 0..400 {
            let (a, b, c) = (next(), next(), next());
            pos.push(Vec3::new(a, b, c) * 0.01);
        }
        let radius = vec![0.25e-3; pos.len()];
        let mut nl = NeighborList::new(0.1e-3);
        nl.build(&Vec3s::from(&pos[..]), &radius);
        let mut brute = Vec::new();
        for i in 0..pos.len() {
            for j in i + 1..pos.len() {
                if (pos[j] - pos[i]).norm() < 0.6e-3 {
                    brute.push([i as u32, j as u32]);
                }
            }
        }
        assert_eq!(nl.pairs, brute);
        assert!(!nl.needs_rebuild(&Vec3s::from(&pos[..])));
        let mut moved = pos.clone();
        moved[7].x += 0.051e-3;
        assert!(nl.needs_rebuild(&Vec3s::from(&moved[..])));
    }
}
