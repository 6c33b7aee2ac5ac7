//! A triangle-mesh wall (the host reads it from STL), with a uniform grid over the
//! triangles so that a sphere looks only at the triangles near it.
//!
//! Triangles are thin two-sided shells. A sphere touching a face's interior makes a face
//! contact; edge and vertex contacts are kept only on "sharp" edges (a boundary, or a
//! dihedral angle above a few degrees), and a closest point shared by two triangles is
//! counted once. So a sphere rolling over a flat surface made of many triangles feels
//! one plane, and one crossing a ridge is not pushed twice.

use super::WallHit;
use crate::error::SimError;
use crate::Vec3;
use std::collections::HashMap;

/// Edges whose neighbouring faces differ by less than this (cosine) are smooth.
const SMOOTH_COS: f64 = 0.9986; // about 3 degrees

#[derive(Debug, Clone)]
pub struct Mesh {
    tris: Vec<[Vec3; 3]>,
    /// Per triangle: whether edges ab, bc, ca are sharp.
    sharp_edge: Vec<[bool; 3]>,
    /// Per triangle: whether vertices a, b, c lie on a sharp edge.
    sharp_vertex: Vec<[bool; 3]>,
    origin: Vec3,
    cell: f64,
    dims: [usize; 3],
    cell_start: Vec<u32>,
    cell_tris: Vec<u32>,
}

/// Which feature of a triangle a closest point lies on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Region {
    Face,
    Edge(usize),
    Vertex(usize),
}

impl Mesh {
    /// Builds a mesh; `cell` is the grid spacing (about the particle diameter is good).
    pub fn new(tris: Vec<[Vec3; 3]>, cell: f64) -> Result<Self, SimError> {
        if tris.is_empty() {
            return Err(SimError::invalid("mesh", "has no triangles"));
        }
        if !(cell > 0.0 && cell.is_finite()) {
            return Err(SimError::invalid("mesh.cell", "must be > 0"));
        }
        let mut lo = Vec3::repeat(f64::INFINITY);
        let mut hi = Vec3::repeat(f64::NEG_INFINITY);
        for (k, t) in tris.iter().enumerate() {
            let n = (t[1] - t[0]).cross(&(t[2] - t[0]));
            if n.norm() <= 0.0 || t.iter().any(|v| !v.iter().all(|c| c.is_finite())) {
                return Err(SimError::invalid(
                    format!("mesh.triangle[{k}]"),
                    "is degenerate or not finite",
                ));
            }
            for v in t {
                lo = lo.inf(v);
                hi = hi.sup(v);
            }
        }
        let ext = hi - lo;
        let mut cell = cell;
        // Keep the grid to a sane size for a large mesh with small particles.
        while (ext.x / cell + 1.0) * (ext.y / cell + 1.0) * (ext.z / cell + 1.0) > 4e6 {
            cell *= 2.0;
        }
        let dims = [
            (ext.x / cell) as usize + 1,
            (ext.y / cell) as usize + 1,
            (ext.z / cell) as usize + 1,
        ];
        let ncell = dims[0] * dims[1] * dims[2];
        let cell_of = |v: f64, o: f64, d: usize| (((v - o) / cell) as usize).min(d - 1);
        let mut lists: Vec<Vec<u32>> = vec![Vec::new(); ncell];
        // A cell lists a triangle only when the triangle comes within the cell's half
        // diagonal of its centre, so every cell holding a point of the triangle lists it
        // (a sphere's closest point on the triangle lies in one of the cells it looks
        // at), and a large slanted triangle is not listed in the cells of its whole box.
        let half_diagonal = 0.5 * cell * 3f64.sqrt() * (1.0 + 1e-9);
        for (k, t) in tris.iter().enumerate() {
            let a = t[0].inf(&t[1]).inf(&t[2]);
            let b = t[0].sup(&t[1]).sup(&t[2]);
            for ix in cell_of(a.x, lo.x, dims[0])..=cell_of(b.x, lo.x, dims[0]) {
                for iy in cell_of(a.y, lo.y, dims[1])..=cell_of(b.y, lo.y, dims[1]) {
                    for iz in cell_of(a.z, lo.z, dims[2])..=cell_of(b.z, lo.z, dims[2]) {
                        let centre = lo
                            + Vec3::new(ix as f64 + 0.5, iy as f64 + 0.5, iz as f64 + 0.5) * cell;
                        if (closest_point(centre, t).0 - centre).norm() > half_diagonal {
                            continue;
                        }
                        lists[(iz * dims[1] + iy) * dims[0] + ix].push(k as u32);
                    }
                }
            }
        }
        let mut cell_start = Vec::with_capacity(ncell + 1);
        let mut cell_tris = Vec::new();
        for l in &lists {
            cell_start.push(cell_tris.len() as u32);
            cell_tris.extend_from_slice(l);
        }
        cell_start.push(cell_tris.len() as u32);
        let (sharp_edge, sharp_vertex) = sharpness(&tris);
        Ok(Mesh {
            tris,
            sharp_edge,
            sharp_vertex,
            origin: lo,
            cell,
            dims,
            cell_start,
            cell_tris,
        })
    }

    pub fn triangles(&self) -> &[[Vec3; 3]] {
        &self.tris
    }

    /// The distance from `p` to the box of the mesh's grid (0 inside): no triangle is
    /// nearer.
    pub fn clearance(&self, p: Vec3) -> f64 {
        let hi = self.origin
            + Vec3::new(
                self.dims[0] as f64,
                self.dims[1] as f64,
                self.dims[2] as f64,
            ) * self.cell;
        let out = (self.origin - p).sup(&(p - hi)).sup(&Vec3::zeros());
        out.norm()
    }

    pub fn hits(&self, p: Vec3, r: f64, out: &mut Vec<WallHit>) {
        let start = out.len();
        let rng = |c: f64, o: f64, d: usize| -> Option<(usize, usize)> {
            let a = ((c - r - o) / self.cell).floor();
            let b = ((c + r - o) / self.cell).floor();
            if b < 0.0 || a > (d - 1) as f64 {
                return None;
            }
            Some((a.max(0.0) as usize, (b as usize).min(d - 1)))
        };
        let (Some(xr), Some(yr), Some(zr)) = (
            rng(p.x, self.origin.x, self.dims[0]),
            rng(p.y, self.origin.y, self.dims[1]),
            rng(p.z, self.origin.z, self.dims[2]),
        ) else {
            return;
        };
        let mut points: [(u32, Vec3); 16] = [(0, Vec3::zeros()); 16];
        let mut npoints = 0usize;
        for iz in zr.0..=zr.1 {
            for iy in yr.0..=yr.1 {
                for ix in xr.0..=xr.1 {
                    let c = (iz * self.dims[1] + iy) * self.dims[0] + ix;
                    let (a, b) = (self.cell_start[c] as usize, self.cell_start[c + 1] as usize);
                    for &k in &self.cell_tris[a..b] {
                        if points[..npoints].iter().any(|(t, _)| *t == k) {
                            continue;
                        }
                        let t = &self.tris[k as usize];
                        let (q, region) = closest_point(p, t);
                        let d = q - p;
                        let dist2 = d.norm_squared();
                        if dist2 >= r * r {
                            continue;
                        }
                        // A smooth edge or vertex counts only where it is the foot of
                        // the perpendicular (the surface is locally flat there); from
                        // anywhere else a neighbouring face already holds the contact.
                        let perpendicular = || {
                            let nrm = (t[1] - t[0]).cross(&(t[2] - t[0])).normalize();
                            let dist = dist2.sqrt();
                            dist == 0.0 || (d.dot(&nrm) / dist).abs() > SMOOTH_COS
                        };
                        let keep = match region {
                            Region::Face => true,
                            Region::Edge(e) => self.sharp_edge[k as usize][e] || perpendicular(),
                            Region::Vertex(v) => {
                                self.sharp_vertex[k as usize][v] || perpendicular()
                            }
                        };
                        let tol = 1e-9 * r;
                        if !keep || points[..npoints].iter().any(|(_, o)| (o - q).norm() < tol) {
                            continue;
                        }
                        if npoints < points.len() {
                            points[npoints] = (k, q);
                            npoints += 1;
                        }
                        let dist = dist2.sqrt();
                        let normal = if dist > 0.0 {
                            d / dist
                        } else {
                            -(t[1] - t[0]).cross(&(t[2] - t[0])).normalize()
                        };
                        out.push(WallHit {
                            feature: k,
                            normal,
                            overlap: r - dist,
                        });
                    }
                }
            }
        }
        out[start..].sort_unstable_by_key(|h| h.feature);
    }
}

/// A vertex position, bit for bit.
type PointKey = (u64, u64, u64);

/// Marks sharp edges (boundary or folded) and the vertices on them.
fn sharpness(tris: &[[Vec3; 3]]) -> (Vec<[bool; 3]>, Vec<[bool; 3]>) {
    let key = |v: &Vec3| (v.x.to_bits(), v.y.to_bits(), v.z.to_bits());
    let mut edges: HashMap<(PointKey, PointKey), Vec<(usize, usize)>> = HashMap::new();
    for (k, t) in tris.iter().enumerate() {
        for e in 0..3 {
            let (a, b) = (key(&t[e]), key(&t[(e + 1) % 3]));
            let k2 = if a < b { (a, b) } else { (b, a) };
            edges.entry(k2).or_default().push((k, e));
        }
    }
    let normal = |t: &[Vec3; 3]| (t[1] - t[0]).cross(&(t[2] - t[0])).normalize();
    let mut sharp_edge = vec![[true; 3]; tris.len()];
    for list in edges.values() {
        if list.len() == 2 {
            let (t0, e0) = list[0];
            let (t1, e1) = list[1];
            let c = normal(&tris[t0]).dot(&normal(&tris[t1])).abs();
            if c > SMOOTH_COS {
                sharp_edge[t0][e0] = false;
                sharp_edge[t1][e1] = false;
            }
        }
    }
    let mut sharp_points: HashMap<PointKey, bool> = HashMap::new();
    for (k, t) in tris.iter().enumerate() {
        for e in 0..3 {
            if sharp_edge[k][e] {
                sharp_points.insert(key(&t[e]), true);
                sharp_points.insert(key(&t[(e + 1) % 3]), true);
            }
        }
    }
    let sharp_vertex = tris
        .iter()
        .map(|t| [0, 1, 2].map(|v| sharp_points.contains_key(&key(&t[v]))))
        .collect();
    (sharp_edge, sharp_vertex)
}

/// Closest point on triangle abc to p, and the feature it lies on (Ericson, Real-Time
/// Collision Detection, 5.1.5). Edge e runs from vertex e to vertex (e+1)%3.
fn closest_point(p: Vec3, t: &[Vec3; 3]) -> (Vec3, Region) {
    let (a, b, c) = (t[0], t[1], t[2]);
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(&ap);
    let d2 = ac.dot(&ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Region::Vertex(0));
    }
    let bp = p - b;
    let d3 = ab.dot(&bp);
    let d4 = ac.dot(&bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Region::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, Region::Edge(0));
    }
    let cp = p - c;
    let d5 = ab.dot(&cp);
    let d6 = ac.dot(&cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Region::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + ac * w, Region::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, Region::Edge(1));
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    (a + ab * v + ac * w, Region::Face)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Mesh {
        // the plane z = 0 over [0,1]^2 as two triangles
        let a = Vec3::new(0.0, 0.0, 0.0);
        let b = Vec3::new(1.0, 0.0, 0.0);
        let c = Vec3::new(1.0, 1.0, 0.0);
        let d = Vec3::new(0.0, 1.0, 0.0);
        Mesh::new(vec![[a, b, c], [a, c, d]], 0.25).expect("valid")
    }

    #[test]
    fn flat_pair_acts_as_one_plane() {
        let m = square();
        let mut out = Vec::new();
        // above the shared diagonal and beside it: always exactly one contact
        for p in [Vec3::new(0.5, 0.5, 0.09), Vec3::new(0.52, 0.48, 0.09)] {
            out.clear();
            m.hits(p, 0.1, &mut out);
            assert_eq!(out.len(), 1, "{p:?} {out:?}");
            assert!((out[0].overlap - 0.01).abs() < 1e-12);
            assert!((out[0].normal - Vec3::new(0.0, 0.0, -1.0)).norm() < 1e-12);
        }
    }

    #[test]
    fn boundary_edge_is_touched() {
        let m = square();
        let mut out = Vec::new();
        m.hits(Vec3::new(1.05, 0.5, 0.0), 0.1, &mut out);
        assert_eq!(out.len(), 1);
        assert!((out[0].normal - Vec3::new(-1.0, 0.0, 0.0)).norm() < 1e-12);
        assert!((out[0].overlap - 0.05).abs() < 1e-12);
    }

    #[test]
    fn the_grid_finds_what_looking_at_every_triangle_finds() {
        // a cone of slanted facets (a hopper's): its triangles' boxes are large, the
        // grid lists each only in the cells it passes through
        let n = 12;
        let v = |r: f64, z: f64, k: usize| {
            let a = std::f64::consts::TAU * (k % n) as f64 / n as f64;
            Vec3::new(r * a.cos(), r * a.sin(), z)
        };
        let mut tris = Vec::new();
        for k in 0..n {
            let (a, b) = (v(1.5, 0.0, k), v(1.5, 0.0, k + 1));
            let (c, d) = (v(4.0, 4.3, k), v(4.0, 4.3, k + 1));
            tris.push([a, b, d]);
            tris.push([a, d, c]);
        }
        let fine = Mesh::new(tris.clone(), 0.5).expect("valid");
        let one_cell = Mesh::new(tris, 100.0).expect("valid");
        let (mut a, mut b) = (Vec::new(), Vec::new());
        let mut seed = 7u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut touched = 0;
        for _ in 0..20_000 {
            let p = Vec3::new(8.0 * next() - 4.0, 8.0 * next() - 4.0, 5.0 * next() - 0.3);
            a.clear();
            b.clear();
            fine.hits(p, 0.25, &mut a);
            one_cell.hits(p, 0.25, &mut b);
            assert_eq!(a.len(), b.len(), "{p:?}: {a:?} against {b:?}");
            // the same contacts; a point two triangles share may be kept under either id
            let key = |h: &WallHit| (h.normal.x, h.normal.y, h.normal.z);
            a.sort_by(|x, y| {
                key(x)
                    .partial_cmp(&key(y))
                    .unwrap_or(std::cmp::Ordering::Equal)
            });
            b.sort_by(|x, y| {
                key(x)
                    .partial_cmp(&key(y))
                    .unwrap_or(std::cmp::Ordering::Equal)
            });
            for (x, y) in a.iter().zip(&b) {
                assert!((x.overlap - y.overlap).abs() < 1e-12, "{p:?}");
                assert!((x.normal - y.normal).norm() < 1e-12, "{p:?}");
            }
            touched += usize::from(!a.is_empty());
        }
        assert!(touched > 1000, "{touched} spheres touched the cone");
        // the clearance is a lower bound of the distance to every triangle
        for _ in 0..2000 {
            let p = Vec3::new(
                30.0 * next() - 15.0,
                30.0 * next() - 15.0,
                30.0 * next() - 15.0,
            );
            let c = fine.clearance(p);
            let nearest = fine
                .tris
                .iter()
                .map(|t| (closest_point(p, t).0 - p).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(c <= nearest + 1e-12, "{p:?}: {c} > {nearest}");
        }
        assert_eq!(fine.clearance(Vec3::new(0.0, 0.0, 1.0)), 0.0);
        assert!((fine.clearance(Vec3::new(0.0, 0.0, 10.0)) - (10.0 - 4.5)).abs() < 0.6);
        assert!(
            fine.cell_tris.len() < 3 * fine.tris.len() * 20,
            "{}",
            fine.cell_tris.len()
        );
    }

    #[test]
    fn degenerate_triangle_is_named() {
        let z = Vec3::zeros();
        let err = Mesh::new(vec![[z, z, Vec3::x()]], 1.0).expect_err("degenerate");
        assert!(err.to_string().contains("triangle[0]"));
    }
}
