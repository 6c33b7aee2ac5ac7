//! A glass sphere dropped onto a resin floor, bouncing to rest: the engine's smallest
//! set-up (materials and their pair values, one wall, one particle), stepped and read
//! back. Prints each bounce's rebound speed and its ratio to the impact speed, which
//! approaches the configured restitution.
//!
//!     cargo run --release -p sim --example bouncing_sphere [restitution]

use sim::particles::NewParticle;
use sim::physics::material::{Material, PairCoefficients};
use sim::physics::wall::{Plane, Shape, Wall};
use sim::{SimulationBuilder, Vec3};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let e: f64 = match std::env::args().nth(1) {
        Some(a) => a.parse()?,
        None => 0.7,
    };
    let mut b = SimulationBuilder::new();
    let glass = b.material(Material::from_shear_modulus(2468.0, 5e7, 0.23));
    let resin = b.material(Material::from_shear_modulus(1070.0, 8.63e8, 0.39));
    let pair = |restitution| PairCoefficients {
        restitution,
        friction: 0.5,
        rolling_friction: 0.0,
    };
    b.pair(glass, glass, pair(0.9))
        .pair(glass, resin, pair(e))
        .pair(resin, resin, pair(e));
    b.wall(Wall {
        name: "floor".into(),
        shape: Shape::Plane(Plane::new(Vec3::zeros(), Vec3::z())),
        material: resin,
        body: 0,
    });
    let r = 0.25e-3;
    b.particle(NewParticle {
        pos: Vec3::new(0.0, 0.0, 2e-3),
        vel: Vec3::zeros(),
        omega: Vec3::zeros(),
        radius: r,
        material: glass,
    });
    let mut sim = b.build()?;
    println!(
        "time step {:.3e} s ({:.0} % of the Rayleigh time)",
        sim.time_step().dt,
        100.0 * sim.time_step().fraction
    );
    // the speed just before the contact begins and just after it ends
    let (mut last, mut falling) = (0.0f64, 0.0f64);
    let mut touching = false;
    let mut bounces = 0;
    while sim.world().time < 0.5 && bounces < 4 {
        sim.step()?;
        let p = &sim.world().particles;
        let (z, vz) = (p.pos.z[0], p.vel.z[0]);
        if !touching && z < r {
            touching = true;
            falling = -last;
        } else if touching && z > r {
            touching = false;
            bounces += 1;
            println!(
                "bounce {bounces}: {falling:.4} m/s in, {vz:.4} m/s out, ratio {:.3}",
                vz / falling
            );
        }
        last = vz;
    }
    println!("configured restitution {e}");
    Ok(())
}
