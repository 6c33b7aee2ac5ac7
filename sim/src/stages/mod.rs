//! The step's stages, one module each, in the order [`crate::Simulation::step`] calls
//! them; each is timed under its [`Stage`], so that a profile and the code read the same
//! (rapier's `counters/stages_counters.rs` habit).
//!
//! | stage | module | what it does |
//! | --- | --- | --- |
//! | [`Stage::Exchange`] | [`exchange`] | sinks take out particles past them; inserters add the batch due |
//! | [`Stage::FirstHalf`] | [`first_half`] | first half kick, drift, the neighbour list's displacement check |
//! | [`Stage::WallMotion`] | [`wall_motion`] | every wall body to its state at the step's end |
//! | [`Stage::NeighborSearch`] | [`neighbor_search`] | the Verlet list rebuilt when due ([`neighbor_list`], [`cell_grid`]); the walls each particle may touch ([`near_walls`]) |
//! | [`Stage::PairContacts`] | [`pair_contacts`] | the listed pairs that touch, through the contact kernel |
//! | [`Stage::WallContacts`] | [`wall_contacts`] | each particle's wall contacts, then gravity and the second half kick ([`wall_contacts::gravity_and_kick`]) |
//! | [`Stage::BodyForces`] | [`body_forces`] | the body-force effects, then the second half kick they delay |
//! | [`Stage::StateCheck`] | [`state_check`] | overlaps, speeds and finite state, naming the particle |
//! | [`Stage::Observers`] | (hooks) | every [`crate::hooks::Observer`] |
//!
//! The contacts' history from one step to the next is kept in [`contact_history`].

pub(crate) mod body_forces;
pub(crate) mod cell_grid;
pub(crate) mod contact_history;
pub(crate) mod exchange;
pub(crate) mod first_half;
pub(crate) mod near_walls;
pub(crate) mod neighbor_list;
pub(crate) mod neighbor_search;
pub(crate) mod pair_contacts;
pub(crate) mod state_check;
pub(crate) mod wall_contacts;
pub(crate) mod wall_motion;

pub use state_check::Limits;

use std::time::{Duration, Instant};

/// The stages of one step, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    Exchange,
    FirstHalf,
    WallMotion,
    NeighborSearch,
    PairContacts,
    WallContacts,
    BodyForces,
    StateCheck,
    Observers,
}

impl Stage {
    pub const ALL: [Stage; 9] = [
        Stage::Exchange,
        Stage::FirstHalf,
        Stage::WallMotion,
        Stage::NeighborSearch,
        Stage::PairContacts,
        Stage::WallContacts,
        Stage::BodyForces,
        Stage::StateCheck,
        Stage::Observers,
    ];

    /// Its name in profiles and `summary.json`: the name of its module, in words, and
    /// what else it does.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Exchange => "exchange",
            Stage::FirstHalf => "first half (kick, drift, list check)",
            Stage::WallMotion => "wall motion",
            Stage::NeighborSearch => "neighbour search",
            Stage::PairContacts => "pair contacts",
            Stage::WallContacts => "wall contacts (with gravity and the second half kick)",
            Stage::BodyForces => "body forces (and the second half kick after them)",
            Stage::StateCheck => "state check",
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
    /// Adds the time since `since` to `stage`'s; returns now, the next stage's start.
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
