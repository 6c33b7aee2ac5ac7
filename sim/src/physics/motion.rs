//! Wall motion: one interface for rigid translations of a wall body, with harmonic
//! drives (A sin(2 pi f t + phi) along any axis, and sums of such terms), a steady
//! travel at constant velocity between two times (the hopper hoisted in the angle of
//! repose test), sampled series (measured displacement samples turned into smooth
//! position and velocity, fed by the live twin) and tabulated series (position and
//! velocity given at each node, as the twin's reconstruction of a measured motion
//! writes them), and cross-axis motion (an axial motion with delayed copies of it along
//! the other two axes, [`CrossAxis`]).

mod cross_axis;

pub use cross_axis::CrossAxis;

use crate::error::SimError;
use crate::Vec3;

/// A rigid translation of a wall body over time.
pub trait WallMotion: Send + Sync + std::fmt::Debug {
    /// Displacement from the rest position at time t (m).
    fn displacement(&self, t: f64) -> Vec3;
    /// Velocity at time t (m/s).
    fn velocity(&self, t: f64) -> Vec3;
}

/// A wall that does not move.
#[derive(Debug, Clone, Copy, Default)]
pub struct Fixed;

impl WallMotion for Fixed {
    fn displacement(&self, _t: f64) -> Vec3 {
        Vec3::zeros()
    }
    fn velocity(&self, _t: f64) -> Vec3 {
        Vec3::zeros()
    }
}

/// A travel at constant velocity from `start` to `stop`, at rest before and after: the
/// displacement is `velocity (t - start)` inside, 0 before, `velocity (stop - start)`
/// after. The velocity jumps at both ends (a wall hoisted by a motor is at speed within
/// a few milliseconds; the beads it carries see the step as a one-step impulse).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Linear {
    pub start: f64,
    pub stop: f64,
    pub velocity: Vec3,
}

impl Linear {
    /// Travel at `velocity` (m/s) from `start` to `stop` (s).
    pub fn new(start: f64, stop: f64, velocity: Vec3) -> Result<Self, SimError> {
        if !(start.is_finite() && stop.is_finite() && stop >= start) {
            return Err(SimError::invalid(
                "motion.stop",
                format!("must be a time at or after the start ({start} s), got {stop} s"),
            ));
        }
        if !velocity.iter().all(|c| c.is_finite()) {
            return Err(SimError::invalid("motion.velocity", "must be finite"));
        }
        Ok(Linear {
            start,
            stop,
            velocity,
        })
    }
}

impl WallMotion for Linear {
    fn displacement(&self, t: f64) -> Vec3 {
        self.velocity * (t.clamp(self.start, self.stop) - self.start)
    }
    fn velocity(&self, t: f64) -> Vec3 {
        if t >= self.start && t < self.stop {
            self.velocity
        } else {
            Vec3::zeros()
        }
    }
}

/// One term A sin(2 pi f (t - t0) + phi) along a unit axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HarmonicTerm {
    pub axis: Vec3,
    pub amplitude: f64,
    pub frequency: f64,
    pub phase: f64,
}

/// A sum of harmonic terms that starts at `start` (at rest before it).
#[derive(Debug, Clone, PartialEq)]
pub struct Harmonic {
    pub start: f64,
    terms: Vec<HarmonicTerm>,
}

impl Harmonic {
    pub fn new(start: f64, terms: Vec<HarmonicTerm>) -> Result<Self, SimError> {
        let mut terms = terms;
        for (k, t) in terms.iter_mut().enumerate() {
            let n = t.axis.norm();
            if !(n > 0.0 && n.is_finite()) {
                return Err(SimError::invalid(
                    format!("drive.terms[{k}].axis"),
                    "must be a non-zero vector",
                ));
            }
            t.axis /= n;
            if !(t.amplitude >= 0.0 && t.amplitude.is_finite()) {
                return Err(SimError::invalid(
                    format!("drive.terms[{k}].amplitude"),
                    "must be >= 0",
                ));
            }
            if !(t.frequency > 0.0 && t.frequency.is_finite()) {
                return Err(SimError::invalid(
                    format!("drive.terms[{k}].frequency"),
                    "must be > 0",
                ));
            }
        }
        Ok(Harmonic { start, terms })
    }

    /// The lab's drive: x = A sin(2 pi f t) along `axis`, from `start`.
    pub fn sine(start: f64, axis: Vec3, amplitude: f64, frequency: f64) -> Result<Self, SimError> {
        Harmonic::new(
            start,
            vec![HarmonicTerm {
                axis,
                amplitude,
                frequency,
                phase: 0.0,
            }],
        )
    }

    pub fn terms(&self) -> &[HarmonicTerm] {
        &self.terms
    }
}

impl WallMotion for Harmonic {
    fn displacement(&self, t: f64) -> Vec3 {
        if t < self.start {
            return self.terms.iter().fold(Vec3::zeros(), |acc, k| {
                acc + k.axis * (k.amplitude * k.phase.sin())
            });
        }
        let tau = t - self.start;
        self.terms.iter().fold(Vec3::zeros(), |acc, k| {
            let w = 2.0 * std::f64::consts::PI * k.frequency;
            acc + k.axis * (k.amplitude * (w * tau + k.phase).sin())
        })
    }

    fn velocity(&self, t: f64) -> Vec3 {
        if t < self.start {
            return Vec3::zeros();
        }
        let tau = t - self.start;
        self.terms.iter().fold(Vec3::zeros(), |acc, k| {
            let w = 2.0 * std::f64::consts::PI * k.frequency;
            acc + k.axis * (k.amplitude * w * (w * tau + k.phase).cos())
        })
    }
}

/// Displacement samples (t_k, x_k) along an axis, turned into a smooth motion.
///
/// Each sample gets a smoothed value and slope from a local least-squares line over the
/// samples within `half_window` (s) of it, which tames sensor noise before it is
/// differentiated; between samples a cubic Hermite spline joins those values and slopes,
/// so the position is C1 and the velocity continuous. Before the first sample the wall
/// rests at the first value; after the last it holds the last value at rest (the live
/// twin appends samples as they arrive, so the last interval is always being extended).
#[derive(Debug, Clone, PartialEq)]
pub struct Sampled {
    pub axis: Vec3,
    pub start: f64,
    half_window: f64,
    t: Vec<f64>,
    x: Vec<f64>,
}

impl Sampled {
    /// An empty series along `axis`; sample times are relative to `start`.
    pub fn new(axis: Vec3, start: f64, half_window: f64) -> Result<Self, SimError> {
        let n = axis.norm();
        if !(n > 0.0 && n.is_finite()) {
            return Err(SimError::invalid("drive.axis", "must be a non-zero vector"));
        }
        if !(half_window >= 0.0 && half_window.is_finite()) {
            return Err(SimError::invalid("drive.smoothing_s", "must be >= 0"));
        }
        Ok(Sampled {
            axis: axis / n,
            start,
            half_window,
            t: Vec::new(),
            x: Vec::new(),
        })
    }

    /// Appends a sample; times must increase strictly.
    pub fn push(&mut self, t: f64, x: f64) -> Result<(), SimError> {
        if !(t.is_finite() && x.is_finite()) {
            return Err(SimError::invalid(
                format!("displacement sample {}", self.t.len()),
                "is not finite",
            ));
        }
        if let Some(&last) = self.t.last() {
            if t <= last {
                return Err(SimError::invalid(
                    format!("displacement sample {}", self.t.len()),
                    format!("time {t} s does not increase (previous {last} s)"),
                ));
            }
        }
        self.t.push(t);
        self.x.push(x);
        Ok(())
    }

    pub fn len(&self) -> usize {
        self.t.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Time of the last sample, relative to `start`.
    pub fn last_time(&self) -> Option<f64> {
        self.t.last().copied()
    }

    /// Smoothed value and slope at sample k.
    fn smoothed(&self, k: usize) -> (f64, f64) {
        let n = self.t.len();
        let tk = self.t[k];
        let mut a = k;
        while a > 0 && tk - self.t[a - 1] <= self.half_window {
            a -= 1;
        }
        let mut b = k;
        while b + 1 < n && self.t[b + 1] - tk <= self.half_window {
            b += 1;
        }
        // at least the neighbours, so that the slope is defined
        let a = if a == k && k > 0 { k - 1 } else { a };
        let b = if b == k && k + 1 < n { k + 1 } else { b };
        if a == b {
            return (self.x[k], 0.0);
        }
        let m = (b - a + 1) as f64;
        let (mut st, mut sx, mut stt, mut stx) = (0.0, 0.0, 0.0, 0.0);
        for i in a..=b {
            let dt = self.t[i] - tk;
            st += dt;
            sx += self.x[i];
            stt += dt * dt;
            stx += dt * self.x[i];
        }
        let den = m * stt - st * st;
        if den <= 0.0 {
            return (self.x[k], 0.0);
        }
        let slope = (m * stx - st * sx) / den;
        let value = (sx - slope * st) / m;
        (value, slope)
    }

    /// Position and velocity along the axis at time t (absolute).
    pub fn eval(&self, t: f64) -> (f64, f64) {
        let n = self.t.len();
        if n == 0 {
            return (0.0, 0.0);
        }
        let tau = t - self.start;
        if tau <= self.t[0] {
            return (self.smoothed(0).0, 0.0);
        }
        if tau >= self.t[n - 1] {
            return (self.smoothed(n - 1).0, 0.0);
        }
        let k = self.t.partition_point(|&s| s <= tau) - 1;
        let (t0, t1) = (self.t[k], self.t[k + 1]);
        let h = t1 - t0;
        let (x0, v0) = self.smoothed(k);
        let (x1, v1) = self.smoothed(k + 1);
        hermite((tau - t0) / h, h, x0, v0, x1, v1)
    }
}

impl WallMotion for Sampled {
    fn displacement(&self, t: f64) -> Vec3 {
        self.axis * self.eval(t).0
    }
    fn velocity(&self, t: f64) -> Vec3 {
        self.axis * self.eval(t).1
    }
}

/// A motion given as position and velocity at increasing nodes (t_k, x_k, v_k) along an
/// axis, joined by cubic Hermite pieces: the position is C1 and matches both the given
/// values and slopes at every node, so a reconstruction that already knows the velocity
/// (the twin's fit of the measured motion) loses nothing to finite differences. Node
/// times are relative to `start`; before the first node the wall rests at x_0, after the
/// last it rests at x_last.
#[derive(Debug, Clone, PartialEq)]
pub struct Tabulated {
    pub axis: Vec3,
    pub start: f64,
    t: Vec<f64>,
    x: Vec<f64>,
    v: Vec<f64>,
}

impl Tabulated {
    /// `field` names the input in errors (e.g. the file the nodes came from).
    pub fn new(
        axis: Vec3,
        start: f64,
        t: Vec<f64>,
        x: Vec<f64>,
        v: Vec<f64>,
        field: &str,
    ) -> Result<Self, SimError> {
        let n = axis.norm();
        if !(n > 0.0 && n.is_finite()) {
            return Err(SimError::invalid(
                format!("{field}: axis"),
                "must be a non-zero vector",
            ));
        }
        if t.len() != x.len() || t.len() != v.len() {
            return Err(SimError::invalid(
                field,
                format!(
                    "{} times, {} positions and {} velocities: one of each per node",
                    t.len(),
                    x.len(),
                    v.len()
                ),
            ));
        }
        if t.len() < 2 {
            return Err(SimError::invalid(field, "needs at least two nodes"));
        }
        for k in 0..t.len() {
            if !(t[k].is_finite() && x[k].is_finite() && v[k].is_finite()) {
                return Err(SimError::invalid(
                    format!("{field}: node {k}"),
                    "is not finite",
                ));
            }
            if k > 0 && t[k] <= t[k - 1] {
                return Err(SimError::invalid(
                    format!("{field}: node {k}"),
                    format!(
                        "time {} s does not increase (previous {} s)",
                        t[k],
                        t[k - 1]
                    ),
                ));
            }
        }
        Ok(Tabulated {
            axis: axis / n,
            start,
            t,
            x,
            v,
        })
    }

    /// Position and velocity along the axis at time t (absolute).
    pub fn eval(&self, t: f64) -> (f64, f64) {
        let n = self.t.len();
        let tau = t - self.start;
        if tau <= self.t[0] {
            return (self.x[0], 0.0);
        }
        if tau >= self.t[n - 1] {
            return (self.x[n - 1], 0.0);
        }
        let k = self.t.partition_point(|&s| s <= tau) - 1;
        let h = self.t[k + 1] - self.t[k];
        let s = (tau - self.t[k]) / h;
        hermite(s, h, self.x[k], self.v[k], self.x[k + 1], self.v[k + 1])
    }

    /// Node times relative to `start`: the span the table covers.
    pub fn span(&self) -> (f64, f64) {
        (self.t[0], self.t[self.t.len() - 1])
    }
}

/// The cubic Hermite piece through (x0, v0) at s = 0 and (x1, v1) at s = 1 over an
/// interval of length h: position and its time derivative at s.
fn hermite(s: f64, h: f64, x0: f64, v0: f64, x1: f64, v1: f64) -> (f64, f64) {
    let (s2, s3) = (s * s, s * s * s);
    let pos = (2.0 * s3 - 3.0 * s2 + 1.0) * x0
        + (s3 - 2.0 * s2 + s) * h * v0
        + (-2.0 * s3 + 3.0 * s2) * x1
        + (s3 - s2) * h * v1;
    let vel = ((6.0 * s2 - 6.0 * s) * x0
        + (3.0 * s2 - 4.0 * s + 1.0) * h * v0
        + (-6.0 * s2 + 6.0 * s) * x1
        + (3.0 * s2 - 2.0 * s) * h * v1)
        / h;
    (pos, vel)
}

impl WallMotion for Tabulated {
    fn displacement(&self, t: f64) -> Vec3 {
        self.axis * self.eval(t).0
    }
    fn velocity(&self, t: f64) -> Vec3 {
        self.axis * self.eval(t).1
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn sine_and_its_derivative() {
        let m = Harmonic::sine(1.0, Vec3::x(), 0.3e-3, 50.0).expect("valid");
        assert_eq!(m.displacement(0.5), Vec3::zeros());
        let t = 1.0 + 0.005; // a quarter period in
        assert!((m.displacement(t).x - 0.3e-3).abs() < 1e-15);
        assert!(m.velocity(t).x.abs() < 1e-12);
        assert!((m.velocity(1.0).x - 0.3e-3 * 2.0 * PI * 50.0).abs() < 1e-12);
    }

    #[test]
    fn linear_travel_rests_moves_and_holds() {
        let v = Vec3::new(0.0, 0.0, 5e-3);
        let m = Linear::new(1.0, 3.0, v).expect("valid");
        assert_eq!(m.displacement(0.5), Vec3::zeros());
        assert_eq!(m.velocity(0.5), Vec3::zeros());
        assert!((m.displacement(2.0).z - 5e-3).abs() < 1e-15);
        assert_eq!(m.velocity(2.0), v);
        // held at the end position, at rest
        assert!((m.displacement(10.0).z - 10e-3).abs() < 1e-15);
        assert_eq!(m.velocity(3.0), Vec3::zeros());
        // the velocity is the derivative of the displacement inside the travel
        let (a, b) = (1.7, 1.7 + 1e-6);
        let fd = (m.displacement(b) - m.displacement(a)) / (b - a);
        assert!((fd - v).norm() < 1e-9, "{fd:?}");
        let err = Linear::new(2.0, 1.0, v).expect_err("stop before start");
        assert!(err.to_string().contains("motion.stop"), "{err}");
    }

    #[test]
    fn sampled_sine_recovers_position_and_velocity() {
        // 10 kHz samples of the lab drive; no noise, no smoothing.
        // Cubic Hermite with finite-difference slopes: errors O(h^2) in velocity.
        let mut s = Sampled::new(Vec3::x(), 0.0, 0.0).expect("valid");
        let (a, w) = (0.3e-3, 2.0 * PI * 50.0);
        for k in 0..2000 {
            let t = k as f64 * 1e-4;
            s.push(t, a * (w * t).sin()).expect("increasing");
        }
        let mut worst_x: f64 = 0.0;
        let mut worst_v: f64 = 0.0;
        for k in 0..1000 {
            let t = 0.01 + k as f64 * 1.37e-4;
            let (x, v) = s.eval(t);
            worst_x = worst_x.max((x - a * (w * t).sin()).abs());
            worst_v = worst_v.max((v - a * w * (w * t).cos()).abs());
        }
        // tolerances: 0.1 % of A and 1 % of A w
        assert!(worst_x < 1e-3 * a, "{worst_x}");
        assert!(worst_v < 1e-2 * a * w, "{worst_v}");
    }

    #[test]
    fn sampled_refuses_time_going_back() {
        let mut s = Sampled::new(Vec3::x(), 0.0, 0.0).expect("valid");
        s.push(1.0, 0.0).expect("first");
        let err = s.push(1.0, 0.0).expect_err("not increasing");
        assert!(err.to_string().contains("sample 1"), "{err}");
    }

    #[test]
    fn tabulated_matches_its_nodes_and_interpolates_a_sine() {
        // Nodes every 0.1 ms of the lab drive with exact slopes: the Hermite pieces are
        // 4th-order accurate (h^4 A w^4 / 384 = 2.5e-9 A here), so between nodes the
        // position is within 1e-8 of A and the velocity within 1e-6 of A w.
        let (a, w) = (0.3e-3, 2.0 * PI * 50.0);
        let t: Vec<f64> = (0..2001).map(|k| k as f64 * 1e-4).collect();
        let x: Vec<f64> = t.iter().map(|t| a * (w * t).sin()).collect();
        let v: Vec<f64> = t.iter().map(|t| a * w * (w * t).cos()).collect();
        let m = Tabulated::new(Vec3::x(), 1.0, t, x, v, "motion").expect("valid");
        assert_eq!(m.displacement(0.5), Vec3::zeros());
        assert_eq!(m.velocity(0.5), Vec3::zeros());
        assert!((m.velocity(1.0 + 1e-4).x - a * w * (w * 1e-4).cos()).abs() < 1e-15);
        let (mut wx, mut wv): (f64, f64) = (0.0, 0.0);
        for k in 0..1000 {
            let tau = 0.01 + k as f64 * 1.37e-4;
            let (p, q) = m.eval(1.0 + tau);
            wx = wx.max((p - a * (w * tau).sin()).abs());
            wv = wv.max((q - a * w * (w * tau).cos()).abs());
        }
        assert!(wx < 1e-8 * a, "{wx}");
        assert!(wv < 1e-6 * a * w, "{wv}");
        // after the last node the wall rests where it ended
        let (p, q) = m.eval(1.0 + 0.3);
        assert_eq!(q, 0.0);
        assert!((p - a * (w * 0.2).sin()).abs() < 1e-18);
    }

    #[test]
    fn tabulated_refuses_bad_nodes_by_name() {
        let ok = || (vec![0.0, 1.0], vec![0.0, 0.0], vec![0.0, 0.0]);
        let (t, x, _) = ok();
        let err = Tabulated::new(Vec3::x(), 0.0, t, x, vec![0.0], "m.csv").expect_err("len");
        assert!(err.to_string().contains("m.csv"), "{err}");
        let (_, x, v) = ok();
        let err = Tabulated::new(Vec3::x(), 0.0, vec![0.0, 0.0], x, v, "m.csv").expect_err("time");
        assert!(err.to_string().contains("node 1"), "{err}");
        let (t, _, v) = ok();
        let err =
            Tabulated::new(Vec3::x(), 0.0, t, vec![0.0, f64::NAN], v, "m.csv").expect_err("nan");
        assert!(err.to_string().contains("node 1"), "{err}");
    }
}
