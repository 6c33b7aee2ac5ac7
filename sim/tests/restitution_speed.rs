//! The `hertz_viscoelastic` normal part in the engine: a bead dropped on the floor at the
//! reference speed rebounds with the pair's e, faster impacts rebound with less and
//! slower ones with more, as the integrated collision equation says; at strength 0 a
//! run with the paper's tangential and rolling parts is the `hertz` run to the bit.

mod common;
use common::*;
use sim::physics::contact::hertz_viscoelastic::{dissipation_for, restitution_at};
use sim::physics::contact::{ModelSpec, PartChoice};
use sim::{Simulation, Vec3};

/// `hertz_viscoelastic` at strength `s`, reference speed `v_ref`, with `rest` the
/// other parts.
fn viscoelastic(s: f64, v_ref: f64, rest: ModelSpec) -> ModelSpec {
    let mut normal = PartChoice::named("hertz_viscoelastic");
    normal.params.insert("velocity_dependence".into(), s);
    normal.params.insert("reference_speed_m_s".into(), v_ref);
    ModelSpec { normal, ..rest }
}

/// A sphere into the floor at `v0` (no gravity, no friction): rebound over impact speed.
fn rebound(spec: ModelSpec, e: f64, v0: f64) -> f64 {
    let (mut b, g, _) = floor_world(coeffs(0.9, 0.0, 0.0), coeffs(e, 0.0, 0.0), Vec3::zeros());
    b.model(spec);
    b.particle(sphere(
        Vec3::new(0.0, 0.0, R + 1e-7),
        Vec3::new(0.0, 0.0, -v0),
        Vec3::zeros(),
        g,
    ));
    b.time_step(fixed(0.01));
    let mut sim = b.build().expect("valid");
    let mut touched = false;
    for _ in 0..10_000_000 {
        sim.step().expect("stable");
        let p = &sim.world().particles;
        let gap = p.pos.z[0] - R;
        touched |= gap < 0.0;
        if touched && gap > 0.0 {
            return p.vel.z[0] / v0;
        }
    }
    panic!("the impact never ended");
}

#[test]
fn a_bead_on_the_floor_rebounds_with_e_at_the_reference_speed_and_less_when_faster() {
    let v_ref = 0.1;
    for e in [0.3, 0.8] {
        let spec = viscoelastic(1.0, v_ref, frictionless());
        // the pair's e at v_ref, within 1 %
        let at_ref = rebound(spec.clone(), e, v_ref);
        assert!((at_ref - e).abs() < 0.01 * e, "e {e}: {at_ref}");
        // at 10 v_ref and v_ref / 10: e(q_e (v / v_ref)^(1/5)) of the collision
        // equation, within 1 %
        let q_e = dissipation_for(e).expect("reachable");
        for ratio in [0.1, 10.0] {
            let got = rebound(spec.clone(), e, ratio * v_ref);
            let want = restitution_at(q_e * f64::powf(ratio, 0.2));
            assert!(
                (got - want).abs() < 0.01 * want,
                "e {e} x{ratio}: {got} vs {want}"
            );
        }
    }
}

/// Two beads over the floor with the model `spec`: one resting, one dropped on it off
/// centre and spinning, so that they roll and slide.
fn two_beads(spec: ModelSpec) -> Simulation {
    let (mut b, g, _) = floor_world(coeffs(0.9, 0.8, 0.03), coeffs(0.3, 0.8, 0.03), gravity());
    b.model(spec);
    b.time_step(fixed(0.2));
    two_beads_colliding(&mut b, g, 50.0);
    b.build().expect("valid")
}

fn gravity() -> Vec3 {
    Vec3::new(0.0, 0.0, -9.81)
}

#[test]
fn at_strength_zero_a_run_is_the_hertz_run_to_the_bit() {
    let mut paper = two_beads(ModelSpec::default());
    let mut off = two_beads(viscoelastic(0.0, 0.1, ModelSpec::default()));
    // the paper's model runs its fused kernel, this one part by part
    assert!(paper.model().fused().is_some() && off.model().fused().is_none());
    paper.run_until(0.02).expect("stable");
    off.run_until(0.02).expect("stable");
    let (a, b) = (&paper.world().particles, &off.world().particles);
    let bits = |p: &sim::particles::Particles| -> Vec<u64> {
        (0..p.len())
            .flat_map(|i| {
                let (x, v, w) = (p.pos.get(i), p.vel.get(i), p.omega.get(i));
                [x.x, x.y, x.z, v.x, v.y, v.z, w.x, w.y, w.z].map(f64::to_bits)
            })
            .collect()
    };
    assert_eq!(bits(a), bits(b));
    // the beads met and moved: a run of contacts, not of free flight
    assert!(a.omega.get(1).norm() > 0.0 && a.vel.get(1).norm() > 0.0);
}
