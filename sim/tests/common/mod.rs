//! Shared set-ups for the physics tests.
#![allow(dead_code)]

use sim::particles::NewParticle;
use sim::physics::contact::{registry, ModelSpec, PartChoice, Scope};
use sim::physics::material::{
    equivalent_youngs_modulus, Material, MaterialId, PairCoefficients, PairValues,
};
use sim::physics::timestep::TimeStep;
use sim::physics::wall::{Plane, Shape, Trough, Wall};
use sim::{Simulation, SimulationBuilder, Vec3};

pub const R: f64 = 1e-3;

pub fn glass() -> Material {
    Material::from_shear_modulus(2500.0, 5e7, 0.25)
}

pub fn resin() -> Material {
    Material::from_shear_modulus(1070.0, 8.63e8, 0.39)
}

/// A small finned trough (10 mm by 4 mm, the paper's teeth, the cover at 4 mm).
pub fn small_trough() -> Trough {
    Trough {
        length: 0.01,
        width: 0.004,
        asperity_height: 0.3e-3,
        tan_alpha: 6.0 / 17.0,
        tan_beta: 2.0,
        cover_height: 4e-3,
    }
}

/// Glass (material 0) and resin (material 1) with the paper's pair values: restitution
/// 0.9 between beads and 0.3 on the walls, friction 0.8, rolling friction 0.03.
pub fn glass_and_resin(b: &mut SimulationBuilder) -> (MaterialId, MaterialId) {
    let g = b.material(glass());
    let w = b.material(resin());
    b.pair(g, g, coeffs(0.9, 0.8, 0.03))
        .pair(g, w, coeffs(0.3, 0.8, 0.03))
        .pair(w, w, coeffs(0.3, 0.8, 0.03));
    (g, w)
}

pub fn coeffs(e: f64, mu_s: f64, mu_r: f64) -> PairCoefficients {
    PairCoefficients {
        restitution: e,
        friction: mu_s,
        rolling_friction: mu_r,
    }
}

/// A builder with glass particles (material 0) and a resin floor (material 1) at z = 0.
pub fn floor_world(
    pp: PairCoefficients,
    pw: PairCoefficients,
    gravity: Vec3,
) -> (SimulationBuilder, MaterialId, MaterialId) {
    let mut b = SimulationBuilder::new();
    let g = b.material(glass());
    let w = b.material(resin());
    b.pair(g, g, pp).pair(g, w, pw).pair(w, w, pw);
    b.gravity(gravity);
    b.wall(Wall {
        name: "floor".into(),
        shape: Shape::Plane(Plane::new(Vec3::zeros(), Vec3::z())),
        material: w,
        body: 0,
    });
    (b, g, w)
}

pub fn sphere(pos: Vec3, vel: Vec3, omega: Vec3, material: MaterialId) -> NewParticle {
    NewParticle {
        pos,
        vel,
        omega,
        radius: R,
        material,
    }
}

/// Two beads of material `g` over the floor: one resting on it, one dropped on it off
/// centre at 0.2 m/s and spinning at `spin_y` rad/s about y, so that they roll and slide.
pub fn two_beads_colliding(b: &mut SimulationBuilder, g: MaterialId, spin_y: f64) {
    b.particle(sphere(
        Vec3::new(0.0, 0.0, R),
        Vec3::zeros(),
        Vec3::zeros(),
        g,
    ));
    b.particle(sphere(
        Vec3::new(0.3 * R, 0.0, 3.2 * R),
        Vec3::new(0.0, 0.0, -0.2),
        Vec3::new(0.0, spin_y, 0.0),
        g,
    ));
}

/// Static Hertz overlap of a sphere of radius R under its weight m g on a wall.
pub fn static_overlap(sim: &Simulation, g: f64) -> f64 {
    let w = sim.world();
    let p = &w.particles;
    let (glass, resin) = (w.materials.material(0), w.materials.material(1));
    let e_star = match (glass, resin) {
        (Some(a), Some(b)) => equivalent_youngs_modulus(a, b),
        _ => panic!("materials 0 and 1 are glass and resin"),
    };
    let f = p.mass[0] * g;
    (3.0 * f / (4.0 * e_star * R.sqrt())).powf(2.0 / 3.0)
}

pub fn frictionless() -> ModelSpec {
    ModelSpec {
        normal: PartChoice::named("hertz"),
        tangential: None,
        rolling: None,
        cohesion: None,
    }
}

pub fn fixed(dt_fraction: f64) -> TimeStep {
    TimeStep::RayleighFraction(dt_fraction)
}

/// Least-squares slope of y over x.
pub fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

/// The seed paper's three pair values and every other per-pair value a registered part
/// takes, at its declared example.
pub fn every_pair_value(c: PairCoefficients) -> PairValues {
    let mut v = PairValues::from(c);
    for e in registry::PARTS {
        for p in e.info.parameters.iter().filter(|p| p.scope == Scope::Pair) {
            v.values.entry(p.name.to_string()).or_insert(p.example);
        }
    }
    v
}

/// The registered part `name` of its category, with its model-wide parameters at their
/// declared examples.
pub fn example_choice(name: &str) -> PartChoice {
    let mut c = PartChoice::named(name);
    if let Some(e) = registry::PARTS.iter().find(|e| e.info.name == name) {
        for p in e.info.parameters.iter().filter(|p| p.scope == Scope::Model) {
            c.params.insert(p.name.to_string(), p.example);
        }
    }
    c
}
