//! What a run shows while it drives: the samples and events as they are recorded, and
//! once a second a status (amplitude and frequency measured against set, heap height and
//! its rate, sample rate, faults). Anything that wants them is a [`LiveSink`] handed to
//! `bench run`: the terminal status line, the rerun viewer, or a consumer in another
//! thread (the live twin) through a [`ChannelSink`].

use std::collections::VecDeque;
use std::io::{IsTerminal, Write};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};

use crate::record::RunToml;

/// Receives a run as it is recorded. Called from the control loop: an implementation
/// must return at once (hand heavy work to another thread, as [`ChannelSink`] does).
/// Every method has a default that does nothing; the trait is object-safe.
pub trait LiveSink: Send {
    /// A setpoint's record was created; the drive goes on next.
    fn begin(&mut self, _run: &RunToml) {}
    /// Laser samples as recorded: (s from drive-on, mm as read).
    fn displacement(&mut self, _samples: &[(f64, f64)]) {}
    /// Heap rows as recorded: (s from drive-on, mm above the empty floor).
    fn heap(&mut self, _rows: &[(f64, f64)]) {}
    fn event(&mut self, _t_s: f64, _kind: &str, _detail: &str) {}
    /// Once a second while the drive is on.
    fn status(&mut self, _status: &LiveStatus) {}
    /// The setpoint's record is closed.
    fn end(&mut self, _id: &str) {}
}

/// One second's summary of a driving run.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveStatus {
    pub id: String,
    /// Record time (s from drive-on) of the newest sample.
    pub t_s: f64,
    /// `ramp up`, `hold 12/60 s`, `ramp down`.
    pub phase: String,
    /// The amplitude setpoint now (it ramps) and the recipe's.
    pub set_amplitude_mm: f64,
    /// Measured (the fundamental at the set frequency, fitted over the last second) and
    /// corrected for the laser's response; `None` until two periods are in.
    pub amplitude_mm: Option<f64>,
    pub set_frequency_hz: f64,
    /// From the upward zero crossings of the last second.
    pub frequency_hz: Option<f64>,
    pub heap_mm: Option<f64>,
    /// Slope of the heap over the last five seconds.
    pub heap_rate_mm_per_s: Option<f64>,
    /// Laser samples per second of device time over the last second.
    pub sample_rate_hz: f64,
    /// What is wrong now or went wrong so far (empty: nothing).
    pub faults: Vec<String>,
}

impl LiveStatus {
    /// The terminal line, e.g.
    /// `paper-A0.30_f50 hold 12/60 s | A 0.300/0.300 mm | f 50.00/50.00 Hz | heap 3.21 mm +0.254 mm/s | 5000 S/s | ok`.
    pub fn line(&self) -> String {
        let opt =
            |v: Option<f64>, prec: usize| v.map_or("-".to_string(), |v| format!("{v:.prec$}"));
        let heap = match self.heap_mm {
            Some(h) => format!(
                "heap {h:.2} mm {} mm/s",
                self.heap_rate_mm_per_s
                    .map_or("-".to_string(), |r| format!("{r:+.3}"))
            ),
            None => "heap -".to_string(),
        };
        let faults = if self.faults.is_empty() {
            "ok".to_string()
        } else {
            self.faults.join(", ")
        };
        format!(
            "{} {} | A {}/{:.3} mm | f {}/{:.2} Hz | {heap} | {:.0} S/s | {faults}",
            self.id,
            self.phase,
            opt(self.amplitude_mm, 3),
            self.set_amplitude_mm,
            opt(self.frequency_hz, 2),
            self.set_frequency_hz,
            self.sample_rate_hz,
        )
    }
}

/// Keeps the last seconds of a run to make its [`LiveStatus`].
#[derive(Debug, Clone, Default)]
pub struct StatusMeter {
    displacement: VecDeque<(f64, f64)>,
    heap: VecDeque<(f64, f64)>,
}

/// Seconds of laser samples kept (rate, frequency).
const DISPLACEMENT_WINDOW_S: f64 = 1.0;
/// Seconds of heap rows the rate is fitted over.
const HEAP_WINDOW_S: f64 = 5.0;

impl StatusMeter {
    pub fn push_displacement(&mut self, samples: &[(f64, f64)]) {
        self.displacement.extend(samples.iter().copied());
        trim(&mut self.displacement, DISPLACEMENT_WINDOW_S);
    }

    pub fn push_heap(&mut self, rows: &[(f64, f64)]) {
        self.heap.extend(rows.iter().copied());
        trim(&mut self.heap, HEAP_WINDOW_S);
    }

    /// Samples per second over the window (device time).
    pub fn sample_rate_hz(&self) -> f64 {
        match (self.displacement.front(), self.displacement.back()) {
            (Some(a), Some(b)) if b.0 > a.0 => (self.displacement.len() - 1) as f64 / (b.0 - a.0),
            _ => 0.0,
        }
    }

    /// Frequency from the upward crossings of the window's mean, interpolated.
    pub fn frequency_hz(&self) -> Option<f64> {
        let n = self.displacement.len();
        if n < 4 {
            return None;
        }
        let mean = self.displacement.iter().map(|s| s.1).sum::<f64>() / n as f64;
        let (lo, hi) = self
            .displacement
            .iter()
            .fold((f64::MAX, f64::MIN), |(l, h), s| (l.min(s.1), h.max(s.1)));
        // Hysteresis of a quarter of the swing, so that noise at rest makes no crossings.
        let band = 0.25 * (hi - lo);
        if band < 1e-3 {
            return None;
        }
        let mut armed = false;
        let mut crossings = Vec::new();
        let mut prev = self.displacement[0];
        for &(t, x) in self.displacement.iter().skip(1) {
            if x < mean - band {
                armed = true;
            }
            if armed && prev.1 < mean && x >= mean {
                let f = (mean - prev.1) / (x - prev.1);
                crossings.push(prev.0 + f * (t - prev.0));
                armed = false;
            }
            prev = (t, x);
        }
        match (crossings.first(), crossings.last()) {
            (Some(a), Some(b)) if crossings.len() >= 2 && b > a => {
                Some((crossings.len() - 1) as f64 / (b - a))
            }
            _ => None,
        }
    }

    /// Amplitude of the component at `frequency_hz` over the window, as read.
    pub fn amplitude_mm(&self, frequency_hz: f64) -> Option<f64> {
        let xs: Vec<(f64, f64)> = self.displacement.iter().copied().collect();
        crate::record::check::fundamental_amplitude(&xs, frequency_hz)
    }

    pub fn heap_mm(&self) -> Option<f64> {
        self.heap.back().map(|r| r.1)
    }

    /// Least-squares slope of the heap over the window.
    pub fn heap_rate_mm_per_s(&self) -> Option<f64> {
        let n = self.heap.len();
        if n < 3 {
            return None;
        }
        let (mt, mh) = self
            .heap
            .iter()
            .fold((0.0, 0.0), |(a, b), r| (a + r.0, b + r.1));
        let (mt, mh) = (mt / n as f64, mh / n as f64);
        let (sxy, sxx) = self.heap.iter().fold((0.0, 0.0), |(xy, xx), r| {
            (xy + (r.0 - mt) * (r.1 - mh), xx + (r.0 - mt) * (r.0 - mt))
        });
        (sxx > 0.0).then(|| sxy / sxx)
    }

    pub fn last_t(&self) -> f64 {
        self.displacement.back().map_or(0.0, |s| s.0)
    }
}

fn trim(q: &mut VecDeque<(f64, f64)>, window_s: f64) {
    let Some(&(newest, _)) = q.back() else { return };
    while q.front().is_some_and(|&(t, _)| newest - t > window_s) {
        q.pop_front();
    }
}

/// A line that another part of the program keeps up to date (the live twin's status),
/// shown after the bench's own.
#[derive(Debug, Clone, Default)]
pub struct SharedLine(Arc<Mutex<String>>);

impl SharedLine {
    pub fn set(&self, line: String) {
        if let Ok(mut s) = self.0.lock() {
            *s = line;
        }
    }

    pub fn get(&self) -> String {
        self.0.lock().map(|s| s.clone()).unwrap_or_default()
    }
}

/// Prints the status line to stderr once a second: rewritten in place on a terminal,
/// one line each on a pipe or a log file.
#[derive(Debug)]
pub struct TerminalStatus {
    tty: bool,
    open_line: bool,
    extra: Option<SharedLine>,
}

impl Default for TerminalStatus {
    fn default() -> Self {
        Self {
            tty: std::io::stderr().is_terminal(),
            open_line: false,
            extra: None,
        }
    }
}

impl TerminalStatus {
    /// The status line followed by `extra`'s newest line.
    pub fn with_extra(extra: SharedLine) -> Self {
        Self {
            extra: Some(extra),
            ..Self::default()
        }
    }
}

impl LiveSink for TerminalStatus {
    fn status(&mut self, s: &LiveStatus) {
        let mut line = s.line();
        if let Some(extra) = self.extra.as_ref().map(SharedLine::get) {
            if !extra.is_empty() {
                line = format!("{line} || {extra}");
            }
        }
        let mut err = std::io::stderr().lock();
        if self.tty {
            let _ = write!(err, "\r{line}\x1b[K");
            self.open_line = true;
        } else {
            let _ = writeln!(err, "{line}");
        }
        let _ = err.flush();
    }

    fn end(&mut self, _id: &str) {
        if std::mem::take(&mut self.open_line) {
            eprintln!();
        }
    }
}

/// What a [`ChannelSink`] forwards.
#[derive(Debug, Clone, PartialEq)]
pub enum LiveMessage {
    Begin(Box<RunToml>),
    Displacement(Vec<(f64, f64)>),
    Heap(Vec<(f64, f64)>),
    Event {
        t_s: f64,
        kind: String,
        detail: String,
    },
    Status(LiveStatus),
    End(String),
}

/// Forwards everything to a bounded channel without ever blocking the control loop: a
/// message that finds the channel full is counted in [`ChannelSink::dropped`] instead.
/// This is how a consumer in another thread (the live twin) plugs into `bench run`.
#[derive(Debug)]
pub struct ChannelSink {
    tx: SyncSender<LiveMessage>,
    dropped: Arc<AtomicU64>,
}

impl ChannelSink {
    /// The sink, its receiving end, and the counter of messages dropped for a full channel.
    pub fn new(capacity: usize) -> (Self, Receiver<LiveMessage>, Arc<AtomicU64>) {
        let (tx, rx) = sync_channel(capacity);
        let dropped = Arc::new(AtomicU64::new(0));
        (
            Self {
                tx,
                dropped: dropped.clone(),
            },
            rx,
            dropped,
        )
    }

    fn send(&self, m: LiveMessage) {
        match self.tx.try_send(m) {
            Ok(()) | Err(TrySendError::Disconnected(_)) => {}
            Err(TrySendError::Full(_)) => {
                self.dropped.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
}

impl LiveSink for ChannelSink {
    fn begin(&mut self, run: &RunToml) {
        self.send(LiveMessage::Begin(Box::new(run.clone())));
    }
    fn displacement(&mut self, samples: &[(f64, f64)]) {
        self.send(LiveMessage::Displacement(samples.to_vec()));
    }
    fn heap(&mut self, rows: &[(f64, f64)]) {
        self.send(LiveMessage::Heap(rows.to_vec()));
    }
    fn event(&mut self, t_s: f64, kind: &str, detail: &str) {
        self.send(LiveMessage::Event {
            t_s,
            kind: kind.into(),
            detail: detail.into(),
        });
    }
    fn status(&mut self, status: &LiveStatus) {
        self.send(LiveMessage::Status(status.clone()));
    }
    fn end(&mut self, id: &str) {
        self.send(LiveMessage::End(id.into()));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn the_meter_measures_rate_frequency_and_heap_slope() {
        let mut m = StatusMeter::default();
        let samples: Vec<(f64, f64)> = (0..10_000)
            .map(|i| {
                let t = f64::from(i) / 5000.0;
                (t, 0.27 * (2.0 * PI * 50.0 * t).sin())
            })
            .collect();
        m.push_displacement(&samples);
        assert!(
            (m.sample_rate_hz() - 5000.0).abs() < 1.0,
            "{}",
            m.sample_rate_hz()
        );
        let f = m.frequency_hz().expect("a sine");
        assert!((f - 50.0).abs() < 0.05, "{f}");
        let rows: Vec<(f64, f64)> = (0..500)
            .map(|i| (f64::from(i) * 0.02, 1.0 + 0.25 * f64::from(i) * 0.02))
            .collect();
        m.push_heap(&rows);
        assert!((m.heap_rate_mm_per_s().expect("rows") - 0.25).abs() < 1e-9);
        assert!((m.heap_mm().expect("rows") - (1.0 + 0.25 * 9.98)).abs() < 1e-9);
        // at rest (noise only) there is no frequency
        let mut rest = StatusMeter::default();
        rest.push_displacement(
            &(0..5000)
                .map(|i| (f64::from(i) / 5000.0, 1e-4 * f64::from(i % 7)))
                .collect::<Vec<_>>(),
        );
        assert_eq!(rest.frequency_hz(), None);
    }

    #[test]
    fn the_status_line_says_set_against_measured_and_what_is_wrong() {
        let mut s = LiveStatus {
            id: "paper-A0.30_f50".into(),
            t_s: 13.0,
            phase: "hold 12/60 s".into(),
            set_amplitude_mm: 0.3,
            amplitude_mm: Some(0.2994),
            set_frequency_hz: 50.0,
            frequency_hz: Some(50.01),
            heap_mm: Some(3.214),
            heap_rate_mm_per_s: Some(0.2541),
            sample_rate_hz: 5000.0,
            faults: vec![],
        };
        assert_eq!(
            s.line(),
            "paper-A0.30_f50 hold 12/60 s | A 0.299/0.300 mm | f 50.01/50.00 Hz | heap 3.21 mm +0.254 mm/s | 5000 S/s | ok"
        );
        s.amplitude_mm = None;
        s.heap_mm = None;
        s.faults = vec!["heap gauge out of range".into(), "2 gap(s)".into()];
        let l = s.line();
        assert!(l.contains("A -/0.300 mm") && l.contains("heap -"), "{l}");
        assert!(l.ends_with("heap gauge out of range, 2 gap(s)"), "{l}");
    }

    #[test]
    fn a_full_channel_drops_and_counts_instead_of_blocking() {
        let (mut sink, rx, dropped) = ChannelSink::new(2);
        for i in 0..5 {
            sink.heap(&[(f64::from(i), 0.0)]);
        }
        assert_eq!(dropped.load(Ordering::Relaxed), 3);
        assert_eq!(rx.try_iter().count(), 2);
    }
}
