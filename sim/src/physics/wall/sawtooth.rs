//! The finned trough floor as an exact periodic sawtooth in the x-z plane, extruded
//! along y. It starts with a tooth valley at x = 0; each tooth is a gentle rise of h over
//! h/tan(alpha), then a steep drop of h over h/tan(beta). It ends at x = length (the open
//! end); a remainder shorter than a tooth is flat, as in the peer's mesh.
//!
//! Finding what a sphere touches is O(1): only the teeth under [x - r, x + r] are
//! looked at. Faces are touched where the centre projects inside them; a tooth tip and
//! the open end's edge (convex vertices) are touched only from their own Voronoi
//! wedge, so no contact is ever counted twice. Valleys are concave: a sphere there
//! touches both faces, as it should.

use super::WallHit;
use crate::error::SimError;
use crate::Vec3;

#[derive(Debug, Clone, PartialEq)]
pub struct Sawtooth {
    height: f64,
    rise: f64,
    period: f64,
    inv_period: f64,
    length: f64,
    teeth: usize,
    /// Polyline vertices (x, z).
    vertices: Vec<(f64, f64)>,
    /// Per segment: unit direction (dx, dz), outward normal (nx, nz), length.
    segs: Vec<Segment>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Segment {
    x0: f64,
    z0: f64,
    dx: f64,
    dz: f64,
    nx: f64,
    nz: f64,
    len: f64,
    /// The vertex ending the segment, whether it is convex, and the next segment's start
    /// and direction (zero direction after the last): what the vertex test needs, kept
    /// beside the segment so that the test is one load of one record.
    vx: f64,
    vz: f64,
    convex_end: bool,
    next_x0: f64,
    next_z0: f64,
    next_dx: f64,
    next_dz: f64,
}

/// One segment as [`Sawtooth::hits`] tests it (fields of the segment record), with the
/// tooth it belongs to, for tests run elsewhere ([`crate::speed::floor_lists`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct SegmentTest {
    pub tooth: f64,
    pub x0: f64,
    pub z0: f64,
    pub dx: f64,
    pub dz: f64,
    pub nx: f64,
    pub nz: f64,
    pub len: f64,
    pub vx: f64,
    pub vz: f64,
    pub convex_end: bool,
    pub next_x0: f64,
    pub next_z0: f64,
    pub next_dx: f64,
    pub next_dz: f64,
}

impl Sawtooth {
    /// A floor of teeth of height `h`, faces of slope `tan_alpha` (gentle, rising in +x)
    /// and `tan_beta` (steep, falling), over `length`.
    pub fn new(h: f64, tan_alpha: f64, tan_beta: f64, length: f64) -> Result<Self, SimError> {
        for (v, name) in [
            (h, "asperity_height"),
            (tan_alpha, "tan_alpha"),
            (tan_beta, "tan_beta"),
            (length, "length"),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(SimError::invalid(format!("trough.{name}"), "must be > 0"));
            }
        }
        let rise = h / tan_alpha;
        let period = rise + h / tan_beta;
        // Same rule as the peer's make_trough_stl.py: whole teeth while they fit.
        let teeth = ((length + 1e-12 * length) / period).floor() as usize;
        if teeth == 0 {
            return Err(SimError::invalid(
                "trough.length",
                format!("shorter than one tooth ({period:.3e} m)"),
            ));
        }
        let mut vertices = Vec::with_capacity(2 * teeth + 2);
        for k in 0..teeth {
            let x0 = k as f64 * period;
            vertices.push((x0, 0.0));
            vertices.push((x0 + rise, h));
        }
        let end = teeth as f64 * period;
        vertices.push((end, 0.0));
        if length - end > 1e-12 * length {
            vertices.push((length, 0.0));
        }
        let mut segs: Vec<Segment> = vertices
            .windows(2)
            .map(|w| {
                let ((x0, z0), (x1, z1)) = (w[0], w[1]);
                let len = ((x1 - x0).powi(2) + (z1 - z0).powi(2)).sqrt();
                let (dx, dz) = ((x1 - x0) / len, (z1 - z0) / len);
                Segment {
                    x0,
                    z0,
                    dx,
                    dz,
                    nx: -dz,
                    nz: dx,
                    len,
                    vx: x1,
                    vz: z1,
                    convex_end: false,
                    next_x0: 0.0,
                    next_z0: 0.0,
                    next_dx: 0.0,
                    next_dz: 0.0,
                }
            })
            .collect();
        let nverts = vertices.len();
        for s in 0..segs.len() {
            let m = s + 1;
            // a tooth tip, or the open end's edge
            segs[s].convex_end = (m % 2 == 1 && m < 2 * teeth) || (m + 1 == nverts && m > 0);
            if let Some(&n) = segs.get(s + 1) {
                segs[s].next_x0 = n.x0;
                segs[s].next_z0 = n.z0;
                segs[s].next_dx = n.dx;
                segs[s].next_dz = n.dz;
            }
        }
        Ok(Sawtooth {
            segs,
            height: h,
            rise,
            period,
            inv_period: 1.0 / period,
            length,
            teeth,
            vertices,
        })
    }

    pub fn period(&self) -> f64 {
        self.period
    }

    pub fn height(&self) -> f64 {
        self.height
    }

    pub fn teeth(&self) -> usize {
        self.teeth
    }

    pub fn length(&self) -> f64 {
        self.length
    }

    /// The segments that a query for a sphere of radius `r` at any x within `margin` of
    /// `x` (body frame) could test: from tooth k's gentle face, k that of the lowest
    /// such x, to the last starting at or before the highest one's range end. Calls `f`
    /// with each segment's index, in increasing order.
    pub(crate) fn segments_near(&self, x: f64, r: f64, margin: f64, mut f: impl FnMut(usize)) {
        let widen = 1e-9 * self.period;
        let lo = (x - margin - r - widen).max(0.0);
        let x_hi = x + margin + r + widen;
        // as the query takes its first segment, from the lowest x (rounding is monotone)
        let k = (lo * self.inv_period) as i64 as usize;
        // as the query stops: at the first segment starting beyond x_hi (never, if NaN)
        let before = |s: usize| self.segs[s].x0 <= x_hi || x_hi.is_nan();
        for s in (2 * k..self.segs.len()).take_while(|&s| before(s)) {
            f(s);
        }
    }

    /// What the query tests of segment `s` (see [`Sawtooth::hits`]).
    pub(crate) fn segment(&self, s: usize) -> SegmentTest {
        test_of(s, &self.segs[s])
    }

    /// How many segments the floor has.
    pub(crate) fn segment_count(&self) -> usize {
        self.segs.len()
    }

    /// What the query's first tests read: (height, length, 1 / period, widening).
    pub(crate) fn query_bounds(&self) -> (f64, f64, f64, f64) {
        (
            self.height,
            self.length,
            self.inv_period,
            1e-9 * self.period,
        )
    }

    /// Floor height at x (z of the surface), for x within [0, length].
    pub fn surface_z(&self, x: f64) -> f64 {
        let k = (x / self.period).floor();
        if k < 0.0 || k as usize >= self.teeth {
            return 0.0;
        }
        let u = x - k * self.period;
        if u <= self.rise {
            self.height * u / self.rise
        } else {
            self.height * (self.period - u) / (self.period - self.rise)
        }
    }

    /// Feature ids: segment s is 2s; the vertex ending segment s is 2s + 1. So the loop
    /// below produces hits already in increasing id.
    #[inline(always)]
    pub fn hits(&self, p: Vec3, r: f64, out: &mut Vec<WallHit>) {
        // Most particles of a bed are wholly above the tooth tips: nothing to look at.
        if p.z - r >= self.height || p.x + r <= 0.0 || p.x - r > self.length {
            return;
        }
        self.hits_near(p, r, out);
    }

    #[inline(always)]
    fn hits_near(&self, p: Vec3, r: f64, out: &mut Vec<WallHit>) {
        // Only segments whose x-extent meets [x - r, x + r] can be within r. The bounds
        // are widened by far more than the rounding of a product so that none is missed;
        // every candidate is then tested exactly. Truncation equals floor here since the
        // argument is clamped to >= 0 first.
        let widen = 1e-9 * self.period;
        let lo = (p.x - r - widen).max(0.0);
        // through i64: a cast to usize costs several times more instructions here
        let k = (lo * self.inv_period) as i64 as usize;
        // From tooth k's gentle face on. A convex vertex is tested with the segment it
        // ends: the tip ending that face is then covered when lo lies in the steep face
        // after it, and the vertex starting the face is a valley (concave). Segments
        // before it end at or before k * period, which lo (widened) passes by more than
        // any rounding of k. Finding which face lo lies in, as before, took a conversion
        // back to a float and a comparison: a chain of latencies that every query waited
        // on before its first load.
        let s_lo = 2 * k;
        // the candidates end at the first segment starting beyond x + r
        self.hits_from(p, r, s_lo, p.x + r + widen, out);
    }

    /// The hits of the segments from `s_lo` on that start at or before `x_hi` (and of
    /// the convex vertices ending them).
    #[inline(always)]
    fn hits_from(&self, p: Vec3, r: f64, s_lo: usize, x_hi: f64, out: &mut Vec<WallHit>) {
        let (px, pz) = (p.x, p.z);
        let Some(segs) = self.segs.get(s_lo..) else {
            return;
        };
        for (s, g) in (s_lo..).zip(segs) {
            if g.x0 > x_hi {
                break;
            }
            let (ex, ez) = (px - g.x0, pz - g.z0);
            let along = ex * g.dx + ez * g.dz;
            if along > 0.0 && along < g.len {
                let d = ex * g.nx + ez * g.nz;
                if d < r && d > -r {
                    out.push(WallHit {
                        feature: 2 * s as u32,
                        normal: Vec3::new(-g.nx, 0.0, -g.nz),
                        overlap: r - d,
                    });
                }
            } else if along >= g.len && g.convex_end {
                // The vertex ending this segment, touched from its own wedge only (after
                // the last segment the next direction is zero, so the test passes).
                if (px - g.next_x0) * g.next_dx + (pz - g.next_z0) * g.next_dz <= 0.0 {
                    let (ex, ez) = (g.vx - px, g.vz - pz);
                    let dist2 = ex * ex + ez * ez;
                    if dist2 < r * r && dist2 > 0.0 {
                        let dist = dist2.sqrt();
                        out.push(WallHit {
                            feature: 2 * s as u32 + 1,
                            normal: Vec3::new(ex / dist, 0.0, ez / dist),
                            overlap: r - dist,
                        });
                    }
                }
            }
        }
    }
}

/// What the query tests of segment `s`, `g`.
fn test_of(s: usize, g: &Segment) -> SegmentTest {
    SegmentTest {
        tooth: (s / 2) as f64,
        x0: g.x0,
        z0: g.z0,
        dx: g.dx,
        dz: g.dz,
        nx: g.nx,
        nz: g.nz,
        len: g.len,
        vx: g.vx,
        vz: g.vz,
        convex_end: g.convex_end,
        next_x0: g.next_x0,
        next_z0: g.next_z0,
        next_dx: g.next_dx,
        next_dz: g.next_dz,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> Sawtooth {
        Sawtooth::new(0.3e-3, 6.0 / 17.0, 2.0, 0.1).expect("valid")
    }

    #[test]
    fn paper_teeth() {
        // h/tan a + h/tan b = 0.85 mm + 0.15 mm = 1 mm: 100 whole teeth over 100 mm.
        let s = paper();
        assert!((s.period() - 1e-3).abs() < 1e-15);
        assert_eq!(s.teeth(), 100);
        assert!((s.surface_z(0.85e-3) - 0.3e-3).abs() < 1e-15);
        assert!(s.surface_z(0.0).abs() < 1e-15);
    }

    #[test]
    fn sphere_on_gentle_face() {
        let s = paper();
        let r = 0.25e-3;
        // centre above the middle of tooth 3's gentle face, along its normal
        let len = (0.85e-3f64.powi(2) + 0.3e-3f64.powi(2)).sqrt();
        let n = (-0.3e-3 / len, 0.85e-3 / len);
        let (fx, fz) = (3e-3 + 0.425e-3, 0.15e-3);
        let p = Vec3::new(fx + n.0 * (r - 1e-6), 0.0, fz + n.1 * (r - 1e-6));
        let mut out = Vec::new();
        s.hits(p, r, &mut out);
        assert_eq!(out.len(), 1, "{out:?}");
        assert_eq!(out[0].feature, 12); // segment 6: gentle face of tooth 3
        assert!((out[0].overlap - 1e-6).abs() < 1e-12);
        assert!((out[0].normal.x + n.0).abs() < 1e-12 && (out[0].normal.z + n.1).abs() < 1e-12);
    }

    #[test]
    fn tip_is_touched_once_from_above() {
        let s = paper();
        let r = 0.25e-3;
        let p = Vec3::new(0.85e-3, 0.0, 0.3e-3 + r - 1e-6);
        let mut out = Vec::new();
        s.hits(p, r, &mut out);
        assert_eq!(out.len(), 1, "{out:?}");
        assert_eq!(out[0].feature, 1); // the tip ending segment 0
        assert!((out[0].normal - Vec3::new(0.0, 0.0, -1.0)).norm() < 1e-12);
    }

    #[test]
    fn valley_touches_both_faces() {
        // a big sphere sitting in the valley at x = 1 mm touches the steep face of tooth
        // 0 and the gentle face of tooth 1
        let s = paper();
        let r = 0.25e-3;
        let p = Vec3::new(1e-3, 0.0, 0.2e-3);
        let mut out = Vec::new();
        s.hits(p, r, &mut out);
        let f: Vec<u32> = out.iter().map(|h| h.feature).collect();
        assert_eq!(f, vec![2, 4], "{out:?}");
    }

    #[test]
    fn candidate_range_misses_nothing() {
        // against asking every segment, for spheres all over and just around the teeth,
        // tooth boundaries included
        let s = paper();
        let mut next = crate::testing::uniform(99);
        let (mut a, mut b) = (Vec::new(), Vec::new());
        let mut touched = 0;
        for k in 0..200_000 {
            let r = 0.25e-3 * (0.2 + 2.0 * next());
            let x = if k % 3 == 0 {
                // exactly at a tooth boundary or tip, plus or minus r, and where the
                // widened range starts right at a boundary (within rounding of it)
                let t = (next() * 100.0).floor() * 1e-3;
                let widen = 1e-9 * s.period();
                let at = [
                    0.0,
                    0.85e-3,
                    r,
                    -r,
                    r + widen,
                    r + widen + 1e-19,
                    r + widen - 1e-19,
                ];
                t + at[k % at.len()]
            } else {
                -1e-3 + 0.102 * next()
            };
            let p = Vec3::new(x, 0.0, -0.2e-3 + 1e-3 * next());
            a.clear();
            b.clear();
            s.hits(p, r, &mut a);
            if !(p.z - r >= s.height || p.x + r <= 0.0 || p.x - r > s.length) {
                s.hits_from(p, r, 0, f64::INFINITY, &mut b);
            }
            assert_eq!(a, b, "x {x} z {} r {r}", p.z);
            touched += usize::from(!a.is_empty());
        }
        assert!(touched > 50_000, "{touched}");
    }

    #[test]
    fn open_end_edge_and_beyond() {
        let s = paper();
        let r = 0.25e-3;
        let mut out = Vec::new();
        // just past the end, slightly below the edge height: touches the edge vertex
        s.hits(Vec3::new(0.1 + 0.2e-3, 0.0, 0.05e-3), r, &mut out);
        assert_eq!(out.len(), 1, "{out:?}");
        assert_eq!(out[0].feature, 2 * 199 + 1); // the edge ending the last segment
        out.clear();
        s.hits(Vec3::new(0.1 + 0.3e-3, 0.0, 0.0), r, &mut out);
        assert!(out.is_empty());
    }
}
