//! Builds a [`Simulation`] from parts, checking everything once: materials and pairs,
//! the contact model, the time step against the Rayleigh time, insertion regions.

use crate::error::SimError;
use crate::insertion::{Inserter, InsertionSpec};
use crate::particles::{NewParticle, Particles};
use crate::physics::contact::{ContactModel, ModelSpec};
use crate::physics::material::{Material, MaterialId, MaterialTable, PairValues};
use crate::physics::motion::{Fixed, WallMotion};
use crate::physics::timestep::{self, ResolvedStep, TimeStep};
use crate::physics::wall::Wall;
use crate::simulation::Simulation;
use crate::speed::floor_lists::WallLists;
use crate::stages::state_check::Limits;
use crate::world::{Sink, WallBody, World};
use crate::Vec3;

#[derive(Debug)]
pub struct SimulationBuilder {
    materials: MaterialTable,
    bodies: Vec<WallBody>,
    walls: Vec<Wall>,
    particles: Vec<NewParticle>,
    inserters: Vec<InsertionSpec>,
    sinks: Vec<Sink>,
    gravity: Vec3,
    time_step: TimeStep,
    model: ModelSpec,
    skin: Option<f64>,
    threads: usize,
    parallel_min: Option<usize>,
    fused: bool,
    spatial_sort: bool,
    wall_lists: WallLists,
    limits: Limits,
}

impl Default for SimulationBuilder {
    fn default() -> Self {
        Self::new()
    }
}

impl SimulationBuilder {
    /// An empty world with body 0, the fixed ground.
    pub fn new() -> Self {
        SimulationBuilder {
            materials: MaterialTable::default(),
            bodies: vec![WallBody {
                name: "ground".into(),
                motion: Box::new(Fixed),
                disp: Vec3::zeros(),
                vel: Vec3::zeros(),
            }],
            walls: Vec::new(),
            particles: Vec::new(),
            inserters: Vec::new(),
            sinks: Vec::new(),
            gravity: Vec3::new(0.0, 0.0, -9.81),
            time_step: TimeStep::RayleighFraction(0.25),
            model: ModelSpec::default(),
            skin: None,
            threads: 1,
            parallel_min: None,
            fused: true,
            spatial_sort: true,
            wall_lists: WallLists::Auto,
            limits: Limits::default(),
        }
    }

    pub fn material(&mut self, m: Material) -> MaterialId {
        self.materials.add(m)
    }

    /// Sets the values of a material pair (restitution, friction, ...: what the model's
    /// parts take per pair; a [`crate::physics::material::PairCoefficients`] gives the
    /// seed paper's three).
    pub fn pair(&mut self, a: MaterialId, b: MaterialId, v: impl Into<PairValues>) -> &mut Self {
        self.materials.set_pair(a, b, v);
        self
    }

    /// Adds a moving body; returns its index for walls and sinks.
    pub fn body(&mut self, name: &str, motion: Box<dyn WallMotion>) -> usize {
        self.bodies.push(WallBody {
            name: name.into(),
            disp: motion.displacement(0.0),
            vel: motion.velocity(0.0),
            motion,
        });
        self.bodies.len() - 1
    }

    pub fn wall(&mut self, w: Wall) -> &mut Self {
        self.walls.push(w);
        self
    }

    pub fn walls(&mut self, w: impl IntoIterator<Item = Wall>) -> &mut Self {
        self.walls.extend(w);
        self
    }

    pub fn particle(&mut self, p: NewParticle) -> &mut Self {
        self.particles.push(p);
        self
    }

    pub fn insertion(&mut self, s: InsertionSpec) -> &mut Self {
        self.inserters.push(s);
        self
    }

    pub fn sink(&mut self, s: Sink) -> &mut Self {
        self.sinks.push(s);
        self
    }

    pub fn gravity(&mut self, g: Vec3) -> &mut Self {
        self.gravity = g;
        self
    }

    pub fn time_step(&mut self, t: TimeStep) -> &mut Self {
        self.time_step = t;
        self
    }

    pub fn model(&mut self, m: ModelSpec) -> &mut Self {
        self.model = m;
        self
    }

    /// Verlet skin (m); default 0.4 of the largest radius.
    pub fn skin(&mut self, s: f64) -> &mut Self {
        self.skin = Some(s);
        self
    }

    pub fn threads(&mut self, n: usize) -> &mut Self {
        self.threads = n;
        self
    }

    /// Beds of at least `n` particles are split among the threads (default
    /// [`PARALLEL_MIN_PARTICLES`]); smaller ones step on one. A small value here splits
    /// beds too small to pay for it (tests of the parallel path). Results do not depend
    /// on it.
    ///
    /// [`PARALLEL_MIN_PARTICLES`]: crate::simulation::PARALLEL_MIN_PARTICLES
    pub fn parallel_min_particles(&mut self, n: usize) -> &mut Self {
        self.parallel_min = Some(n);
        self
    }

    /// Whether to take the engine's short cuts (default): a fused kernel for a model that
    /// has one, looking only at the walls a particle can reach, and not testing pairs too
    /// far apart to touch yet ([`crate::speed::sleeping_pairs`]). Off, every model runs
    /// part by part, every wall is asked about every particle and every listed pair is
    /// tested. Results are the same bits either way; this is for checking that, and for
    /// profiling.
    pub fn short_cuts(&mut self, on: bool) -> &mut Self {
        self.fused = on;
        self
    }

    /// When to test sawtooth floors through per-particle segment lists (default: where
    /// few particles near a floor touch it; see
    /// [`crate::speed::floor_lists::WallLists`]). Results are the same bits either way;
    /// this is for checking that, and for profiling.
    pub fn wall_lists(&mut self, mode: WallLists) -> &mut Self {
        self.wall_lists = mode;
        self
    }

    /// Whether to renumber the particles in space order at each neighbour-list rebuild
    /// (default on; see [`crate::speed::reorder`]). It changes the order forces are
    /// summed in, so results differ from an unsorted run in the last bits; it is the same
    /// on any number of threads and across a resume either way. A model with a part that
    /// cannot mirror its history is never renumbered.
    pub fn spatial_sort(&mut self, on: bool) -> &mut Self {
        self.spatial_sort = on;
        self
    }

    pub fn limits(&mut self, l: Limits) -> &mut Self {
        self.limits = l;
        self
    }

    /// Checks everything and builds the simulation.
    pub fn build(self) -> Result<Simulation, SimError> {
        let materials = self.materials;
        let mut model = ContactModel::build(&self.model, &materials)?;
        if !self.fused {
            model = model.unfused();
        }
        let mat = |id: MaterialId, field: &str| {
            materials
                .material(id)
                .copied()
                .ok_or_else(|| SimError::invalid(field, format!("no material {id}")))
        };
        let mut radii = Vec::new();
        for (k, p) in self.particles.iter().enumerate() {
            if !(p.radius > 0.0 && p.radius.is_finite()) {
                return Err(SimError::invalid(
                    format!("particles[{k}].radius"),
                    "must be > 0",
                ));
            }
            radii.push((
                p.radius,
                mat(p.material, &format!("particles[{k}].material"))?,
            ));
        }
        for (k, s) in self.inserters.iter().enumerate() {
            s.validate()?;
            // an inserter's smallest size sets its Rayleigh time, its largest the skin
            let m = mat(s.material, &format!("insertion[{k}].material"))?;
            radii.push((s.radius_min(), m));
            if s.radius_spread > 0.0 {
                radii.push((s.radius_max(), m));
            }
        }
        for w in &self.walls {
            mat(w.material, &format!("walls.{}.material", w.name))?;
            if w.body >= self.bodies.len() {
                return Err(SimError::invalid(
                    format!("walls.{}.body", w.name),
                    "no such body",
                ));
            }
        }
        for s in &self.sinks {
            if s.body >= self.bodies.len() {
                return Err(SimError::invalid(
                    format!("sinks.{}.body", s.name),
                    "no such body",
                ));
            }
        }
        let step: ResolvedStep = timestep::resolve(self.time_step, radii.iter().copied())?;
        let rmax = radii.iter().map(|(r, _)| *r).fold(0.0, f64::max);
        let skin = self.skin.unwrap_or(0.4 * rmax);
        if !(skin > 0.0 && skin.is_finite()) {
            return Err(SimError::invalid("neighbor.skin", "must be > 0"));
        }
        let mut particles = Particles::default();
        for (k, p) in self.particles.iter().enumerate() {
            let density = mat(p.material, "particles.material")?.density;
            particles.push(k as u64, p, density);
        }
        let inserters = self
            .inserters
            .into_iter()
            .map(Inserter::new)
            .collect::<Result<Vec<_>, _>>()?;
        let world = World {
            next_id: particles.len() as u64,
            particles,
            materials,
            walls: self.walls,
            bodies: self.bodies,
            gravity: self.gravity,
            sinks: self.sinks,
            removed: Vec::new(),
            dt: step.dt,
            time: 0.0,
            step: 0,
        };
        let mut sim = Simulation::new(
            world,
            model,
            skin,
            inserters,
            self.limits,
            step,
            self.threads,
        )?;
        if let Some(n) = self.parallel_min {
            sim.set_parallel_min(n);
        }
        sim.set_cull_walls(self.fused);
        sim.set_sleep_pairs(self.fused);
        sim.set_spatial_sort(self.spatial_sort);
        sim.set_wall_lists(self.wall_lists);
        Ok(sim)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::material::PairCoefficients;
    use crate::physics::timestep::rayleigh_time;

    /// A fill of beads of radius 0.25 mm, spread `spread`, with step `step`.
    fn fill(spread: f64, step: TimeStep) -> Result<Simulation, SimError> {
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
        b.insertion(InsertionSpec {
            region_lo: Vec3::zeros(),
            region_hi: Vec3::repeat(0.01),
            count: 10,
            rate: 1000.0,
            start: 0.0,
            interval: 0.01,
            radius: 0.25e-3,
            radius_spread: spread,
            material: g,
            velocity: Vec3::zeros(),
            seed: 1,
            attempts: 100,
        });
        b.time_step(step);
        b.build()
    }

    #[test]
    fn a_spread_fill_takes_its_step_from_the_smallest_size() {
        let glass = Material::from_shear_modulus(2468.0, 5e7, 0.23);
        let sim = fill(0.2, TimeStep::RayleighFraction(0.25)).expect("builds");
        let t_small = rayleigh_time(0.8 * 0.25e-3, &glass);
        assert!((sim.time_step().dt - 0.25 * t_small).abs() < 1e-12 * t_small);
        // a step inside the one-size Rayleigh time but past the smallest bead's
        let dt = 0.9 * rayleigh_time(0.25e-3, &glass);
        assert!(dt > t_small);
        fill(0.0, TimeStep::Fixed(dt)).expect("fits one size");
        let err = fill(0.2, TimeStep::Fixed(dt)).expect_err("too big for the small ones");
        assert!(matches!(err, SimError::TimeStepTooLarge { .. }), "{err}");
    }
}
