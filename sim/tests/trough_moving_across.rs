//! A trough body moving along its floor's normal (z) or across itself (y), not only along
//! its axis: the sawtooth floor (both of its query paths), the cover and the side walls
//! go with it, so a bead resting on each is carried by the body's travel.

mod common;
use common::*;
use sim::physics::motion::Linear;
use sim::physics::timestep::TimeStep;
use sim::speed::WallLists;
use sim::{SimulationBuilder, Vec3};

const RADIUS: f64 = 0.25e-3;
/// The body travels this far (m), from 0.05 s to 0.1 s.
const TRAVEL: f64 = 0.25e-3;

/// A bead at `start` under `gravity` in a still trough that from 0.05 s to 0.1 s
/// travels `TRAVEL` along `dir`; the bead's displacement over that travel (from 0.05 s,
/// when it rests, to 0.15 s, when it rests again).
fn carried(start: Vec3, gravity: Vec3, dir: Vec3, lists: WallLists) -> Vec3 {
    let mut b = SimulationBuilder::new();
    let (g, w) = glass_and_resin(&mut b);
    b.gravity(gravity);
    let lift = Linear::new(0.05, 0.1, dir * (TRAVEL / 0.05)).expect("valid");
    let body = b.body("trough", Box::new(lift));
    let trough = small_trough();
    b.walls(trough.walls(w, body).expect("valid"));
    b.particle(sim::particles::NewParticle {
        pos: start,
        vel: Vec3::zeros(),
        omega: Vec3::zeros(),
        radius: RADIUS,
        material: g,
    });
    b.time_step(TimeStep::Fixed(1.51e-6)).wall_lists(lists);
    let mut sim = b.build().expect("valid");
    sim.run_until(0.05).expect("settles");
    let before = sim.world().particles.pos.get(0);
    // what is left of the fall rings in the contact at a fraction of a mm/s: that is
    // nanometres of travel at the contact's frequency
    assert!(
        sim.world().particles.vel.get(0).norm() < 1e-3,
        "not at rest before the travel"
    );
    sim.run_until(0.15).expect("carried");
    assert!(
        sim.world().particles.vel.get(0).norm() < 1e-3,
        "not at rest after the travel"
    );
    sim.world().particles.pos.get(0) - before
}

/// The bead went with the body: `TRAVEL` along `dir`, to 1 % (its contact's overlap
/// is the same before and after; what is left is how far it slid or rolled meanwhile).
fn assert_carried(d: Vec3, dir: Vec3, what: &str) {
    let along = d.dot(&dir);
    assert!(
        (along - TRAVEL).abs() < 0.01 * TRAVEL,
        "{what}: moved {along:e} m along the travel, the body {TRAVEL:e} m ({d:?})"
    );
}

#[test]
fn the_floor_rising_along_its_normal_lifts_a_bead_on_it() {
    // in a valley of the teeth, mid-width: the floor alone holds it
    let start = Vec3::new(5.1e-3, 2e-3, 0.6e-3);
    for lists in [WallLists::Always, WallLists::Never] {
        let d = carried(start, Vec3::new(0.0, 0.0, -9.81), Vec3::z(), lists);
        assert_carried(d, Vec3::z(), &format!("floor ({lists:?})"));
    }
}

#[test]
fn the_cover_going_down_pushes_a_bead_held_against_it() {
    // gravity up: the bead rests under the cover (at 4 mm), which then comes down
    let d = carried(
        Vec3::new(5e-3, 2e-3, 3.5e-3),
        Vec3::new(0.0, 0.0, 9.81),
        -Vec3::z(),
        WallLists::Auto,
    );
    assert_carried(d, -Vec3::z(), "cover");
}

#[test]
fn a_side_wall_moving_across_pushes_a_bead_resting_on_it() {
    // gravity towards the low side wall, the bead between floor and cover
    let d = carried(
        Vec3::new(5e-3, 1e-3, 2e-3),
        Vec3::new(0.0, -9.81, 0.0),
        Vec3::y(),
        WallLists::Auto,
    );
    assert_carried(d, Vec3::y(), "side wall");
}
