//! The seed paper's vibrating-trough case as an engine set-up: a validated config turned
//! into SI units and a [`sim::Simulation`] (materials, the finned trough on a vibrating
//! body, the inclined gravity, the fill, the discharge sink at the open end).

use crate::config::contact::{self, ContactSpec};
use crate::config::SimConfig;
use anyhow::{bail, Context, Result};
use sim::insertion::InsertionSpec;
use sim::physics::contact::PartParams;
use sim::physics::motion::{CrossAxis, Harmonic, HarmonicTerm, Tabulated, WallMotion};
use sim::physics::timestep::TimeStep;
use sim::physics::wall::Trough;
use sim::world::Sink;
use sim::{Simulation, SimulationBuilder, Vec3};

const MM: f64 = 1e-3;
/// Standard gravity (m/s^2), as the peer inputs use.
pub const G: f64 = 9.81;
/// How far below the tooth valleys a bead's centre must be to count as fallen off the
/// open end (m): the peer's simulation box ends 2 mm below them.
pub const FALL_DEPTH: f64 = 2e-3;

/// Why `contact.side_walls` is refused with `trough.mesh_stl`.
pub(crate) const MESH_HAS_NO_SIDES: &str = "a trough mesh (trough.mesh_stl) is one wall, \
     with no side walls or cover to give other values; leave side_walls out, or use the \
     built-in trough";

/// A built case and what the runner needs to know about it.
#[derive(Debug)]
pub struct Scenario {
    pub sim: Simulation,
    pub trough: Trough,
    /// World time at which the drive starts (end of the fill).
    pub vibration_start: f64,
    pub end_time: f64,
    pub n_total: usize,
    pub bead_diameter: f64,
    /// Index of the discharge sink (past the open end).
    pub discharge_sink: usize,
    /// Index of the sink below the floor: a bead that rolled off the open end too slowly
    /// to clear the edge falls there, and the inclined gravity would carry it back under
    /// the trough for ever; it is discharged too (as the peer code's box loses it).
    pub fall_sink: usize,
    pub gravity: Vec3,
}

/// The gravity of a trough inclined `deg` degrees uphill along +x.
pub fn inclined_gravity(deg: f64) -> Vec3 {
    inclined_gravity_of(deg, G)
}

/// The gravity `g` (m/s^2) of a trough inclined `deg` degrees uphill along +x.
pub fn inclined_gravity_of(deg: f64, g: f64) -> Vec3 {
    let th = deg.to_radians();
    Vec3::new(-g * th.sin(), 0.0, -g * th.cos())
}

/// The gravity of a config's trough: `environment.gravity_m_s2` (9.81 by default),
/// tilted by the inclination.
pub fn gravity_of(c: &SimConfig) -> Vec3 {
    inclined_gravity_of(c.trough.inclination_deg, crate::config::gravity_m_s2(c))
}

impl Scenario {
    /// Beads discharged so far: past the open end, or fallen off it.
    pub fn discharged(&self) -> usize {
        let w = self.sim.world();
        w.removed_by(self.discharge_sink) + w.removed_by(self.fall_sink)
    }
}

/// Builds the simulation of a validated config.
pub fn build(c: &SimConfig) -> Result<Scenario> {
    let (mut b, glass) = builder(c)?;
    let d = c.particles.diameter_mm * MM;
    let f = &c.fill;
    let ry = f.region_y_mm.unwrap_or([0.0, c.trough.width_mm]);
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
    finish(c, b, f.count)
}

/// The trough geometry of a config, in SI units.
pub fn trough_of(c: &SimConfig) -> Trough {
    let tr = &c.trough;
    Trough {
        length: tr.length_mm * MM,
        width: tr.width_mm * MM,
        asperity_height: tr.h_mm(c.particles.diameter_mm) * MM,
        tan_alpha: tr.tan_a(),
        tan_beta: tr.tan_b(),
        cover_height: tr.cover_height_mm * MM,
    }
}

/// Builds the simulation from a builder that already has its beads (or their inserter).
pub fn finish(c: &SimConfig, b: SimulationBuilder, n_total: usize) -> Result<Scenario> {
    let mut sim = b.build().context("building the simulation")?;
    for (k, e) in c.effects.iter().enumerate() {
        let params: PartParams = e.params.clone().into_iter().collect();
        let effect = sim::physics::effects::build(&e.name, &params)
            .with_context(|| format!("effects[{k}]"))?;
        sim.add_body_force(effect);
    }
    Ok(Scenario {
        sim,
        trough: trough_of(c),
        vibration_start: c.time.generation_s,
        end_time: c.time.generation_s + c.time.vibration_s,
        n_total,
        bead_diameter: c.particles.diameter_mm * MM,
        discharge_sink: 0,
        fall_sink: 1,
        gravity: gravity_of(c),
    })
}

/// Everything of the case but the beads: materials, model, trough, drive, sink, time
/// step. Returns the builder and the beads' material.
pub fn builder(c: &SimConfig) -> Result<(SimulationBuilder, sim::physics::material::MaterialId)> {
    let mut b = SimulationBuilder::new();
    let (particle, wall) = contact::materials(c);
    let (glass, resin) = (b.material(particle), b.material(wall));
    // the parts and the pair values as the config gives them, the pair classes mapped
    // to the material pairs (`_pp`: glass on glass, `_pw`: glass on the walls' resin)
    let k = ContactSpec::of(&c.contact)?;
    k.set_pairs(
        |x, y, v| {
            b.pair(x, y, v);
        },
        glass,
        resin,
    );
    // with `contact.side_walls`, the side walls and the cover in a material of their own
    let sides = k.side.is_some().then(|| b.material(wall));
    if let Some(sides) = sides {
        k.set_side_pairs(
            |x, y, v| {
                b.pair(x, y, v);
            },
            glass,
            resin,
            sides,
        );
    }
    b.model(k.model);
    b.gravity(gravity_of(c));

    let start = c.time.generation_s;
    let drive = drive_motion(c, start)?;
    let body = b.body("trough", drive);
    let trough = trough_of(c);
    match &c.trough.mesh_stl {
        None => {
            let mut walls = trough.walls(resin, body).context("trough")?;
            if let Some(sides) = sides {
                for w in walls.iter_mut() {
                    if Trough::SIDES_AND_COVER.contains(&w.name.as_str()) {
                        w.material = sides;
                    }
                }
            }
            b.walls(walls);
        }
        Some(_) if sides.is_some() => bail!("contact.side_walls: {MESH_HAS_NO_SIDES}"),
        Some(path) => {
            let tris =
                crate::geometry::stl::read_stl(std::path::Path::new(path), c.trough.mesh_scale_m)
                    .with_context(|| format!("trough.mesh_stl = {path}"))?;
            let tris: Vec<[Vec3; 3]> = tris
                .into_iter()
                .map(|t| t.map(|v| Vec3::new(v[0], v[1], v[2])))
                .collect();
            let mesh = sim::physics::wall::Mesh::new(tris, c.particles.diameter_mm * MM)
                .with_context(|| format!("trough.mesh_stl = {path}"))?;
            b.wall(sim::physics::wall::Wall {
                name: "trough_mesh".into(),
                shape: sim::physics::wall::Shape::Mesh(mesh),
                material: resin,
                body,
            });
        }
    }
    b.sink(Sink {
        name: "discharge".into(),
        body,
        axis: Vec3::x(),
        beyond: trough.length,
    });
    // Centres more than FALL_DEPTH below the valleys: the trough is closed but at its
    // open end, so a bead there has left through it.
    b.sink(Sink {
        name: "fell off the end".into(),
        body,
        axis: -Vec3::z(),
        beyond: FALL_DEPTH - 0.5 * c.particles.diameter_mm * MM,
    });

    b.time_step(match (c.time.dt_s, c.time.rayleigh_fraction) {
        (Some(dt), _) => TimeStep::Fixed(dt),
        (None, Some(f)) => TimeStep::RayleighFraction(f),
        (None, None) => TimeStep::RayleighFraction(0.25),
    });
    b.threads(c.run.threads);
    Ok((b, glass))
}

/// The trough's motion from the drive's start: the commanded sine, or the motion file
/// (the twin's reconstruction of a measured motion) when the config names one; with
/// `drive.cross_axis` (a fraction not 0), that motion with its delayed copies along the
/// floor's normal and across the trough ([`CrossAxis`]).
fn drive_motion(c: &SimConfig, start: f64) -> Result<Box<dyn WallMotion>> {
    let axial = axial_motion(c, start)?;
    match &c.drive.cross_axis {
        Some(x) if x.normal_fraction != 0.0 || x.lateral_fraction != 0.0 => {
            let delay = x.phase_deg / 360.0 / c.drive.frequency_hz;
            let m = CrossAxis::new(axial, x.normal_fraction, x.lateral_fraction, delay)
                .context("drive.cross_axis")?;
            Ok(Box::new(m))
        }
        _ => Ok(axial),
    }
}

/// The drive's motion along the trough's axis.
fn axial_motion(c: &SimConfig, start: f64) -> Result<Box<dyn WallMotion>> {
    if let Some(path) = &c.drive.motion_csv {
        let nodes = crate::twin::motion_file::read(std::path::Path::new(path))
            .with_context(|| format!("drive.motion_csv = {path}"))?;
        let m = Tabulated::new(Vec3::x(), start, nodes.t, nodes.x, nodes.v, path)
            .with_context(|| format!("drive.motion_csv = {path}"))?;
        return Ok(Box::new(m));
    }
    let drive = Harmonic::new(
        start,
        vec![HarmonicTerm {
            axis: Vec3::x(),
            amplitude: c.drive.amplitude_mm * MM,
            frequency: c.drive.frequency_hz,
            phase: c.drive.phase_deg.to_radians(),
        }],
    )
    .context("drive")?;
    Ok(Box::new(drive))
}

#[cfg(test)]
mod tests;
