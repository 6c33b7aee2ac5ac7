//! A running simulation: the world, the contact model, each stage's own state, and the
//! step, which calls the stages in order (see [`crate::stages`] for what each does):
//! exchange, first half, wall motion, neighbour search, pair contacts, wall contacts,
//! body forces, state check, observers.

use crate::checkpoint::State;
use crate::error::SimError;
use crate::hooks::{BodyForce, Observer};
use crate::insertion::Inserter;
use crate::physics::contact::kernel::{Generic, Kernel};
use crate::physics::contact::{ContactModel, PartContext};
use crate::physics::timestep::ResolvedStep;
use crate::speed::floor_lists::WallLists;
use crate::speed::pool::{StageParts, STAGE_FIRST, STAGE_PAIRS, STAGE_WALLS};
use crate::speed::threads::Threads;
use crate::stages::exchange::Exchange;
use crate::stages::first_half::Moved;
use crate::stages::neighbor_search::{NeighborSearch, Touches};
use crate::stages::pair_contacts::{self, PairContacts};
use crate::stages::state_check::{self, Limits, Worst};
use crate::stages::wall_contacts::{self, Found, WallContacts, WallInputs};
use crate::stages::{body_forces, first_half, wall_motion, Stage, StageTimers};
use crate::world::World;
use crate::Vec3;
use std::sync::Arc;
use std::time::Instant;

pub use crate::speed::threads::PARALLEL_MIN_PARTICLES;

pub struct Simulation {
    world: World,
    model: Arc<ContactModel>,
    threads: Threads,
    exchange: Exchange,
    /// Each wall body's (displacement, velocity) at the end of the step.
    bodies: Vec<(Vec3, Vec3)>,
    search: NeighborSearch,
    pairs: PairContacts,
    walls: WallContacts,
    body_forces: Vec<Box<dyn BodyForce>>,
    observers: Vec<Box<dyn Observer>>,
    limits: Limits,
    step_info: ResolvedStep,
    timers: StageTimers,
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
        let threads =
            Threads::new(threads).map_err(|e| SimError::invalid("threads", e.to_string()))?;
        let stride = model.history_len();
        Ok(Simulation {
            world,
            model: Arc::new(model),
            threads,
            exchange: Exchange {
                inserters,
                past_sink: None,
            },
            bodies: Vec::new(),
            search: NeighborSearch::new(skin, stride),
            pairs: PairContacts::new(stride),
            walls: WallContacts::new(stride),
            body_forces: Vec::new(),
            observers: Vec::new(),
            limits,
            step_info,
            timers: StageTimers::default(),
        })
    }

    pub(crate) fn set_parallel_min(&mut self, particles: usize) {
        self.threads.parallel_min = particles;
    }

    pub(crate) fn set_wall_lists(&mut self, mode: WallLists) {
        self.search.near.lists = mode;
    }

    pub(crate) fn set_spatial_sort(&mut self, on: bool) {
        self.search.spatial_sort = on && self.model.can_mirror();
    }

    pub(crate) fn set_sleep_pairs(&mut self, on: bool) {
        self.pairs.sleep = on;
    }

    pub(crate) fn set_cull_walls(&mut self, on: bool) {
        self.search.near.cull = on;
        // the sets are made again for the new setting at the next step
        self.search.near.clear();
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
            neighbors: self.search.list.clone(),
            pair_history: self.pairs.hist.clone(),
            wall_history: self.walls.to_history(),
            inserters: self.exchange.inserters.clone(),
        }
    }

    /// Restores a state saved from a simulation built from the same set-up; the run then
    /// continues bit for bit as if it had never stopped.
    pub fn restore_state(&mut self, s: State) -> Result<(), SimError> {
        s.check_fits(
            self.world.dt,
            self.world.bodies.len(),
            &self.exchange.inserters,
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
        // The skin is this build's (a speed setting: results do not depend on when the
        // list is rebuilt), so a saved list of another skin is rebuilt at the next step,
        // its pairs' history carried over.
        let list = &mut self.search.list;
        let skin = list.skin;
        *list = s.neighbors;
        if list.skin != skin {
            list.skin = skin;
            list.invalidate();
        }
        self.pairs.hist = s.pair_history;
        // in key order, whichever order the saving build kept them in
        let mut walls = s.wall_history;
        walls.sort();
        self.walls.set(walls);
        self.exchange.inserters = s.inserters;
        self.search.pairs_dirty = true;
        self.exchange.past_sink = None;
        Ok(())
    }

    pub fn world(&self) -> &World {
        &self.world
    }

    /// Direct access, e.g. to set up a test state; the neighbour list is rebuilt.
    pub fn world_mut(&mut self) -> &mut World {
        self.search.list.invalidate();
        self.search.pairs_dirty = true;
        self.exchange.past_sink = None;
        self.walls.forget_walls();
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

    /// Starts the stage times and the threads' part times ([`Simulation::thread_parts`])
    /// from zero.
    pub fn reset_timers(&mut self) {
        self.timers.reset();
        self.threads.pool.reset_parts();
    }

    /// For each stage split among the threads (the first half, the pair contacts and the
    /// wall contacts), how many steps split it and the time each thread's part took,
    /// since the simulation was built or its timers reset. The stage's own time
    /// ([`Simulation::timers`]) is the slowest part's plus the hand-off; on one thread,
    /// or in steps taken on one, nothing is added here.
    pub fn thread_parts(&self) -> Vec<(Stage, StageParts)> {
        let parts = self.threads.pool.parts();
        [
            (Stage::FirstHalf, STAGE_FIRST),
            (Stage::PairContacts, STAGE_PAIRS),
            (Stage::WallContacts, STAGE_WALLS),
        ]
        .into_iter()
        .map(|(stage, k)| (stage, parts.get(k).cloned().unwrap_or_default()))
        .collect()
    }

    pub fn threads(&self) -> usize {
        self.threads.pool.threads()
    }

    /// Steps this simulation has taken since it was built or restored (a checkpoint does
    /// not keep the count) on one thread although it has several, because
    /// the workers were often found not running (more runnable threads than cores, or
    /// cores taken away by the host): what explains a many-thread run as slow as one.
    pub fn crowded_steps(&self) -> u64 {
        self.threads.crowded_steps()
    }

    pub fn inserters(&self) -> &[Inserter] {
        &self.exchange.inserters
    }

    pub fn neighbor_builds(&self) -> u64 {
        self.search.list.builds
    }

    /// Pairs in the Verlet list (touching or not).
    pub fn listed_pairs(&self) -> usize {
        self.search.list.pairs.len()
    }

    /// Contacts in the last force evaluation: (particle pairs, particle-wall).
    pub fn contact_counts(&self) -> (usize, usize) {
        (self.pairs.touching(), self.walls.len())
    }

    /// Listed pairs asleep after the last step: apart by more than the particles can
    /// have closed since they were last tested (see [`crate::speed::sleeping_pairs`]).
    pub fn sleeping_pairs(&self) -> usize {
        self.pairs.wake.asleep()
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

    /// Runs `n` steps (the pool hot throughout, when there are threads).
    pub fn run_steps(&mut self, n: u64) -> Result<(), SimError> {
        self.on_pool(|s| {
            for _ in 0..n {
                s.step_inner()?;
            }
            Ok(())
        })
    }

    /// Runs until the world time reaches `t` (to within half a step), the pool's
    /// threads kept awake between the split stages throughout.
    pub fn run_until(&mut self, t: f64) -> Result<(), SimError> {
        self.on_pool(|s| {
            while s.world.time + 0.5 * s.world.dt < t {
                s.step_inner()?;
            }
            Ok(())
        })
    }

    /// One time step. Prefer [`Simulation::run_until`] or [`Simulation::run_steps`] for
    /// many steps with threads: between calls the pool's threads may fall asleep.
    pub fn step(&mut self) -> Result<(), SimError> {
        self.on_pool(|s| s.step_inner())
    }

    /// Runs `f` with the pool hot (its threads spinning between stages) when the bed is
    /// large enough to be split. A split stage here lasts a few to tens of microseconds,
    /// less than waking a sleeping thread takes.
    fn on_pool<R>(&mut self, f: impl FnOnce(&mut Self) -> R) -> R {
        if !self
            .threads
            .stretch_pays(self.world.step, self.world.particles.len())
        {
            return f(self);
        }
        let pool = Arc::clone(&self.threads.pool);
        let _hot = pool.stretch();
        f(self)
    }

    /// One step with the model's fused kernel if it has one, else part by part.
    fn step_inner(&mut self) -> Result<(), SimError> {
        let model = Arc::clone(&self.model);
        match model.fused() {
            Some(fused) => self.step_with(fused),
            None => self.step_with(&Generic(&model)),
        }
    }

    /// The step: the stages in order, each timed under its name.
    fn step_with<K: Kernel>(&mut self, kernel: &K) -> Result<(), SimError> {
        let mut t = Instant::now();
        self.timed(Stage::Exchange, &mut t, Self::exchange);
        let (chunks, moved) = self.timed(Stage::FirstHalf, &mut t, Self::first_half);
        self.timed(Stage::WallMotion, &mut t, Self::wall_motion);
        self.timed(Stage::NeighborSearch, &mut t, |s| {
            s.neighbor_search(moved.past_limit)
        });
        let worst = self.timed(Stage::PairContacts, &mut t, |s| {
            s.pair_contacts(kernel, chunks)
        });
        let found = self.timed(Stage::WallContacts, &mut t, |s| s.wall_contacts(kernel));
        let bad = if self.body_forces.is_empty() {
            found.bad
        } else {
            self.timed(Stage::BodyForces, &mut t, Self::body_forces)
        };
        self.world.time += self.world.dt;
        self.world.step += 1;
        self.timed(Stage::StateCheck, &mut t, |s| {
            s.state_check(worst.then(found.worst), bad)
        })?;
        self.timed(Stage::Observers, &mut t, Self::observe);
        self.timers.count_step();
        Ok(())
    }

    /// Runs one stage and adds its time to `stage`'s; `t` is its start, and becomes the
    /// next stage's.
    #[inline(always)]
    fn timed<R>(&mut self, stage: Stage, t: &mut Instant, f: impl FnOnce(&mut Self) -> R) -> R {
        let r = f(self);
        *t = self.timers.add(stage, *t);
        r
    }

    fn exchange(&mut self) {
        let (search, pairs, walls) = (&mut self.search, &mut self.pairs, &mut self.walls);
        self.exchange.run(&mut self.world, search, pairs, walls);
    }

    /// Plans the threads' ranges for this step (rebalancing, crowding), then the first
    /// half over them. Returns the number of ranges and what the drift found.
    fn first_half(&mut self) -> (usize, Moved) {
        let (dt, n) = (self.world.dt, self.world.particles.len());
        let chunks = self.threads.plan(self.world.step, n);
        let th = &self.threads;
        let p = &mut self.world.particles;
        let moved = first_half::run(p, dt, &self.search.list, &th.pool, th.split.bounds());
        self.pairs.advance(moved.fastest(), dt);
        (chunks, moved)
    }

    fn wall_motion(&mut self) {
        let t_end = self.world.time + self.world.dt;
        wall_motion::run(&mut self.world, t_end, &mut self.bodies);
    }

    fn neighbor_search(&mut self, past_limit: bool) {
        let touches = Touches {
            world: &mut self.world,
            pairs: &mut self.pairs,
            walls: &mut self.walls,
            split: &mut self.threads.split,
        };
        self.search
            .run(past_limit, touches, &self.bodies, &self.model);
    }

    fn pair_contacts<K: Kernel>(&mut self, kernel: &K, chunks: usize) -> Worst {
        let physics = pair_contacts::Physics {
            kernel,
            materials: &self.world.materials,
            coefficients: self.model.coefficients(),
            ctx: PartContext { dt: self.world.dt },
        };
        let (th, p) = (&mut self.threads, &mut self.world.particles);
        let (pairs, list) = (&mut self.pairs, &self.search.list.pairs);
        pair_contacts::run(&physics, p, list, pairs, &mut th.split, &th.pool, chunks)
    }

    /// The wall contacts, gravity and (without body forces) the second half kick.
    fn wall_contacts<K: Kernel>(&mut self, kernel: &K) -> Found {
        let (dt, max_speed) = (self.world.dt, self.limits.max_speed);
        let kick = self.body_forces.is_empty();
        let inputs = WallInputs {
            kernel,
            ctx: PartContext { dt },
            materials: &self.world.materials,
            coefficients: self.model.coefficients(),
            walls: &self.world.walls,
            bodies: &self.bodies,
            sinks: &self.world.sinks,
            gravity: self.world.gravity,
            by_wall: &self.search.near.by_wall,
            saw: &self.search.near.floor_lists,
            kick: kick.then_some((0.5 * dt, max_speed * max_speed)),
        };
        let (th, p) = (&self.threads, &mut self.world.particles);
        let found = wall_contacts::run(&inputs, p, &th.pool, th.split.bounds(), &mut self.walls);
        self.exchange.past_sink = Some(found.past_sink);
        found
    }

    /// The body forces and the second half kick after them; whether a particle failed
    /// the quick state check.
    fn body_forces(&mut self) -> bool {
        let w = &mut self.world;
        let t_end = w.time + w.dt;
        body_forces::run(
            &self.body_forces,
            t_end,
            &mut w.particles,
            w.dt,
            self.limits.max_speed,
        )
    }

    fn state_check(&self, worst: Worst, bad: bool) -> Result<(), SimError> {
        state_check::run(
            &self.world,
            worst,
            bad,
            &self.limits,
            self.step_info.fraction,
        )
    }

    fn observe(&mut self) {
        for o in &mut self.observers {
            o.observe(&self.world);
        }
    }
}

#[cfg(test)]
#[path = "simulation_tests.rs"]
mod tests;
