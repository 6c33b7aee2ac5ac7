//! What the host does with each sample block while a setpoint runs: writes the samples
//! to the record, averages the heap gauge into `heap.csv` rows, checks every channel's
//! flags (and the readings themselves: at an ADC rail, beyond what the fill can make),
//! and writes every change as an event, to the record and to the live sinks.

use std::time::Instant;

use firmware_protocol::StatusFlags;

use super::live::{LiveSink, StatusMeter};
use super::BenchError;
use crate::devices::gateway::Batch;
use crate::devices::sensors::{channel_name, LASER_CHANNEL};
use crate::record::check::FILL_MARGIN;
use crate::record::Recorder;
use crate::safety::{AmplitudeMonitor, Trip};

/// One setpoint's acquisition state.
pub(super) struct Acq<'a> {
    pub rec: Recorder,
    pub live: &'a mut Vec<Box<dyn LiveSink>>,
    /// Device time (s) of drive-on; record time is device time minus this.
    pub t0: f64,
    pub monitor: AmplitudeMonitor,
    pub meter: StatusMeter,
    pub last_sample: Instant,
    pub last_t: f64,
    /// Heap height the gauge read at rest before drive-on, taken off every row (0: the
    /// heights are measured from the device map's empty reading).
    pub heap_offset_mm: f64,
    pub heap_interval_s: f64,
    heap_acc: (f64, f64, u32),
    heap_next: f64,
    /// The heap height the whole fill makes; above it (with a margin) a reading is flagged.
    pub fill_height_mm: f64,
    /// Channels streamed: the laser, and the gauge if the bench has one.
    pub channels: u8,
    pub samples: u64,
    pub gaps: u64,
    pub link_noise: u64,
    out_of_range: [bool; 2],
    alarm: [bool; 2],
    beyond_fill: bool,
}

impl<'a> Acq<'a> {
    pub fn new(rec: Recorder, live: &'a mut Vec<Box<dyn LiveSink>>, window_s: f64) -> Self {
        Self {
            rec,
            live,
            t0: 0.0,
            monitor: AmplitudeMonitor::new(window_s),
            meter: StatusMeter::default(),
            last_sample: Instant::now(),
            last_t: 0.0,
            heap_offset_mm: 0.0,
            heap_interval_s: 0.02,
            heap_acc: (0.0, 0.0, 0),
            heap_next: 0.0,
            fill_height_mm: f64::INFINITY,
            channels: 1,
            samples: 0,
            gaps: 0,
            link_noise: 0,
            out_of_range: [false; 2],
            alarm: [false; 2],
            beyond_fill: false,
        }
    }

    /// Writes an event to the record and to every live sink.
    pub fn event(&mut self, t_s: f64, kind: &str, detail: &str) -> Result<(), BenchError> {
        self.rec.event(t_s, kind, detail)?;
        for s in self.live.iter_mut() {
            s.event(t_s, kind, detail);
        }
        Ok(())
    }

    /// What is wrong right now, for the status line.
    pub fn faults(&self) -> Vec<String> {
        let mut f = Vec::new();
        for ch in 0..self.channels {
            let c = usize::from(ch);
            if self.out_of_range[c] {
                f.push(format!("{} out of range", channel_name(ch)));
            }
            if self.alarm[c] {
                f.push(format!("{} alarm", channel_name(ch)));
            }
        }
        if self.beyond_fill {
            f.push("heap beyond what the fill can make".into());
        }
        if self.gaps > 0 {
            f.push(format!("{} gap(s)", self.gaps));
        }
        if self.link_noise > 0 {
            f.push(format!("{} link noise", self.link_noise));
        }
        f
    }

    /// Takes one block; returns the trip it calls for, if any.
    pub fn take(&mut self, b: &Batch) -> Result<Option<Trip>, BenchError> {
        if let Some(lost) = &b.lost {
            self.gaps += 1;
            let detail = format!(
                "{} frame(s) lost; no samples between t = {:.6} s and {:.6} s",
                lost.frames_lost,
                lost.from_s - self.t0,
                lost.to_s - self.t0
            );
            tracing::warn!("gap: {detail}");
            self.event(lost.from_s - self.t0, "gap", &detail)?;
        }
        let xs: Vec<(f64, f64)> = b
            .displacement
            .iter()
            .map(|&(t, x)| (t - self.t0, x))
            .collect();
        for &(t, x) in &xs {
            self.rec.displacement(t, x)?;
            self.monitor.push(t, x);
            self.last_t = t;
            self.samples += 1;
        }
        if !xs.is_empty() {
            self.last_sample = b.arrived;
            self.meter.push_displacement(&xs);
            for s in self.live.iter_mut() {
                s.displacement(&xs);
            }
        }
        let mut rows = Vec::new();
        for &(t, h) in &b.heap {
            let t = t - self.t0;
            let h = h - self.heap_offset_mm;
            self.heap_acc = (
                self.heap_acc.0 + t,
                self.heap_acc.1 + h,
                self.heap_acc.2 + 1,
            );
            if t >= self.heap_next {
                let n = f64::from(self.heap_acc.2);
                rows.push((self.heap_acc.0 / n, self.heap_acc.1 / n));
                self.heap_acc = (0.0, 0.0, 0);
                self.heap_next = t + self.heap_interval_s;
            }
        }
        for &(t, h) in &rows {
            self.rec.heap(t, h)?;
            let beyond = h > (1.0 + FILL_MARGIN) * self.fill_height_mm;
            if beyond != self.beyond_fill {
                self.beyond_fill = beyond;
                let (kind, detail) = if beyond {
                    (
                        "heap_beyond_fill",
                        format!(
                            "channel 1 (heap gauge): {h:.3} mm is more than the {:.3} mm the fill can make",
                            self.fill_height_mm
                        ),
                    )
                } else {
                    (
                        "heap_within_fill",
                        format!("channel 1 (heap gauge): {h:.3} mm"),
                    )
                };
                tracing::warn!("{kind}: {detail}");
                self.event(t, kind, &detail)?;
            }
        }
        if !rows.is_empty() {
            self.meter.push_heap(&rows);
            for s in self.live.iter_mut() {
                s.heap(&rows);
            }
        }
        let t = self.last_t;
        for ch in 0..self.channels {
            let c = usize::from(ch);
            let alarm = b.flags.intersects(StatusFlags::sensor_alarm(ch));
            if alarm && ch == LASER_CHANNEL {
                // Without a trustworthy laser the over-amplitude check is blind: stop.
                self.alarm[c] = true;
                return Ok(Some(Trip::SensorAlarm { channel: ch }));
            }
            if alarm != self.alarm[c] {
                self.alarm[c] = alarm;
                let (kind, what) = if alarm {
                    ("sensor_alarm", "raised its alarm output: readings invalid")
                } else {
                    ("alarm_cleared", "alarm output cleared")
                };
                let detail = format!("channel {ch} ({}): {what}", channel_name(ch));
                tracing::warn!("{detail}");
                self.event(t, kind, &detail)?;
            }
            let flagged = b.flags.intersects(StatusFlags::out_of_range(ch));
            let oor = flagged || b.at_rail[c];
            if oor != self.out_of_range[c] {
                self.out_of_range[c] = oor;
                let (kind, what) = match (oor, flagged) {
                    (true, true) => ("out_of_range", "out of its range (flagged by the gateway)"),
                    (true, false) => ("out_of_range", "reading at a rail of the ADC: clipped"),
                    (false, _) => ("back_in_range", "back in its range"),
                };
                let detail = format!("channel {ch} ({}): {what}", channel_name(ch));
                tracing::warn!("{detail}");
                self.event(t, kind, &detail)?;
            }
        }
        Ok(None)
    }
}
