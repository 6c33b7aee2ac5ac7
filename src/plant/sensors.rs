//! The plant's sensors: how a true trough motion and a true heap height become what a
//! bench records. The laser is a first-order lag stepped far faster than it samples,
//! with a static gain, Gaussian noise and quantisation; the heap gauge (or camera)
//! samples at its frame rate with a gain, an offset, a lag, noise and steps.

use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

/// The laser on the trough.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Laser {
    #[serde(default = "laser_rate")]
    pub rate_hz: f64,
    /// rms noise (mm) and the reading's step (mm).
    #[serde(default = "laser_noise")]
    pub noise_mm: f64,
    #[serde(default = "laser_lsb")]
    pub lsb_mm: f64,
    /// The true response: first-order time constant (s) and static gain.
    #[serde(default = "laser_tau")]
    pub time_constant_s: f64,
    #[serde(default = "one")]
    pub gain: f64,
    /// What the record's `[sensor]` says of it (what the lab believes); default: the truth.
    #[serde(default)]
    pub recorded_time_constant_s: Option<f64>,
    #[serde(default)]
    pub recorded_gain: Option<f64>,
}

/// The heap gauge (or a camera reading heights off frames).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeapGauge {
    #[serde(default = "gauge_rate")]
    pub rate_hz: f64,
    #[serde(default = "gauge_noise")]
    pub noise_mm: f64,
    #[serde(default = "gauge_lsb")]
    pub lsb_mm: f64,
    /// reading = offset + gain x true height, `lag_s` late.
    #[serde(default = "one")]
    pub gain: f64,
    #[serde(default)]
    pub offset_mm: f64,
    #[serde(default)]
    pub lag_s: f64,
    /// The end of the gauge's range (mm): beyond it the reading stays there (a laser
    /// or camera whose window the heap outgrows). None: no end.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range_mm: Option<f64>,
}

fn laser_rate() -> f64 {
    2000.0
}
fn laser_noise() -> f64 {
    0.003
}
fn laser_lsb() -> f64 {
    0.001
}
fn laser_tau() -> f64 {
    1.5e-3
}
fn one() -> f64 {
    1.0
}
fn gauge_rate() -> f64 {
    50.0
}
fn gauge_noise() -> f64 {
    0.02
}
fn gauge_lsb() -> f64 {
    0.01
}

impl Default for Laser {
    fn default() -> Self {
        Laser {
            rate_hz: laser_rate(),
            noise_mm: laser_noise(),
            lsb_mm: laser_lsb(),
            time_constant_s: laser_tau(),
            gain: 1.0,
            recorded_time_constant_s: None,
            recorded_gain: None,
        }
    }
}

impl Default for HeapGauge {
    fn default() -> Self {
        HeapGauge {
            rate_hz: gauge_rate(),
            noise_mm: gauge_noise(),
            lsb_mm: gauge_lsb(),
            gain: 1.0,
            offset_mm: 0.0,
            lag_s: 0.0,
            range_mm: None,
        }
    }
}

/// Checks a sensor's fields; errors name them under `prefix`.
pub fn check(prefix: &str, fields: &[(&str, f64, bool)]) -> anyhow::Result<()> {
    for &(name, v, strictly) in fields {
        let ok = v.is_finite() && if strictly { v > 0.0 } else { v >= 0.0 };
        if !ok {
            anyhow::bail!(
                "{prefix}.{name} = {v}: must be {}",
                if strictly {
                    "positive"
                } else {
                    "zero or positive"
                }
            );
        }
    }
    Ok(())
}

impl Laser {
    pub fn check(&self, prefix: &str) -> anyhow::Result<()> {
        check(
            prefix,
            &[
                ("rate_hz", self.rate_hz, true),
                ("noise_mm", self.noise_mm, false),
                ("lsb_mm", self.lsb_mm, false),
                ("time_constant_s", self.time_constant_s, false),
                ("gain", self.gain, true),
            ],
        )
    }

    /// Samples (t_s, x_mm) of the true motion `truth` (mm) from 0 to `t_end`; the lag
    /// starts settled on the motion at rest before t = 0.
    pub fn read(&self, truth: &dyn Fn(f64) -> f64, t_end: f64, seed: u64) -> Vec<(f64, f64)> {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let noise = Normal::new(0.0, self.noise_mm.max(1e-300)).ok();
        let every = (1.0 / self.rate_hz / 5e-6).round().max(1.0) as usize;
        let h = 1.0 / self.rate_hz / every as f64;
        let tau = self.time_constant_s;
        let decay = if tau > 0.0 { (-h / tau).exp() } else { 0.0 };
        let (mut r, mut x_prev) = (truth(0.0), truth(0.0));
        // t_end itself is a sample when it falls on one: 1.0 / 5e-6 is 199999.99...
        let steps = (t_end / h * (1.0 + 1e-12)).floor() as usize;
        let mut out = Vec::with_capacity(steps / every + 1);
        out.push((0.0, self.finish(self.gain * r, &mut rng, noise.as_ref())));
        for n in 1..=steps {
            let t = n as f64 * h;
            let x = truth(t);
            r = if tau > 0.0 {
                // exact for a truth linear over the step
                x + (r - x_prev) * decay - (x - x_prev) * (tau / h) * (1.0 - decay)
            } else {
                x
            };
            x_prev = x;
            if n % every == 0 {
                out.push((t, self.finish(self.gain * r, &mut rng, noise.as_ref())));
            }
        }
        out
    }

    fn finish(&self, y: f64, rng: &mut rand_pcg::Pcg64, noise: Option<&Normal<f64>>) -> f64 {
        let y = y + if self.noise_mm > 0.0 {
            noise.map_or(0.0, |n| n.sample(rng))
        } else {
            0.0
        };
        quantise(y, self.lsb_mm)
    }
}

impl HeapGauge {
    pub fn check(&self, prefix: &str) -> anyhow::Result<()> {
        check(
            prefix,
            &[
                ("rate_hz", self.rate_hz, true),
                ("noise_mm", self.noise_mm, false),
                ("lsb_mm", self.lsb_mm, false),
                ("gain", self.gain, true),
                ("lag_s", self.lag_s, false),
            ],
        )?;
        if !self.offset_mm.is_finite() {
            anyhow::bail!("{prefix}.offset_mm = {}: must be finite", self.offset_mm);
        }
        if let Some(r) = self.range_mm.filter(|r| !(r.is_finite() && *r > 0.0)) {
            anyhow::bail!("{prefix}.range_mm = {r}: must be a positive number");
        }
        Ok(())
    }

    /// Readings (t_s, h_mm) of the true heap `(t, h)` (mm, increasing t) from 0 to
    /// `t_end`.
    pub fn read(&self, t: &[f64], h: &[f64], t_end: f64, seed: u64) -> Vec<(f64, f64)> {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let noise = Normal::new(0.0, self.noise_mm.max(1e-300)).ok();
        let n = (t_end * self.rate_hz * (1.0 + 1e-12)).floor() as usize;
        (0..=n)
            .map(|k| {
                let tk = k as f64 / self.rate_hz;
                let truth = interp(t, h, tk - self.lag_s);
                let mut y = self.offset_mm + self.gain * truth;
                if let Some(r) = self.range_mm {
                    y = y.min(r);
                }
                if self.noise_mm > 0.0 {
                    y += noise.as_ref().map_or(0.0, |d| d.sample(&mut rng));
                }
                (tk, quantise(y, self.lsb_mm))
            })
            .collect()
    }
}

fn quantise(y: f64, lsb: f64) -> f64 {
    if lsb > 0.0 {
        (y / lsb).round() * lsb
    } else {
        y
    }
}

/// Linear interpolation, held at the ends.
pub fn interp(t: &[f64], h: &[f64], at: f64) -> f64 {
    if t.is_empty() {
        return 0.0;
    }
    let k = t.partition_point(|&s| s <= at);
    if k == 0 {
        return h[0];
    }
    if k >= t.len() {
        return h[t.len() - 1];
    }
    let s = (at - t[k - 1]) / (t[k] - t[k - 1]);
    h[k - 1] + s * (h[k] - h[k - 1])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_laser_reads_a_sine_through_its_lag() {
        // 50 Hz through a 1.5 ms lag: amplitude x 0.905, no noise, no steps
        let l = Laser {
            noise_mm: 0.0,
            lsb_mm: 0.0,
            ..Laser::default()
        };
        let w = 2.0 * std::f64::consts::PI * 50.0;
        let s = l.read(&|t| 0.3 * (w * t).sin(), 1.0, 1);
        assert_eq!(s.len(), 2001);
        let peak = s[1000..].iter().map(|s| s.1.abs()).fold(0.0, f64::max);
        let want = 0.3 / (1.0 + (w * 1.5e-3f64).powi(2)).sqrt();
        assert!((peak - want).abs() < 0.002, "{peak} vs {want}");
    }

    #[test]
    fn the_gauge_adds_its_offset_gain_lag_and_steps() {
        let g = HeapGauge {
            rate_hz: 10.0,
            noise_mm: 0.0,
            lsb_mm: 0.1,
            gain: 2.0,
            offset_mm: 1.0,
            lag_s: 0.2,
            range_mm: None,
        };
        let t = [0.0, 10.0];
        let h = [0.0, 10.0];
        let r = g.read(&t, &h, 1.0, 1);
        assert_eq!(r.len(), 11);
        // at 1.0 s: 1 + 2 x 0.8 = 2.6
        assert!((r[10].1 - 2.6).abs() < 1e-9, "{:?}", r[10]);
        assert!((r[1].1 - 1.0).abs() < 1e-9);
        // a gauge whose range ends at 2 mm reads 2 mm beyond it
        let clipped = HeapGauge {
            range_mm: Some(2.0),
            ..g
        };
        let r = clipped.read(&t, &h, 1.0, 1);
        assert!(
            (r[10].1 - 2.0).abs() < 1e-9 && (r[3].1 - 1.2).abs() < 1e-9,
            "{r:?}"
        );
    }
}
