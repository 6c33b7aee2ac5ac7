//! The plant's true trough motion: the drive ramped up to its setpoint, held, and ramped
//! down, with the harmonic distortion and the frequency error a real exciter has.

use crate::twin::motion_file::MotionNodes;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// How the exciter really moves the trough (beyond the commanded A and f).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionSpec {
    /// Linear ramps of the amplitude at the start and the end (s).
    #[serde(default = "ramp")]
    pub ramp_s: f64,
    /// Time at the setpoint between the ramps (s).
    pub hold_s: f64,
    /// Harmonics as [order, amplitude relative to the fundamental, phase (rad)].
    #[serde(default)]
    pub harmonics: Vec<[f64; 3]>,
    /// The box's frequency error: it drives f (1 + this).
    #[serde(default)]
    pub frequency_error: f64,
    /// The amplitude the box reaches, relative to the setpoint.
    #[serde(default = "one")]
    pub amplitude_ratio: f64,
}

fn ramp() -> f64 {
    0.6
}
fn one() -> f64 {
    1.0
}

impl MotionSpec {
    pub fn check(&self, prefix: &str) -> anyhow::Result<()> {
        super::sensors::check(
            prefix,
            &[
                ("ramp_s", self.ramp_s, false),
                ("hold_s", self.hold_s, true),
                ("amplitude_ratio", self.amplitude_ratio, true),
            ],
        )?;
        if !(self.frequency_error.is_finite() && self.frequency_error.abs() < 0.5) {
            anyhow::bail!(
                "{prefix}.frequency_error = {}: must lie within (-0.5, 0.5)",
                self.frequency_error
            );
        }
        for (k, h) in self.harmonics.iter().enumerate() {
            if !(h[0] >= 2.0 && h[0].fract() == 0.0 && h[1].is_finite() && h[1] >= 0.0) {
                anyhow::bail!(
                    "{prefix}.harmonics[{k}] = {h:?}: must be [order >= 2 (whole), ratio >= 0, phase]"
                );
            }
        }
        Ok(())
    }

    /// When the drive goes off (s after it went on).
    pub fn drive_off_s(&self) -> f64 {
        2.0 * self.ramp_s + self.hold_s
    }
}

/// The motion of one run: the spec at a setpoint.
#[derive(Debug, Clone)]
pub struct TrueMotion {
    pub spec: MotionSpec,
    pub amplitude_mm: f64,
    pub frequency_hz: f64,
}

impl TrueMotion {
    /// The amplitude envelope (mm) and its rate of change (mm/s) at t.
    fn envelope(&self, t: f64) -> (f64, f64) {
        let a = self.amplitude_mm * self.spec.amplitude_ratio;
        let r = self.spec.ramp_s;
        let off = self.spec.drive_off_s();
        if t <= 0.0 || t >= off {
            (0.0, 0.0)
        } else if r > 0.0 && t < r {
            (a * t / r, a / r)
        } else if r > 0.0 && t > off - r {
            (a * (off - t) / r, -a / r)
        } else {
            (a, 0.0)
        }
    }

    /// Position (mm), velocity (mm/s) and acceleration (mm/s^2) at t.
    pub fn at(&self, t: f64) -> (f64, f64, f64) {
        let (e, de) = self.envelope(t);
        let w = 2.0 * PI * self.frequency_hz * (1.0 + self.spec.frequency_error);
        let mut terms = vec![(1.0, 1.0, 0.0)];
        terms.extend(self.spec.harmonics.iter().map(|h| (h[0], h[1], h[2])));
        let (mut f, mut f1, mut f2) = (0.0, 0.0, 0.0);
        for (k, ratio, phase) in terms {
            let (s, c) = (k * w * t + phase).sin_cos();
            f += ratio * s;
            f1 += ratio * k * w * c;
            f2 -= ratio * k * w * k * w * s;
        }
        // the ramps' kinks carry no impulse into the acceleration (de is piecewise
        // constant), as a real box's current ramps do not
        (e * f, de * f + e * f1, 2.0 * de * f1 + e * f2)
    }
}

/// A motion at the engine's nodes (SI) every `step_s` from 0 to `off_s`; `at` gives the
/// position, velocity and acceleration in mm, mm/s and mm/s^2.
pub fn tabulate(at: impl Fn(f64) -> (f64, f64, f64), off_s: f64, step_s: f64) -> MotionNodes {
    let n = (off_s / step_s).round() as usize;
    let mut nodes = MotionNodes::default();
    for k in 0..=n {
        let t = (k as f64 * step_s).min(off_s);
        let (x, v, a) = at(t);
        nodes.t.push(t);
        nodes.x.push(x * 1e-3);
        nodes.v.push(v * 1e-3);
        nodes.a.push(a * 1e-3);
    }
    nodes
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramps_hold_and_stops() {
        let m = TrueMotion {
            spec: MotionSpec {
                ramp_s: 0.5,
                hold_s: 1.0,
                harmonics: vec![],
                frequency_error: 0.0,
                amplitude_ratio: 1.0,
            },
            amplitude_mm: 0.3,
            frequency_hz: 50.0,
        };
        assert_eq!(m.at(-0.1), (0.0, 0.0, 0.0));
        assert_eq!(m.at(2.5), (0.0, 0.0, 0.0));
        // a quarter period into the hold: the peak
        let (x, v, _) = m.at(0.505);
        assert!((x - 0.3).abs() < 1e-12 && v.abs() < 1e-9, "{x} {v}");
        // near half way up the ramp, at a peak (t = 0.005 + 0.02 k): 49 % of A
        assert!((m.at(0.245).0 - 0.147).abs() < 1e-9, "{}", m.at(0.245).0);
        assert_eq!(m.spec.drive_off_s(), 2.0);
    }
}
