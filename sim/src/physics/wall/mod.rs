//! Walls: the shapes particles touch, each with a material and the rigid body (and so the
//! motion) it belongs to.
//!
//! A shape answers one question: which of its features does a sphere overlap, with what
//! normal and how deep. Features carry stable ids so that tangential history follows a
//! contact from step to step. Shapes work in their body's frame; the engine subtracts the
//! body's displacement first.

pub mod mesh;
pub mod plane;
pub mod sawtooth;
pub mod trough;

use crate::physics::material::MaterialId;
use crate::Vec3;

pub use mesh::Mesh;
pub use plane::Plane;
pub use sawtooth::Sawtooth;
pub use trough::Trough;

/// One overlap of a sphere with a wall feature.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallHit {
    /// Stable id of the face, edge or vertex touched, unique within the shape.
    pub feature: u32,
    /// Unit normal from the sphere's centre towards the wall.
    pub normal: Vec3,
    /// Overlap depth (m), > 0.
    pub overlap: f64,
}

/// The geometric shapes a wall can have.
#[derive(Debug, Clone)]
pub enum Shape {
    Plane(Plane),
    Sawtooth(Sawtooth),
    Mesh(Mesh),
}

impl Shape {
    /// Appends the hits of a sphere (centre `p` in the body frame, radius `r`) to `out`,
    /// in increasing feature id.
    #[inline]
    pub fn hits(&self, p: Vec3, r: f64, out: &mut Vec<WallHit>) {
        match self {
            Shape::Plane(s) => s.hits(p, r, out),
            Shape::Sawtooth(s) => s.hits(p, r, out),
            Shape::Mesh(s) => s.hits(p, r, out),
        }
    }
}

impl Shape {
    /// A lower bound on the distance from `p` (body frame) to the shape: a sphere of
    /// radius r centred there cannot touch it while this exceeds r (for a mesh, the
    /// distance to its grid's box).
    #[inline]
    pub fn clearance(&self, p: Vec3) -> f64 {
        match self {
            Shape::Plane(s) => (p - s.point).dot(&s.normal).abs(),
            Shape::Sawtooth(s) => (p.z - s.height()).max(0.0),
            Shape::Mesh(s) => s.clearance(p),
        }
    }
}

/// A wall: a shape, its material, and the index of the body that moves it.
#[derive(Debug, Clone)]
pub struct Wall {
    pub name: String,
    pub shape: Shape,
    pub material: MaterialId,
    pub body: usize,
}
