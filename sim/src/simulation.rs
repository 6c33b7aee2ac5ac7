//! A running simulation: the world plus the engine's own state (neighbour list, contact
//! history, scratch, timers, threads), and the step that drives the stages in order:
//! exchange -> integrate (first half) -> wall motion -> neighbour search -> pair contacts
//! -> wall contacts -> body forces -> integrate (second half) -> observers.

use crate::checkpoint::State;
use crate::contact::ContactModel;
use crate::error::SimError;
use crate::gather::{self, Scratch};
use crate::history::{remap_pairs, PairHistory, WallHistory};
use crate::hooks::{BodyForce, Observer};
use crate::insertion::Inserter;
use crate::integrate;
use crate::neighbor::NeighborList;
use crate::pipeline::{Stage, StageTimers};
use crate::sanity::{self, Limits};
use crate::timestep::ResolvedStep;
use crate::world::{Removal, World};
use std::time::Instant;

/// Beds smaller than this step on the calling thread even when threads are given.
pub const PARALLEL_MIN_PARTICLES: usize = 4096;

pub struct Simulation {
    world: World,
    model: ContactModel,
    neighbors: NeighborList,
    pair_hist: PairHistory,
    pair_spare: PairHistory,
    old_pairs: Vec<[u32; 2]>,
    wall_hist: WallHistory,
    scratch: Scratch,
    inserters: Vec<Inserter>,
    body_forces: Vec<Box<dyn BodyForce>>,
    observers: Vec<Box<dyn Observer>>,
    limits: Limits,
    step_info: ResolvedStep,
    timers: StageTimers,
    pool: std::sync::Arc<rayon::ThreadPool>,
}

impl std::fmt::Debug for Simulation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Simulation")
            .field("particles", &self.world.particles.len())
            .field("time", &self.world.time)
            .field("step", &self.world.step)
            .field("model", &self.model.part_names())
            .finish()
    }
}

impl Simulation {
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn new(
        world: World,
        model: ContactModel,
        skin: f64,
        inserters: Vec<Inserter>,
        limits: Limits,
        step_info: ResolvedStep,
        threads: usize,
    ) -> Result<Self, SimError> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.max(1))
            .build()
            .map_err(|e| SimError::invalid("threads", e.to_string()))?;
        let stride = model.history_len();
        Ok(Simulation {
            world,
            model,
            neighbors: NeighborList::new(skin),
            pair_hist: PairHistory::new(stride),
            pair_spare: PairHistory::new(stride),
            old_pairs: Vec::new(),
            wall_hist: WallHistory::new(stride),
            scratch: Scratch::default(),
            inserters,
            body_forces: Vec::new(),
            observers: Vec::new(),
            limits,
            step_info,
            timers: StageTimers::default(),
            pool: std::sync::Arc::new(pool),
        })
    }

    pub(crate) fn set_batch(&mut self, batch: usize) {
        self.scratch.batch = batch;
    }

    /// The complete dynamic state, for a checkpoint.
    pub fn save_state(&self) -> State {
        State {
            particles: self.world.particles.clone(),
            removed: self.world.removed.clone(),
            time: self.world.time,
            step: self.world.step,
            next_id: self.world.next_id,
            dt: self.world.dt,
            bodies: self.world.bodies.iter().map(|b| (b.disp, b.vel)).collect(),
            neighbors: self.neighbors.clone(),
            pair_history: self.pair_hist.clone(),
            wall_history: self.wall_hist.clone(),
            inserters: self.inserters.clone(),
        }
    }

    /// Restores a state saved from a simulation built from the same set-up; the run then
    /// continues bit for bit as if it had never stopped.
    pub fn restore_state(&mut self, s: State) -> Result<(), SimError> {
        s.check_fits(
            self.world.dt,
            self.world.bodies.len(),
            &self.inserters,
            self.model.history_len(),
        )?;
        self.world.particles = s.particles;
        self.world.removed = s.removed;
        self.world.time = s.time;
        self.world.step = s.step;
        self.world.next_id = s.next_id;
        for (b, (d, v)) in self.world.bodies.iter_mut().zip(s.bodies) {
            b.disp = d;
            b.vel = v;
        }
        self.neighbors = s.neighbors;
        self.pair_hist = s.pair_history;
        self.wall_hist = s.wall_history;
        self.inserters = s.inserters;
        Ok(())
    }

    pub fn world(&self) -> &World {
        &self.world
    }

    /// Direct access, e.g. to set up a test state; the neighbour list is rebuilt.
    pub fn world_mut(&mut self) -> &mut World {
        self.neighbors.invalidate();
        &mut self.world
    }

    pub fn model(&self) -> &ContactModel {
        &self.model
    }

    pub fn time_step(&self) -> ResolvedStep {
        self.step_info
    }

    pub fn timers(&self) -> &StageTimers {
        &self.timers
    }

    pub fn reset_timers(&mut self) {
        self.timers.reset();
    }

    pub fn threads(&self) -> usize {
        self.pool.current_num_threads()
    }

    pub fn inserters(&self) -> &[Inserter] {
        &self.inserters
    }

    pub fn neighbor_builds(&self) -> u64 {
        self.neighbors.builds
    }

    /// Contacts in the last force evaluation: (particle pairs, particle-wall).
    pub fn contact_counts(&self) -> (usize, usize) {
        (
            self.pair_hist.touching.iter().filter(|t| **t).count(),
            self.wall_hist.keys.len(),
        )
    }

    pub fn add_body_force(&mut self, f: Box<dyn BodyForce>) {
        self.body_forces.push(f);
    }

    pub fn add_observer(&mut self, o: Box<dyn Observer>) {
        self.observers.push(o);
    }

    /// Takes the observers back (e.g. to read what they measured).
    pub fn take_observers(&mut self) -> Vec<Box<dyn Observer>> {
        std::mem::take(&mut self.observers)
    }

    /// Runs `n` steps.
    pub fn run_steps(&mut self, n: u64) -> Result<(), SimError> {
        for _ in 0..n {
            self.step()?;
        }
        Ok(())
    }

    /// Runs until the world time reaches `t` (to within half a step).
    pub fn run_until(&mut self, t: f64) -> Result<(), SimError> {
        while self.world.time + 0.5 * self.world.dt < t {
            self.step()?;
        }
        Ok(())
    }

    /// One time step. With several threads and a bed large enough to split, the whole
    /// step runs on the pool, so that its workers never spin against a caller thread
    /// doing the serial stages; smaller beds run inline, where waking threads would cost
    /// more than they save (measured: 2.3x slower for the paper's 1500 beads).
    pub fn step(&mut self) -> Result<(), SimError> {
        if self.pool.current_num_threads() > 1
            && self.world.particles.len() >= PARALLEL_MIN_PARTICLES
        {
            let pool = std::sync::Arc::clone(&self.pool);
            pool.install(|| self.step_inner())
        } else {
            self.step_inner()
        }
    }

    fn step_inner(&mut self) -> Result<(), SimError> {
        let mut t = Instant::now();
        self.exchange();
        t = self.timers.add(Stage::Exchange, t);

        let dt = self.world.dt;
        integrate::first_half(&mut self.world.particles, dt);
        t = self.timers.add(Stage::IntegrateFirst, t);

        let t_new = self.world.time + dt;
        self.world.move_bodies(t_new);
        t = self.timers.add(Stage::WallMotion, t);

        if self.neighbors.needs_rebuild(&self.world.particles.pos) {
            self.old_pairs.clear();
            self.old_pairs.extend_from_slice(&self.neighbors.pairs);
            self.neighbors
                .build(&self.world.particles.pos, &self.world.particles.radius);
            self.pair_hist
                .carry(&self.old_pairs, &self.neighbors.pairs, &mut self.pair_spare);
        }
        t = self.timers.add(Stage::NeighborSearch, t);

        gather::clear_forces(&mut self.world);
        self.scratch.worst_overlap = (0.0, 0);
        gather::pair_contacts(
            &mut self.world,
            &self.neighbors.pairs,
            &mut self.pair_hist,
            &self.model,
            &mut self.scratch,
            &self.pool,
        );
        t = self.timers.add(Stage::PairContacts, t);
        gather::wall_contacts(
            &mut self.world,
            &mut self.wall_hist,
            &self.model,
            &mut self.scratch,
            &self.pool,
        );
        t = self.timers.add(Stage::WallContacts, t);

        let g = self.world.gravity;
        let p = &mut self.world.particles;
        for i in 0..p.len() {
            p.force[i] += g * p.mass[i];
        }
        for f in &self.body_forces {
            f.apply(t_new, &mut self.world.particles);
        }
        t = self.timers.add(Stage::BodyForces, t);

        let bad = integrate::second_half(&mut self.world.particles, dt, self.limits.max_speed);
        self.world.time = t_new;
        self.world.step += 1;
        let (worst, id) = self.scratch.worst_overlap;
        if worst > self.limits.max_overlap_fraction {
            return Err(sanity::overlap_error(
                &self.world,
                id,
                worst,
                self.step_info.fraction,
            ));
        }
        if bad.is_some() {
            sanity::check_state(&self.world, &self.limits, self.step_info.fraction)?;
        }
        t = self.timers.add(Stage::IntegrateSecond, t);

        for o in &mut self.observers {
            o.observe(&self.world);
        }
        self.timers.add(Stage::Observers, t);
        self.timers.count_step();
        Ok(())
    }

    /// Takes out particles past the sinks, then inserts the batches due.
    fn exchange(&mut self) {
        let w = &mut self.world;
        if !w.sinks.is_empty() {
            let p = &w.particles;
            let mut remove: Option<Vec<bool>> = None;
            for i in 0..p.len() {
                for (k, s) in w.sinks.iter().enumerate() {
                    let local = p.pos[i] - w.bodies[s.body].disp;
                    if local.dot(&s.axis) > s.beyond + p.radius[i] {
                        remove.get_or_insert_with(|| vec![false; p.len()])[i] = true;
                        w.removed.push(Removal {
                            id: p.id[i],
                            time: w.time,
                            sink: k,
                        });
                        break;
                    }
                }
            }
            if let Some(mask) = remove {
                let map = w.particles.retain_mask(&mask);
                remap_pairs(&mut self.neighbors.pairs, &mut self.pair_hist, &map);
                self.wall_hist.remap(&map);
                self.neighbors.invalidate();
            }
        }
        let mut added = 0;
        for ins in &mut self.inserters {
            let density = w
                .materials
                .material(ins.spec.material)
                .map_or(0.0, |m| m.density);
            added += ins.run(w.time, &mut w.particles, density, w.gravity, &mut w.next_id);
        }
        if added > 0 {
            self.neighbors.invalidate();
        }
    }
}
