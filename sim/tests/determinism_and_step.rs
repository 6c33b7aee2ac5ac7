//! Tests 9 and 10 of the engine issue: bitwise determinism (same set-up and seed, any
//! thread count), and a time step above the Rayleigh time refused with a clear message.

mod common;
use common::*;
use sim::insertion::InsertionSpec;
use sim::physics::motion::Harmonic;
use sim::physics::timestep::TimeStep;
use sim::speed::WallLists;
use sim::world::Sink;
use sim::{SimError, Simulation, SimulationBuilder, Vec3};

/// A small finned trough case: 120 beads poured, then vibrated, beads leaving the open end.
fn trough_case(threads: usize, seed: u64) -> Simulation {
    trough_case_with(threads, seed, true)
}

fn trough_case_with(threads: usize, seed: u64, short_cuts: bool) -> Simulation {
    trough_case_lists(threads, seed, short_cuts, WallLists::Auto)
}

fn trough_case_lists(threads: usize, seed: u64, short_cuts: bool, lists: WallLists) -> Simulation {
    let mut b = SimulationBuilder::new();
    let (g, w) = glass_and_resin(&mut b);
    let th = 10f64.to_radians();
    b.gravity(Vec3::new(-9.81 * th.sin(), 0.0, -9.81 * th.cos()));
    let body = b.body(
        "trough",
        Box::new(Harmonic::sine(0.045, Vec3::x(), 0.3e-3, 50.0).expect("valid")),
    );
    let trough = small_trough();
    b.walls(trough.walls(w, body).expect("valid"));
    b.sink(Sink {
        name: "discharge".into(),
        body,
        axis: Vec3::x(),
        beyond: trough.length,
    });
    b.insertion(InsertionSpec {
        region_lo: Vec3::new(0.004, 0.0, 0.5e-3),
        region_hi: Vec3::new(0.008, 0.004, 3.5e-3),
        count: 120,
        rate: 12000.0,
        start: 0.0,
        interval: 0.001,
        radius: 0.25e-3,
        radius_spread: 0.0,
        material: g,
        velocity: Vec3::new(0.0, 0.0, -0.05),
        seed,
        attempts: 1000,
    });
    b.time_step(TimeStep::Fixed(1.51e-6));
    b.threads(threads)
        .parallel_min_particles(0)
        .short_cuts(short_cuts)
        .wall_lists(lists);
    b.build().expect("valid")
}

fn state_bits(sim: &Simulation) -> Vec<u64> {
    let p = &sim.world().particles;
    let mut bits: Vec<u64> = p.id.clone();
    for i in 0..p.len() {
        for v in [p.pos.get(i), p.vel.get(i), p.omega.get(i), p.force.get(i)] {
            bits.extend(v.iter().map(|c| c.to_bits()));
        }
    }
    bits
}

#[test]
fn short_cuts_change_no_bit() {
    // The fused kernel against the three parts, and looking only at reachable walls
    // against asking every wall, over pouring, settling and vibration.
    let steps = 36_000;
    let mut fast = trough_case_with(1, 7, true);
    let mut plain = trough_case_with(1, 7, false);
    fast.run_steps(steps).expect("stable");
    plain.run_steps(steps).expect("stable");
    assert!(fast.contact_counts().1 > 10, "wall contacts were exercised");
    // pairs slept (most listed pairs, in a bed at rest), and none does without the cuts
    let listed = fast.listed_pairs();
    assert!(
        fast.sleeping_pairs() * 4 > listed,
        "{} of {listed} asleep",
        fast.sleeping_pairs()
    );
    assert_eq!(plain.sleeping_pairs(), 0);
    assert_eq!(state_bits(&fast), state_bits(&plain));
    // the floor tested through segment lists throughout, and never
    for lists in [WallLists::Always, WallLists::Never] {
        let mut l = trough_case_lists(1, 7, true, lists);
        l.run_steps(steps).expect("stable");
        assert_eq!(state_bits(&l), state_bits(&plain), "{lists:?}");
    }
    // and the comparison can fail: the two differ once a bead is nudged
    let mut nudged = trough_case_with(1, 7, false);
    nudged.run_steps(steps - 100).expect("stable");
    nudged.world_mut().particles.vel.x[0] += 1e-9;
    nudged.run_steps(100).expect("stable");
    assert_ne!(state_bits(&fast), state_bits(&nudged));
}

#[test]
fn bitwise_identical_across_runs_and_thread_counts() {
    let steps = 40_000; // 0.06 s: pouring and settling, then 15 ms of vibration
    let mut a = trough_case(1, 5);
    a.run_steps(29_000).expect("stable");
    assert!(a.world().particles.len() > 50, "beads were poured");
    assert!(
        a.contact_counts().0 > 16,
        "enough contacts to split into batches (settled, before the drive starts)"
    );
    a.run_steps(steps - 29_000).expect("stable");
    let mut b = trough_case(1, 5);
    b.run_steps(steps).expect("stable");
    let mut c = trough_case(2, 5);
    assert_eq!(c.threads(), 2);
    c.run_steps(steps).expect("stable");
    assert_eq!(state_bits(&a), state_bits(&b), "same thread count differs");
    assert_eq!(state_bits(&a), state_bits(&c), "1 and 2 threads differ");
    // a different seed gives a different run (the comparison above can fail)
    let mut d = trough_case(1, 6);
    d.run_steps(steps).expect("stable");
    assert_ne!(state_bits(&a), state_bits(&d));
}

#[test]
fn time_step_above_rayleigh_is_refused_clearly() {
    let (mut b, g, _) = floor_world(coeffs(0.5, 0.5, 0.0), coeffs(0.5, 0.5, 0.0), Vec3::zeros());
    b.particle(sphere(
        Vec3::new(0.0, 0.0, 2.0 * R),
        Vec3::zeros(),
        Vec3::zeros(),
        g,
    ));
    b.time_step(TimeStep::Fixed(1e-3));
    let err = b.build().expect_err("dt far above the Rayleigh time");
    assert!(matches!(err, SimError::TimeStepTooLarge { .. }));
    let msg = err.to_string();
    assert!(
        msg.contains("Rayleigh time") && msg.contains("at most 100 %"),
        "{msg}"
    );
    assert!(msg.contains("1.000e-3 s"), "names the step: {msg}");
}

#[test]
fn checkpoint_restart_is_bitwise_identical() {
    // 20k steps straight, against 12k steps, a checkpoint through bytes, a fresh
    // simulation from the same set-up, and 8k more steps. The split falls mid-pour.
    let mut straight = trough_case(1, 5);
    straight.run_steps(20_000).expect("stable");

    let mut first = trough_case(1, 5);
    first.run_steps(12_000).expect("stable");
    let bytes = bincode::serialize(&first.save_state()).expect("serialises");
    drop(first);
    let state = bincode::deserialize(&bytes).expect("deserialises");
    let mut resumed = trough_case(2, 5);
    resumed.restore_state(state).expect("fits");
    resumed.run_steps(8_000).expect("stable");
    assert_eq!(resumed.world().step, 20_000);
    assert_eq!(state_bits(&straight), state_bits(&resumed));
    assert_eq!(straight.world().removed, resumed.world().removed);
}

#[test]
fn checkpoint_of_another_set_up_is_refused() {
    let mut a = trough_case(1, 5);
    a.run_steps(10).expect("stable");
    let state = a.save_state();
    let mut other = trough_case(1, 6); // another fill seed: another fill
    let err = other.restore_state(state).expect_err("different fill");
    assert!(err.to_string().contains("checkpoint"), "{err}");
}
