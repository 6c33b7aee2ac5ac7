//! An infinite plane wall acting as a half-space: particles live on the side its normal
//! points to.

use super::WallHit;
use crate::Vec3;

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plane {
    pub point: Vec3,
    /// Unit normal pointing into the particles' side.
    pub normal: Vec3,
}

impl Plane {
    /// A plane through `point` with the given normal (normalised here).
    pub fn new(point: Vec3, normal: Vec3) -> Self {
        Plane {
            point,
            normal: normal.normalize(),
        }
    }

    #[inline]
    pub fn hits(&self, p: Vec3, r: f64, out: &mut Vec<WallHit>) {
        if let Some(h) = self.hit(p, r) {
            out.push(h);
        }
    }

    /// The plane's one possible hit.
    #[inline(always)]
    pub fn hit(&self, p: Vec3, r: f64) -> Option<WallHit> {
        let d = (p - self.point).dot(&self.normal);
        // A centre more than r behind the plane is past it, not in contact: such a
        // particle has left through an opening and must not be yanked back.
        (d < r && d > -r).then(|| WallHit {
            feature: 0,
            normal: -self.normal,
            overlap: r - d,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overlap_and_normal() {
        let pl = Plane::new(Vec3::zeros(), Vec3::new(0.0, 0.0, 2.0));
        let mut out = Vec::new();
        pl.hits(Vec3::new(5.0, 1.0, 0.9), 1.0, &mut out);
        assert_eq!(out.len(), 1);
        assert!((out[0].overlap - 0.1).abs() < 1e-12);
        assert_eq!(out[0].normal, Vec3::new(0.0, 0.0, -1.0));
        out.clear();
        pl.hits(Vec3::new(0.0, 0.0, 1.1), 1.0, &mut out);
        assert!(out.is_empty());
    }
}
