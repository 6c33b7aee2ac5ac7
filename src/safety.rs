//! Safety limits and the checks that stop the drive.
//!
//! Limits come from config and are checked before anything is sent to the box. At run
//! time the bench stops the drive on: a second Ctrl-C, SIGTERM, SIGHUP or a panic; the
//! laser's alarm; no samples for longer than `sample_timeout_ms`; a measured amplitude
//! above `overamplitude_factor × setpoint` (plus a noise floor, so that a near-zero
//! setpoint during a ramp does not trip on sensor noise). Amplitude is only ever ramped,
//! except by those stops. This module reads no files and knows no devices.

use std::collections::VecDeque;
use std::time::Duration;

use serde::{Deserialize, Serialize};

const G_M_S2: f64 = 9.80665;

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    pub max_amplitude_mm: f64,
    pub min_frequency_hz: f64,
    pub max_frequency_hz: f64,
    /// Peak acceleration A(2πf)² of the trough.
    pub max_acceleration_m_s2: f64,
    /// Amplitude slew rate used for ramps up and down.
    pub ramp_rate_mm_per_s: f64,
    /// Timeout programmed into the box's comms-loss watchdog.
    pub watchdog_timeout_ms: u64,
    /// The drive is stopped when no displacement sample arrives for this long.
    #[serde(default = "default_sample_timeout_ms")]
    pub sample_timeout_ms: u64,
    #[serde(default = "default_overamplitude_factor")]
    pub overamplitude_factor: f64,
    #[serde(default = "default_noise_floor_mm")]
    pub amplitude_noise_floor_mm: f64,
}

fn default_sample_timeout_ms() -> u64 {
    100
}
fn default_overamplitude_factor() -> f64 {
    1.5
}
fn default_noise_floor_mm() -> f64 {
    0.05
}

/// A setpoint refused by the limits.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LimitError {
    #[error("amplitude {amplitude_mm} mm exceeds max_amplitude_mm = {max} mm")]
    Amplitude { amplitude_mm: f64, max: f64 },
    #[error("frequency {frequency_hz} Hz is outside [{min}, {max}] Hz")]
    Frequency {
        frequency_hz: f64,
        min: f64,
        max: f64,
    },
    #[error("peak acceleration {accel:.1} m/s² ({g:.2} g) exceeds max_acceleration_m_s2 = {max}")]
    Acceleration { accel: f64, g: f64, max: f64 },
    #[error("amplitude {0} mm is not a finite, non-negative number")]
    NotFinite(f64),
}

/// A limit that is not a usable number: the field (`limits.…`) and what is wrong. The
/// config loader adds the file's name; this module reads no files, so the drivers can
/// use it without a way back into the device layer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("field `{field}`: {message}")]
pub struct InvalidLimit {
    pub field: &'static str,
    pub message: String,
}

fn check_range(field: &'static str, value: f64, lo: f64, hi: f64) -> Result<(), InvalidLimit> {
    if !value.is_finite() || value < lo || value > hi {
        return Err(InvalidLimit {
            field,
            message: format!("{value} is outside the allowed range [{lo}, {hi}]"),
        });
    }
    Ok(())
}

/// Peak acceleration of x = A sin 2πft, in m/s².
pub fn peak_acceleration_m_s2(amplitude_mm: f64, frequency_hz: f64) -> f64 {
    let w = 2.0 * std::f64::consts::PI * frequency_hz;
    amplitude_mm * 1e-3 * w * w
}

impl Limits {
    /// Checks every limit's range; a config loader names the file around the error.
    pub fn validate(&self) -> Result<(), InvalidLimit> {
        check_range("limits.max_amplitude_mm", self.max_amplitude_mm, 0.0, 10.0)?;
        check_range(
            "limits.min_frequency_hz",
            self.min_frequency_hz,
            0.1,
            5000.0,
        )?;
        check_range(
            "limits.max_frequency_hz",
            self.max_frequency_hz,
            self.min_frequency_hz,
            5000.0,
        )?;
        check_range(
            "limits.max_acceleration_m_s2",
            self.max_acceleration_m_s2,
            0.0,
            2000.0,
        )?;
        check_range(
            "limits.ramp_rate_mm_per_s",
            self.ramp_rate_mm_per_s,
            1e-3,
            100.0,
        )?;
        check_range(
            "limits.watchdog_timeout_ms",
            self.watchdog_timeout_ms as f64,
            20.0,
            60_000.0,
        )?;
        check_range(
            "limits.sample_timeout_ms",
            self.sample_timeout_ms as f64,
            5.0,
            10_000.0,
        )?;
        check_range(
            "limits.overamplitude_factor",
            self.overamplitude_factor,
            1.0,
            10.0,
        )?;
        check_range(
            "limits.amplitude_noise_floor_mm",
            self.amplitude_noise_floor_mm,
            0.0,
            1.0,
        )?;
        Ok(())
    }

    /// Checks one operating point against every limit.
    pub fn check(&self, amplitude_mm: f64, frequency_hz: f64) -> Result<(), LimitError> {
        if !amplitude_mm.is_finite() || amplitude_mm < 0.0 {
            return Err(LimitError::NotFinite(amplitude_mm));
        }
        if amplitude_mm > self.max_amplitude_mm {
            return Err(LimitError::Amplitude {
                amplitude_mm,
                max: self.max_amplitude_mm,
            });
        }
        if !(self.min_frequency_hz..=self.max_frequency_hz).contains(&frequency_hz) {
            return Err(LimitError::Frequency {
                frequency_hz,
                min: self.min_frequency_hz,
                max: self.max_frequency_hz,
            });
        }
        let accel = peak_acceleration_m_s2(amplitude_mm, frequency_hz);
        if accel > self.max_acceleration_m_s2 {
            return Err(LimitError::Acceleration {
                accel,
                g: accel / G_M_S2,
                max: self.max_acceleration_m_s2,
            });
        }
        Ok(())
    }

    pub fn watchdog_timeout(&self) -> Duration {
        Duration::from_millis(self.watchdog_timeout_ms)
    }

    pub fn sample_timeout(&self) -> Duration {
        Duration::from_millis(self.sample_timeout_ms)
    }

    /// The largest amplitude a healthy drive may show at `setpoint_mm`.
    pub fn amplitude_ceiling_mm(&self, setpoint_mm: f64) -> f64 {
        self.overamplitude_factor * setpoint_mm + self.amplitude_noise_floor_mm
    }
}

/// Moves an amplitude towards a target at a bounded slew rate: ramps, never steps.
#[derive(Debug, Clone)]
pub struct Ramp {
    rate_mm_per_s: f64,
    current_mm: f64,
}

impl Ramp {
    pub fn new(rate_mm_per_s: f64) -> Self {
        Self {
            rate_mm_per_s,
            current_mm: 0.0,
        }
    }

    pub fn current_mm(&self) -> f64 {
        self.current_mm
    }

    /// Advances by `dt` towards `target_mm` and returns the new setpoint.
    pub fn step(&mut self, target_mm: f64, dt: Duration) -> f64 {
        let max_step = self.rate_mm_per_s * dt.as_secs_f64();
        let delta = (target_mm - self.current_mm).clamp(-max_step, max_step);
        self.current_mm += delta;
        self.current_mm
    }

    pub fn reached(&self, target_mm: f64) -> bool {
        (self.current_mm - target_mm).abs() < 1e-9
    }
}

/// Why the drive was stopped.
#[derive(Debug, Clone, PartialEq)]
pub enum Trip {
    /// The sensor on `channel` raised its alarm (the laser's alarm stops the drive).
    SensorAlarm {
        channel: u8,
    },
    NoSamples {
        for_ms: u64,
    },
    OverAmplitude {
        measured_mm: f64,
        ceiling_mm: f64,
    },
    /// An immediate stop was asked for: a second Ctrl-C, SIGTERM, SIGHUP (named).
    Interrupted(String),
    Panic(String),
    Device(String),
}

impl std::fmt::Display for Trip {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Trip::SensorAlarm { channel: 0 } => write!(f, "channel 0 (laser): sensor alarm"),
            Trip::SensorAlarm { channel } => write!(f, "channel {channel}: sensor alarm"),
            Trip::NoSamples { for_ms } => write!(f, "no displacement samples for {for_ms} ms"),
            Trip::OverAmplitude {
                measured_mm,
                ceiling_mm,
            } => write!(
                f,
                "measured amplitude {measured_mm:.4} mm above the ceiling {ceiling_mm:.4} mm"
            ),
            Trip::Interrupted(by) => write!(f, "interrupted ({by})"),
            Trip::Panic(m) => write!(f, "panic: {m}"),
            Trip::Device(m) => write!(f, "device: {m}"),
        }
    }
}

impl Trip {
    /// Short machine-readable kind for `events.csv`.
    pub fn kind(&self) -> &'static str {
        match self {
            Trip::SensorAlarm { .. } => "sensor_alarm",
            Trip::NoSamples { .. } => "no_samples",
            Trip::OverAmplitude { .. } => "over_amplitude",
            Trip::Interrupted(_) => "interrupted",
            Trip::Panic(_) => "panic",
            Trip::Device(_) => "device_fault",
        }
    }
}

/// Measured amplitude: half the peak-to-peak displacement over a sliding time window.
#[derive(Debug, Clone)]
pub struct AmplitudeMonitor {
    window_s: f64,
    samples: VecDeque<(f64, f64)>,
}

impl AmplitudeMonitor {
    /// `window_s` should cover at least two periods of the drive.
    pub fn new(window_s: f64) -> Self {
        Self {
            window_s,
            samples: VecDeque::new(),
        }
    }

    pub fn push(&mut self, t_s: f64, x_mm: f64) {
        self.samples.push_back((t_s, x_mm));
        while let Some(&(t0, _)) = self.samples.front() {
            if t_s - t0 > self.window_s {
                self.samples.pop_front();
            } else {
                break;
            }
        }
    }

    pub fn clear(&mut self) {
        self.samples.clear();
    }

    /// `None` until the window is filled.
    pub fn amplitude_mm(&self) -> Option<f64> {
        let (first, last) = (self.samples.front()?, self.samples.back()?);
        if last.0 - first.0 < 0.9 * self.window_s {
            return None;
        }
        let (lo, hi) = self
            .samples
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &(_, x)| {
                (lo.min(x), hi.max(x))
            });
        Some(0.5 * (hi - lo))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> Limits {
        Limits {
            max_amplitude_mm: 1.0,
            min_frequency_hz: 10.0,
            max_frequency_hz: 100.0,
            max_acceleration_m_s2: 60.0,
            ramp_rate_mm_per_s: 1.0,
            watchdog_timeout_ms: 200,
            sample_timeout_ms: 100,
            overamplitude_factor: 1.5,
            amplitude_noise_floor_mm: 0.05,
        }
    }

    #[test]
    fn limits_refuse_each_bound() {
        let l = limits();
        assert!(l.check(0.3, 50.0).is_ok()); // 29.6 m/s²
        assert!(matches!(
            l.check(1.5, 20.0),
            Err(LimitError::Amplitude { .. })
        ));
        assert!(matches!(
            l.check(0.3, 5.0),
            Err(LimitError::Frequency { .. })
        ));
        assert!(matches!(
            l.check(0.9, 60.0),
            Err(LimitError::Acceleration { .. })
        ));
        assert!(matches!(
            l.check(f64::NAN, 50.0),
            Err(LimitError::NotFinite(_))
        ));
    }

    #[test]
    fn ramp_never_steps() {
        let mut r = Ramp::new(1.0);
        let dt = Duration::from_millis(20);
        let mut prev = 0.0;
        for _ in 0..100 {
            let a = r.step(0.3, dt);
            assert!(a - prev <= 0.02 + 1e-12);
            prev = a;
        }
        assert!(r.reached(0.3));
        let a = r.step(0.0, dt);
        assert!((0.3 - a - 0.02).abs() < 1e-12);
    }

    #[test]
    fn monitor_measures_half_peak_to_peak() {
        let mut m = AmplitudeMonitor::new(0.04);
        assert_eq!(m.amplitude_mm(), None);
        for i in 0..1000 {
            let t = f64::from(i) * 1e-4;
            m.push(t, 0.3 * (2.0 * std::f64::consts::PI * 50.0 * t).sin());
        }
        let a = m.amplitude_mm().expect("window filled");
        assert!((a - 0.3).abs() < 0.005, "{a}");
    }
}
