//! Neighbour search: a cell grid builds a Verlet list of particle pairs within
//! r_i + r_j + skin; the list is rebuilt only when some particle has moved more than half
//! the skin since the last build (so no pair can come into contact unseen).
//!
//! Pairs are kept sorted by (i, j), i < j: the order contact forces are summed in then
//! depends only on the particle order, never on when the list was rebuilt or on threads.

use crate::speed::soa::Vec3s;
use crate::stages::cell_grid::Grid;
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

    /// Whether some particle has moved more than skin/2 since the last build (the first
    /// half's check, one particle at a time).
    #[cfg(test)]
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
        let grid = Grid::new(pos, 2.0 * rmax + self.skin);
        // counting sort of particles by cell: deterministic, no hashing
        self.cell_of.clear();
        self.cell_start.clear();
        self.cell_start.resize(grid.cells() + 1, 0);
        let mut in_order = true;
        let mut last = 0;
        for p in pos.iter() {
            let id = grid.key(grid.coord(&p));
            in_order &= id >= last;
            last = id;
            self.cell_of.push(id as u32);
            self.cell_start[id + 1] += 1;
        }
        for k in 0..grid.cells() {
            self.cell_start[k + 1] += self.cell_start[k];
        }
        if in_order {
            // particles numbered in cell order (as `crate::speed::reorder` leaves them):
            // every j > i lies in i's cell or a later one
            self.forward(&grid, pos, radius);
        } else {
            self.all_cells(&grid, pos, radius);
        }
    }

    /// The pairs of particles numbered in cell order: per particle, the particles after
    /// it in its cell and in the 13 neighbour cells that come later in the order. Those
    /// are five runs of consecutive numbers, in increasing order, so each particle's row
    /// comes out sorted, and each run is tested without a branch (a particle kept or not
    /// moves only the end of the row), where testing every neighbour cell's particles
    /// against `j > i` mispredicted about half of the tests.
    fn forward(&mut self, grid: &Grid, pos: &Vec3s, radius: &[f64]) {
        let n = radius.len().min(pos.len());
        let (px, py, pz, radius) = (&pos.x[..n], &pos.y[..n], &pos.z[..n], &radius[..n]);
        let [d0, d1, d2] = grid.dims;
        let start = &self.cell_start;
        // the particles of cells (x, y, z - 1..=z + 1), clipped to the grid: one run
        let column = |x: usize, y: usize, z: usize| {
            let (z0, z1) = (z.saturating_sub(1), (z + 1).min(d2 - 1));
            (
                start[grid.key([x, y, z0])] as usize,
                start[grid.key([x, y, z1]) + 1] as usize,
            )
        };
        for i in 0..n {
            let [x, y, z] = grid.coord(&Vec3::new(px[i], py[i], pz[i]));
            let mut runs = [(0, 0); 5];
            // its own cell after i and the next in z
            runs[0] = (
                i + 1,
                start[grid.key([x, y, (z + 1).min(d2 - 1)]) + 1] as usize,
            );
            if y + 1 < d1 {
                runs[1] = column(x, y + 1, z);
            }
            if x + 1 < d0 {
                for (k, yy) in (y.saturating_sub(1)..=(y + 1).min(d1 - 1)).enumerate() {
                    runs[2 + k] = column(x + 1, yy, z);
                }
            }
            let (xi, yi, zi) = (px[i], py[i], pz[i]);
            let ri = radius[i] + self.skin;
            for (a, b) in runs {
                if a >= b {
                    continue;
                }
                let mut m = self.pairs.len();
                self.pairs.resize(m + (b - a), [0; 2]);
                for (j, (((&x, &y), &z), &r)) in (a..).zip(
                    px[a..b]
                        .iter()
                        .zip(&py[a..b])
                        .zip(&pz[a..b])
                        .zip(&radius[a..b]),
                ) {
                    let (dx, dy, dz) = (x - xi, y - yi, z - zi);
                    // Vec3::norm_squared's sum, in its order
                    let d2 = (dx * dx + dy * dy) + dz * dz;
                    let cut = ri + r;
                    self.pairs[m] = [i as u32, j as u32];
                    m += usize::from(d2 < cut * cut);
                }
                self.pairs.truncate(m);
            }
        }
    }

    /// The pairs when particles are not in cell order: per particle, every particle after
    /// it in the 27 cells around it, each row sorted.
    fn all_cells(&mut self, grid: &Grid, pos: &Vec3s, radius: &[f64]) {
        let n = pos.len();
        self.sorted.clear();
        self.sorted.resize(n, 0);
        let mut fill = self.cell_start.clone();
        for (i, &c) in self.cell_of.iter().enumerate() {
            self.sorted[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
        let dims = grid.dims;
        for i in 0..n {
            let pi = pos.get(i);
            let c = grid.coord(&pi);
            let ri = radius[i] + self.skin;
            self.row.clear();
            for dx in -1i64..=1 {
                let x = c[0] as i64 + dx;
                if x < 0 || x >= dims[0] as i64 {
                    continue;
                }
                for dy in -1i64..=1 {
                    let y = c[1] as i64 + dy;
                    if y < 0 || y >= dims[1] as i64 {
                        continue;
                    }
                    for dz in -1i64..=1 {
                        let z = c[2] as i64 + dz;
                        if z < 0 || z >= dims[2] as i64 {
                            continue;
                        }
                        let id = grid.key([x as usize, y as usize, z as usize]);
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

    /// All pairs closer than r_i + r_j + skin, by brute force, in (i, j) order.
    fn brute(pos: &Vec3s, radius: &[f64], skin: f64) -> Vec<[u32; 2]> {
        let mut out = Vec::new();
        for i in 0..pos.len() {
            for j in i + 1..pos.len() {
                let cut = radius[i] + skin + radius[j];
                if (pos.get(j) - pos.get(i)).norm_squared() < cut * cut {
                    out.push([i as u32, j as u32]);
                }
            }
        }
        out
    }

    #[test]
    fn particles_in_cell_order_give_the_same_pairs_through_the_later_cells_only() {
        // a dense jittered box, some particles on the grid's faces and corners, radii
        // varied; renumbered as the simulation does before each build
        let mut next = crate::testing::uniform(99);
        let skin = 0.1e-3;
        let mut pos = Vec3s::new();
        let mut radius = Vec::new();
        for _ in 0..1500 {
            pos.push(Vec3::new(4e-3 * next(), 2.5e-3 * next(), 3e-3 * next()));
            radius.push(0.25e-3 * (0.8 + 0.4 * next()));
        }
        pos.push(Vec3::new(0.0, 0.0, 0.0));
        pos.push(Vec3::new(4e-3, 2.5e-3, 3e-3));
        radius.extend([0.3e-3, 0.3e-3]);
        let rmax = radius.iter().cloned().fold(0.0, f64::max);
        let (mut order, mut scratch) = (Vec::new(), Vec::new());
        assert!(crate::speed::reorder::spatial_order(
            &pos,
            2.0 * rmax + skin,
            &mut order,
            &mut scratch
        ));
        let pos = pos.permuted(&order);
        let radius: Vec<f64> = order.iter().map(|&o| radius[o as usize]).collect();
        let mut nl = NeighborList::new(skin);
        nl.build(&pos, &radius);
        let expect = brute(&pos, &radius, skin);
        assert!(expect.len() > 5000, "{}", expect.len());
        assert_eq!(nl.pairs, expect);
        // the same particles out of cell order take the other path, to the same pairs
        let swap: Vec<u32> = (0..pos.len() as u32).rev().collect();
        let (rpos, rrad) = (
            pos.permuted(&swap),
            swap.iter().map(|&o| radius[o as usize]).collect::<Vec<_>>(),
        );
        nl.build(&rpos, &rrad);
        assert_eq!(nl.pairs, brute(&rpos, &rrad, skin));
    }
}
