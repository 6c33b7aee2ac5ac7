//! Tests 1 and 2 of the engine issue: Hertz impact duration and peak overlap against the
//! closed-form Hertz solution, and the realised restitution against the configured e.

mod common;
use common::*;
use sim::particles::NewParticle;
use sim::physics::material::equivalent_youngs_modulus;
use sim::physics::timestep::TimeStep;
use sim::{Simulation, SimulationBuilder, Vec3};

/// Runs one sphere into the floor at speed v0 (no gravity) and returns
/// (contact duration, peak overlap, rebound speed).
fn wall_impact(e: f64, v0: f64, dt_fraction: f64) -> (f64, f64, f64) {
    let (mut b, g, _) = floor_world(coeffs(0.9, 0.5, 0.0), coeffs(e, 0.5, 0.0), Vec3::zeros());
    b.particle(sphere(
        Vec3::new(0.0, 0.0, R + 1e-7),
        Vec3::new(0.0, 0.0, -v0),
        Vec3::zeros(),
        g,
    ));
    b.time_step(TimeStep::RayleighFraction(dt_fraction));
    let sim = b.build().expect("valid set-up");
    measure(sim, |w| R - w.particles.pos.z[0], |w| w.particles.vel.z[0])
}

/// Two equal spheres head on, each at v0/2 (relative speed v0).
fn pair_impact(e: f64, v0: f64, dt_fraction: f64) -> (f64, f64, f64) {
    let mut b = SimulationBuilder::new();
    let g = b.material(glass());
    b.pair(g, g, coeffs(e, 0.5, 0.0));
    b.gravity(Vec3::zeros());
    let gap = 1e-7;
    for s in [-1.0, 1.0] {
        b.particle(NewParticle {
            pos: Vec3::new(s * (R + gap), 0.0, 0.0),
            vel: Vec3::new(-s * 0.5 * v0, 0.0, 0.0),
            omega: Vec3::zeros(),
            radius: R,
            material: g,
        });
    }
    b.time_step(TimeStep::RayleighFraction(dt_fraction));
    let sim = b.build().expect("valid set-up");
    measure(
        sim,
        |w| 2.0 * R - (w.particles.pos.x[1] - w.particles.pos.x[0]),
        |w| w.particles.vel.x[1] - w.particles.vel.x[0],
    )
}

fn measure(
    mut sim: Simulation,
    overlap: impl Fn(&sim::world::World) -> f64,
    rel_speed: impl Fn(&sim::world::World) -> f64,
) -> (f64, f64, f64) {
    let v_in = rel_speed(sim.world()).abs();
    let dt = sim.world().dt;
    let (mut started, mut t0, mut peak) = (false, 0.0, 0.0f64);
    for _ in 0..10_000_000 {
        sim.step().expect("stable");
        let w = sim.world();
        let d = overlap(w);
        if d > 0.0 && !started {
            started = true;
            // interpolate the touch-down within the step
            t0 = w.time - dt * d / (d + (v_in * dt - d).max(0.0)).max(1e-300);
        }
        peak = peak.max(d);
        if started && d <= 0.0 {
            let prev = d + rel_speed(w).abs() * dt;
            let t1 = w.time - dt * (-d) / (prev - d).max(1e-300);
            return (t1 - t0, peak, rel_speed(w).abs() / v_in);
        }
    }
    panic!("the impact never ended");
}

/// Closed-form Hertz: delta_max = (15 m* v0^2 / (16 E* sqrt(R*)))^(2/5),
/// t_c = 2.9432 delta_max / v0.
fn hertz(m_eff: f64, r_eff: f64, e_star: f64, v0: f64) -> (f64, f64) {
    let d = (15.0 * m_eff * v0 * v0 / (16.0 * e_star * r_eff.sqrt())).powf(0.4);
    (2.943_2 * d / v0, d)
}

#[test]
fn elastic_impact_matches_hertz_within_two_percent() {
    let v0 = 0.5;
    // sphere on wall: R* = R, m* = m
    let sim = {
        let (mut b, g, _) =
            floor_world(coeffs(0.9, 0.5, 0.0), coeffs(1.0, 0.5, 0.0), Vec3::zeros());
        b.particle(sphere(
            Vec3::new(0.0, 0.0, 2.0 * R),
            Vec3::zeros(),
            Vec3::zeros(),
            g,
        ));
        b.build().expect("valid")
    };
    let w = sim.world();
    let m = w.particles.mass[0];
    let (glass, resin) = (glass(), resin());
    let (pw, pp) = (
        equivalent_youngs_modulus(&glass, &resin),
        equivalent_youngs_modulus(&glass, &glass),
    );
    let (tc, dmax) = hertz(m, R, pw, v0);
    let (t, d, _) = wall_impact(1.0, v0, 0.02);
    assert!((t - tc).abs() / tc < 0.02, "wall: duration {t:e} vs {tc:e}");
    assert!(
        (d - dmax).abs() / dmax < 0.02,
        "wall: overlap {d:e} vs {dmax:e}"
    );

    // sphere on sphere: R* = R/2, m* = m/2
    let (tc, dmax) = hertz(0.5 * m, 0.5 * R, pp, v0);
    let (t, d, _) = pair_impact(1.0, v0, 0.02);
    assert!((t - tc).abs() / tc < 0.02, "pair: duration {t:e} vs {tc:e}");
    assert!(
        (d - dmax).abs() / dmax < 0.02,
        "pair: overlap {d:e} vs {dmax:e}"
    );
}

#[test]
fn restitution_matches_configured_e_within_two_percent() {
    for e in [0.3, 0.5, 0.7, 0.9] {
        for v0 in [0.05, 1.0] {
            let (_, _, ew) = wall_impact(e, v0, 0.05);
            assert!(
                (ew - e).abs() / e < 0.02,
                "wall e={e} v0={v0}: measured {ew}"
            );
            let (_, _, ep) = pair_impact(e, v0, 0.05);
            assert!(
                (ep - e).abs() / e < 0.02,
                "pair e={e} v0={v0}: measured {ep}"
            );
        }
    }
}
