//! Unit tests of [`Simulation`]'s own bookkeeping.

use super::*;
use crate::particles::NewParticle;
use crate::physics::material::{Material, PairCoefficients};
use crate::speed::threads::REBALANCE_STEPS;
use crate::{SimulationBuilder, Vec3};

/// A cloud of 200 particles falling freely (no walls, rarely touching), on `threads`.
fn cloud(threads: usize) -> Simulation {
    let mut b = SimulationBuilder::new();
    let g = b.material(Material::from_shear_modulus(2468.0, 5e7, 0.23));
    b.pair(
        g,
        g,
        PairCoefficients {
            restitution: 0.9,
            friction: 0.8,
            rolling_friction: 0.03,
        },
    );
    for k in 0..200u32 {
        let (x, y, z) = (f64::from(k % 6), f64::from(k / 6 % 6), f64::from(k / 36));
        b.particle(NewParticle {
            pos: Vec3::new(x, y, z) * 0.49e-3,
            vel: Vec3::new(0.0, 0.0, -0.01 * f64::from(k % 3)),
            omega: Vec3::zeros(),
            radius: 0.25e-3,
            material: g,
        });
    }
    b.threads(threads).parallel_min_particles(0);
    b.build().expect("valid")
}

#[test]
fn a_pool_whose_workers_start_late_steps_on_one_thread_and_says_so() {
    let steps = REBALANCE_STEPS + 100;
    let mut one = cloud(1);
    one.run_steps(steps).expect("stable");
    assert_eq!(one.crowded_steps(), 0);
    // every worker part late: at the first rebalance the pool is taken as crowded
    let mut late = cloud(2);
    std::sync::Arc::get_mut(&mut late.threads.pool)
        .expect("not shared")
        .set_late_after(std::time::Duration::ZERO);
    late.run_steps(steps).expect("stable");
    assert_eq!(
        late.crowded_steps(),
        steps - REBALANCE_STEPS,
        "from step {REBALANCE_STEPS} on"
    );
    // never late: none
    let mut fine = cloud(2);
    std::sync::Arc::get_mut(&mut fine.threads.pool)
        .expect("not shared")
        .set_late_after(std::time::Duration::from_secs(3600));
    fine.run_steps(steps).expect("stable");
    assert_eq!(fine.crowded_steps(), 0);
    // and the results do not depend on it
    let bits = |s: &Simulation| -> Vec<u64> {
        let p = &s.world().particles;
        p.pos
            .iter()
            .chain(p.vel.iter())
            .flat_map(|v| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()])
            .collect()
    };
    assert_eq!(bits(&one), bits(&late));
    assert_eq!(bits(&one), bits(&fine));
}

#[test]
fn each_split_stage_reports_its_threads_parts() {
    let mut two = cloud(2);
    std::sync::Arc::get_mut(&mut two.threads.pool)
        .expect("not shared")
        .set_late_after(std::time::Duration::from_secs(3600));
    two.run_steps(300).expect("stable");
    let parts = two.thread_parts();
    let stages: Vec<Stage> = parts.iter().map(|(s, _)| *s).collect();
    assert_eq!(
        stages,
        [Stage::FirstHalf, Stage::PairContacts, Stage::WallContacts]
    );
    for (stage, p) in &parts {
        // every step split every stage, and a part runs within its stage
        assert_eq!(p.runs, 300, "{stage:?}");
        assert_eq!(p.seconds.len(), 2);
        let whole = two.timers().get(*stage).as_secs_f64();
        assert!(
            p.seconds.iter().all(|&s| s > 0.0 && s <= whole),
            "{stage:?}: {:?} of {whole}",
            p.seconds
        );
    }
    two.reset_timers();
    assert!(two.thread_parts().iter().all(|(_, p)| p.runs == 0));
    // one thread: nothing is split
    let mut one = cloud(1);
    one.run_steps(20).expect("stable");
    assert!(one.thread_parts().iter().all(|(_, p)| p.runs == 0));
}
