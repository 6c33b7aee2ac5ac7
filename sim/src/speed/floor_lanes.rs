//! The sawtooth floor's query four segments at a time, for the particles near the floor
//! in one call: each query's candidate segments (from tooth k's gentle face on) are read
//! as one record per tooth ([`Window`]: four segments' fields side by side), tested in
//! four lanes without a branch (one AVX2 vector where the CPU has it), and only the hits
//! are read out. The same tests as [`Sawtooth::hits`], the same operations in the same
//! order on each segment, so the same hits to the bit (tested against it at every vector
//! width). A query whose candidates do not fit in four segments (possible only for a
//! sphere at least a tooth's period wide; the paper's particles are half a period wide)
//! is handed to that loop.
//!
//! Why: the loop tests one segment at a time, with branches that depend on where the
//! particle sits on its tooth; in the paper's fill a second query per particle cost
//! 10-12 % of a step, and this takes about 3 % off one (docs/PERFORMANCE.md, "Floor query in
//! lanes").

use crate::physics::wall::sawtooth::{Sawtooth, SegmentTest};
use crate::physics::wall::WallHit;
use crate::speed::soa::Vec3sRef;
use crate::Vec3;

/// Segments tested side by side.
pub(crate) const LANES: usize = 4;

/// Segments 2k..2k + 4 of the floor (tooth k's two faces and the next tooth's), each
/// field of the four side by side; past the last segment, lanes that never pass.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Window {
    x0: [f64; LANES],
    z0: [f64; LANES],
    dx: [f64; LANES],
    dz: [f64; LANES],
    nx: [f64; LANES],
    nz: [f64; LANES],
    len: [f64; LANES],
    vx: [f64; LANES],
    vz: [f64; LANES],
    next_x0: [f64; LANES],
    next_z0: [f64; LANES],
    next_dx: [f64; LANES],
    next_dz: [f64; LANES],
    /// All ones where the segment ends in a convex vertex.
    convex_end: [u64; LANES],
    /// Where segment 2k + 4 starts (+inf if there is none): a query whose candidates
    /// end before it fits in the window.
    beyond: f64,
}

/// A floor's segments four at a time: one window per tooth, and one for the part after
/// the last tooth. Made once per floor, by the wall contacts stage.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Lanes {
    windows: Vec<Window>,
}

impl Lanes {
    pub fn of(st: &Sawtooth) -> Self {
        let segs: Vec<SegmentTest> = (0..st.segment_count()).map(|s| st.segment(s)).collect();
        Lanes {
            windows: windows(&segs),
        }
    }
}

/// One window per tooth, and one for the part after the last tooth.
fn windows(segs: &[SegmentTest]) -> Vec<Window> {
    // past the last segment: one that never starts
    let empty = SegmentTest {
        x0: f64::INFINITY,
        ..SegmentTest::default()
    };
    let seg = |s: usize| segs.get(s).copied().unwrap_or(empty);
    (0..segs.len().div_ceil(2) + 1)
        .map(|k| {
            let g: [SegmentTest; LANES] = std::array::from_fn(|c| seg(2 * k + c));
            let f = |pick: fn(&SegmentTest) -> f64| std::array::from_fn(|c| pick(&g[c]));
            Window {
                x0: f(|s| s.x0),
                z0: f(|s| s.z0),
                dx: f(|s| s.dx),
                dz: f(|s| s.dz),
                nx: f(|s| s.nx),
                nz: f(|s| s.nz),
                len: f(|s| s.len),
                vx: f(|s| s.vx),
                vz: f(|s| s.vz),
                next_x0: f(|s| s.next_x0),
                next_z0: f(|s| s.next_z0),
                next_dx: f(|s| s.next_dx),
                next_dz: f(|s| s.next_dz),
                convex_end: std::array::from_fn(|c| 0u64.wrapping_sub(u64::from(g[c].convex_end))),
                beyond: seg(2 * k + LANES).x0,
            }
        })
        .collect()
}

/// What a window's test found: bit c of `face` (`vertex`) set where segment c's face
/// (its end vertex) is touched, and what the hit needs of each lane.
struct Touched {
    face: u32,
    vertex: u32,
    d: [f64; LANES],
    ex: [f64; LANES],
    ez: [f64; LANES],
    dist2: [f64; LANES],
}

/// The hits of particles `particles` (positions less `disp`: the floor's frame) with the
/// floor, particle by particle and in increasing feature within a particle (as
/// [`Sawtooth::hits`] gives them), added to `out` with their particle; on AVX2 where
/// `isa` has it.
#[allow(clippy::too_many_arguments)]
pub(crate) fn floor_hits_widest(
    isa: crate::speed::isa::Isa,
    st: &Sawtooth,
    lanes: &Lanes,
    particles: &[u32],
    pos: Vec3sRef<'_>,
    disp: Vec3,
    radius: &[f64],
    out: &mut Vec<(u32, WallHit)>,
) {
    use crate::speed::isa::Isa;
    #[cfg(target_arch = "x86_64")]
    if isa != Isa::Baseline && Isa::Avx2.supported() {
        // SAFETY: the CPU has AVX2, checked just above.
        #[allow(unsafe_code)]
        return unsafe { floor_hits_avx2(st, lanes, particles, pos, disp, radius, out) };
    }
    let _ = isa;
    floor_hits(st, lanes, particles, pos, disp, radius, out, test_window)
}

/// [`floor_hits`] with the window test in AVX2 vectors; unsafe only because it must not
/// run on a CPU without AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(unsafe_code)]
unsafe fn floor_hits_avx2(
    st: &Sawtooth,
    lanes: &Lanes,
    particles: &[u32],
    pos: Vec3sRef<'_>,
    disp: Vec3,
    radius: &[f64],
    out: &mut Vec<(u32, WallHit)>,
) {
    floor_hits(
        st,
        lanes,
        particles,
        pos,
        disp,
        radius,
        out,
        |w, px, pz, r, x_hi| {
            // SAFETY: this function runs only where AVX2 is
            unsafe { test_window_avx2(w, px, pz, r, x_hi) }
        },
    )
}

/// The loop over the particles, with `test` for a window.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn floor_hits(
    st: &Sawtooth,
    lanes: &Lanes,
    particles: &[u32],
    pos: Vec3sRef<'_>,
    disp: Vec3,
    radius: &[f64],
    out: &mut Vec<(u32, WallHit)>,
    test: impl Fn(&Window, f64, f64, f64, f64) -> Touched,
) {
    let (height, length, inv_period, widen) = st.query_bounds();
    let wins = &lanes.windows;
    let mut one = Vec::new();
    for &k in particles {
        let i = k as usize;
        let (p, r) = (pos.get(i) - disp, radius[i]);
        // as `Sawtooth::hits`: most particles of a bed are wholly above the tooth tips
        if p.z - r >= height || p.x + r <= 0.0 || p.x - r > length {
            continue;
        }
        let lo = (p.x - r - widen).max(0.0);
        let tooth = (lo * inv_period) as i64 as usize;
        let x_hi = p.x + r + widen;
        match wins.get(tooth) {
            Some(w) if w.beyond > x_hi => {
                let f = test(w, p.x, p.z, r, x_hi);
                push_hits(w, &f, 2 * tooth, r, k, out);
            }
            _ => {
                one.clear();
                st.hits(p, r, &mut one);
                out.extend(one.iter().map(|h| (k, *h)));
            }
        }
    }
}

/// The loop's test of each segment (`Sawtooth::hits_from`), lane by lane, without a
/// branch: for a sphere at (`px`, `pz`) of radius `r` whose candidates end at `x_hi`.
#[inline(always)]
#[allow(clippy::neg_cmp_op_on_partial_ord)] // the negation is the point: NaN starts
fn test_window(w: &Window, px: f64, pz: f64, r: f64, x_hi: f64) -> Touched {
    let mut f = Touched {
        face: 0,
        vertex: 0,
        d: [0.0; LANES],
        ex: [0.0; LANES],
        ez: [0.0; LANES],
        dist2: [0.0; LANES],
    };
    for c in 0..LANES {
        let started = !(w.x0[c] > x_hi);
        let (sx, sz) = (px - w.x0[c], pz - w.z0[c]);
        let along = sx * w.dx[c] + sz * w.dz[c];
        let d = sx * w.nx[c] + sz * w.nz[c];
        let inside = (along > 0.0) & (along < w.len[c]);
        f.face |= u32::from(started & inside & (d < r) & (d > -r)) << c;
        let wedge = (px - w.next_x0[c]) * w.next_dx[c] + (pz - w.next_z0[c]) * w.next_dz[c];
        let (ex, ez) = (w.vx[c] - px, w.vz[c] - pz);
        let dist2 = ex * ex + ez * ez;
        let tip = (along >= w.len[c]) & (w.convex_end[c] != 0) & (wedge <= 0.0);
        f.vertex |= u32::from(started & !inside & tip & (dist2 < r * r) & (dist2 > 0.0)) << c;
        (f.d[c], f.ex[c], f.ez[c], f.dist2[c]) = (d, ex, ez, dist2);
    }
    f
}

/// [`test_window`] in AVX2 vectors: the same operations in the same order on each lane,
/// each comparison the same on NaN as the scalar one. Unsafe only because it must not
/// run on a CPU without AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(unsafe_code)]
#[inline]
unsafe fn test_window_avx2(w: &Window, px: f64, pz: f64, r: f64, x_hi: f64) -> Touched {
    use std::arch::x86_64::*;
    // SAFETY: each array holds LANES = 4 f64, what one unaligned load or store moves
    let ld = |a: &[f64; LANES]| unsafe { _mm256_loadu_pd(a.as_ptr()) };
    let (vpx, vpz, vr) = (_mm256_set1_pd(px), _mm256_set1_pd(pz), _mm256_set1_pd(r));
    let zero = _mm256_setzero_pd();
    let x0 = ld(&w.x0);
    // !(x0 > x_hi): true on NaN, as the scalar negation
    let started = _mm256_cmp_pd::<_CMP_NGT_UQ>(x0, _mm256_set1_pd(x_hi));
    let sx = _mm256_sub_pd(vpx, x0);
    let sz = _mm256_sub_pd(vpz, ld(&w.z0));
    let along = _mm256_add_pd(_mm256_mul_pd(sx, ld(&w.dx)), _mm256_mul_pd(sz, ld(&w.dz)));
    let d = _mm256_add_pd(_mm256_mul_pd(sx, ld(&w.nx)), _mm256_mul_pd(sz, ld(&w.nz)));
    let len = ld(&w.len);
    let inside = _mm256_and_pd(
        _mm256_cmp_pd::<_CMP_GT_OQ>(along, zero),
        _mm256_cmp_pd::<_CMP_LT_OQ>(along, len),
    );
    let near = _mm256_and_pd(
        _mm256_cmp_pd::<_CMP_LT_OQ>(d, vr),
        _mm256_cmp_pd::<_CMP_GT_OQ>(d, _mm256_set1_pd(-r)),
    );
    let face = _mm256_and_pd(_mm256_and_pd(started, inside), near);
    let wedge = _mm256_add_pd(
        _mm256_mul_pd(_mm256_sub_pd(vpx, ld(&w.next_x0)), ld(&w.next_dx)),
        _mm256_mul_pd(_mm256_sub_pd(vpz, ld(&w.next_z0)), ld(&w.next_dz)),
    );
    let ex = _mm256_sub_pd(ld(&w.vx), vpx);
    let ez = _mm256_sub_pd(ld(&w.vz), vpz);
    let dist2 = _mm256_add_pd(_mm256_mul_pd(ex, ex), _mm256_mul_pd(ez, ez));
    // SAFETY: four u64, one unaligned load
    let convex = unsafe { _mm256_loadu_pd(w.convex_end.as_ptr().cast::<f64>()) };
    let tip = _mm256_and_pd(
        _mm256_and_pd(_mm256_cmp_pd::<_CMP_GE_OQ>(along, len), convex),
        _mm256_cmp_pd::<_CMP_LE_OQ>(wedge, zero),
    );
    let close = _mm256_and_pd(
        _mm256_cmp_pd::<_CMP_LT_OQ>(dist2, _mm256_set1_pd(r * r)),
        _mm256_cmp_pd::<_CMP_GT_OQ>(dist2, zero),
    );
    let vertex = _mm256_and_pd(_mm256_and_pd(started, _mm256_andnot_pd(inside, tip)), close);
    let mut f = Touched {
        face: _mm256_movemask_pd(face) as u32,
        vertex: _mm256_movemask_pd(vertex) as u32,
        d: [0.0; LANES],
        ex: [0.0; LANES],
        ez: [0.0; LANES],
        dist2: [0.0; LANES],
    };
    // SAFETY: as the loads
    unsafe {
        _mm256_storeu_pd(f.d.as_mut_ptr(), d);
        _mm256_storeu_pd(f.ex.as_mut_ptr(), ex);
        _mm256_storeu_pd(f.ez.as_mut_ptr(), ez);
        _mm256_storeu_pd(f.dist2.as_mut_ptr(), dist2);
    }
    f
}

/// The hits a window's test found, in increasing segment (the first is `s0`).
#[inline(always)]
fn push_hits(
    w: &Window,
    f: &Touched,
    s0: usize,
    r: f64,
    particle: u32,
    out: &mut Vec<(u32, WallHit)>,
) {
    let mut any = f.face | f.vertex;
    while any != 0 {
        let c = any.trailing_zeros() as usize;
        any &= any - 1;
        let Ok(s) = u32::try_from(s0 + c) else {
            return;
        };
        let hit = if f.face >> c & 1 == 1 {
            WallHit {
                feature: 2 * s,
                normal: Vec3::new(-w.nx[c], 0.0, -w.nz[c]),
                overlap: r - f.d[c],
            }
        } else {
            let dist = f.dist2[c].sqrt();
            WallHit {
                feature: 2 * s + 1,
                normal: Vec3::new(f.ex[c] / dist, 0.0, f.ez[c] / dist),
                overlap: r - dist,
            }
        };
        out.push((particle, hit));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::speed::soa::Vec3s;

    /// The loop's hits of each particle, with its index.
    fn by_loop(st: &Sawtooth, pos: &Vec3s, radius: &[f64], disp: Vec3) -> Vec<(u32, WallHit)> {
        let mut out = Vec::new();
        let mut one = Vec::new();
        for (i, x) in pos.iter().enumerate() {
            one.clear();
            st.hits(x - disp, radius[i], &mut one);
            out.extend(one.iter().map(|h| (i as u32, *h)));
        }
        out
    }

    fn same_bits(a: &[(u32, WallHit)], b: &[(u32, WallHit)]) -> bool {
        let bits = |h: &WallHit| [h.normal.x, h.normal.y, h.normal.z, h.overlap].map(f64::to_bits);
        a.len() == b.len()
            && a.iter()
                .zip(b)
                .all(|((i, h), (j, g))| i == j && h.feature == g.feature && bits(h) == bits(g))
    }

    #[test]
    fn lanes_give_the_loops_hits_to_the_bit_at_every_width() {
        // the paper's teeth and a floor with a flat remainder after its last tooth;
        // particles from well inside the teeth to above them, past both ends, of radii
        // that fit the window and radii that do not (handed to the loop)
        let floors = [
            Sawtooth::new(0.3e-3, 6.0 / 17.0, 2.0, 0.1).expect("valid"),
            Sawtooth::new(0.3e-3, 6.0 / 17.0, 2.0, 0.0105).expect("valid"),
        ];
        let mut next = crate::testing::uniform(7);
        for st in &floors {
            let n = 20_000;
            let mut pos = Vec3s::default();
            let mut radius = Vec::new();
            for q in 0..n {
                let r = match q % 4 {
                    0 => 0.25e-3,
                    1 => 0.05e-3 + 0.3e-3 * next(),
                    2 => 0.1e-3 * next(),
                    _ => 0.2e-3 + 1.5e-3 * next(),
                };
                let x = -1e-3 + (st.length() + 2e-3) * next();
                let z = -0.1e-3 + 0.8e-3 * next();
                pos.push(Vec3::new(x, 5e-3 * next(), z));
                radius.push(r);
            }
            // a tooth tip and a valley exactly, a NaN particle, and particles at the far
            // end
            pos.push(Vec3::new(0.85e-3, 1e-3, 0.3e-3 + 0.2e-3));
            radius.push(0.25e-3);
            pos.push(Vec3::new(1e-3, 1e-3, 0.2e-3));
            radius.push(0.25e-3);
            pos.push(Vec3::new(f64::NAN, 1e-3, 0.2e-3));
            radius.push(0.25e-3);
            pos.push(Vec3::new(st.length() - 0.1e-3, 1e-3, 0.1e-3));
            radius.push(0.25e-3);
            pos.push(Vec3::new(st.length() + 0.2e-3, 1e-3, 0.1e-3));
            radius.push(0.25e-3);
            let disp = Vec3::new(0.13e-3, 0.0, -0.02e-3);
            let expect = by_loop(st, &pos, &radius, disp);
            let faces = expect.iter().filter(|(_, h)| h.feature % 2 == 0).count();
            let tips = expect.len() - faces;
            assert!(faces > 2000 && tips > 200, "{faces} faces, {tips} tips");
            let particles: Vec<u32> = (0..pos.len() as u32).collect();
            for isa in crate::speed::isa::Isa::available() {
                let mut got = vec![(9, expect[0].1)];
                got.clear();
                floor_hits_widest(
                    isa,
                    st,
                    &Lanes::of(st),
                    &particles,
                    pos.view(),
                    disp,
                    &radius,
                    &mut got,
                );
                assert!(same_bits(&got, &expect), "{isa:?}");
            }
            // a subset of the particles gives the subset of the hits
            let odd: Vec<u32> = particles.iter().copied().filter(|b| b % 2 == 1).collect();
            let mut got = Vec::new();
            let isa = crate::speed::isa::Isa::detected();
            floor_hits_widest(
                isa,
                st,
                &Lanes::of(st),
                &odd,
                pos.view(),
                disp,
                &radius,
                &mut got,
            );
            let want: Vec<_> = expect.iter().copied().filter(|(b, _)| b % 2 == 1).collect();
            assert!(same_bits(&got, &want));
        }
    }

    #[test]
    fn windows_hold_four_segments_and_where_the_next_starts() {
        let st = Sawtooth::new(0.3e-3, 6.0 / 17.0, 2.0, 0.0105).expect("valid");
        let w = &Lanes::of(&st).windows;
        // 10 teeth and a flat remainder: 21 segments, windows for teeth 0..=10 and one more
        assert_eq!(w.len(), 12);
        assert_eq!(w[0].x0[1], st.segment(1).x0);
        assert_eq!(w[0].beyond, st.segment(4).x0);
        assert_eq!(w[9].x0[2], st.segment(20).x0);
        assert!(w[9].x0[3].is_infinite() && w[9].beyond.is_infinite());
        assert_eq!(w[10].x0[0], st.segment(20).x0);
        assert!(w[10].x0[1].is_infinite() && w[10].beyond.is_infinite());
        assert!(w[11].x0.iter().all(|x| x.is_infinite()));
    }
}
