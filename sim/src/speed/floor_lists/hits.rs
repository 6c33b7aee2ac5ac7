//! This step's test of the listed segments ([`Hits::test`]), branch-free and vectorised,
//! and what the wall contacts stage reads of it ([`Hits::iter`]).

use super::SawList;
use crate::physics::wall::WallHit;
use crate::speed::isa::widest;
use crate::speed::soa::Vec3sRef;
use crate::Vec3;

/// What the test found for a range of one list: per listed segment, what kind of hit
/// (0: none, 1: the face, 2: the vertex ending it) and its values (face: the normal's x
/// and z and the overlap; vertex: the offset to the vertex in x and z and its squared
/// length, the root and division left to the few that hit).
#[derive(Debug, Clone, Default)]
pub struct Hits {
    kind: Vec<f64>,
    a: Vec<f64>,
    b: Vec<f64>,
    c: Vec<f64>,
    /// The first list entry tested.
    first: usize,
    /// The tested entries that hit (from `first`), `hits` of them.
    hit: Vec<u32>,
    hits: usize,
}

impl Hits {
    /// Runs the test on entries `range` of `list` for this step's particle positions and
    /// the body displacements `bodies`.
    pub fn test(
        &mut self,
        list: &SawList,
        range: std::ops::Range<usize>,
        pos: Vec3sRef<'_>,
        radius: &[f64],
        bodies: &[(Vec3, Vec3)],
    ) {
        let isa = crate::speed::isa::Isa::detected();
        self.test_on(isa, list, range, pos, radius, bodies);
    }

    /// [`Hits::test`] compiled for `isa`.
    pub(crate) fn test_on(
        &mut self,
        isa: crate::speed::isa::Isa,
        list: &SawList,
        range: std::ops::Range<usize>,
        pos: Vec3sRef<'_>,
        radius: &[f64],
        bodies: &[(Vec3, Vec3)],
    ) {
        let n = range.len();
        // every entry is written by the test: grown, never cleared
        for v in [&mut self.kind, &mut self.a, &mut self.b, &mut self.c] {
            if v.len() < n {
                v.resize(n, 0.0);
            }
        }
        if self.hit.len() < n {
            self.hit.resize(n, 0);
        }
        self.first = range.start;
        let disp = bodies[list.body].0;
        test_widest(
            isa,
            Segs::of(list, range),
            Query {
                px: pos.x,
                pz: pos.z,
                radius,
                disp_x: disp.x,
                disp_z: disp.z,
                bounds: list.bounds,
            },
            &mut self.kind[..n],
            &mut self.a[..n],
            &mut self.b[..n],
            &mut self.c[..n],
        );
        // the entries that hit, in order, without a branch per entry
        let mut count = 0;
        for (q, &kind) in self.kind[..n].iter().enumerate() {
            self.hit[count] = q as u32;
            count += usize::from(kind != 0.0);
        }
        self.hits = count;
    }

    /// The hits of the last test as (particle, hit), in list order: by particle, and each
    /// particle's in increasing feature id, as [`Sawtooth::hits`] gives them for the particle's
    /// radius in `radius`. An iterator rather than a callback, so that the caller's
    /// loop body (a wall contact's whole work) is its own code, not a closure too big
    /// to be inlined here.
    ///
    /// [`Sawtooth::hits`]: crate::physics::wall::Sawtooth::hits
    #[inline(always)]
    pub fn iter<'a>(
        &'a self,
        list: &'a SawList,
        radius: &'a [f64],
    ) -> impl Iterator<Item = (usize, WallHit)> + 'a {
        let (hit, particles) = (&self.hit[..self.hits], &list.particle[self.first..]);
        hit.iter().map(move |&q| {
            let q = q as usize;
            let i = particles[q] as usize;
            let s = list.seg[self.first + q];
            let h = if self.kind[q] == 1.0 {
                WallHit {
                    feature: 2 * s,
                    normal: Vec3::new(self.a[q], 0.0, self.b[q]),
                    overlap: self.c[q],
                }
            } else {
                let dist = self.c[q].sqrt();
                WallHit {
                    feature: 2 * s + 1,
                    normal: Vec3::new(self.a[q] / dist, 0.0, self.b[q] / dist),
                    overlap: radius[i] - dist,
                }
            };
            (i, h)
        })
    }
}

/// A range of a list's entries, each field cut to one length.
struct Segs<'a> {
    particle: &'a [u32],
    tooth: &'a [f64],
    x0: &'a [f64],
    z0: &'a [f64],
    dx: &'a [f64],
    dz: &'a [f64],
    len: &'a [f64],
    vx: &'a [f64],
    vz: &'a [f64],
    convex: &'a [f64],
    next_dx: &'a [f64],
    next_dz: &'a [f64],
}

impl<'a> Segs<'a> {
    fn of(l: &'a SawList, r: std::ops::Range<usize>) -> Self {
        Segs {
            particle: &l.particle[r.clone()],
            tooth: &l.tooth[r.clone()],
            x0: &l.x0[r.clone()],
            z0: &l.z0[r.clone()],
            dx: &l.dx[r.clone()],
            dz: &l.dz[r.clone()],
            len: &l.len[r.clone()],
            vx: &l.vx[r.clone()],
            vz: &l.vz[r.clone()],
            convex: &l.convex[r.clone()],
            next_dx: &l.next_dx[r.clone()],
            next_dz: &l.next_dz[r],
        }
    }
}

/// The particles and the wall's place this step.
struct Query<'a> {
    px: &'a [f64],
    pz: &'a [f64],
    radius: &'a [f64],
    disp_x: f64,
    disp_z: f64,
    bounds: (f64, f64, f64, f64),
}

widest! {
    /// [`test_all`] on `isa`.
    fn test_widest(
        s: Segs<'_>,
        q: Query<'_>,
        kind: &mut [f64],
        a: &mut [f64],
        b: &mut [f64],
        c: &mut [f64],
    ) -> () = test_all
}

/// The query of [`Sawtooth::hits`] for each listed segment, its branches turned into
/// selections: the same operations on the same values, so the same hits and bits. The
/// outputs are arguments of their own, so that the compiler knows they alias nothing it
/// reads (in a struct it would have to check, and with this many arrays it does not
/// vectorise).
///
/// [`Sawtooth::hits`]: crate::physics::wall::Sawtooth::hits
#[inline(always)]
fn test_all(
    s: Segs<'_>,
    q: Query<'_>,
    kind: &mut [f64],
    a: &mut [f64],
    b: &mut [f64],
    c: &mut [f64],
) {
    let n = s.particle.len();
    let nb = q.px.len().min(q.pz.len()).min(q.radius.len());
    let Some(last) = nb.checked_sub(1) else {
        return;
    };
    let (px, pz, radius) = (&q.px[..nb], &q.pz[..nb], &q.radius[..nb]);
    let (height, length, inv_period, widen) = q.bounds;
    let (particle, tooth, x0, z0) = (&s.particle[..n], &s.tooth[..n], &s.x0[..n], &s.z0[..n]);
    let (dx, dz, len) = (&s.dx[..n], &s.dz[..n], &s.len[..n]);
    let (vx, vz, convex) = (&s.vx[..n], &s.vz[..n], &s.convex[..n]);
    let (next_dx, next_dz) = (&s.next_dx[..n], &s.next_dz[..n]);
    let (kind, a, b, c) = (&mut kind[..n], &mut a[..n], &mut b[..n], &mut c[..n]);
    for k in 0..n {
        // listed particles are in range; the clamp only lets the compiler drop its checks
        let i = (particle[k] as usize).min(last);
        let r = radius[i];
        // the body frame, as `x - disp` per component
        let (x, z) = (px[i] - q.disp_x, pz[i] - q.disp_z);
        // Sawtooth::hits: nothing below the tips, before the start or past the end
        let looked = !(z - r >= height || x + r <= 0.0 || x - r > length);
        // hits_near: from tooth k's gentle face (2k) to the last starting at x_hi
        let lo = (x - r - widen).max(0.0);
        let first_tooth = (lo * inv_period).trunc();
        let x_hi = x + r + widen;
        // the query stops at the first segment starting beyond x_hi (never, if NaN)
        let before_end = (x0[k] <= x_hi) | x_hi.is_nan();
        let tested = looked & (tooth[k] >= first_tooth) & before_end;
        // hits_from, for this segment
        let (ex, ez) = (x - x0[k], z - z0[k]);
        let along = ex * dx[k] + ez * dz[k];
        // the outward normal is (-dz, dx), exactly as the segment stores it
        let d = ex * -dz[k] + ez * dx[k];
        let face = (along > 0.0) & (along < len[k]) & (d < r) & (d > -r);
        // the next segment starts at this one's end vertex (after the last, the next
        // direction is zero and the test passes whatever the start)
        let wedge = (x - vx[k]) * next_dx[k] + (z - vz[k]) * next_dz[k] <= 0.0;
        let (fx, fz) = (vx[k] - x, vz[k] - z);
        let dist2 = fx * fx + fz * fz;
        let vertex =
            (along >= len[k]) & (convex[k] == 1.0) & wedge & (dist2 < r * r) & (dist2 > 0.0);
        let face = tested & face;
        let vertex = tested & vertex;
        kind[k] = if face {
            1.0
        } else if vertex {
            2.0
        } else {
            0.0
        };
        a[k] = if face { -(-dz[k]) } else { fx };
        b[k] = if face { -dx[k] } else { fz };
        c[k] = if face { r - d } else { dist2 };
    }
}

#[cfg(test)]
mod tests {
    use super::super::{make, WallLists};
    use super::*;
    use crate::physics::wall::{Sawtooth, Shape, Wall};
    use crate::speed::soa::Vec3s;

    /// Particles near the paper's floor, listed at one place and tested at places within
    /// the margin of it: the hits are those of the query, bit for bit, at every width.
    #[test]
    fn listed_segments_give_the_query_s_hits() {
        let st = Sawtooth::new(0.3e-3, 6.0 / 17.0, 2.0, 0.1).expect("valid");
        let walls = vec![
            Wall {
                name: "side".into(),
                shape: Shape::Plane(crate::physics::wall::Plane::new(Vec3::zeros(), Vec3::y())),
                material: 0,
                body: 0,
            },
            Wall {
                name: "floor".into(),
                shape: Shape::Sawtooth(st.clone()),
                material: 0,
                body: 0,
            },
        ];
        let mut next = crate::testing::uniform(5);
        let margin = 0.15e-3;
        let n = 4000;
        let mut pos = Vec3s::new();
        let mut radius = Vec::new();
        for k in 0..n {
            // some exactly on tooth boundaries and tips, the open end and the start
            let x = match k % 5 {
                0 => (next() * 100.0).floor() * 1e-3 + [0.0, 0.85e-3][k % 2],
                1 => 0.1 + 0.4e-3 * (next() - 0.5),
                2 => 0.4e-3 * (next() - 0.5),
                _ => 0.1 * next(),
            };
            pos.push(Vec3::new(x, 0.0, -0.1e-3 + 0.9e-3 * next()));
            radius.push(0.25e-3 * (0.8 + 0.4 * next()));
        }
        // every particle near the floor, some also near the side
        let near: Vec<u32> = (0..n).map(|k| if k % 7 == 0 { 3 } else { 2 }).collect();
        let body0 = [(Vec3::new(0.1e-3, 0.0, 0.0), Vec3::zeros())];
        let mut lists = Vec::new();
        make(
            WallLists::Always,
            0,
            &pos,
            &radius,
            &walls,
            &body0,
            &near,
            margin,
            &mut lists,
        );
        assert_eq!(lists.len(), 1);
        assert_eq!(lists[0].wall, 1);
        let mut want = Vec::new();
        let mut touched = 0;
        for isa in crate::speed::isa::Isa::available() {
            for trial in 0..6 {
                // particles and body moved, together by less than the margin
                let shift = |v: f64| (v - 0.5) * 2.0 * 0.45 * margin;
                let body = [(
                    body0[0].0 + Vec3::new(shift(next()), 0.0, shift(next())),
                    Vec3::zeros(),
                )];
                let mut moved = pos.clone();
                for i in 0..n {
                    let p = pos.get(i);
                    let d = if trial == 0 {
                        Vec3::zeros()
                    } else {
                        Vec3::new(shift(next()), 0.0, shift(next()))
                    };
                    moved.set(i, p + d);
                }
                // one chunk, then two
                for cut in [0, n / 3] {
                    let mut hits = [Hits::default(), Hits::default()];
                    let chunks = [(0, cut), (cut, n)];
                    let mut got = vec![Vec::new(); n];
                    for (h, &(lo, hi)) in hits.iter_mut().zip(&chunks) {
                        let rg = lists[0].range_of(lo, hi);
                        h.test_on(isa, &lists[0], rg, moved.view(), &radius, &body);
                        for (i, hit) in h.iter(&lists[0], &radius) {
                            assert!(
                                (lo..hi).contains(&i),
                                "{isa:?} particle {i} outside its chunk"
                            );
                            got[i].push(hit);
                        }
                    }
                    for (i, got) in got.iter().enumerate() {
                        want.clear();
                        let p = moved.get(i) - body[0].0;
                        st.hits(p, radius[i], &mut want);
                        assert_eq!(got, &want, "{isa:?} particle {i} at {p:?}");
                        touched += usize::from(!got.is_empty());
                    }
                }
            }
        }
        assert!(touched > 5_000, "{touched}");
    }

    #[test]
    fn too_small_a_margin_misses_hits() {
        // the test above is able to fail: with no margin, particles that moved lose hits
        let st = Sawtooth::new(0.3e-3, 6.0 / 17.0, 2.0, 0.1).expect("valid");
        let walls = vec![Wall {
            name: "floor".into(),
            shape: Shape::Sawtooth(st.clone()),
            material: 0,
            body: 0,
        }];
        let mut pos = Vec3s::new();
        let n = 400;
        for k in 0..n {
            // at 0.1 to 0.4 mm: in the valleys and over the tips
            pos.push(Vec3::new(
                1e-3 + 0.037e-3 * k as f64,
                0.0,
                0.1e-3 + 0.05e-3 * (k % 7) as f64,
            ));
        }
        let radius = vec![0.25e-3; n];
        let body = [(Vec3::zeros(), Vec3::zeros())];
        let mut lists = Vec::new();
        let near = vec![1; n];
        make(
            WallLists::Always,
            0,
            &pos,
            &radius,
            &walls,
            &body,
            &near,
            0.0,
            &mut lists,
        );
        let mut moved = pos.clone();
        for i in 0..n {
            let dx = if i % 2 == 0 { 0.12e-3 } else { -0.12e-3 };
            moved.set(i, pos.get(i) + Vec3::new(dx, 0.0, 0.0));
        }
        let mut h = Hits::default();
        h.test(&lists[0], 0..lists[0].len(), moved.view(), &radius, &body);
        let mut got = vec![Vec::new(); n];
        for (i, hit) in h.iter(&lists[0], &radius) {
            got[i].push(hit);
        }
        let mut lost = 0;
        let mut want = Vec::new();
        for (i, &r) in radius.iter().enumerate() {
            want.clear();
            st.hits(moved.get(i), r, &mut want);
            lost += usize::from(got[i] != want);
        }
        assert!(lost > 10, "{lost}");
    }
}
