//! The step as a pipeline of named, timed stages, so that a profile reads like the
//! algorithm (rapier's `counters/stages_counters.rs` habit).

pub mod cell_grid;
pub mod contact_history;
pub mod neighbor_list;
pub mod pair_contacts;
pub mod state_check;
pub mod wall_contacts;

use std::time::{Duration, Instant};

/// The stages of one step, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Insertion and removal (sinks).
    Exchange,
    /// First half kick and drift, with the neighbour-list displacement check.
    IntegrateFirst,
    WallMotion,
    NeighborSearch,
    /// Pair contacts over the Verlet list (and, on one thread, their force sums).
    PairContacts,
    /// One pass per bead: its pair-force sum (with threads), its wall contacts, gravity
    /// and, without body forces, the second half kick.
    WallContacts,
    BodyForces,
    /// The state check, and the second half kick when body forces run after the wall
    /// pass (otherwise the kick is part of [`Stage::WallContacts`]).
    IntegrateSecond,
    Observers,
}

impl Stage {
    pub const ALL: [Stage; 9] = [
        Stage::Exchange,
        Stage::IntegrateFirst,
        Stage::WallMotion,
        Stage::NeighborSearch,
        Stage::PairContacts,
        Stage::WallContacts,
        Stage::BodyForces,
        Stage::IntegrateSecond,
        Stage::Observers,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Stage::Exchange => "exchange",
            Stage::IntegrateFirst => "first kick, drift, list check",
            Stage::WallMotion => "wall motion",
            Stage::NeighborSearch => "neighbour search",
            Stage::PairContacts => "pair contacts",
            Stage::WallContacts => "wall contacts, force sums, second kick",
            Stage::BodyForces => "body forces",
            Stage::IntegrateSecond => "state check (second kick with body forces)",
            Stage::Observers => "observers",
        }
    }
}

/// Wall-clock time spent in each stage.
#[derive(Debug, Clone, Default)]
pub struct StageTimers {
    total: [Duration; 9],
    steps: u64,
}

impl StageTimers {
    pub fn add(&mut self, stage: Stage, since: Instant) -> Instant {
        let now = Instant::now();
        self.total[stage as usize] += now - since;
        now
    }

    pub(crate) fn count_step(&mut self) {
        self.steps += 1;
    }

    pub fn steps(&self) -> u64 {
        self.steps
    }

    pub fn get(&self, stage: Stage) -> Duration {
        self.total[stage as usize]
    }

    pub fn total(&self) -> Duration {
        self.total.iter().sum()
    }

    /// (stage name, total time) in pipeline order.
    pub fn table(&self) -> Vec<(&'static str, Duration)> {
        Stage::ALL
            .iter()
            .map(|s| (s.name(), self.get(*s)))
            .collect()
    }

    pub fn reset(&mut self) {
        *self = StageTimers::default();
    }
}
