//! Tests 3, 4 and 5 of the engine issue: sliding becomes rolling at 5/7 v0 after
//! 2 v0/(7 mu_s g); a rolling sphere decelerates at (5/7) mu_r g; a sphere on an incline
//! stays put below tan(theta) = mu_r and accelerates at (5/7) g (sin - mu_r cos) above.

mod common;
use common::*;
use sim::{Simulation, Vec3};

const G: f64 = 9.81;

/// A sphere resting on the floor (at its static overlap), with the given velocity and
/// spin; gravity `g` in the floor's frame.
fn on_floor(mu_s: f64, mu_r: f64, gravity: Vec3, v: Vec3, omega: Vec3) -> Simulation {
    let build = |z: f64| {
        let (mut b, g, _) = floor_world(coeffs(0.5, mu_s, mu_r), coeffs(0.5, mu_s, mu_r), gravity);
        b.particle(sphere(Vec3::new(0.0, 0.0, z), v, omega, g));
        b.time_step(fixed(0.2));
        b.build().expect("valid")
    };
    let probe = build(R);
    let d = static_overlap(&probe, -gravity.z);
    build(R - d)
}

#[test]
fn sliding_sphere_ends_rolling_at_five_sevenths() {
    let (v0, mu) = (0.5, 0.3);
    let mut sim = on_floor(
        mu,
        0.0,
        Vec3::new(0.0, 0.0, -G),
        Vec3::new(v0, 0.0, 0.0),
        Vec3::zeros(),
    );
    let t_roll = 2.0 * v0 / (7.0 * mu * G);
    // while sliding: v = v0 - mu g t (tolerance 1 % of v0)
    sim.run_until(0.5 * t_roll).expect("stable");
    let v = sim.world().particles.vel.x[0];
    assert!(
        (v - (v0 - mu * G * 0.5 * t_roll)).abs() < 0.01 * v0,
        "sliding v {v}"
    );
    // at t = 2 v0 / (7 mu g): v = 5/7 v0 (tolerance 1 %)
    sim.run_until(t_roll).expect("stable");
    let v = sim.world().particles.vel.x[0];
    assert!((v - 5.0 / 7.0 * v0).abs() < 0.01 * v0, "v at t_roll {v}");
    // and it stays there, rolling: v = omega R (tolerance 1 %)
    sim.run_until(3.0 * t_roll).expect("stable");
    let p = &sim.world().particles;
    let (v, w) = (p.vel.x[0], p.omega.y[0]);
    assert!((v - 5.0 / 7.0 * v0).abs() < 0.01 * v0, "rolling v {v}");
    assert!(
        (w * R - v).abs() < 0.01 * v,
        "no-slip: omega R {} vs v {v}",
        w * R
    );
}

#[test]
fn rolling_sphere_decelerates_at_five_sevenths_mu_r_g() {
    let (v0, mu_r) = (0.2, 0.05);
    let mut sim = on_floor(
        0.5,
        mu_r,
        Vec3::new(0.0, 0.0, -G),
        Vec3::new(v0, 0.0, 0.0),
        Vec3::new(0.0, v0 / R, 0.0),
    );
    let (mut t, mut v) = (Vec::new(), Vec::new());
    for k in 1..=20 {
        sim.run_until(0.02 * k as f64).expect("stable");
        t.push(sim.world().time);
        v.push(sim.world().particles.vel.x[0]);
    }
    let a = -slope(&t, &v);
    let want = 5.0 / 7.0 * mu_r * G;
    // tolerance 2 %
    assert!((a - want).abs() / want < 0.02, "deceleration {a} vs {want}");
    // it comes to rest and never rolls back (tolerance 1e-4 m/s)
    let t_stop = v0 / want;
    let mut min_v = f64::MAX;
    while sim.world().time < 1.3 * t_stop {
        sim.step().expect("stable");
        min_v = min_v.min(sim.world().particles.vel.x[0]);
    }
    let p = &sim.world().particles;
    assert!(min_v > -1e-4, "rolled back: {min_v}");
    assert!(
        p.vel.x[0].abs() < 1e-4 && p.omega.y[0].abs() * R < 1e-4,
        "still moving {:?}",
        p.vel.get(0)
    );
}

fn incline(theta: f64) -> Vec3 {
    Vec3::new(-G * theta.sin(), 0.0, -G * theta.cos())
}

#[test]
fn sphere_on_incline_holds_below_mu_r_and_rolls_above() {
    let mu_r: f64 = 0.1;
    let theta_c = mu_r.atan();
    // below: 0.4 theta_c, so that even the start-up transient of the tangential spring
    // stays under the rolling resistance
    let theta = 0.4 * theta_c;
    let mut sim = on_floor(0.8, mu_r, incline(theta), Vec3::zeros(), Vec3::zeros());
    sim.run_until(0.3).expect("stable");
    let p = &sim.world().particles;
    // stays put: less than 0.1 % of R in 0.3 s
    assert!(p.pos.x[0].abs() < 1e-3 * R, "crept {:e} m", p.pos.x[0]);
    assert!(p.vel.get(0).norm() < 1e-5);

    // above: 2 theta_c rolls down at (5/7) g (sin - mu_r cos), tolerance 2 %
    let theta = 2.0 * theta_c;
    let mut sim = on_floor(0.8, mu_r, incline(theta), Vec3::zeros(), Vec3::zeros());
    let (mut t, mut v) = (Vec::new(), Vec::new());
    for k in 1..=20 {
        sim.run_until(0.01 * k as f64).expect("stable");
        t.push(sim.world().time);
        v.push(sim.world().particles.vel.x[0]);
    }
    let a = -slope(&t, &v);
    let want = 5.0 / 7.0 * G * (theta.sin() - mu_r * theta.cos());
    assert!((a - want).abs() / want < 0.02, "acceleration {a} vs {want}");
}
