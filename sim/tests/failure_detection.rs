//! Non-finite or exploding state stops the run with an error naming the particle, the
//! step and the likely cause (the engine issue's "Failure" requirement).

mod common;
use common::*;
use sim::particles::NewParticle;
use sim::{SimError, SimulationBuilder, Vec3};

fn two_beads(gap: f64) -> sim::Simulation {
    let mut b = SimulationBuilder::new();
    let g = b.material(glass());
    b.pair(g, g, coeffs(0.5, 0.5, 0.0)).gravity(Vec3::zeros());
    for (k, x) in [-(R + 0.5 * gap), R + 0.5 * gap].into_iter().enumerate() {
        b.particle(NewParticle {
            pos: Vec3::new(x, 0.0, 0.0),
            vel: Vec3::zeros(),
            omega: Vec3::new(0.0, 0.0, k as f64),
            radius: R,
            material: g,
        });
    }
    b.build().expect("valid")
}

#[test]
fn non_finite_state_names_particle_step_and_cause() {
    let mut sim = two_beads(1e-4);
    sim.run_steps(3).expect("fine so far");
    sim.world_mut().particles.vel.y[1] = f64::NAN;
    let err = sim.step().expect_err("NaN must stop the run");
    match &err {
        SimError::Unstable { step, particle, .. } => {
            assert_eq!(*step, 4);
            assert_eq!(*particle, 1);
        }
        other => panic!("wrong error {other:?}"),
    }
    let msg = err.to_string();
    assert!(
        msg.contains("non-finite") && msg.contains("likely cause"),
        "{msg}"
    );
}

#[test]
fn exploding_speed_and_deep_overlap_are_caught() {
    let mut sim = two_beads(1e-4);
    sim.world_mut().particles.vel.x[0] = 1e3;
    let msg = sim.step().expect_err("too fast").to_string();
    assert!(msg.contains("particle 0") && msg.contains("m/s"), "{msg}");

    // placed half a radius into each other: the overlap check names the cause
    let mut sim = two_beads(-0.6 * R);
    let msg = sim.step().expect_err("deep overlap").to_string();
    assert!(
        msg.contains("overlaps") && msg.contains("Rayleigh"),
        "{msg}"
    );
}
