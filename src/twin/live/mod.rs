//! The live twin (`bench run --twin`): the DEM follows the bench while it records.
//!
//! The bench hands its samples to a [`ChannelSink`] (bounded, never blocking the control
//! loop); a thread of its own takes them off the channel at once into its own queue and,
//! for each setpoint's record:
//! - builds the record's DEM case (`twin::case`, the model file's physics, one seed: an
//!   ensemble is not feasible live; the replay gives the band) and pours the fill while
//!   the drive ramps up;
//! - reconstructs the trough's motion from the laser samples as they come, with the
//!   replay's fit and the sensor's lag and gain undone (`motion`), and advances the DEM
//!   only as far as that motion is known (a chunk plus half a fit window behind the
//!   newest sample at best);
//! - writes a row every 10 ms of record time to `twin_live.csv` in the run's folder:
//!   measured and predicted (eq. 8, as the replay) heap height, their difference, the
//!   wall's displacement, the real-time factor and how far behind the bench it is;
//!   `twin_live_motion.csv`, the motion it used; and at the end `twin_live.json`;
//! - with the `rerun` feature, logs the same and the trough and beads in 3D to
//!   `twin_live.rrd` beside them, laid out by a blueprint (and to the viewer with
//!   `--viewer`).
//!
//! The DEM is slower than real time, so it falls behind; it never drops the bench's
//! samples for that (its queue is unbounded; the bench's own record is written by the
//! bench, whatever the twin does). When the bench closes a record, the twin by default
//! finishes that record's simulation (to its last heap row) before it starts the next
//! setpoint's; with `finish: false` it stops there instead and says so in the summary.

mod motion;
mod setpoint;
mod status;
#[cfg(test)]
mod tests;
#[cfg(feature = "rerun")]
mod viewer;

pub use motion::{ChunkInfo, LiveMotion, MotionFeed, CHUNK_S};
pub use setpoint::{LiveSummary, MOTION_CSV, ROW_EVERY_S, SUMMARY};
pub use status::TwinStatus;

/// The file the rows go to, in each run's folder.
pub const CSV: &str = setpoint::CSV;

use crate::bench::live::{ChannelSink, LiveMessage, SharedLine};
use crate::record::RunToml;
use crate::twin::model::ModelFile;
use crate::twin::wall_motion::{SensorResponse, Settings};
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use setpoint::{Case, SetpointTwin};
use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, TryRecvError};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Messages the bench may queue before the twin's thread takes them (it takes them
/// every few tens of ms; the bench sends about a hundred a second).
const CHANNEL: usize = 4096;

/// How the live twin runs.
#[derive(Debug, Clone)]
pub struct LiveOptions {
    pub model: ModelFile,
    /// The laser's response for records without a `[sensor]` table (the device map's).
    pub sensor_default: SensorResponse,
    pub motion: Settings,
    /// The campaign folder: the record of setpoint `id` is `out/id`.
    pub out: PathBuf,
    /// After the bench closes a record, simulate the rest of it (true) or stop there.
    pub finish: bool,
    /// A progress bar (with ETA) while the twin finishes after the bench.
    pub progress: bool,
    /// Also stream the rerun recording to the viewer (`rerun` feature).
    pub viewer: bool,
    /// A record like the coming ones (the recipe's trough, fill and silo): its fill is
    /// poured before the first record opens and again after each one closes, so that
    /// the next twin starts with its drive.
    pub pour_ahead: Option<RunToml>,
}

/// What the twin did: one summary per setpoint it twinned, and what went wrong.
#[derive(Debug, Default)]
pub struct LiveOutcome {
    pub runs: Vec<LiveSummary>,
    pub errors: Vec<String>,
}

/// The running twin.
pub struct LiveTwin {
    join: JoinHandle<LiveOutcome>,
    stop: Arc<AtomicBool>,
    poured: Arc<AtomicBool>,
    /// Its newest status line.
    pub line: SharedLine,
}

impl LiveTwin {
    /// Starts the twin's thread; the sink goes to `bench run`'s live sinks.
    pub fn spawn(opts: LiveOptions) -> Result<(Self, ChannelSink)> {
        let (sink, rx, dropped) = ChannelSink::new(CHANNEL);
        let stop = Arc::new(AtomicBool::new(false));
        let poured = Arc::new(AtomicBool::new(false));
        let line = SharedLine::default();
        let worker = Worker {
            opts,
            rx,
            dropped,
            stop: stop.clone(),
            line: line.clone(),
            queue: VecDeque::new(),
            bench_over: false,
            out: LiveOutcome::default(),
            ahead: None,
            poured: poured.clone(),
        };
        let join = std::thread::Builder::new()
            .name("live-twin".into())
            .spawn(move || worker.run())
            .context("starting the live twin's thread")?;
        Ok((
            Self {
                join,
                stop,
                poured,
                line,
            },
            sink,
        ))
    }

    /// Asks the twin to stop where it is (keeping everything it wrote).
    pub fn stop(&self) {
        self.stop.store(true, Ordering::Relaxed);
    }

    /// The first record's fill is poured (or there is nothing to pour ahead): a bench
    /// that starts its drive now has a twin that follows from the start.
    pub fn poured(&self) -> bool {
        self.poured.load(Ordering::Relaxed)
    }

    pub fn is_finished(&self) -> bool {
        self.join.is_finished()
    }

    /// Waits for the twin: it ends once the bench's sink is dropped and every record
    /// it had is finished (or stopped).
    pub fn join(self) -> Result<LiveOutcome> {
        self.join
            .join()
            .map_err(|_| anyhow::anyhow!("the live twin's thread panicked"))
    }
}

struct Worker {
    opts: LiveOptions,
    rx: Receiver<LiveMessage>,
    dropped: Arc<AtomicU64>,
    stop: Arc<AtomicBool>,
    line: SharedLine,
    queue: VecDeque<LiveMessage>,
    /// The bench's sink is gone: no more messages.
    bench_over: bool,
    out: LiveOutcome,
    /// The next record's case, poured while there is time.
    ahead: Option<Case>,
    /// Set once the first record's case is poured ahead (or cannot be).
    poured: Arc<AtomicBool>,
}

impl Worker {
    fn run(mut self) -> LiveOutcome {
        let mut current: Option<(SetpointTwin, u64)> = None;
        self.prepare_ahead();
        let mut last_status = Instant::now();
        let mut bar: Option<ProgressBar> = None;
        if self.ahead.is_none() {
            self.poured.store(true, Ordering::Relaxed);
        }
        loop {
            self.take_messages();
            if self.stop.load(Ordering::Relaxed) {
                if let Some((tw, d0)) = current.take() {
                    self.close(tw, Some("stopped"), d0);
                }
                break;
            }
            self.hand_out(&mut current);
            let close_now = match current.as_mut() {
                Some((tw, _)) => {
                    if self.bench_over && !tw.ended {
                        // the bench ended without closing the record (an error on its side)
                        tw.end();
                    }
                    tw.ended && (tw.done() || !self.opts.finish)
                }
                None => false,
            };
            if close_now {
                if let Some((tw, d0)) = current.take() {
                    let why = (!tw.done()).then_some("stopped at the bench's end");
                    self.close(tw, why, d0);
                }
                if let Some(b) = bar.take() {
                    b.finish_and_clear();
                }
                continue;
            }
            let mut worked = current.as_mut().is_some_and(|(tw, _)| tw.work());
            if !worked && !self.bench_over {
                worked = self.pour_ahead();
            }
            if last_status.elapsed() >= Duration::from_millis(250) {
                last_status = Instant::now();
                if let Some((tw, _)) = current.as_ref() {
                    let s = tw.status();
                    self.line.set(s.line());
                    if self.bench_over && self.opts.progress {
                        let b = bar.get_or_insert_with(|| new_bar(&tw.id));
                        b.set_length((s.goal_s.max(0.0) * 1e3) as u64);
                        b.set_position((s.sim_s.max(0.0) * 1e3) as u64);
                        b.set_message(s.line());
                    }
                }
            }
            if !worked {
                if current.is_none() && self.queue.is_empty() && self.bench_over {
                    break;
                }
                self.wait_message();
            }
        }
        if let Some(b) = bar {
            b.finish_and_clear();
        }
        self.out
    }

    /// Everything the bench has sent, off the bounded channel into the queue.
    fn take_messages(&mut self) {
        loop {
            match self.rx.try_recv() {
                Ok(m) => self.queue.push_back(m),
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => {
                    self.bench_over = true;
                    break;
                }
            }
        }
    }

    fn wait_message(&mut self) {
        if self.bench_over {
            std::thread::sleep(Duration::from_millis(5));
            return;
        }
        match self.rx.recv_timeout(Duration::from_millis(20)) {
            Ok(m) => self.queue.push_back(m),
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => self.bench_over = true,
        }
    }

    /// The queued messages to the setpoint they belong to; a new setpoint's begin waits
    /// until the one before is closed.
    fn hand_out(&mut self, current: &mut Option<(SetpointTwin, u64)>) {
        while let Some(m) = self.queue.front() {
            let waiting = current.as_ref().is_some_and(|(t, _)| t.ended);
            if waiting || (matches!(m, LiveMessage::Begin(_)) && current.is_some()) {
                break;
            }
            let Some(m) = self.queue.pop_front() else {
                break;
            };
            match m {
                LiveMessage::Begin(run) => {
                    let id = run.run.id.clone();
                    let dir = self.opts.out.join(&id);
                    self.poured.store(true, Ordering::Relaxed);
                    match SetpointTwin::start(*run, &dir, &self.opts, self.ahead.take()) {
                        Ok(tw) => {
                            *current = Some((tw, self.dropped.load(Ordering::Relaxed)));
                        }
                        Err(e) => {
                            tracing::warn!(
                                "live twin of {id}: {e:#}; the bench run goes on without it"
                            );
                            self.out.errors.push(format!("{id}: {e:#}"));
                        }
                    }
                }
                LiveMessage::Displacement(s) => {
                    if let Some((tw, _)) = current.as_mut() {
                        tw.displacement(&s);
                    }
                }
                LiveMessage::Heap(rows) => {
                    if let Some((tw, _)) = current.as_mut() {
                        tw.heap(&rows);
                    }
                }
                LiveMessage::End(_) => {
                    if let Some((tw, _)) = current.as_mut() {
                        tw.end();
                    }
                }
                LiveMessage::Event { .. } | LiveMessage::Status(_) => {}
            }
        }
    }

    /// Builds the next record's case (when the records to come are known).
    fn prepare_ahead(&mut self) {
        let Some(run) = &self.opts.pour_ahead else {
            return;
        };
        match Case::build(run, std::path::Path::new("the recipe"), &self.opts) {
            Ok(c) => self.ahead = Some(c),
            Err(e) => tracing::warn!("live twin: cannot prepare the recipe's case: {e:#}"),
        }
    }

    /// One stretch of the next record's pour; false when there is nothing to pour.
    fn pour_ahead(&mut self) -> bool {
        let Some(c) = self.ahead.as_mut() else {
            return false;
        };
        match c.pour() {
            Ok(true) => true,
            Ok(false) => {
                self.poured.store(true, Ordering::Relaxed);
                false
            }
            Err(e) => {
                tracing::warn!("live twin: pouring ahead: {e:#}");
                self.ahead = None;
                self.poured.store(true, Ordering::Relaxed);
                false
            }
        }
    }

    fn close(&mut self, tw: SetpointTwin, why: Option<&str>, dropped_before: u64) {
        let id = tw.id.clone();
        let dropped = self.dropped.load(Ordering::Relaxed) - dropped_before;
        match tw.close(why, dropped) {
            Ok(s) => {
                self.line.set(String::new());
                self.out.runs.push(s);
            }
            Err(e) => self.out.errors.push(format!("{id}: {e:#}")),
        }
        if self.ahead.is_none() && !(self.bench_over && self.queue.is_empty()) {
            self.prepare_ahead();
        }
    }
}

fn new_bar(id: &str) -> ProgressBar {
    let b = ProgressBar::new(1);
    b.set_style(
        ProgressStyle::with_template("{prefix} {bar:25} eta {eta} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    b.set_prefix(format!("twin {id}"));
    b
}

impl LiveSummary {
    /// The summary's line for the terminal.
    pub fn line(&self) -> String {
        let f = |v: Option<f64>, d: usize| v.map_or("-".to_string(), |v| format!("{v:.d$}"));
        format!(
            "twin {}: {} at t = {:.2} of {:.2} s (rtf {:.3}, {:.1} s behind at the bench's end) | \
             wall amplitude {} mm (commanded {:.3}) | h {}/{} mm | R_c {}/{} 1/s (measured/predicted)",
            self.id,
            self.ending,
            self.simulated_to_s,
            self.record_end_s,
            self.rtf,
            self.behind_at_bench_end_s,
            f(self.wall_amplitude_mm, 4),
            self.commanded_amplitude_mm,
            f(self.h_measured_final_mm, 3),
            f(self.h_predicted_final_mm, 3),
            f(self.rc_measured_per_s, 4),
            f(self.rc_predicted_per_s, 4),
        )
    }
}
