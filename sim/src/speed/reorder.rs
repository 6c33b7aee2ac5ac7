//! Renumbering the particles in space order, for cache locality. Particles are numbered
//! in insertion order, which in a poured bed has little to do with where they lie: a
//! particle's neighbours then sit anywhere in the arrays and every pair touches two
//! far-apart cache lines. At each neighbour-list rebuild the particles are renumbered by
//! the grid cell they are in (x slowest, then y, then z; by old number within a cell), so
//! that neighbours are near in memory and the pair list walks the arrays almost in order.
//!
//! The order is a function of the positions alone (a counting sort, no hashing), so it is
//! the same on any number of threads and after a resume. Renumbering changes the order
//! forces are summed in, so results differ from an unsorted run in the last bits; that is
//! why it can be switched off ([`crate::SimulationBuilder::spatial_sort`]).

use crate::speed::soa::Vec3s;
use crate::stages::cell_grid::Grid;
use crate::Vec3;

/// Fills `order` with the old index of each new position: particles sorted by the cell of
/// side `cell` they are in. Returns whether that is not already the present order.
pub fn spatial_order(pos: &Vec3s, cell: f64, order: &mut Vec<u32>, scratch: &mut Vec<u32>) -> bool {
    order.clear();
    let n = pos.len();
    if n < 2 || !(cell > 0.0 && cell.is_finite()) {
        order.extend(0..n as u32);
        return false;
    }
    let grid = Grid::new(pos, cell);
    let key = |p: &Vec3| grid.key(grid.coord(p));
    let ncell = grid.cells();
    scratch.clear();
    scratch.resize(ncell + 1, 0);
    for p in pos.iter() {
        scratch[key(&p) + 1] += 1;
    }
    for k in 0..ncell {
        scratch[k + 1] += scratch[k];
    }
    order.resize(n, 0);
    let mut changed = false;
    for (i, p) in pos.iter().enumerate() {
        let slot = &mut scratch[key(&p)];
        order[*slot as usize] = i as u32;
        changed |= *slot as usize != i;
        *slot += 1;
    }
    changed
}

/// The inverse of `order`: `map[old] = new`.
pub fn inverse(order: &[u32], map: &mut Vec<u32>) {
    map.clear();
    map.resize(order.len(), 0);
    for (new, &old) in order.iter().enumerate() {
        map[old as usize] = new as u32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sorts_by_cell_x_slowest_and_keeps_old_order_within_a_cell() {
        let pos = [
            Vec3::new(2.5, 0.0, 0.0), // cell x 2
            Vec3::new(0.5, 1.5, 0.0), // x 0, y 1
            Vec3::new(0.2, 0.1, 0.9), // x 0, y 0 (same cell as the next)
            Vec3::new(0.4, 0.3, 0.1), // x 0, y 0
            Vec3::new(1.5, 0.0, 0.0), // x 1
        ];
        let (mut order, mut scratch, mut map) = (Vec::new(), Vec::new(), Vec::new());
        assert!(spatial_order(
            &Vec3s::from(&pos[..]),
            1.0,
            &mut order,
            &mut scratch
        ));
        assert_eq!(order, vec![2, 3, 1, 4, 0]);
        inverse(&order, &mut map);
        assert_eq!(map, vec![4, 2, 0, 1, 3]);
        // sorted particles give the identity, and say so
        let sorted: Vec<Vec3> = order.iter().map(|&o| pos[o as usize]).collect();
        assert!(!spatial_order(
            &Vec3s::from(&sorted[..]),
            1.0,
            &mut order,
            &mut scratch
        ));
        assert_eq!(order, vec![0, 1, 2, 3, 4]);
    }

    #[test]
    fn far_flung_particles_get_a_bounded_grid() {
        let pos = [
            Vec3::zeros(),
            Vec3::new(1e6, 1e6, 1e6),
            Vec3::new(1.0, 0.0, 0.0),
        ];
        let (mut order, mut scratch) = (Vec::new(), Vec::new());
        spatial_order(&Vec3s::from(&pos[..]), 1e-3, &mut order, &mut scratch);
        assert!(scratch.len() <= 8_000_001);
        let mut seen = order.clone();
        seen.sort_unstable();
        assert_eq!(seen, vec![0, 1, 2]);
    }
}
