//! A running simulation: the world plus the engine's own state (neighbour list, contact
//! history, scratch, timers, threads), and the step that drives the stages in order:
//! exchange -> first kick and drift -> wall motion -> neighbour search -> pair contacts
//! -> one pass per bead (wall contacts, sums, second kick) -> body forces -> state check
//! -> observers.

use crate::checkpoint::State;
use crate::error::SimError;
use crate::hooks::{BodyForce, Observer};
use crate::insertion::Inserter;
use crate::physics::contact::fused::hertz_mindlin_type_a::HertzMindlinTypeA;
use crate::physics::contact::kernel::{Fused, Generic, Kernel};
use crate::physics::contact::{ContactModel, PartContext};
use crate::physics::integrate;
use crate::physics::timestep::ResolvedStep;
use crate::speed::pool::Team;
use crate::speed::reorder;
use crate::speed::split::Split;
use crate::stages::contact_history::{remap_pairs, renumber_pairs, PairHistory};
use crate::stages::neighbor_list::NeighborList;
use crate::stages::pair_contacts::{self, PairInputs};
use crate::stages::state_check::{self, Limits};
use crate::stages::wall_contacts::{self, BeadInputs, ChunkScratch, WallContacts};
use crate::stages::{Stage, StageTimers};
use crate::world::{Removal, World};
use std::time::Instant;

/// Beds smaller than this step on one thread even when threads are given. A step hands
/// work to the team three times (about 1 µs each on this 2-vCPU machine: `cargo run
/// --release -p sim --example handoff`, its 200-round row) and one
/// thread spends some 35 ns per bead per step, so from a few hundred beads on two
/// threads pay: 750 beads ran 1.1-1.35x faster on two (see docs/PERFORMANCE.md,
/// "Threads"). A stretch of steps that starts below it stays on one thread to its end.
pub const PARALLEL_MIN_PARTICLES: usize = 512;

/// Steps between two rebalancings of the threads' shares of the beads.
const REBALANCE_STEPS: u64 = 500;

/// Late starts of a worker's part (see `Team::take_late`) in `REBALANCE_STEPS` steps
/// beyond which the machine is taken as crowded. A late start costs up to a time slice
/// of the scheduler, milliseconds against tens of microseconds a step, so a few are
/// enough; a quiet machine gives about one at the start of each stretch of steps.
const CROWDED_LATE: u64 = 8;

/// Steps run on one thread once the team's workers were found often not running.
const CROWDED_STEPS: u64 = 50_000;

pub struct Simulation {
    world: World,
    model: std::sync::Arc<ContactModel>,
    neighbors: NeighborList,
    pair_hist: PairHistory,
    pair_spare: PairHistory,
    old_pairs: Vec<[u32; 2]>,
    pair_blocks: Vec<Box<crate::physics::contact::kernel::Block>>,
    /// Which listed pairs the pair stage may skip, made again with the list.
    pair_wake: crate::speed::sleeping_pairs::PairWake,
    /// Let pairs sleep (off: every listed pair is tested each step).
    sleep_pairs: bool,
    /// How the beads and the pair list are shared among threads.
    split: Split,
    /// Per parallel stage, each thread's time in it since the last rebalance (s).
    busy: Vec<Vec<f64>>,
    /// The pair list has changed since the near-wall sets and the split were made.
    pairs_dirty: bool,
    /// Per bead, the walls it may touch; made again when `near_dirty` or a body has
    /// moved too far from `near_disp`.
    near: Vec<u32>,
    by_wall: Vec<Vec<u32>>,
    /// The sawtooth walls' segments listed per bead, made with `near`.
    saw_lists: Vec<crate::speed::floor_lists::SawList>,
    wall_lists: crate::speed::floor_lists::WallLists,
    near_disp: Vec<crate::Vec3>,
    near_dirty: bool,
    /// Look only at the walls in `near` (off: every wall for every bead).
    cull_walls: bool,
    /// Renumber the beads in space order at each rebuild (and the model can).
    spatial_sort: bool,
    /// New order, its inverse and the sort's cell counts, reused.
    order: Vec<u32>,
    order_map: Vec<u32>,
    order_cells: Vec<u32>,
    walls: WallContacts,
    bead_scratch: Vec<ChunkScratch>,
    body_state: Vec<(crate::Vec3, crate::Vec3)>,
    /// Whether a bead was past a sink at the end of the last step (None: unknown).
    sink_hint: Option<bool>,
    /// Beds of at least this many beads are split among the threads.
    parallel_min: usize,
    /// Step before which the bed stays on one thread: the machine was found crowded.
    serial_until: u64,
    /// Steps taken on one thread for that reason (see [`Simulation::crowded_steps`]).
    crowded_steps: u64,
    inserters: Vec<Inserter>,
    body_forces: Vec<Box<dyn BodyForce>>,
    observers: Vec<Box<dyn Observer>>,
    limits: Limits,
    step_info: ResolvedStep,
    timers: StageTimers,
    team: std::sync::Arc<Team>,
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
        let team = Team::new(threads).map_err(|e| SimError::invalid("threads", e.to_string()))?;
        let stride = model.history_len();
        Ok(Simulation {
            world,
            model: std::sync::Arc::new(model),
            neighbors: NeighborList::new(skin),
            pair_hist: PairHistory::new(stride),
            pair_spare: PairHistory::new(stride),
            old_pairs: Vec::new(),
            pair_blocks: Vec::new(),
            pair_wake: Default::default(),
            sleep_pairs: true,
            split: Split::default(),
            busy: Vec::new(),
            pairs_dirty: true,
            near: Vec::new(),
            by_wall: Vec::new(),
            saw_lists: Vec::new(),
            wall_lists: crate::speed::floor_lists::WallLists::Auto,
            near_disp: Vec::new(),
            near_dirty: true,
            cull_walls: true,
            spatial_sort: false,
            order: Vec::new(),
            order_map: Vec::new(),
            order_cells: Vec::new(),
            walls: WallContacts::new(stride),
            bead_scratch: Vec::new(),
            body_state: Vec::new(),
            sink_hint: None,
            parallel_min: PARALLEL_MIN_PARTICLES,
            serial_until: 0,
            crowded_steps: 0,
            inserters,
            body_forces: Vec::new(),
            observers: Vec::new(),
            limits,
            step_info,
            timers: StageTimers::default(),
            team: std::sync::Arc::new(team),
        })
    }

    pub(crate) fn set_parallel_min(&mut self, beads: usize) {
        self.parallel_min = beads;
    }

    pub(crate) fn set_wall_lists(&mut self, mode: crate::speed::floor_lists::WallLists) {
        self.wall_lists = mode;
    }

    pub(crate) fn set_spatial_sort(&mut self, on: bool) {
        self.spatial_sort = on && self.model.can_mirror();
    }

    pub(crate) fn set_sleep_pairs(&mut self, on: bool) {
        self.sleep_pairs = on;
    }

    pub(crate) fn set_cull_walls(&mut self, on: bool) {
        self.cull_walls = on;
        // the sets are made again for the new setting at the next step
        self.near.clear();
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
            wall_history: self.walls.to_history(&self.bead_scratch),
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
        // The skin is this build's (a speed setting: results do not depend on when the
        // list is rebuilt), so a saved list of another skin is rebuilt at the next step,
        // its pairs' history carried over.
        let skin = self.neighbors.skin;
        self.neighbors = s.neighbors;
        if self.neighbors.skin != skin {
            self.neighbors.skin = skin;
            self.neighbors.invalidate();
        }
        self.pair_hist = s.pair_history;
        // in key order, whichever order the saving build kept them in
        let mut walls = s.wall_history;
        walls.sort();
        self.walls.set(walls);
        self.inserters = s.inserters;
        self.pairs_dirty = true;
        self.sink_hint = None;
        Ok(())
    }

    pub fn world(&self) -> &World {
        &self.world
    }

    /// Direct access, e.g. to set up a test state; the neighbour list is rebuilt.
    pub fn world_mut(&mut self) -> &mut World {
        self.neighbors.invalidate();
        self.pairs_dirty = true;
        self.sink_hint = None;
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
        self.team.reset_parts();
    }

    /// For each stage split among the threads (the first kick, the pair contacts and the
    /// wall contacts with the second kick), how many steps split it and the time each
    /// thread's part took, since the simulation was built or its timers reset. The
    /// stage's own time ([`Simulation::timers`]) is the slowest part's plus the hand-off;
    /// on one thread, or in steps taken on one, nothing is added here.
    pub fn thread_parts(&self) -> Vec<(Stage, crate::speed::pool::StageParts)> {
        let parts = self.team.parts();
        [
            (Stage::IntegrateFirst, crate::speed::pool::STAGE_FIRST),
            (Stage::PairContacts, crate::speed::pool::STAGE_PAIRS),
            (Stage::WallContacts, crate::speed::pool::STAGE_BEADS),
        ]
        .into_iter()
        .map(|(stage, k)| (stage, parts.get(k).cloned().unwrap_or_default()))
        .collect()
    }

    pub fn threads(&self) -> usize {
        self.team.threads()
    }

    /// Steps this simulation has taken since it was built or restored (a checkpoint does
    /// not keep the count) on one thread although it has several, because
    /// the workers were often found not running (more runnable threads than cores, or
    /// cores taken away by the host): what explains a many-thread run as slow as one.
    pub fn crowded_steps(&self) -> u64 {
        self.crowded_steps
    }

    pub fn inserters(&self) -> &[Inserter] {
        &self.inserters
    }

    pub fn neighbor_builds(&self) -> u64 {
        self.neighbors.builds
    }

    /// Pairs in the Verlet list (touching or not).
    pub fn listed_pairs(&self) -> usize {
        self.neighbors.pairs.len()
    }

    /// Contacts in the last force evaluation: (particle pairs, particle-wall).
    pub fn contact_counts(&self) -> (usize, usize) {
        (
            self.pair_hist.touching.iter().filter(|t| **t).count(),
            self.walls.len(&self.bead_scratch),
        )
    }

    /// Listed pairs asleep after the last step: apart by more than the beads can have
    /// closed since they were last tested (see [`crate::speed::sleeping_pairs`]).
    pub fn sleeping_pairs(&self) -> usize {
        let travel = self.pair_wake.travel;
        self.pair_wake
            .wake
            .iter()
            .filter(|&&w| !crate::speed::sleeping_pairs::awake(travel, w))
            .count()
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

    /// Runs `n` steps (the team hot throughout, when there are threads).
    pub fn run_steps(&mut self, n: u64) -> Result<(), SimError> {
        self.on_team(|s| {
            for _ in 0..n {
                s.step_inner()?;
            }
            Ok(())
        })
    }

    /// Runs until the world time reaches `t` (to within half a step), the team's
    /// threads kept awake between the parallel stages throughout.
    pub fn run_until(&mut self, t: f64) -> Result<(), SimError> {
        self.on_team(|s| {
            while s.world.time + 0.5 * s.world.dt < t {
                s.step_inner()?;
            }
            Ok(())
        })
    }

    /// One time step. Prefer [`Simulation::run_until`] or [`Simulation::run_steps`] for
    /// many steps with threads: between calls the team's threads may fall asleep.
    pub fn step(&mut self) -> Result<(), SimError> {
        self.on_team(|s| s.step_inner())
    }

    /// Runs `f` with the team hot (its threads spinning between stages) when the bed is
    /// large enough to be split. A parallel stage here lasts a few to tens of
    /// microseconds, less than waking a sleeping thread takes.
    fn on_team<R>(&mut self, f: impl FnOnce(&mut Self) -> R) -> R {
        let small = self.world.particles.len() < self.parallel_min;
        let crowded = self.world.step < self.serial_until;
        if self.team.threads() <= 1 || small || crowded || self.team.is_hot() {
            return f(self);
        }
        let team = std::sync::Arc::clone(&self.team);
        let _hot = team.stretch();
        f(self)
    }

    /// Chunks to split the per-bead stages into: one per thread for beds large enough
    /// that splitting pays, within a stretch of steps (results do not depend on it).
    fn chunks(&self, n: usize) -> usize {
        let t = self.team.threads();
        if t > 1 && self.team.is_hot() && n >= self.parallel_min {
            t
        } else {
            1
        }
    }

    fn step_inner(&mut self) -> Result<(), SimError> {
        let model = std::sync::Arc::clone(&self.model);
        match model.fused() {
            Some(Fused::HertzMindlinTypeA) => self.step_with(&HertzMindlinTypeA),
            None => self.step_with(&Generic(&model)),
        }
    }

    fn step_with<K: Kernel>(&mut self, kernel: &K) -> Result<(), SimError> {
        let mut t = Instant::now();
        self.exchange();
        t = self.timers.add(Stage::Exchange, t);

        let dt = self.world.dt;
        let n = self.world.particles.len();
        let mut chunks = self.chunks(n);
        // the threads' shares of the beads follow their measured times
        let rebalance = chunks > 1 && self.world.step.is_multiple_of(REBALANCE_STEPS);
        if rebalance {
            self.team.take_busy(&mut self.busy);
            // workers often not running: more runnable threads than cores, where each
            // hand-off waits for a thread the scheduler has put aside; step on one
            // thread for a while (results do not depend on it)
            if self.team.take_late() > CROWDED_LATE {
                self.serial_until = self.world.step + CROWDED_STEPS;
                self.team.cool();
                chunks = 1;
            }
        }
        if self.team.threads() > 1 && self.world.step < self.serial_until {
            self.crowded_steps += 1;
        }
        self.split
            .plan(n, chunks, rebalance.then_some(self.busy.as_slice()));
        let moved = integrate::first_half_moved(
            &mut self.world.particles,
            dt,
            self.neighbors.ref_pos(),
            self.neighbors.move_limit2(),
            &self.team,
            self.split.bounds(),
        );
        // off, a travel of NaN wakes every pair
        let fastest = if self.sleep_pairs {
            moved.fastest()
        } else {
            f64::NAN
        };
        self.pair_wake.advance(fastest, dt);
        t = self.timers.add(Stage::IntegrateFirst, t);

        let t_new = self.world.time + dt;
        self.world.move_bodies(t_new);
        self.body_state.clear();
        self.body_state
            .extend(self.world.bodies.iter().map(|b| (b.disp, b.vel)));
        t = self.timers.add(Stage::WallMotion, t);

        if moved.past_limit || self.neighbors.must_rebuild(n) {
            if self.spatial_sort {
                self.renumber();
            }
            self.old_pairs.clear();
            self.old_pairs.extend_from_slice(&self.neighbors.pairs);
            self.neighbors
                .build(&self.world.particles.pos, &self.world.particles.radius);
            self.pair_hist
                .carry(&self.old_pairs, &self.neighbors.pairs, &mut self.pair_spare);
            self.pairs_dirty = true;
        }
        if self.pairs_dirty || !self.pair_wake.fits(self.neighbors.pairs.len()) {
            self.pair_wake.reset(
                self.neighbors.pairs.len(),
                self.world.particles.pos.view(),
                self.neighbors.skin,
            );
            self.split.invalidate();
            self.pairs_dirty = false;
            self.near_dirty = true;
        }
        let allowance = wall_contacts::body_allowance(self.neighbors.skin);
        let body_moved = self.near_disp.len() != self.body_state.len()
            || self
                .near_disp
                .iter()
                .zip(&self.body_state)
                .any(|(d0, (d, _))| (d - d0).norm_squared() > allowance * allowance);
        if !self.cull_walls {
            // every bead looks at every wall: the sets change only with the bead count
            self.saw_lists.clear();
            if self.near.len() != n {
                self.near.clear();
                self.near.resize(n, u32::MAX);
                wall_contacts::beads_by_wall(
                    &self.near,
                    self.world.walls.len(),
                    0,
                    &mut self.by_wall,
                );
            }
        } else if self.near_dirty || body_moved || self.near.len() != n {
            wall_contacts::near_walls(
                &self.world.particles.pos,
                &self.world.particles.radius,
                &self.world.walls,
                &self.body_state,
                self.neighbors.skin + allowance,
                &mut self.near,
            );
            crate::speed::floor_lists::make(
                self.wall_lists,
                self.walls.len(&self.bead_scratch),
                &self.world.particles.pos,
                &self.world.particles.radius,
                &self.world.walls,
                &self.body_state,
                &self.near,
                self.neighbors.skin + allowance,
                &mut self.saw_lists,
            );
            self.near_disp.clear();
            self.near_disp
                .extend(self.body_state.iter().map(|(d, _)| *d));
            self.near_dirty = false;
            let listed = self.saw_lists.iter().fold(0u32, |m, l| m | 1 << l.wall);
            wall_contacts::beads_by_wall(
                &self.near,
                self.world.walls.len(),
                listed,
                &mut self.by_wall,
            );
        }
        t = self.timers.add(Stage::NeighborSearch, t);

        let ctx = PartContext {
            dt,
            pairs: self.world.materials.params(),
        };
        let (pin, sums) = PairInputs::split(
            &mut self.world.particles,
            &self.world.materials,
            ctx,
            &self.neighbors.pairs,
        );
        let worst_pairs = pair_contacts::pair_contacts(
            kernel,
            &pin,
            &mut self.pair_hist,
            &mut self.pair_wake,
            &mut self.split,
            &mut self.pair_blocks,
            &self.team,
            chunks,
            sums,
        );
        t = self.timers.add(Stage::PairContacts, t);

        let kick_now = self.body_forces.is_empty();
        let max_speed = self.limits.max_speed;
        let inputs = BeadInputs {
            kernel,
            ctx,
            materials: &self.world.materials,
            walls: &self.world.walls,
            bodies: &self.body_state,
            sinks: &self.world.sinks,
            gravity: self.world.gravity,
            by_wall: &self.by_wall,
            saw: &self.saw_lists,
            kick: kick_now.then_some((0.5 * dt, max_speed * max_speed)),
        };
        let found = wall_contacts::run(
            &inputs,
            &mut self.world.particles,
            &mut self.bead_scratch,
            &self.team,
            self.split.bounds(),
            &mut self.walls,
        );
        self.sink_hint = Some(found.past_sink);
        t = self.timers.add(Stage::WallContacts, t);

        let mut bad = found.bad;
        if !kick_now {
            for f in &self.body_forces {
                f.apply(t_new, &mut self.world.particles);
            }
            t = self.timers.add(Stage::BodyForces, t);
            bad = integrate::second_half(&mut self.world.particles, dt, max_speed).is_some();
        }
        self.world.time = t_new;
        self.world.step += 1;
        let worst = worst_pairs.then(found.worst);
        if worst.fraction > self.limits.max_overlap_fraction {
            return Err(state_check::overlap_error(
                &self.world,
                worst.id,
                worst.fraction,
                self.step_info.fraction,
            ));
        }
        if bad {
            state_check::check_state(&self.world, &self.limits, self.step_info.fraction)?;
        }
        t = self.timers.add(Stage::IntegrateSecond, t);

        for o in &mut self.observers {
            o.observe(&self.world);
        }
        self.timers.add(Stage::Observers, t);
        self.timers.count_step();
        Ok(())
    }

    /// Puts the beads in space order (see [`crate::speed::reorder`]), renumbering the
    /// histories with them. Called just before a rebuild, which makes the pair list,
    /// adjacency and near-wall sets afresh for the new numbers.
    fn renumber(&mut self) {
        let p = &mut self.world.particles;
        let rmax = p.radius.iter().cloned().fold(0.0, f64::max);
        let cell = 2.0 * rmax + self.neighbors.skin;
        if !reorder::spatial_order(&p.pos, cell, &mut self.order, &mut self.order_cells) {
            return;
        }
        p.permute(&self.order);
        reorder::inverse(&self.order, &mut self.order_map);
        let model = &self.model;
        renumber_pairs(
            &mut self.neighbors.pairs,
            &mut self.pair_hist,
            &self.order_map,
            |h| {
                model.mirror_history(h);
            },
        );
        self.walls
            .join(&self.bead_scratch)
            .renumber(&self.order_map);
        self.pairs_dirty = true;
    }

    /// Takes out particles past the sinks, then inserts the batches due.
    fn exchange(&mut self) {
        let w = &mut self.world;
        // The last step's bead pass says whether any bead is past a sink; without that
        // word (first step, a restored or edited world) every bead is looked at.
        let look = self.sink_hint.take() != Some(false);
        if !w.sinks.is_empty() && look {
            let p = &w.particles;
            let mut remove: Option<Vec<bool>> = None;
            for i in 0..p.len() {
                for (k, s) in w.sinks.iter().enumerate() {
                    let local = p.pos.get(i) - w.bodies[s.body].disp;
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
                self.walls.join(&self.bead_scratch).remap(&map);
                self.neighbors.invalidate();
                self.pairs_dirty = true;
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

#[cfg(test)]
#[path = "simulation_tests.rs"]
mod tests;
