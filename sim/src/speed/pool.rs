//! A fixed pool of threads for the engine's parallel stages. Part c of every stage runs
//! on thread c (part 0 on the caller), so each thread works on the same particles from
//! stage to stage and step to step, and they stay in its core's cache. While a stretch of
//! steps runs the other threads spin between stages (the pool is "hot"); otherwise they
//! sleep.
//!
//! Why not rayon: on the paper's 1500 particles a stage lasts a few to some tens of
//! microseconds. Through `rayon` (a worker spinning on `yield_now`, stealing each stage's
//! second half) two threads were slower than one in every stage, the perfectly parallel
//! first kick included (14 µs a step against 9.6), since a stolen job starts late and its
//! caller waits in `sched_yield`; and a chunk is not bound to a thread. Here a stage is
//! handed over by one store and one load per thread (see docs/PERFORMANCE.md, "Thread
//! pool").

// The hand-over passes a pointer to a job on the caller's stack, as rayon's `join` does;
// the caller waits until every thread has finished with it before the job goes away.
#![allow(unsafe_code)]

use std::cell::UnsafeCell;
use std::panic::{self, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::{self, JoinHandle};

/// Stages whose times a pool keeps apart.
pub const STAGES: usize = 4;
/// The engine's parallel stages, as [`Pool::map`] is told them.
pub const STAGE_FIRST: usize = 0;
pub const STAGE_PAIRS: usize = 1;
pub const STAGE_WALLS: usize = 2;

/// Spins of an idle thread (outside a stretch of steps) before it sleeps: some
/// milliseconds, so that steps called one by one still find it awake.
const IDLE_SPINS: u32 = 20_000;

/// A posted part: the job, and the function that runs part `c` of it.
#[derive(Clone, Copy)]
struct Task {
    job: *const (),
    run: unsafe fn(*const (), usize),
}

/// One thread's mailbox, on its own cache lines: what the owner writes (the task and
/// its number) on one, what the thread writes (the number it finished) on another, so
/// that the owner's spinning on the one does not pull the other away from the thread.
#[repr(align(128))]
struct Seat {
    /// Number of the last task posted to the thread, and of the last it finished.
    posted: AtomicU64,
    task: UnsafeCell<Option<Task>>,
    sleeping: AtomicBool,
    finished: OwnLine<AtomicU64>,
}

/// A value on cache lines of its own.
#[repr(align(128))]
struct OwnLine<T>(T);

impl<T> std::ops::Deref for OwnLine<T> {
    type Target = T;
    fn deref(&self) -> &T {
        &self.0
    }
}

// SAFETY: `task` is written only by the pool's owner, before it raises `posted` and
// while `finished` equals `posted` (the thread is not reading it); the thread reads it
// only after seeing the raised `posted` and before raising `finished`. The release and
// acquire operations on those counters order every access, so no two ever overlap. The
// job behind the pointer is `Sync` (see `Pool::map`).
unsafe impl Sync for Seat {}
// SAFETY: as above; the pointer is only followed under that protocol.
unsafe impl Send for Seat {}

struct Shared {
    seats: Vec<Seat>,
    hot: AtomicBool,
    quit: AtomicBool,
    /// Parts a worker started late (see [`Pool::take_late`]).
    late: AtomicU64,
}

/// One parallel stage's split since [`Pool::reset_parts`]: how many times it was split
/// among the threads, and the seconds each thread's part took in all (`seconds[c]`:
/// thread c).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StageParts {
    pub runs: u64,
    pub seconds: Vec<f64>,
}

/// The threads of a simulation: the caller plus `threads - 1` workers.
pub struct Pool {
    shared: Arc<Shared>,
    workers: Vec<JoinHandle<()>>,
    /// Nanoseconds spent in part c of stage s since [`Pool::take_busy`], at
    /// `s * threads + c`.
    busy: Vec<AtomicU64>,
    /// The same since [`Pool::reset_parts`], and how often each stage was split
    /// (`runs[s]`): what [`Pool::parts`] reports. Written by the owner only.
    total: Vec<AtomicU64>,
    runs: Vec<AtomicU64>,
    /// A worker's part that starts this long after it was posted is late ([`LATE`]).
    late_after: std::time::Duration,
}

impl std::fmt::Debug for Pool {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Pool")
            .field("threads", &self.threads())
            .finish()
    }
}

impl Pool {
    /// A pool of `threads` threads (at least one: the caller).
    pub fn new(threads: usize) -> std::io::Result<Self> {
        let extra = threads.max(1) - 1;
        let shared = Arc::new(Shared {
            seats: (0..extra)
                .map(|_| Seat {
                    posted: AtomicU64::new(0),
                    finished: OwnLine(AtomicU64::new(0)),
                    task: UnsafeCell::new(None),
                    sleeping: AtomicBool::new(false),
                })
                .collect(),
            hot: AtomicBool::new(false),
            quit: AtomicBool::new(false),
            late: AtomicU64::new(0),
        });
        let mut workers = Vec::with_capacity(extra);
        for w in 0..extra {
            let s = Arc::clone(&shared);
            let spawned = thread::Builder::new()
                .name(format!("sim-{}", w + 1))
                .spawn(move || work(&s, w));
            match spawned {
                Ok(h) => workers.push(h),
                Err(e) => {
                    let pool = Pool {
                        shared,
                        workers,
                        busy: Vec::new(),
                        total: Vec::new(),
                        runs: Vec::new(),
                        late_after: LATE,
                    };
                    drop(pool);
                    return Err(e);
                }
            }
        }
        let counters = |n: usize| (0..n).map(|_| AtomicU64::new(0)).collect();
        Ok(Pool {
            shared,
            workers,
            busy: counters(STAGES * (extra + 1)),
            total: counters(STAGES * (extra + 1)),
            runs: counters(STAGES),
            late_after: LATE,
        })
    }

    /// Per stage (below [`STAGES`]), the times its parts took since the last
    /// [`Pool::reset_parts`] (part c is thread c's) and how many times it was split among
    /// the threads; a stage run on one thread adds nothing. What two threads' times say
    /// about the split: equal parts are a balanced stage, and a part that takes nearly
    /// what one thread takes over all the particles is a thread slowed by what the threads
    /// share, not by its share of the work.
    pub fn parts(&self) -> Vec<StageParts> {
        let t = self.threads();
        self.total
            .chunks(t)
            .zip(&self.runs)
            .map(|(parts, runs)| StageParts {
                runs: runs.load(Ordering::Relaxed),
                seconds: parts
                    .iter()
                    .map(|p| p.load(Ordering::Relaxed) as f64 * 1e-9)
                    .collect(),
            })
            .collect()
    }

    /// Starts [`Pool::parts`] from zero.
    pub fn reset_parts(&self) {
        for c in self.total.iter().chain(&self.runs) {
            c.store(0, Ordering::Relaxed);
        }
    }

    /// Seconds spent in each part of each stage (`out[s][c]`: stage s, part c, which is
    /// thread c) since the last call.
    pub fn take_busy(&self, out: &mut Vec<Vec<f64>>) {
        let t = self.threads();
        out.resize_with(STAGES, Vec::new);
        for (o, b) in out.iter_mut().zip(self.busy.chunks(t)) {
            o.clear();
            o.extend(b.iter().map(|b| b.swap(0, Ordering::Relaxed) as f64 * 1e-9));
        }
    }

    pub fn threads(&self) -> usize {
        self.workers.len() + 1
    }

    /// Whether a stretch of steps is running (the workers spin between stages).
    pub fn is_hot(&self) -> bool {
        self.shared.hot.load(Ordering::Relaxed)
    }

    /// Lets the workers sleep before the stretch ends (its guard still ends it).
    pub fn cool(&self) {
        self.shared.hot.store(false, Ordering::SeqCst);
    }

    /// How many parts since the last call a worker started more than [`LATE`] after
    /// they were posted: a worker that was not running, because the machine has more
    /// runnable threads than cores.
    pub fn take_late(&self) -> u64 {
        self.shared.late.swap(0, Ordering::Relaxed)
    }

    /// Sets how late a worker's part may start before it counts as late.
    #[cfg(test)]
    pub(crate) fn set_late_after(&mut self, d: std::time::Duration) {
        self.late_after = d;
    }

    /// Keeps the workers spinning until the guard is dropped.
    pub fn stretch(&self) -> Stretch<'_> {
        self.shared.hot.store(true, Ordering::SeqCst);
        for (seat, h) in self.shared.seats.iter().zip(&self.workers) {
            if seat.sleeping.load(Ordering::SeqCst) {
                h.thread().unpark();
            }
        }
        Stretch(self)
    }

    /// Runs `f(c, parts[c])` for every part, part c on thread c (part 0 here; parts
    /// beyond the pool's threads here too, after it), and returns the results in part
    /// order; the parts' times are added to `stage`'s (below [`STAGES`]; see
    /// [`Pool::take_busy`]). A panic in any part is raised here once all parts have
    /// stopped.
    pub fn map<P, R, F>(&self, stage: usize, parts: Vec<P>, f: &F) -> Vec<R>
    where
        P: Send,
        R: Send,
        F: Fn(usize, P) -> R + Sync,
    {
        let count = parts.len();
        let posted = (count.max(1) - 1).min(self.workers.len());
        if posted == 0 {
            return parts
                .into_iter()
                .enumerate()
                .map(|(c, p)| f(c, p))
                .collect();
        }
        let job = Job {
            posted_at: std::time::Instant::now(),
            late_after: self.late_after,
            late: &self.shared.late,
            parts: parts
                .into_iter()
                .map(|p| UnsafeCell::new(Some(p)))
                .collect(),
            out: (0..count).map(|_| UnsafeCell::new(None)).collect(),
            f,
        };
        let ptr = std::ptr::from_ref(&job).cast::<()>();
        let task = Task {
            job: ptr,
            run: run_part::<P, R, F>,
        };
        // waits for the workers when dropped, on every path out of here: they hold `ptr`
        let wait = Wait {
            shared: &self.shared,
            posted,
        };
        for (seat, h) in self.shared.seats.iter().zip(&self.workers).take(posted) {
            // SAFETY: the worker has finished its last task (every `map` waits for it),
            // so it is not reading `task`; it reads it only after the store below.
            unsafe { *seat.task.get() = Some(task) };
            let n = seat.posted.load(Ordering::Relaxed) + 1;
            seat.posted.store(n, Ordering::SeqCst);
            if seat.sleeping.load(Ordering::SeqCst) {
                h.thread().unpark();
            }
        }
        for c in std::iter::once(0).chain(posted + 1..count) {
            // SAFETY: `ptr` is `job`, alive here; parts 0 and those from `posted + 1` on
            // are posted to no worker, so this thread alone runs them.
            unsafe { run_part::<P, R, F>(ptr, c) };
        }
        drop(wait);
        let mut out = Vec::with_capacity(count);
        if let Some(r) = self.runs.get(stage) {
            r.fetch_add(1, Ordering::Relaxed);
        }
        for (c, cell) in job.out.into_iter().enumerate() {
            match cell.into_inner() {
                Some((Ok(r), ns)) => {
                    let t = self.threads();
                    if c < t {
                        for b in [&self.busy, &self.total] {
                            if let Some(b) = b.get(stage * t + c) {
                                b.fetch_add(ns, Ordering::Relaxed);
                            }
                        }
                    }
                    out.push(r);
                }
                Some((Err(p), _)) => panic::resume_unwind(p),
                None => unreachable!("every part of a pool job runs"),
            }
        }
        out
    }
}

impl Drop for Pool {
    fn drop(&mut self) {
        self.shared.quit.store(true, Ordering::SeqCst);
        for h in &self.workers {
            h.thread().unpark();
        }
        for h in self.workers.drain(..) {
            // a worker only ends by seeing `quit`; its panics are caught per part
            let _ = h.join();
        }
    }
}

/// The pool is hot while this lives.
pub struct Stretch<'a>(&'a Pool);

impl Drop for Stretch<'_> {
    fn drop(&mut self) {
        self.0.shared.hot.store(false, Ordering::SeqCst);
    }
}

/// A part's result (or its panic) and its time in nanoseconds.
type Done<R> = (thread::Result<R>, u64);

/// A stage handed to the pool: its parts, their results, the function.
struct Job<'f, P, R, F> {
    posted_at: std::time::Instant,
    late_after: std::time::Duration,
    late: &'f AtomicU64,
    parts: Vec<UnsafeCell<Option<P>>>,
    /// Each part's result and how long it took (ns).
    out: Vec<UnsafeCell<Option<Done<R>>>>,
    f: &'f F,
}

/// Runs part `c` of the job behind `job`.
///
/// # Safety
/// `job` must point to a live `Job<P, R, F>` with more than `c` parts, and no other
/// thread may run part `c` of it.
unsafe fn run_part<P, R, F: Fn(usize, P) -> R>(job: *const (), c: usize) {
    // SAFETY: as the caller guarantees; part c's cells are this thread's alone.
    let job = unsafe { &*job.cast::<Job<'_, P, R, F>>() };
    let (part, out) = (&job.parts[c], &job.out[c]);
    // SAFETY: part c's cells are touched by this thread only (see above)
    if let Some(p) = unsafe { (*part.get()).take() } {
        let t = std::time::Instant::now();
        if c > 0 && t.duration_since(job.posted_at) >= job.late_after {
            job.late.fetch_add(1, Ordering::Relaxed);
        }
        let r = panic::catch_unwind(AssertUnwindSafe(|| (job.f)(c, p)));
        let ns = u64::try_from(t.elapsed().as_nanos()).unwrap_or(u64::MAX);
        // SAFETY: as above
        unsafe { *out.get() = Some((r, ns)) };
    }
}

struct Wait<'a> {
    shared: &'a Shared,
    posted: usize,
}

impl Drop for Wait<'_> {
    fn drop(&mut self) {
        for seat in &self.shared.seats[..self.posted] {
            let n = seat.posted.load(Ordering::Relaxed);
            let mut spins = 0u32;
            while seat.finished.load(Ordering::Acquire) != n {
                spins = spins.saturating_add(1);
                relax(spins);
            }
        }
    }
}

/// One turn of a wait that has lasted `spins` turns: a pause, or, once the wait is long
/// (more threads than cores, or a core taken away), a yield to the scheduler, so that a
/// waiting thread does not keep the one it waits for off a core.
#[inline(always)]
fn relax(spins: u32) {
    if spins < YIELD_AFTER {
        std::hint::spin_loop();
    } else {
        thread::yield_now();
    }
}

/// Turns of a wait before it yields its core at each turn: some tens of microseconds,
/// longer than a thread that is running takes to answer. Two paper runs of two threads
/// each at once on the two cores ran 3x slower than two of one thread with 10 000 turns
/// here, 1.7x with 256.
const YIELD_AFTER: u32 = 256;

/// A part started this long after it was posted was posted to a worker that was not
/// running: a running one, spinning, answers within a few microseconds.
pub const LATE: std::time::Duration = std::time::Duration::from_micros(50);

/// Worker `w`'s loop: wait for a task (spinning while hot, then sleeping), run its part
/// `w + 1`, say it is finished.
fn work(shared: &Shared, w: usize) {
    let seat = &shared.seats[w];
    let mut done = 0u64;
    loop {
        let mut spins = 0u32;
        let n = loop {
            let n = seat.posted.load(Ordering::Acquire);
            if n != done {
                break n;
            }
            if shared.quit.load(Ordering::Acquire) {
                return;
            }
            if shared.hot.load(Ordering::Relaxed) || spins < IDLE_SPINS {
                spins = spins.saturating_add(1);
                relax(spins);
                continue;
            }
            seat.sleeping.store(true, Ordering::SeqCst);
            // looked at again after saying so, so that a post or a stretch in between
            // (which wakes only a thread that says it sleeps) is never missed
            if seat.posted.load(Ordering::SeqCst) == done
                && !shared.quit.load(Ordering::SeqCst)
                && !shared.hot.load(Ordering::SeqCst)
            {
                thread::park();
            }
            seat.sleeping.store(false, Ordering::SeqCst);
            spins = 0;
        };
        // SAFETY: the owner wrote the task before raising `posted`, which the acquire
        // load above saw, and keeps the job alive until `finished` reaches n.
        if let Some(task) = unsafe { *seat.task.get() } {
            // SAFETY: part w + 1 was posted to this thread only.
            unsafe { (task.run)(task.job, w + 1) };
        }
        done = n;
        seat.finished.store(n, Ordering::Release);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parts_run_on_their_own_threads_in_order() {
        let pool = Pool::new(3).expect("threads");
        let me = thread::current().id();
        for hot in [false, true] {
            let _s = hot.then(|| pool.stretch());
            for round in 0..200u64 {
                let parts: Vec<(u64, Vec<u64>)> = (0..5).map(|c| (round, vec![c; 10])).collect();
                let out = pool.map(0, parts, &|c, (r, mut v): (u64, Vec<u64>)| {
                    v.iter_mut().for_each(|x| *x += r);
                    (c, v.iter().sum::<u64>(), thread::current().id())
                });
                let sums: Vec<u64> = out.iter().map(|o| o.1).collect();
                assert_eq!(sums, (0..5).map(|c| 10 * (c + round)).collect::<Vec<_>>());
                assert!(out.iter().enumerate().all(|(c, o)| o.0 == c));
                // parts 0, 3 and 4 here; 1 and 2 on the two workers
                assert_eq!(out[0].2, me);
                assert_eq!(out[3].2, me);
                assert!(out[1].2 != me && out[2].2 != me && out[1].2 != out[2].2);
            }
        }
    }

    #[test]
    fn each_thread_s_part_times_add_up_until_reset() {
        let pool = Pool::new(2).expect("threads");
        let nap = |ms: u64| thread::sleep(std::time::Duration::from_millis(ms));
        for _ in 0..3 {
            pool.map(STAGE_PAIRS, vec![2u64, 6], &|_, ms: u64| nap(ms));
        }
        // the balancer's times are taken apart from these
        let mut busy = Vec::new();
        pool.take_busy(&mut busy);
        let parts = pool.parts();
        assert_eq!(parts.len(), STAGES);
        assert_eq!(parts[STAGE_PAIRS].runs, 3);
        let s = &parts[STAGE_PAIRS].seconds;
        assert_eq!(s.len(), 2);
        // sleeps are lower bounds; the longer part stays the longer
        assert!(s[0] >= 0.006 && s[1] >= 0.018 && s[1] > s[0], "{s:?}");
        assert_eq!(
            parts[STAGE_FIRST],
            StageParts {
                runs: 0,
                seconds: vec![0.0, 0.0]
            }
        );
        pool.reset_parts();
        assert!(pool
            .parts()
            .iter()
            .all(|p| p.runs == 0 && p.seconds.iter().all(|&x| x == 0.0)));
        // a pool of one splits nothing
        let one = Pool::new(1).expect("threads");
        one.map(STAGE_PAIRS, vec![1, 2], &|_, x: i32| x);
        assert_eq!(
            one.parts()[STAGE_PAIRS],
            StageParts {
                runs: 0,
                seconds: vec![0.0]
            }
        );
    }

    #[test]
    fn a_panicking_part_is_raised_after_all_parts_stop() {
        let pool = Pool::new(2).expect("threads");
        let ran = AtomicU64::new(0);
        let r = panic::catch_unwind(AssertUnwindSafe(|| {
            pool.map(0, vec![0, 1], &|c, _: i32| {
                ran.fetch_add(1, Ordering::SeqCst);
                assert!(c == 0, "part {c} fails");
            })
        }));
        assert!(r.is_err());
        assert_eq!(ran.load(Ordering::SeqCst), 2);
        // and the pool still works
        assert_eq!(pool.map(1, vec![1, 2], &|_, x: i32| x * 2), [2, 4]);
    }

    #[test]
    fn a_worker_that_starts_late_is_counted() {
        // with no delay allowed every worker part is late, with an hour none is (the
        // real threshold's verdict depends on the machine's load)
        let mut pool = Pool::new(3).expect("threads");
        pool.late_after = std::time::Duration::ZERO;
        for _ in 0..10 {
            pool.map(0, vec![0u64; 3], &|_, _| ());
        }
        assert_eq!((pool.take_late(), pool.take_late()), (20, 0));
        pool.late_after = std::time::Duration::from_secs(3600);
        pool.map(0, vec![0u64; 3], &|_, _| ());
        assert_eq!(pool.take_late(), 0);
    }

    #[test]
    fn a_sleeping_worker_wakes_for_a_part() {
        let pool = Pool::new(2).expect("threads");
        // long enough for the worker to have gone to sleep
        thread::sleep(std::time::Duration::from_millis(200));
        assert_eq!(pool.map(3, vec![1, 2], &|_, x: i32| x + 1), [2, 3]);
        assert_eq!(
            Pool::new(1).expect("one").map(0, vec![5], &|_, x: i32| x),
            [5]
        );
    }
}
