//! The angle-of-repose test of the seed paper (§3.2, Fig. 8) as a host scenario beside
//! the trough case: (a) a hopper stands on a horizontal floor, (b) it is filled with a
//! given volume of beads, (c) it is hoisted slowly until they have all run out, (d) the
//! angle of the pile is measured ([`crate::measures::repose`]).
//!
//! A config with `[hopper]` ([`crate::config::hopper`]) is this test. The world: the
//! floor, a plane at z = 0 of the walls' material, on the ground; the hopper, a
//! triangle mesh ([`funnel`]) on a body that rests with its lower rim on the floor
//! through the fill (`time.generation_s`) and then rises at `lift_speed_mm_s` by
//! `lift_height_mm` ([`sim::physics::motion::Linear`]); gravity straight down,
//! `environment.gravity_m_s2`. The contact set is the config's, particle-wall values for
//! both the floor and the hopper (the paper takes one friction for every pair).
//!
//! [`run`] runs it and writes `config.toml`, `timeseries.csv` (one row per record step:
//! time from the lift's start, the hopper's lift, beads inside the hopper, the pile's
//! height, the beads' mean speed), `pile.csv` (every bead's final position),
//! `flanks.csv` (the surface points each sector's line was fitted to, and the line) and
//! `summary.json` (the angle, its spread over the sectors, each sector's angle, the
//! pile's height, when the hopper emptied). The sweep runs hopper points as it runs
//! trough points (`crate::runner::run_case`).

pub mod funnel;
pub mod run;

use crate::config::contact::{self, ContactSpec};
use crate::config::{HopperSection, SimConfig};
use anyhow::{Context, Result};
use sim::insertion::InsertionSpec;
use sim::physics::contact::PartParams;
use sim::physics::motion::Linear;
use sim::physics::timestep::TimeStep;
use sim::physics::wall::{Mesh, Plane, Shape, Wall};
use sim::{Simulation, SimulationBuilder, Vec3};

const MM: f64 = 1e-3;

/// A built hopper test.
#[derive(Debug)]
pub struct HopperCase {
    pub sim: Simulation,
    pub hopper: HopperSection,
    /// Index of the hopper's body.
    pub body: usize,
    /// World time at which the lift starts (end of the fill).
    pub lift_start: f64,
    pub end_time: f64,
    pub n_total: usize,
    pub bead_radius: f64,
}

/// The hopper section of a config that has one.
pub fn section(c: &SimConfig) -> Result<&HopperSection> {
    c.hopper
        .as_ref()
        .context("not a hopper config: it has no [hopper] table")
}

/// Builds the hopper test of a validated config.
pub fn build(c: &SimConfig) -> Result<HopperCase> {
    let h = section(c)?.clone();
    let mut b = SimulationBuilder::new();
    let (particle, wall) = contact::materials(c);
    let (glass, resin) = (b.material(particle), b.material(wall));
    let k = ContactSpec::of(&c.contact)?;
    k.set_pairs(
        |x, y, v| {
            b.pair(x, y, v);
        },
        glass,
        resin,
    );
    b.model(k.model);
    b.gravity(Vec3::new(0.0, 0.0, -crate::config::gravity_m_s2(c)));
    b.wall(Wall {
        name: "floor".into(),
        shape: Shape::Plane(Plane::new(Vec3::zeros(), Vec3::z())),
        material: resin,
        body: 0,
    });
    let lift_start = c.time.generation_s;
    let lift = Linear::new(
        lift_start,
        lift_start + h.lift_s(),
        Vec3::new(0.0, 0.0, h.lift_speed_mm_s * MM),
    )
    .context("hopper lift")?;
    let body = b.body("hopper", Box::new(lift));
    let d = c.particles.diameter_mm * MM;
    let mesh = Mesh::new(funnel::triangles(&h), d).context("hopper mesh")?;
    b.wall(Wall {
        name: "hopper".into(),
        shape: Shape::Mesh(mesh),
        material: resin,
        body,
    });
    let f = &c.fill;
    let half = 0.5 * h.top_diameter_mm;
    let ry = f.region_y_mm.unwrap_or([-half, half]);
    let v = f.initial_velocity_mm_s;
    b.insertion(InsertionSpec {
        region_lo: Vec3::new(f.region_x_mm[0], ry[0], f.region_z_mm[0]) * MM,
        region_hi: Vec3::new(f.region_x_mm[1], ry[1], f.region_z_mm[1]) * MM,
        count: f.count,
        rate: f.rate_per_s,
        start: 0.0,
        interval: f.batch_interval_s,
        radius: 0.5 * d,
        radius_spread: f.diameter_spread,
        material: glass,
        velocity: Vec3::new(v[0], v[1], v[2]) * MM,
        seed: c.run.seed,
        attempts: 10_000,
    });
    b.time_step(match (c.time.dt_s, c.time.rayleigh_fraction) {
        (Some(dt), _) => TimeStep::Fixed(dt),
        (None, Some(f)) => TimeStep::RayleighFraction(f),
        (None, None) => TimeStep::RayleighFraction(0.25),
    });
    b.threads(c.run.threads);
    let mut sim = b.build().context("building the hopper test")?;
    for (k, e) in c.effects.iter().enumerate() {
        let params: PartParams = e.params.clone().into_iter().collect();
        let effect = sim::physics::effects::build(&e.name, &params)
            .with_context(|| format!("effects[{k}]"))?;
        sim.add_body_force(effect);
    }
    Ok(HopperCase {
        sim,
        hopper: h,
        body,
        lift_start,
        end_time: c.time.generation_s + c.time.vibration_s,
        n_total: f.count,
        bead_radius: 0.5 * d,
    })
}

impl HopperCase {
    /// Whether a bead centre `p` (m, world frame) lies inside the hopper as it stands now.
    pub fn inside(&self, p: Vec3) -> bool {
        let lift = self.sim.world().bodies[self.body].disp.z;
        let z = (p.z - lift) / MM;
        z >= 0.0
            && z <= self.hopper.height_mm()
            && p.x.hypot(p.y) / MM < self.hopper.radius_at_mm(z)
    }
}
