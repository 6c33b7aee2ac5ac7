//! Test 6 of the engine issue: an elastic, frictionless box of 100 spheres drifts less
//! than 0.1 % in total energy over 1e5 steps.

mod common;
use common::*;
use sim::particles::NewParticle;
use sim::physics::material::equivalent_youngs_modulus;
use sim::physics::wall::{Plane, Shape, Wall};
use sim::{SimulationBuilder, Vec3};

/// Kinetic plus Hertz elastic energy, (8/15) E* sqrt(R*) delta^(5/2) per contact.
fn total_energy(sim: &sim::Simulation, half: f64) -> f64 {
    let w = sim.world();
    let p = &w.particles;
    let (pp, pw) = (
        equivalent_youngs_modulus(&glass(), &glass()),
        equivalent_youngs_modulus(&glass(), &resin()),
    );
    let mut e = p.kinetic_energy();
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            let d = 2.0 * R - (p.pos.get(j) - p.pos.get(i)).norm();
            if d > 0.0 {
                e += 8.0 / 15.0 * pp * (0.5 * R).sqrt() * d.powf(2.5);
            }
        }
        for k in 0..3 {
            for s in [-1.0, 1.0] {
                let d = R - (half - s * p.pos.get(i)[k]);
                if d > 0.0 {
                    e += 8.0 / 15.0 * pw * R.sqrt() * d.powf(2.5);
                }
            }
        }
    }
    e
}

#[test]
fn elastic_box_conserves_energy() {
    let mut b = SimulationBuilder::new();
    let g = b.material(glass());
    let w = b.material(resin());
    b.pair(g, g, coeffs(1.0, 0.0, 0.0))
        .pair(g, w, coeffs(1.0, 0.0, 0.0))
        .pair(w, w, coeffs(1.0, 0.0, 0.0));
    b.model(frictionless()).gravity(Vec3::zeros());
    let half = 6.0 * R;
    for k in 0..3 {
        for s in [-1.0, 1.0] {
            let mut n = Vec3::zeros();
            n[k] = -s;
            b.wall(Wall {
                name: format!("side{k}{s}"),
                shape: Shape::Plane(Plane::new(-n * half, n)),
                material: w,
                body: 0,
            });
        }
    }
    // 100 spheres on a jittered lattice with pseudo-random velocities
    let mut seed = 99u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut n = 0;
    'fill: for ix in 0..5 {
        for iy in 0..5 {
            for iz in 0..5 {
                if n == 100 {
                    break 'fill;
                }
                let c = |i: usize| -half + 1.6 * R + i as f64 * 2.2 * R;
                b.particle(NewParticle {
                    pos: Vec3::new(c(ix), c(iy), c(iz)),
                    vel: Vec3::new(rnd(), rnd(), rnd()) * 0.6,
                    omega: Vec3::zeros(),
                    radius: R,
                    material: g,
                });
                n += 1;
            }
        }
    }
    b.time_step(fixed(0.1));
    let mut sim = b.build().expect("valid");
    let e0 = total_energy(&sim, half);
    let mut collided = 0;
    for _ in 0..100 {
        sim.run_steps(1000).expect("stable");
        collided += sim.contact_counts().0;
    }
    let e1 = total_energy(&sim, half);
    assert!(collided > 0, "the spheres never met");
    let drift = (e1 - e0).abs() / e0;
    // tolerance 0.1 %
    assert!(drift < 1e-3, "energy drift {drift:e} ({e0:e} -> {e1:e})");
    assert_eq!(sim.world().step, 100_000);
}
