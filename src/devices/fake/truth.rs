//! What the simulated sensors see: the trough's true motion and the heap's true height.
//! Both are traits so that a recorded run or, later, the DEM twin can stand in.

use crate::record::RunRecord;

/// The exciter's output at a moment, as the simulated box reports it.
#[derive(Debug, Clone, Copy, Default)]
pub struct DriveNow {
    pub amplitude_mm: f64,
    pub frequency_hz: f64,
}

/// True trough displacement along its axis, positive uphill.
pub trait MotionTruth: Send {
    /// Called with increasing `t_s` (device time in seconds).
    fn x_mm(&mut self, t_s: f64, drive: DriveNow) -> f64;
}

/// True heap height in the silo above its empty floor.
///
/// Object-safe (the fake gateway holds a `Box<dyn HeapTruth>`), so a DEM-driven source
/// can stand in for the model.
pub trait HeapTruth: Send {
    /// Called with increasing `t_s` (device time in seconds).
    fn h_mm(&mut self, t_s: f64, drive: DriveNow) -> f64;
    /// The operator emptied the silo and poured the fill back onto the trough; a source
    /// that cannot (a recording) keeps going.
    fn empty(&mut self) {}
}

/// x = A sin φ with φ integrated from the (possibly changing) frequency, plus an optional
/// second harmonic (`distortion`, fraction of A) and cross-axis motion leaking into the
/// sensor (`cross_axis`, fraction of A at 90°).
#[derive(Debug, Clone, Default)]
pub struct Harmonic {
    pub distortion: f64,
    pub cross_axis: f64,
    phase: f64,
    last_t: Option<f64>,
}

impl Harmonic {
    pub fn new(distortion: f64, cross_axis: f64) -> Self {
        Self {
            distortion,
            cross_axis,
            phase: 0.0,
            last_t: None,
        }
    }
}

impl MotionTruth for Harmonic {
    fn x_mm(&mut self, t_s: f64, d: DriveNow) -> f64 {
        let dt = self.last_t.map_or(0.0, |t0| t_s - t0);
        self.last_t = Some(t_s);
        self.phase = (self.phase + 2.0 * std::f64::consts::PI * d.frequency_hz * dt)
            .rem_euclid(2.0 * std::f64::consts::PI);
        let p = self.phase;
        d.amplitude_mm * (p.sin() + self.distortion * (2.0 * p).sin() + self.cross_axis * p.cos())
    }
}

/// Heap model: beads arrive after a transport delay at a rate that grows with how far
/// the peak acceleration exceeds gravity's normal component (no transport below it), and
/// that falls as the fill runs out: dh/dt = gain (Γ − 1) (1 − h / capacity), so the heap
/// never outgrows what the fill can make.
#[derive(Debug, Clone)]
pub struct SimpleHeap {
    /// Height gain in mm/s per unit of (Γ − 1), Γ = Aω²/(g cos θ), with a full trough.
    pub gain_mm_per_s: f64,
    pub inclination_deg: f64,
    pub delay_s: f64,
    /// The height the whole fill makes in the silo, V_tot / (π d0² / 4); `None`: no limit
    /// (a fill that never runs out, to drive the gauge to its range).
    pub capacity_mm: Option<f64>,
    h_mm: f64,
    last_t: Option<f64>,
    history: std::collections::VecDeque<(f64, f64)>,
}

impl SimpleHeap {
    pub fn new(gain_mm_per_s: f64, inclination_deg: f64, delay_s: f64) -> Self {
        Self {
            gain_mm_per_s,
            inclination_deg,
            delay_s,
            capacity_mm: None,
            h_mm: 0.0,
            last_t: None,
            history: Default::default(),
        }
    }

    /// The same model with a fill that makes at most `capacity_mm` of heap.
    pub fn with_capacity(mut self, capacity_mm: f64) -> Self {
        self.capacity_mm = Some(capacity_mm);
        self
    }
}

impl HeapTruth for SimpleHeap {
    fn h_mm(&mut self, t_s: f64, d: DriveNow) -> f64 {
        let w = 2.0 * std::f64::consts::PI * d.frequency_hz;
        let gamma =
            d.amplitude_mm * 1e-3 * w * w / (9.80665 * self.inclination_deg.to_radians().cos());
        let rate = self.gain_mm_per_s * (gamma - 1.0).max(0.0);
        self.history.push_back((t_s, rate));
        // The rate that reaches the silo now left the fill region `delay_s` ago.
        let mut delayed = 0.0;
        while let Some(&(t0, r)) = self.history.front() {
            if t_s - t0 >= self.delay_s {
                delayed = r;
                self.history.pop_front();
            } else {
                break;
            }
        }
        let dt = self.last_t.map_or(0.0, |t0| t_s - t0);
        self.last_t = Some(t_s);
        let left = match self.capacity_mm {
            Some(c) if c > 0.0 => (1.0 - self.h_mm / c).max(0.0),
            Some(_) => 0.0,
            None => 1.0,
        };
        self.h_mm += delayed * left * dt;
        self.h_mm
    }

    fn empty(&mut self) {
        self.h_mm = 0.0;
        self.history.clear();
    }
}

/// Plays a stored run back: linear interpolation in its series, holding the ends.
#[derive(Debug, Clone)]
pub struct Playback {
    series: Vec<(f64, f64)>,
    i: usize,
}

impl Playback {
    pub fn displacement(run: &RunRecord) -> Self {
        Self {
            series: run.displacement.clone(),
            i: 0,
        }
    }

    pub fn heap(run: &RunRecord) -> Self {
        Self {
            series: run.heap.clone(),
            i: 0,
        }
    }

    fn at(&mut self, t: f64) -> f64 {
        let s = &self.series;
        if s.is_empty() {
            return 0.0;
        }
        while self.i + 1 < s.len() && s[self.i + 1].0 <= t {
            self.i += 1;
        }
        let (t0, v0) = s[self.i];
        match s.get(self.i + 1) {
            Some(&(t1, v1)) if t > t0 => v0 + (v1 - v0) * ((t - t0) / (t1 - t0)).min(1.0),
            _ => v0,
        }
    }
}

impl MotionTruth for Playback {
    fn x_mm(&mut self, t_s: f64, _: DriveNow) -> f64 {
        self.at(t_s)
    }
}

impl HeapTruth for Playback {
    fn h_mm(&mut self, t_s: f64, _: DriveNow) -> f64 {
        self.at(t_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_heap_approaches_what_the_fill_makes_and_starts_again_when_emptied() {
        let mut h = SimpleHeap::new(2.0, 10.0, 0.0).with_capacity(24.0);
        let d = DriveNow {
            amplitude_mm: 0.3,
            frequency_hz: 50.0,
        };
        let mut last = 0.0;
        for i in 0..=60_000 {
            last = h.h_mm(f64::from(i) * 1e-3, d);
            assert!(last <= 24.0);
        }
        // rate 2 (Γ − 1) ≈ 4.1 mm/s at 0.3 mm, 50 Hz: e-folding in ~6 s, so 60 s is full
        assert!(last > 23.9, "{last}");
        h.empty();
        assert!(h.h_mm(60.001, d) < 0.01, "one ms of heap after emptying");
    }
}
