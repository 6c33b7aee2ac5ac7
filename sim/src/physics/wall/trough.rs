//! The seed paper's trough as a set of walls: the finned floor (analytic sawtooth), two
//! side walls, the closed downhill end wall at x = 0, and a cover plate; the uphill end
//! at x = length is open. Trough frame: x along the axis (uphill), y across, z normal to
//! the floor; the valleys of the teeth are at z = 0.

use super::{Plane, Sawtooth, Shape, Wall};
use crate::error::SimError;
use crate::physics::material::MaterialId;
use crate::Vec3;

/// Geometry of a finned trough (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trough {
    pub length: f64,
    pub width: f64,
    pub asperity_height: f64,
    pub tan_alpha: f64,
    pub tan_beta: f64,
    /// Height of the cover plate above the tooth valleys.
    pub cover_height: f64,
}

impl Trough {
    /// The walls that hold the beads in from the sides and from above (not the floor,
    /// not the closed end), by name: those a case may give other contact values.
    pub const SIDES_AND_COVER: [&'static str; 3] = ["side_low_y", "side_high_y", "cover"];

    /// Distance between two asperities d_a = h (1/tan a + 1/tan b).
    pub fn tooth_period(&self) -> f64 {
        self.asperity_height * (1.0 / self.tan_alpha + 1.0 / self.tan_beta)
    }

    /// phi_a of eq. (15): d_a / d_p.
    pub fn phi_a(&self, particle_diameter: f64) -> f64 {
        self.tooth_period() / particle_diameter
    }

    /// The walls of the trough, all on `body` and of `material`.
    pub fn walls(&self, material: MaterialId, body: usize) -> Result<Vec<Wall>, SimError> {
        if !(self.width > 0.0 && self.width.is_finite()) {
            return Err(SimError::invalid("trough.width", "must be > 0"));
        }
        if !(self.cover_height > self.asperity_height && self.cover_height.is_finite()) {
            return Err(SimError::invalid(
                "trough.cover_height",
                "must be above the asperity height",
            ));
        }
        let floor = Sawtooth::new(
            self.asperity_height,
            self.tan_alpha,
            self.tan_beta,
            self.length,
        )?;
        let wall = |name: &str, shape: Shape| Wall {
            name: name.to_string(),
            shape,
            material,
            body,
        };
        Ok(vec![
            wall("floor", Shape::Sawtooth(floor)),
            wall(
                "side_low_y",
                Shape::Plane(Plane::new(Vec3::zeros(), Vec3::y())),
            ),
            wall(
                "side_high_y",
                Shape::Plane(Plane::new(Vec3::new(0.0, self.width, 0.0), -Vec3::y())),
            ),
            wall("end", Shape::Plane(Plane::new(Vec3::zeros(), Vec3::x()))),
            wall(
                "cover",
                Shape::Plane(Plane::new(
                    Vec3::new(0.0, 0.0, self.cover_height),
                    -Vec3::z(),
                )),
            ),
        ])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_phi_a() {
        let t = Trough {
            length: 0.1,
            width: 0.01,
            asperity_height: 0.3e-3,
            tan_alpha: 6.0 / 17.0,
            tan_beta: 2.0,
            cover_height: 6e-3,
        };
        // d_a = 1 mm, d_p = 0.5 mm: phi_a = 2 (eq. 15)
        assert!((t.phi_a(0.5e-3) - 2.0).abs() < 1e-12);
        let walls = t.walls(1, 0).expect("valid");
        assert_eq!(walls.len(), 5);
        for name in Trough::SIDES_AND_COVER {
            assert!(walls.iter().any(|w| w.name == name), "{name}");
        }
    }
}
