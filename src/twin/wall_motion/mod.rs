//! The trough's motion from the laser's samples: what the DEM's trough does in the twin.
//!
//! Real samples are noisy (µm rms on a 0.3 mm motion), quantised, taken at 1-10 kHz,
//! delayed and attenuated by the sensor's response, and sometimes interrupted; the
//! engine needs a smooth position and velocity. The method is a sliding-window least
//! squares fit of the drive's fundamental and its harmonics with slowly varying
//! amplitude and phase:
//!
//! 1. the drive frequency is found from the data (the periodogram's peak near the
//!    commanded frequency), so a box whose clock is off is followed;
//! 2. windows of `window_periods` periods, one every `hop_periods`, each fit an offset
//!    and harmonics of that frequency, each term with a linear change across the window
//!    (so ramps and drifts do not bias the centre value, also in windows cut off by the
//!    record's ends);
//! 3. harmonics are kept only where their coherent amplitude over the run (phase
//!    referred to the fundamental) exceeds one window's standard error: below that a
//!    harmonic adds more noise to the acceleration than it removes bias;
//! 4. each harmonic k is corrected for the sensor's first-order response (the reading
//!    is gain x H(i k w) x truth, H = 1/(1 + i k w tau)), which the simulated bench's laser
//!    shows as 8-13 % low amplitude at 50-60 Hz;
//! 5. the coefficients at the window centres are joined by natural cubic splines, and
//!    position, velocity and acceleration follow analytically at the output nodes.
//!
//! Gaps (a step between samples larger than `GAP_FACTOR` x the median step) up to
//! `max_gap_s` are bridged by the windows around them and reported; a longer one, or a
//! record that does not cover the asked span, is refused with its time.

mod spline;
mod window_fit;

#[cfg(test)]
mod tests;

use super::motion_file::MotionNodes;
use anyhow::{bail, Result};
use spline::Spline;
use std::f64::consts::PI;

/// A step this many times the median sample step is a gap (as the record reader's).
pub const GAP_FACTOR: f64 = crate::record::reader::GAP_FACTOR;

/// How the reconstruction works; the defaults are what the twin uses.
#[derive(Debug, Clone, PartialEq)]
pub struct Settings {
    /// Length of one fit window, in periods of the drive.
    pub window_periods: f64,
    /// Distance between window centres, in periods.
    pub hop_periods: f64,
    /// Highest harmonic order looked at.
    pub max_harmonic: usize,
    /// Longest gap in the samples that is bridged (s).
    pub max_gap_s: f64,
    /// Distance between the output nodes (s).
    pub node_interval_s: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            window_periods: 8.0,
            hop_periods: 1.0,
            max_harmonic: 6,
            max_gap_s: 0.05,
            node_interval_s: 1e-4,
        }
    }
}

/// The laser's response: reading = gain x (first-order lag of time constant tau) of truth.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorResponse {
    pub time_constant_s: f64,
    pub gain: f64,
}

impl SensorResponse {
    pub const NONE: SensorResponse = SensorResponse {
        time_constant_s: 0.0,
        gain: 1.0,
    };

    /// |H| at a frequency: what a reading's amplitude is of the truth's.
    pub fn amplitude_ratio(&self, frequency_hz: f64) -> f64 {
        let wt = 2.0 * PI * frequency_hz * self.time_constant_s;
        self.gain / (1.0 + wt * wt).sqrt()
    }
}

/// A gap the windows bridged.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct BridgedGap {
    pub from_s: f64,
    pub to_s: f64,
}

/// The reconstructed motion and what was learnt on the way.
#[derive(Debug, Clone)]
pub struct Reconstruction {
    /// Nodes over the asked span, in SI units.
    pub nodes: MotionNodes,
    /// The drive frequency found in the data (Hz).
    pub frequency_hz: f64,
    /// Harmonic orders kept (1 always).
    pub orders: Vec<usize>,
    /// Amplitude of each kept order relative to the fundamental's, over the run.
    pub harmonic_ratios: Vec<(usize, f64)>,
    /// The fundamental's amplitude at each window centre, corrected (t_s, mm).
    pub envelope: Vec<(f64, f64)>,
    /// The median of the envelope over its upper half (the hold), corrected and as the
    /// sensor read it (mm).
    pub amplitude_mm: f64,
    pub read_amplitude_mm: f64,
    /// The fit's residual rms: the laser's noise and quantisation (mm).
    pub noise_rms_mm: f64,
    pub gaps: Vec<BridgedGap>,
    pub sensor: SensorResponse,
}

/// Reconstructs the motion over `span` (s, record time) from `samples` (t_s, x_mm as
/// read), whose commanded frequency is `nominal_hz`.
pub fn reconstruct(
    samples: &[(f64, f64)],
    nominal_hz: f64,
    sensor: SensorResponse,
    span: (f64, f64),
    settings: &Settings,
) -> Result<Reconstruction> {
    if !(nominal_hz.is_finite() && nominal_hz > 0.0) {
        bail!("the drive frequency {nominal_hz} Hz must be positive");
    }
    if !(span.0.is_finite() && span.1 > span.0) {
        bail!("the span [{}, {}] s is empty", span.0, span.1);
    }
    let period = 1.0 / nominal_hz;
    let half = 0.5 * settings.window_periods * period;
    let lo = samples.partition_point(|s| s.0 < span.0 - half);
    let hi = samples.partition_point(|s| s.0 <= span.1 + half);
    let used = &samples[lo..hi];
    if used.len() < 16 {
        bail!(
            "displacement.csv has {} samples within {:.3}-{:.3} s: too few to reconstruct the motion",
            used.len(),
            span.0,
            span.1
        );
    }
    let gaps = check_coverage(used, span, settings.max_gap_s)?;
    let t: Vec<f64> = used.iter().map(|s| s.0).collect();
    let y: Vec<f64> = used.iter().map(|s| s.1).collect();

    let frequency_hz = find_frequency(&t, &y, nominal_hz);
    let w = 2.0 * PI * frequency_hz;
    let period = 1.0 / frequency_hz;
    let half = 0.5 * settings.window_periods * period;
    let hop = settings.hop_periods * period;
    let centres: Vec<f64> = {
        let n = ((span.1 - span.0) / hop).ceil() as usize;
        (0..=n)
            .map(|j| (span.0 + j as f64 * hop).min(span.1))
            .collect()
    };
    let all: Vec<usize> = (1..=settings.max_harmonic.max(1)).collect();
    let first = fit_windows(&t, &y, &centres, half, w, period, &all);
    if first.len() < 2 {
        bail!("displacement.csv: too few windows of samples could be fitted to reconstruct the motion");
    }
    let orders = select_orders(&first, &all);
    let fits = if orders.len() == all.len() {
        first
    } else {
        fit_windows(&t, &y, &centres, half, w, period, &orders)
    };

    // Corrected coefficients per window: Z_k = (a - i b) (1 + i k w tau) / gain.
    let tau = sensor.time_constant_s;
    let corrected: Vec<Corrected> = fits
        .iter()
        .map(|f| {
            let h = f
                .harmonics
                .iter()
                .zip(&orders)
                .map(|(&(a, b), &k)| {
                    let kwt = k as f64 * w * tau;
                    // (a - i b)(1 + i kwt) = (a + b kwt) + i (a kwt - b)
                    let (re, im) = (a + b * kwt, a * kwt - b);
                    (re / sensor.gain, -im / sensor.gain)
                })
                .collect();
            Corrected {
                centre: f.centre,
                offset: f.offset / sensor.gain,
                harmonics: h,
            }
        })
        .collect();

    let knots: Vec<f64> = corrected.iter().map(|c| c.centre).collect();
    let offset = Spline::new(knots.clone(), corrected.iter().map(|c| c.offset).collect());
    let coef: Vec<(Spline, Spline)> = (0..orders.len())
        .map(|h| {
            (
                Spline::new(
                    knots.clone(),
                    corrected.iter().map(|c| c.harmonics[h].0).collect(),
                ),
                Spline::new(
                    knots.clone(),
                    corrected.iter().map(|c| c.harmonics[h].1).collect(),
                ),
            )
        })
        .collect();

    let nodes = eval_nodes(&offset, &coef, &orders, w, span, settings.node_interval_s);
    let envelope: Vec<(f64, f64)> = corrected
        .iter()
        .map(|c| (c.centre, c.harmonics[0].0.hypot(c.harmonics[0].1)))
        .collect();
    let read: Vec<f64> = fits
        .iter()
        .map(|f| f.harmonics[0].0.hypot(f.harmonics[0].1))
        .collect();
    let (rss, dof) = fits
        .iter()
        .fold((0.0, 0usize), |(r, d), f| (r + f.rss, d + f.dof));
    Ok(Reconstruction {
        nodes,
        frequency_hz,
        harmonic_ratios: harmonic_ratios(&corrected, &orders),
        orders,
        amplitude_mm: upper_median(envelope.iter().map(|e| e.1).collect()),
        read_amplitude_mm: upper_median(read),
        envelope,
        noise_rms_mm: (rss / dof.max(1) as f64).sqrt(),
        gaps,
        sensor,
    })
}

/// Refuses a record that leaves part of the span uncovered for longer than `max_gap`,
/// and lists the shorter gaps that will be bridged.
fn check_coverage(s: &[(f64, f64)], span: (f64, f64), max_gap: f64) -> Result<Vec<BridgedGap>> {
    let first = s[0].0;
    let last = s[s.len() - 1].0;
    if first > span.0 + max_gap {
        bail!(
            "displacement.csv starts at t = {first:.4} s, {:.4} s after the twin's start \
             ({:.4} s): more than the {max_gap} s the twin bridges",
            first - span.0,
            span.0
        );
    }
    if last < span.1 - max_gap {
        bail!(
            "displacement.csv ends at t = {last:.4} s, {:.4} s before the twin's end \
             ({:.4} s): more than the {max_gap} s the twin bridges",
            span.1 - last,
            span.1
        );
    }
    let mut steps: Vec<f64> = s.windows(2).map(|w| w[1].0 - w[0].0).collect();
    let mid = steps.len() / 2;
    let median = *steps.select_nth_unstable_by(mid, f64::total_cmp).1;
    let mut gaps = Vec::new();
    for w in s.windows(2) {
        let d = w[1].0 - w[0].0;
        if d > max_gap {
            bail!(
                "displacement.csv has no samples from t = {:.4} s to {:.4} s: a gap of \
                 {d:.4} s, more than the {max_gap} s the twin bridges",
                w[0].0,
                w[1].0
            );
        }
        if d > GAP_FACTOR * median {
            gaps.push(BridgedGap {
                from_s: w[0].0,
                to_s: w[1].0,
            });
        }
    }
    Ok(gaps)
}

/// The frequency near `nominal` where the periodogram of `y` peaks: a grid finer than
/// the record's resolution, then golden-section refinement.
fn find_frequency(t: &[f64], y: &[f64], nominal: f64) -> f64 {
    let mean = y.iter().sum::<f64>() / y.len() as f64;
    let power = |f: f64| {
        let w = 2.0 * PI * f;
        let (mut c, mut s) = (0.0, 0.0);
        for (&ti, &yi) in t.iter().zip(y) {
            let (sn, cs) = (w * ti).sin_cos();
            c += (yi - mean) * cs;
            s += (yi - mean) * sn;
        }
        c * c + s * s
    };
    let duration = (t[t.len() - 1] - t[0]).max(1.0 / nominal);
    let step = 0.2 / duration;
    let (lo, hi) = (0.97 * nominal, 1.03 * nominal);
    let n = ((hi - lo) / step).ceil() as usize;
    let mut best = (nominal, power(nominal));
    for j in 0..=n {
        let f = lo + j as f64 * step;
        let p = power(f);
        if p > best.1 {
            best = (f, p);
        }
    }
    let (mut a, mut b) = (best.0 - step, best.0 + step);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..40 {
        let c = b - g * (b - a);
        let d = a + g * (b - a);
        if power(c) > power(d) {
            b = d;
        } else {
            a = c;
        }
    }
    let f = 0.5 * (a + b);
    // A motion with no fundamental above the noise (a drive at zero amplitude) has no
    // frequency to find: keep the commanded one.
    if power(f) > 0.0 {
        f
    } else {
        nominal
    }
}

fn fit_windows(
    t: &[f64],
    y: &[f64],
    centres: &[f64],
    half: f64,
    w: f64,
    period: f64,
    orders: &[usize],
) -> Vec<window_fit::WindowFit> {
    centres
        .iter()
        .filter_map(|&c| {
            let a = t.partition_point(|&s| s < c - half);
            let b = t.partition_point(|&s| s <= c + half);
            // at least one and a half periods of data, or the harmonics are not told
            // apart from the linear terms
            if b <= a || t[b - 1] - t[a] < 1.5 * period {
                return None;
            }
            window_fit::fit(&t[a..b], &y[a..b], c, half, w, orders)
        })
        .collect()
}

/// Keeps the fundamental and every harmonic whose coherent amplitude (each window's
/// coefficient referred to the fundamental's phase, averaged over the run) exceeds a
/// window's standard error of one coefficient.
fn select_orders(fits: &[window_fit::WindowFit], all: &[usize]) -> Vec<usize> {
    let sigma = {
        let mut s: Vec<f64> = fits.iter().map(|f| f.coef_sigma).collect();
        let mid = s.len() / 2;
        *s.select_nth_unstable_by(mid, f64::total_cmp).1
    };
    let mut keep = vec![1];
    for (h, &k) in all.iter().enumerate().skip(1) {
        let (mut re, mut im, mut n) = (0.0, 0.0, 0usize);
        for f in fits {
            let (a1, b1) = f.harmonics[0];
            let amp1 = a1.hypot(b1);
            if amp1 <= 0.0 {
                continue;
            }
            // z_k * conj(u1)^k with u1 = z_1 / |z_1|: the harmonic's phase relative to
            // the fundamental's, which is fixed for a real harmonic and random for noise
            let phase1 = (-b1).atan2(a1);
            let (a, b) = f.harmonics[h];
            let ph = (-b).atan2(a) - k as f64 * phase1;
            let amp = a.hypot(b);
            re += amp * ph.cos();
            im += amp * ph.sin();
            n += 1;
        }
        if n > 0 && (re / n as f64).hypot(im / n as f64) > sigma {
            keep.push(k);
        }
    }
    keep
}

/// One window's coefficients with the sensor's response taken out.
struct Corrected {
    centre: f64,
    offset: f64,
    harmonics: Vec<(f64, f64)>,
}

fn harmonic_ratios(corrected: &[Corrected], orders: &[usize]) -> Vec<(usize, f64)> {
    let amp = |h: usize| {
        upper_median(
            corrected
                .iter()
                .map(|c| c.harmonics[h].0.hypot(c.harmonics[h].1))
                .collect(),
        )
    };
    let a1 = amp(0);
    orders
        .iter()
        .enumerate()
        .map(|(h, &k)| (k, if a1 > 0.0 { amp(h) / a1 } else { 0.0 }))
        .collect()
}

/// The median of the upper half of the values: the hold's level of an envelope that
/// ramps up and down.
fn upper_median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let upper = &v[v.len() / 2..];
    upper[upper.len() / 2]
}

fn eval_nodes(
    offset: &Spline,
    coef: &[(Spline, Spline)],
    orders: &[usize],
    w: f64,
    span: (f64, f64),
    dt: f64,
) -> MotionNodes {
    let n = ((span.1 - span.0) / dt).round().max(1.0) as usize;
    let mut m = MotionNodes::default();
    for j in 0..=n {
        let t = (span.0 + j as f64 * dt).min(span.1);
        let (mut x, mut v, mut a) = offset.eval(t);
        for ((ca, cb), &k) in coef.iter().zip(orders) {
            let kw = k as f64 * w;
            let (s, c) = (kw * t).sin_cos();
            let (a0, a1, a2) = ca.eval(t);
            let (b0, b1, b2) = cb.eval(t);
            x += a0 * c + b0 * s;
            v += a1 * c + b1 * s + kw * (-a0 * s + b0 * c);
            a += a2 * c + b2 * s + 2.0 * kw * (-a1 * s + b1 * c) - kw * kw * (a0 * c + b0 * s);
        }
        m.t.push(t);
        // mm -> m
        m.x.push(x * 1e-3);
        m.v.push(v * 1e-3);
        m.a.push(a * 1e-3);
    }
    m
}
