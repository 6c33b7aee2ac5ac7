//! Renumbering beads in space order at list rebuilds (`SimulationBuilder::spatial_sort`)
//! must not change the physics. Two beads squeezed between side walls, in a sticking
//! contact with a loaded tangential spring, are swapped in the arrays (a third bead
//! flying off drags the sort's grid under them), and their contact must come out the
//! same, bit for bit, as in a run that never renumbers: the pair is then stored the other
//! way round and its history mirrored (a pair's numbers are the only thing that differs,
//! so nothing else can change the sums).

mod common;
use common::*;
use sim::physics::wall::{Plane, Shape, Wall};
use sim::{Simulation, Vec3};

fn squeezed(sort: bool) -> Simulation {
    let (mut b, g, w) = floor_world(
        coeffs(0.5, 0.8, 0.0),
        coeffs(0.5, 0.8, 0.0),
        Vec3::new(0.0, 0.0, -9.81),
    );
    // A and B side by side across the trough, B 0.4 mm behind A along x: a window of
    // 0.4 mm where a cell boundary puts B before A, wider than the grid's shift between
    // two rebuilds (half a skin, 0.2 mm), so some rebuild swaps them.
    let dx = 0.4e-3;
    let gap = 2.0 * R - 2e-6;
    let dy = (gap * gap - dx * dx).sqrt();
    let ya = R - 1e-6;
    let width = ya + dy + R - 1e-6;
    for (name, point, normal) in [
        ("low_y", Vec3::zeros(), Vec3::y()),
        ("high_y", Vec3::new(0.0, width, 0.0), -Vec3::y()),
    ] {
        b.wall(Wall {
            name: name.into(),
            shape: Shape::Plane(Plane::new(point, normal)),
            material: w,
            body: 0,
        });
    }
    let xa = 10e-3;
    b.particle(sphere(
        Vec3::new(xa, ya, R),
        Vec3::zeros(),
        Vec3::zeros(),
        g,
    ));
    b.particle(sphere(
        Vec3::new(xa - dx, ya + dy, R),
        Vec3::zeros(),
        Vec3::zeros(),
        g,
    ));
    // the lowest x of the bed, flying off: it drags the sort's grid and forces rebuilds
    b.particle(sphere(
        Vec3::new(0.0, 0.5 * width, 20e-3),
        Vec3::new(-1.0, 0.0, 0.0),
        Vec3::zeros(),
        g,
    ));
    b.spatial_sort(sort);
    b.build().expect("valid")
}

/// Bits of each bead's state, by id.
fn by_id(sim: &Simulation) -> Vec<(u64, Vec<u64>)> {
    let p = &sim.world().particles;
    let mut out: Vec<(u64, Vec<u64>)> = (0..p.len())
        .map(|i| {
            let bits = [
                p.pos.get(i),
                p.vel.get(i),
                p.omega.get(i),
                p.force.get(i),
                p.torque.get(i),
            ]
            .iter()
            .flat_map(|v| v.iter().map(|c| c.to_bits()).collect::<Vec<_>>())
            .collect();
            (p.id[i], bits)
        })
        .collect();
    out.sort_by_key(|(id, _)| *id);
    out
}

#[test]
fn renumbering_keeps_every_bit_of_a_loaded_contact() {
    let mut sorted = squeezed(true);
    let mut plain = squeezed(false);
    let (mut flips, mut last) = (0, None);
    for _ in 0..300 {
        sorted.run_steps(10).expect("runs");
        plain.run_steps(10).expect("runs");
        let ids = &sorted.world().particles.id;
        let a_first = ids.iter().position(|&i| i == 0) < ids.iter().position(|&i| i == 1);
        assert_eq!(sorted.contact_counts().0, 1, "A and B keep touching");
        if last.is_some_and(|l| l != a_first) {
            flips += 1;
        }
        last = Some(a_first);
        assert_eq!(
            by_id(&sorted),
            by_id(&plain),
            "at step {}",
            sorted.world().step
        );
    }
    // the swap happened early, with the spring loaded (the beads press apart along x and
    // friction holds them), and the runs agreed for long after it
    assert_eq!(flips, 1, "A and B swapped {flips} times");
    assert_eq!(sorted.world().particles.id, [2, 1, 0]);
    let p = &plain.world().particles;
    assert_eq!(p.id[..2], [0, 1], "the plain run keeps insertion order");
    assert!(
        p.vel.get(0).norm() < 1e-3 && p.vel.get(1).norm() < 1e-3,
        "the contact sticks"
    );
}
