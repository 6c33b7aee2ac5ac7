//! The angle of repose of a pile of beads on a horizontal floor (seed paper §3.2, Figs.
//! 8-9), from the beads' positions.
//!
//! # The rule
//! - The pile's height `H` is the highest bead top (`z + r`) above the floor (z = 0).
//!   Its axis is the horizontal centroid of the beads whose top lies above `H / 2`.
//! - Around the axis the pile is cut into `sectors` equal sectors of azimuth, the first
//!   centred on +x (4 sectors: both sides of the pile seen along y, and both seen along
//!   x, as in two photographs of the pile). In each sector the distance from the axis is
//!   cut into bins one bead diameter wide; the surface point of a bin is the top of its
//!   highest bead, at that bead's own distance from the axis.
//! - The flank of a sector is its surface points whose height lies within `band` (as
//!   fractions of `H`; default 0.2-0.8): the top is rounded by the outlet and the foot
//!   spreads in single beads that rolled away, and neither is the slope. A straight line
//!   is fitted through them by least squares; the sector's angle is `atan(-slope)`.
//!   A sector with fewer than [`MIN_FLANK_POINTS`] points in the band has no angle.
//! - The pile's angle is the mean over the sectors that have one; their spread
//!   (sample standard deviation) and each sector's angle are reported beside it.

use super::fit::least_squares;
use super::MeasureError;

/// Fewest surface points a sector's flank needs for its line.
pub const MIN_FLANK_POINTS: usize = 3;

/// How to measure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReposeRule {
    /// Sectors around the axis.
    pub sectors: usize,
    /// The band of heights, as fractions of the pile's height, that the fit takes.
    pub band: [f64; 2],
    /// Radial bin width (m); a bead diameter.
    pub bin: f64,
}

/// One sector's flank and its line.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Flank {
    /// Azimuth of the sector's centre (degrees from +x).
    pub azimuth_deg: f64,
    /// The surface points in the band: (distance from the axis, height), m.
    pub points: Vec<[f64; 2]>,
    /// The sector's angle (degrees), when it has enough points.
    pub angle_deg: Option<f64>,
    /// Height of the fitted line at the axis (m).
    pub intercept_m: Option<f64>,
}

/// The pile's angle and what it was measured from.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Repose {
    /// Mean of the sectors' angles (degrees).
    pub angle_deg: f64,
    /// Sample standard deviation of the sectors' angles (0 for one sector).
    pub spread_deg: f64,
    pub height_m: f64,
    /// The pile's axis (m).
    pub axis: [f64; 2],
    /// Beads in the pile (all beads given).
    pub beads: usize,
    pub flanks: Vec<Flank>,
}

/// Measures the angle of repose of the beads at `pos` (m, floor at z = 0), all of
/// radius `radius`, by the rule in the module doc.
pub fn angle_of_repose(
    pos: &[[f64; 3]],
    radius: f64,
    rule: &ReposeRule,
) -> Result<Repose, MeasureError> {
    check_rule(rule, radius)?;
    if pos.is_empty() {
        return Err(MeasureError::TooFewSamples {
            what: "beads in the pile",
            needed: 1,
            got: 0,
        });
    }
    if let Some(i) = pos.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
        return Err(MeasureError::NonFinite {
            what: "bead position",
            index: i,
        });
    }
    let height = pos
        .iter()
        .map(|p| p[2] + radius)
        .fold(f64::NEG_INFINITY, f64::max);
    let upper: Vec<&[f64; 3]> = pos
        .iter()
        .filter(|p| p[2] + radius > 0.5 * height)
        .collect();
    let n_up = upper.len() as f64;
    let axis = [
        upper.iter().map(|p| p[0]).sum::<f64>() / n_up,
        upper.iter().map(|p| p[1]).sum::<f64>() / n_up,
    ];
    let n = rule.sectors;
    let width = std::f64::consts::TAU / n as f64;
    let r_max = pos
        .iter()
        .map(|p| (p[0] - axis[0]).hypot(p[1] - axis[1]))
        .fold(0.0_f64, f64::max);
    let bins = (r_max / rule.bin) as usize + 1;
    // per sector and bin: the highest bead's (distance, top)
    let mut top: Vec<Vec<Option<[f64; 2]>>> = vec![vec![None; bins]; n];
    for p in pos {
        let (dx, dy) = (p[0] - axis[0], p[1] - axis[1]);
        let r = dx.hypot(dy);
        let phi = (dy.atan2(dx) + 0.5 * width).rem_euclid(std::f64::consts::TAU);
        let s = ((phi / width) as usize).min(n - 1);
        let b = ((r / rule.bin) as usize).min(bins - 1);
        let z = p[2] + radius;
        let cell = &mut top[s][b];
        if cell.is_none_or(|c| z > c[1]) {
            *cell = Some([r, z]);
        }
    }
    let (lo, hi) = (rule.band[0] * height, rule.band[1] * height);
    let mut flanks = Vec::with_capacity(n);
    for (s, sector) in top.iter().enumerate() {
        let points: Vec<[f64; 2]> = sector
            .iter()
            .flatten()
            .filter(|c| c[1] >= lo && c[1] <= hi)
            .copied()
            .collect();
        let fit = (points.len() >= MIN_FLANK_POINTS)
            .then(|| {
                let r: Vec<f64> = points.iter().map(|c| c[0]).collect();
                let z: Vec<f64> = points.iter().map(|c| c[1]).collect();
                least_squares(&r, &z)
            })
            .flatten();
        flanks.push(Flank {
            azimuth_deg: (s as f64 * width).to_degrees(),
            points,
            angle_deg: fit.map(|f| (-f.slope).atan().to_degrees()),
            intercept_m: fit.map(|f| f.intercept),
        });
    }
    let angles: Vec<f64> = flanks.iter().filter_map(|f| f.angle_deg).collect();
    if angles.is_empty() {
        return Err(MeasureError::TooFewSamples {
            what: "surface points in the band of a sector's flank",
            needed: MIN_FLANK_POINTS,
            got: flanks.iter().map(|f| f.points.len()).max().unwrap_or(0),
        });
    }
    let k = angles.len() as f64;
    let mean = angles.iter().sum::<f64>() / k;
    let spread = if angles.len() > 1 {
        (angles.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / (k - 1.0)).sqrt()
    } else {
        0.0
    };
    Ok(Repose {
        angle_deg: mean,
        spread_deg: spread,
        height_m: height,
        axis,
        beads: pos.len(),
        flanks,
    })
}

fn check_rule(rule: &ReposeRule, radius: f64) -> Result<(), MeasureError> {
    super::positive("radius", radius)?;
    super::positive("bin", rule.bin)?;
    if rule.sectors == 0 {
        return Err(MeasureError::InvalidParameter {
            name: "sectors",
            value: 0.0,
            why: "at least one sector",
        });
    }
    let [lo, hi] = rule.band;
    if !(lo >= 0.0 && hi <= 1.0 && lo < hi) {
        return Err(MeasureError::InvalidParameter {
            name: "band",
            value: lo,
            why: "must be [low, high] with 0 <= low < high <= 1",
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const R: f64 = 0.25e-3;

    /// Beads on a jittered square lattice (spacing one diameter), every lattice column
    /// filled from the floor up to the surface `top(x, y)` (the highest bead's top there),
    /// plus `strays` single beads on the floor out past the foot.
    fn pile(top: impl Fn(f64, f64) -> f64, extent: f64, strays: usize) -> Vec<[f64; 3]> {
        let d = 2.0 * R;
        let mut out = Vec::new();
        let n = (extent / d) as i64;
        let mut seed = 12345u64;
        let mut jitter = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 33) as f64 / (1u64 << 31) as f64 - 0.5) * 0.3 * d
        };
        for i in -n..=n {
            for j in -n..=n {
                let (x, y) = (i as f64 * d + jitter(), j as f64 * d + jitter());
                let t = top(x, y);
                let mut z = R;
                while z + R <= t {
                    out.push([x, y, z]);
                    z += d;
                }
                // the column's top bead sits exactly at the surface
                if t > 2.0 * R {
                    out.push([x, y, t - R]);
                }
            }
        }
        for k in 0..strays {
            let a = k as f64 * 2.399;
            out.push([1.2 * extent * a.cos(), 1.2 * extent * a.sin(), R]);
        }
        out
    }

    fn rule() -> ReposeRule {
        ReposeRule {
            sectors: 4,
            band: [0.2, 0.8],
            bin: 2.0 * R,
        }
    }

    #[test]
    fn a_cone_of_known_angle_is_measured_within_a_degree() {
        for angle in [22.0_f64, 26.0, 35.0] {
            let (h, tan) = (5e-3, angle.to_radians().tan());
            let pos = pile(|x, y| h - x.hypot(y) * tan, h / tan + 1e-3, 40);
            let m = angle_of_repose(&pos, R, &rule()).expect("a pile");
            assert!(
                (m.angle_deg - angle).abs() < 1.0,
                "{angle}: measured {} ({:?})",
                m.angle_deg,
                m.flanks.iter().map(|f| f.angle_deg).collect::<Vec<_>>()
            );
            assert!(m.spread_deg < 1.5, "{}", m.spread_deg);
            assert!((m.height_m - h).abs() < 2.0 * R, "{}", m.height_m);
            assert!(m.axis[0].abs() < R && m.axis[1].abs() < R, "{:?}", m.axis);
            assert!(m.flanks.iter().all(|f| f.angle_deg.is_some()));
        }
    }

    #[test]
    fn each_sector_sees_its_own_side() {
        // a ridge steeper towards +x (40 degrees) than towards -x (20 degrees), flat in y
        // within the pile: sector 0 (+x) and sector 2 (-x) tell them apart
        let h = 5e-3;
        let (t1, t2) = (40f64.to_radians().tan(), 20f64.to_radians().tan());
        let top = |x: f64, y: f64| {
            let r = x.hypot(y);
            if x >= 0.0 {
                h - r * t1
            } else {
                h - r * t2
            }
        };
        let pos = pile(top, h / t2 + 1e-3, 0);
        let m = angle_of_repose(&pos, R, &rule()).expect("a pile");
        let a0 = m.flanks[0].angle_deg.expect("+x side");
        let a2 = m.flanks[2].angle_deg.expect("-x side");
        assert!(a0 > 36.0 && a0 < 44.0, "+x {a0}");
        assert!(a2 > 17.0 && a2 < 23.0, "-x {a2}");
        assert!(m.spread_deg > 5.0, "{}", m.spread_deg);
    }

    #[test]
    fn the_band_leaves_out_the_foot_and_the_top() {
        // a cone whose lowest fifth flattens to 5 degrees (beads that ran out): the band
        // [0.2, 0.8] does not see the foot
        let (h, tan) = (5e-3, 30f64.to_radians().tan());
        let r_knee = 0.8 * h / tan;
        let top = |x: f64, y: f64| {
            let r = x.hypot(y);
            if r < r_knee {
                h - r * tan
            } else {
                0.2 * h - (r - r_knee) * 5f64.to_radians().tan()
            }
        };
        let pos = pile(top, r_knee + 3e-3, 0);
        let m = angle_of_repose(&pos, R, &rule()).expect("a pile");
        assert!((m.angle_deg - 30.0).abs() < 1.5, "{}", m.angle_deg);
        let all = ReposeRule {
            band: [0.0, 1.0],
            ..rule()
        };
        let m = angle_of_repose(&pos, R, &all).expect("a pile");
        assert!(
            m.angle_deg < 27.0,
            "the foot pulls an unbanded fit down: {}",
            m.angle_deg
        );
    }

    #[test]
    fn a_flat_layer_has_no_flank() {
        let pos: Vec<[f64; 3]> = (0..50).map(|i| [i as f64 * 2.0 * R, 0.0, R]).collect();
        let e = angle_of_repose(&pos, R, &rule()).expect_err("one layer is no pile");
        assert!(e.to_string().contains("surface points"), "{e}");
        let e = angle_of_repose(&[], R, &rule()).expect_err("no beads");
        assert!(e.to_string().contains("beads in the pile"), "{e}");
        let bad = ReposeRule {
            band: [0.8, 0.2],
            ..rule()
        };
        let e = angle_of_repose(&pos, R, &bad).expect_err("band reversed");
        assert!(e.to_string().contains("band"), "{e}");
    }
}
