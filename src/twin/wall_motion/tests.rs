//! The reconstruction against motions whose truth is known, read through a sensor that
//! is simulated independently of the reconstruction's own model of it: a first-order
//! lag stepped at 200 kHz, Gaussian noise, quantisation.

use super::*;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

const W: f64 = 2.0 * PI * 50.0;

/// A truth: position, velocity and acceleration (mm, mm/s, mm/s^2) at t.
type Truth = dyn Fn(f64) -> (f64, f64, f64);

/// The drive of the issue's test: x = A(t) [sin wt + 0.05 sin(2wt + 0.3) + 0.02 sin(3wt +
/// 1.1)] with A growing 10 % over the run.
fn drifting(t_end: f64) -> impl Fn(f64) -> (f64, f64, f64) {
    move |t| {
        let amp = 0.3 * (1.0 + 0.1 * t / t_end);
        let damp = 0.3 * 0.1 / t_end;
        let terms = [(1.0, 1.0, 0.0), (2.0, 0.05, 0.3), (3.0, 0.02, 1.1)];
        let (mut f, mut f1, mut f2) = (0.0, 0.0, 0.0);
        for (k, r, p) in terms {
            let (s, c) = (k * W * t + p).sin_cos();
            f += r * s;
            f1 += r * k * W * c;
            f2 -= r * (k * W) * (k * W) * s;
        }
        (amp * f, damp * f + amp * f1, 2.0 * damp * f1 + amp * f2)
    }
}

/// Samples of `truth` through a first-order lag (tau), at `rate`, with Gaussian noise
/// (`noise_mm` rms) and quantisation (`lsb_mm`), from t = 0 to `t_end`; the sensor runs
/// from t = -0.1 s, so it reads a motion that was already going as it would.
fn read(
    truth: &Truth,
    tau: f64,
    rate: f64,
    noise_mm: f64,
    lsb_mm: f64,
    t_end: f64,
) -> Vec<(f64, f64)> {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
    let noise = Normal::new(0.0, noise_mm).expect("valid");
    let h = 5e-6;
    let decay = (-h / tau).exp();
    let every = (1.0 / (rate * h)).round() as usize;
    let lead = 20_000;
    let (mut r, mut x_prev) = (truth(-0.1).0, truth(-0.1).0);
    let mut out = Vec::new();
    let steps = (t_end / h).round() as usize;
    for n in 1..=steps + lead {
        let t = (n as f64 - lead as f64) * h;
        let x = truth(t).0;
        // exact for a truth linear over the step
        r = x + (r - x_prev) * decay - (x - x_prev) * (tau / h) * (1.0 - decay);
        x_prev = x;
        if n > lead && (n - lead) % every == 0 {
            let y = r + noise.sample(&mut rng);
            out.push((t, (y / lsb_mm).round() * lsb_mm));
        }
    }
    out
}

/// RMS of (got - want) over RMS of want, over nodes within [from, to].
fn relative_rms(m: &MotionNodes, truth: &Truth, pick: usize, from: f64, to: f64) -> f64 {
    let (mut e, mut w) = (0.0, 0.0);
    for k in 0..m.t.len() {
        if m.t[k] < from || m.t[k] > to {
            continue;
        }
        let want = [truth(m.t[k]).0, truth(m.t[k]).1, truth(m.t[k]).2][pick];
        let got = [m.x[k], m.v[k], m.a[k]][pick] * 1e3;
        e += (got - want) * (got - want);
        w += want * want;
    }
    (e / w).sqrt()
}

const LASER: SensorResponse = SensorResponse {
    time_constant_s: 1.5e-3,
    gain: 1.0,
};

#[test]
fn the_issue_s_known_motion_is_reconstructed_within_2_and_5_percent() {
    // 2nd and 3rd harmonics, 10 % amplitude drift, 3 µm rms noise, 1 µm quantisation,
    // 2 kHz, read through the laser's 1.5 ms lag. Bounds (the issue's): velocity within
    // 2 % rms of the true velocity, acceleration within 5 %, over the whole run.
    let t_end = 5.0;
    let truth = drifting(t_end);
    let samples = read(&truth, 1.5e-3, 2000.0, 3e-3, 1e-3, t_end);
    let r = reconstruct(&samples, 50.0, LASER, (0.0, t_end), &Settings::default())
        .expect("reconstructs");
    let ev = relative_rms(&r.nodes, &truth, 1, 0.0, t_end);
    let ea = relative_rms(&r.nodes, &truth, 2, 0.0, t_end);
    let ex = relative_rms(&r.nodes, &truth, 0, 0.0, t_end);
    eprintln!("relative rms errors: position {ex:.5}, velocity {ev:.5}, acceleration {ea:.5}");
    assert!(ev < 0.02, "velocity {ev}");
    assert!(ea < 0.05, "acceleration {ea}");
    assert!(ex < 0.02, "position {ex}");
    assert!((r.frequency_hz - 50.0).abs() < 1e-3, "{}", r.frequency_hz);
    assert!(r.orders.starts_with(&[1, 2, 3]), "{:?}", r.orders);
    // the hold's amplitude: the upper half of a 10 % ramp, about 0.3 x 1.075
    assert!(
        (r.amplitude_mm - 0.3225).abs() < 0.005,
        "{}",
        r.amplitude_mm
    );
    // what the sensor read: 0.905 of it at 50 Hz
    let ratio = r.read_amplitude_mm / r.amplitude_mm;
    assert!(
        (ratio - LASER.amplitude_ratio(50.0)).abs() < 0.003,
        "{ratio}"
    );
    // noise and quantisation: sqrt(3^2 + 1/12) µm
    assert!(
        (r.noise_rms_mm - 3.01e-3).abs() < 0.3e-3,
        "{}",
        r.noise_rms_mm
    );
    assert!(r.gaps.is_empty());
}

#[test]
fn without_the_lag_correction_the_velocity_is_off_by_the_sensor_s_response() {
    // the same record taken at face value: the amplitude is 9.5 % low and the phase
    // 25° late, far outside the 2 % the correction reaches
    let t_end = 2.0;
    let truth = drifting(t_end);
    let samples = read(&truth, 1.5e-3, 2000.0, 3e-3, 1e-3, t_end);
    let raw = reconstruct(
        &samples,
        50.0,
        SensorResponse::NONE,
        (0.0, t_end),
        &Settings::default(),
    )
    .expect("reconstructs");
    assert!(relative_rms(&raw.nodes, &truth, 1, 0.0, t_end) > 0.3);
}

#[test]
fn the_drive_s_start_ramp_is_followed() {
    // 0 -> 0.3 mm over 0.6 s (the bench's 0.5 mm/s ramp), 5 kHz like the bench's gateway
    let ramp = |t: f64| {
        let (amp, damp) = if t < 0.6 { (0.5 * t, 0.5) } else { (0.3, 0.0) };
        let (s, c) = (W * t).sin_cos();
        (
            amp * s,
            damp * s + amp * W * c,
            2.0 * damp * W * c - amp * W * W * s,
        )
    };
    let samples = read(&ramp, 1.5e-3, 5000.0, 4e-3, 1e-3, 1.5);
    let r =
        reconstruct(&samples, 50.0, LASER, (0.0, 1.5), &Settings::default()).expect("reconstructs");
    for &(t, amp) in &r.envelope {
        let want = (0.5 * t).min(0.3);
        // the knee at 0.6 s is rounded over about a window
        let tol = if (t - 0.6).abs() < 0.1 { 0.012 } else { 0.004 };
        assert!((amp - want).abs() < tol, "t {t}: {amp} vs {want}");
    }
    let ev = relative_rms(&r.nodes, &ramp, 1, 0.0, 1.5);
    assert!(ev < 0.03, "velocity {ev}");
}

#[test]
fn a_gap_below_the_limit_is_bridged_and_reported_one_above_is_refused() {
    let t_end = 2.0;
    let truth = drifting(t_end);
    let samples = read(&truth, 1.5e-3, 2000.0, 3e-3, 1e-3, t_end);
    let cut = |from: f64, to: f64| -> Vec<(f64, f64)> {
        samples
            .iter()
            .copied()
            .filter(|s| s.0 <= from || s.0 >= to)
            .collect()
    };
    // 30 ms missing (one and a half periods): bridged, reported, still within bounds
    let r = reconstruct(
        &cut(1.0, 1.03),
        50.0,
        LASER,
        (0.0, t_end),
        &Settings::default(),
    )
    .expect("bridged");
    assert_eq!(r.gaps.len(), 1);
    assert!((r.gaps[0].from_s - 1.0).abs() < 1e-9 && (r.gaps[0].to_s - 1.03).abs() < 1e-9);
    assert!(relative_rms(&r.nodes, &truth, 1, 0.0, t_end) < 0.02);
    // 80 ms missing: refused, with the times
    let err = reconstruct(
        &cut(1.0, 1.08),
        50.0,
        LASER,
        (0.0, t_end),
        &Settings::default(),
    )
    .expect_err("too long");
    let msg = err.to_string();
    assert!(msg.contains("1.0000 s to 1.0800 s"), "{msg}");
    // a record that stops early is refused with where it stops
    let err = reconstruct(
        &cut(1.5, 9.0),
        50.0,
        LASER,
        (0.0, t_end),
        &Settings::default(),
    )
    .expect_err("ends early");
    assert!(err.to_string().contains("ends at t = 1.499"), "{err}");
}

#[test]
fn a_box_whose_frequency_is_off_is_followed() {
    // the box drives 50.3 Hz where 50 was commanded
    let w = 2.0 * PI * 50.3;
    let truth = move |t: f64| {
        let (s, c) = (w * t).sin_cos();
        (0.3 * s, 0.3 * w * c, -0.3 * w * w * s)
    };
    let samples = read(&truth, 1.5e-3, 2000.0, 3e-3, 1e-3, 3.0);
    let r =
        reconstruct(&samples, 50.0, LASER, (0.0, 3.0), &Settings::default()).expect("reconstructs");
    assert!((r.frequency_hz - 50.3).abs() < 0.005, "{}", r.frequency_hz);
    assert!(relative_rms(&r.nodes, &truth, 1, 0.0, 3.0) < 0.02);
}
