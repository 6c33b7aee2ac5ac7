//! How a step shares its work among threads: the [`Pool`], the particles' [`Split`]
//! into ranges, when the split is rebalanced, and when a crowded machine makes the step
//! run on one thread for a while. Results never depend on any of it.

use crate::speed::pool::Pool;
use crate::speed::split::Split;
use std::sync::Arc;

/// Beds smaller than this step on one thread even when threads are given. A step hands
/// work to the pool three times (about 1 µs each on a 2-vCPU machine) and one thread
/// spends some 35 ns per particle per step, so from a few hundred particles on two
/// threads pay: 750 ran 1.1-1.35x faster on two (docs/PERFORMANCE.md, "Small beds on one
/// thread"). A stretch of steps that starts below it stays on one thread to its end.
pub const PARALLEL_MIN_PARTICLES: usize = 512;

/// Steps between two rebalancings of the threads' shares of the particles.
pub(crate) const REBALANCE_STEPS: u64 = 500;

/// Late starts of a worker's part (see [`Pool::take_late`]) in `REBALANCE_STEPS` steps
/// beyond which the machine is taken as crowded. A late start costs up to a time slice
/// of the scheduler, milliseconds against tens of microseconds a step, so a few are
/// enough; a quiet machine gives about one at the start of each stretch of steps.
const CROWDED_LATE: u64 = 8;

/// Steps run on one thread once the pool's workers were found often not running.
const CROWDED_STEPS: u64 = 50_000;

/// The threads of a simulation and how the particles are shared among them.
#[derive(Debug)]
pub(crate) struct Threads {
    pub pool: Arc<Pool>,
    /// How the particles and the pair list are shared among the threads.
    pub split: Split,
    /// Per split stage, each thread's time in it since the last rebalance (s).
    busy: Vec<Vec<f64>>,
    /// Beds of at least this many particles are split among the threads.
    pub parallel_min: usize,
    /// Step before which the bed stays on one thread: the machine was found crowded.
    serial_until: u64,
    /// Steps taken on one thread for that reason.
    crowded_steps: u64,
}

impl Threads {
    pub fn new(threads: usize) -> std::io::Result<Self> {
        Ok(Threads {
            pool: Arc::new(Pool::new(threads)?),
            split: Split::default(),
            busy: Vec::new(),
            parallel_min: PARALLEL_MIN_PARTICLES,
            serial_until: 0,
            crowded_steps: 0,
        })
    }

    /// Whether a stretch of steps starting at `step` with `n` particles runs on the pool
    /// kept hot (its threads spinning between stages): it has threads, the bed is large
    /// enough to split and the machine was not found crowded. Already hot: no.
    pub fn stretch_pays(&self, step: u64, n: usize) -> bool {
        let small = n < self.parallel_min;
        let crowded = step < self.serial_until;
        !(self.pool.threads() <= 1 || small || crowded || self.pool.is_hot())
    }

    /// Plans the ranges of this step's split stages for `n` particles and returns how
    /// many there are: one per thread for beds large enough that splitting pays, within
    /// a hot stretch; every [`REBALANCE_STEPS`] steps the ranges follow the threads'
    /// measured times, and if the workers were often found not running (more runnable
    /// threads than cores, where each hand-off waits for a thread the scheduler has put
    /// aside) the bed steps on one thread for a while.
    pub fn plan(&mut self, step: u64, n: usize) -> usize {
        let t = self.pool.threads();
        let mut chunks = if t > 1 && self.pool.is_hot() && n >= self.parallel_min {
            t
        } else {
            1
        };
        let rebalance = chunks > 1 && step.is_multiple_of(REBALANCE_STEPS);
        if rebalance {
            self.pool.take_busy(&mut self.busy);
            if self.pool.take_late() > CROWDED_LATE {
                self.serial_until = step + CROWDED_STEPS;
                self.pool.cool();
                chunks = 1;
            }
        }
        if t > 1 && step < self.serial_until {
            self.crowded_steps += 1;
        }
        self.split
            .plan(n, chunks, rebalance.then_some(self.busy.as_slice()));
        chunks
    }

    /// Steps taken on one thread although there are several, because the workers were
    /// often found not running.
    pub fn crowded_steps(&self) -> u64 {
        self.crowded_steps
    }
}
