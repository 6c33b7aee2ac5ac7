//! The hopper's wall as triangles: a cone from the outlet up to the top diameter, and a
//! straight part above it, as a thin shell of flat facets (the engine's mesh walls are
//! two-sided). The facets' mid-lines lie on the nominal radius, so the polygon holds the
//! beads exactly where a round hopper would at the facets' middles.

use crate::config::HopperSection;
use sim::Vec3;

const MM: f64 = 1e-3;

/// The hopper's triangles (m), its lower rim at z = 0, its axis the z axis.
pub fn triangles(h: &HopperSection) -> Vec<[Vec3; 3]> {
    let n = h.segments.max(3);
    // vertex radius whose facet mid-line lies on the nominal radius
    let grow = 1.0 / (std::f64::consts::PI / n as f64).cos();
    let mut rings = vec![
        (0.0, h.radius_at_mm(0.0)),
        (h.cone_height_mm, h.radius_at_mm(h.cone_height_mm)),
    ];
    if h.straight_height_mm > 0.0 {
        rings.push((h.height_mm(), 0.5 * h.top_diameter_mm));
    }
    let vertex = |ring: (f64, f64), k: usize| {
        let a = std::f64::consts::TAU * (k % n) as f64 / n as f64;
        Vec3::new(ring.1 * grow * a.cos(), ring.1 * grow * a.sin(), ring.0) * MM
    };
    let mut tris = Vec::with_capacity(2 * n * (rings.len() - 1));
    for w in rings.windows(2) {
        for k in 0..n {
            let (a, b) = (vertex(w[0], k), vertex(w[0], k + 1));
            let (c, d) = (vertex(w[1], k), vertex(w[1], k + 1));
            tris.push([a, b, d]);
            tris.push([a, d, c]);
        }
    }
    tris
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hopper() -> HopperSection {
        HopperSection {
            outlet_diameter_mm: 4.0,
            top_diameter_mm: 12.0,
            cone_height_mm: 6.0,
            straight_height_mm: 3.0,
            lift_speed_mm_s: 5.0,
            lift_height_mm: 8.0,
            segments: 48,
            fit_band: [0.2, 0.8],
            sectors: 4,
        }
    }

    #[test]
    fn facets_lie_on_the_nominal_radius_at_their_middles() {
        let h = hopper();
        let tris = triangles(&h);
        assert_eq!(tris.len(), 2 * 48 * 2);
        for t in &tris {
            // the facet's middle at its mid-height
            let m = (t[0] + t[1] + t[2]) / 3.0;
            let c = m / MM;
            let want = h.radius_at_mm(c.z);
            let a = c.y.atan2(c.x);
            // distance of the facet's plane from the axis along the facet's normal direction
            let n = (t[1] - t[0]).cross(&(t[2] - t[0])).normalize();
            let horizontal = Vec3::new(n.x, n.y, 0.0).norm();
            assert!(horizontal > 0.5, "facets are walls, not floors");
            let r_mid = (c.x * c.x + c.y * c.y).sqrt();
            // a triangle's centroid sits off the facet's mid-line by a little; within 3 %
            assert!(
                (r_mid - want).abs() / want < 0.03,
                "{a}: {r_mid} against {want}"
            );
        }
        let zmax = tris
            .iter()
            .flat_map(|t| t.iter().map(|v| v.z))
            .fold(0.0_f64, f64::max);
        assert!((zmax - 9e-3).abs() < 1e-12);
    }

    #[test]
    fn the_radius_grows_along_the_cone_then_stays() {
        let h = hopper();
        assert_eq!(h.radius_at_mm(0.0), 2.0);
        assert!((h.radius_at_mm(3.0) - 4.0).abs() < 1e-12);
        assert_eq!(h.radius_at_mm(7.0), 6.0);
        assert_eq!(h.height_mm(), 9.0);
    }
}
