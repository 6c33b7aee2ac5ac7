//! The cell grid by which the particles are renumbered ([`crate::speed::reorder`]) and
//! the neighbour list is built ([`crate::stages::neighbor_list`]): cells of a given side
//! from the lowest corner of the particles, numbered x slowest, then y, then z. The two
//! share it so that particles just renumbered are in the build's cell order, which its
//! faster path needs.

use crate::speed::soa::Vec3s;
use crate::Vec3;

/// Cells beyond this count make the grid coarser (particles flung far apart), so that a
/// grid never asks for a huge table.
const MAX_CELLS: f64 = 8e6;

pub(crate) struct Grid {
    lo: Vec3,
    cell: f64,
    pub dims: [usize; 3],
}

impl Grid {
    /// The grid of cells of side `cell` (doubled until there are at most
    /// [`MAX_CELLS`]) over the particles at `pos`.
    pub fn new(pos: &Vec3s, cell: f64) -> Self {
        let mut lo = Vec3::repeat(f64::INFINITY);
        let mut hi = Vec3::repeat(f64::NEG_INFINITY);
        for p in pos.iter() {
            lo = lo.inf(&p);
            hi = hi.sup(&p);
        }
        let ext = hi - lo;
        let mut cell = cell;
        while (ext.x / cell + 1.0) * (ext.y / cell + 1.0) * (ext.z / cell + 1.0) > MAX_CELLS {
            cell *= 2.0;
        }
        let dims = [
            (ext.x / cell) as usize + 1,
            (ext.y / cell) as usize + 1,
            (ext.z / cell) as usize + 1,
        ];
        Grid { lo, cell, dims }
    }

    pub fn cells(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    /// The cell (x, y, z) of a point, clamped to the grid.
    #[inline(always)]
    pub fn coord(&self, p: &Vec3) -> [usize; 3] {
        let c = |v: f64, lo: f64, d: usize| (((v - lo) / self.cell) as usize).min(d - 1);
        [
            c(p.x, self.lo.x, self.dims[0]),
            c(p.y, self.lo.y, self.dims[1]),
            c(p.z, self.lo.z, self.dims[2]),
        ]
    }

    /// A cell's number in the grid's order.
    #[inline(always)]
    pub fn key(&self, [x, y, z]: [usize; 3]) -> usize {
        (x * self.dims[1] + y) * self.dims[2] + z
    }
}
