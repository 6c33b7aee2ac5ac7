//! Regression: a bead that rolls off the open end too slowly to clear the edge used to
//! fall past the floor's end without ever passing the discharge plane (x > L + r); the
//! inclined gravity (-g sin 10° along x) then carried it back under the trough, falling
//! for ever, and the cell grid spanning it made every later neighbour rebuild slower
//! without end. It is discharged now, as the peer code's box loses it.

use vibrotwin::config;
use vibrotwin::scenario;

#[test]
fn a_bead_that_drops_off_the_edge_is_discharged_not_lost_under_the_trough() {
    let overrides: Vec<String> = [
        "fill.count=1",
        "fill.rate_per_s=1000",
        "time.generation_s=0.3",
        "time.vibration_s=0.01",
        "run.threads=1",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let cfg = config::from_str(config::EMBEDDED_MINI, "mini", &overrides).expect("config");
    let mut sc = scenario::build(&cfg).expect("scenario");
    let l = cfg.trough.length_mm * 1e-3;
    // the inserter adds the bead
    sc.sim.run_until(0.01).expect("pour");
    assert_eq!(sc.sim.world().particles.len(), 1);
    {
        let p = &mut sc.sim.world_mut().particles;
        // just off the edge: the centre 0.2 mm past the end and 0.3 mm below the valleys,
        // clear of the edge (0.36 mm from it), at rest; from here the inclined gravity
        // draws it back under the floor as it falls
        p.pos.set(0, sim::Vec3::new(l + 2e-4, 2.5e-3, -3e-4));
        p.vel.set(0, sim::Vec3::zeros());
    }
    sc.sim.run_until(0.1).expect("fall");
    assert_eq!(
        sc.sim.world().particles.len(),
        0,
        "the bead is still in the world"
    );
    assert_eq!(sc.discharged(), 1);
    assert_eq!(sc.sim.world().removed_by(sc.fall_sink), 1);
}
