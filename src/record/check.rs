//! Whether a read run record is whole and its data valid, as `vibrotwin bench check`
//! reports it: how the run ended (complete, e-stop and why, or cut off), the stretches a
//! sensor flagged or that lie outside what the gauge or the fill can give, and the
//! amplitude measured in the hold, corrected for the laser's recorded response.

use std::path::{Path, PathBuf};

use super::reader::{Event, RunRecord};
use super::run_toml::fill_height_mm;

/// A heap height more than this fraction above what the fill can make is flagged.
pub const FILL_MARGIN: f64 = 0.05;
/// A heap row within this of an end of the gauge's range is at the limit (clipped).
pub const RANGE_EDGE_MM: f64 = 0.05;
/// Time after `ramp_up_done` left out of the amplitude (the exciter settling).
const HOLD_SETTLE_S: f64 = 0.05;

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Ending {
    /// `drive_on` … `drive_off` and no e-stop: a normal end.
    Complete { drive_on_s: f64, drive_off_s: f64 },
    /// The host stopped the drive: `reason` is the trip's kind (`no_samples`,
    /// `interrupted`, …).
    Stopped {
        reason: String,
        t_s: f64,
        detail: String,
    },
    /// Neither a `drive_off` nor an e-stop: the host was killed or lost power.
    CutOff { last_t_s: f64 },
    /// No `events.csv`: nothing says how the run went.
    Unknown,
}

/// A stretch of a series not to be trusted.
#[derive(Debug, Clone, PartialEq)]
pub struct Invalid {
    pub file: &'static str,
    pub from_s: f64,
    pub to_s: f64,
    pub why: String,
}

/// The hold's amplitude against the setpoint.
#[derive(Debug, Clone, PartialEq)]
pub struct Amplitude {
    pub set_mm: f64,
    pub frequency_hz: f64,
    /// Of the fundamental, fitted over the hold, as the laser read it.
    pub measured_mm: f64,
    /// `measured / (gain |H(f)|)` where the record has a `[sensor]` table.
    pub corrected_mm: Option<f64>,
    /// gain |H(f)| used for the correction.
    pub response: Option<f64>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Heap {
    pub first_mm: f64,
    pub last_mm: f64,
    pub max_mm: f64,
    /// V_tot / (π d0² / 4).
    pub fill_height_mm: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct RunCheck {
    pub ending: Ending,
    /// What makes the record not ok besides its ending and invalid stretches.
    pub problems: Vec<String>,
    pub invalid: Vec<Invalid>,
    pub amplitude: Option<Amplitude>,
    pub heap: Option<Heap>,
}

impl RunCheck {
    /// A complete run with no problem and no invalid stretch.
    pub fn ok(&self) -> bool {
        matches!(self.ending, Ending::Complete { .. })
            && self.problems.is_empty()
            && self.invalid.is_empty()
    }
}

/// The run folders named: a run folder itself, or a campaign folder whose run folders
/// (subfolders with a `run.toml`) are taken in name order.
pub fn run_folders(paths: &[PathBuf]) -> Result<Vec<PathBuf>, String> {
    let mut out = Vec::new();
    for p in paths {
        if p.join("run.toml").is_file() {
            out.push(p.clone());
            continue;
        }
        let entries = std::fs::read_dir(p)
            .map_err(|e| format!("{}: not a run or campaign folder: {e}", p.display()))?;
        let mut runs: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|d| d.join("run.toml").is_file())
            .collect();
        if runs.is_empty() {
            return Err(format!(
                "{}: has no run.toml and no run folders in it",
                p.display()
            ));
        }
        runs.sort();
        out.extend(runs);
    }
    Ok(out)
}

/// Checks a read record.
pub fn check_run(r: &RunRecord) -> RunCheck {
    let mut problems = Vec::new();
    if r.displacement.is_empty() {
        problems.push("displacement.csv has no rows".to_string());
    }
    let ending = ending(r);
    if r.events_file && !r.events.iter().any(|e| e.kind == "drive_on") {
        problems.push("events.csv has no drive_on".to_string());
    }
    if !r.events_file {
        problems.push("no events.csv: nothing says whether the run is whole".to_string());
    }
    let end_t = last_time(r);
    let mut invalid = flagged_stretches(&r.events, end_t);
    let h_fill = fill_height_mm(&r.run.fill, &r.run.silo);
    invalid.extend(heap_stretches(
        &r.heap,
        |h| h > (1.0 + FILL_MARGIN) * h_fill,
        &format!("heap above the {h_fill:.3} mm the fill can make"),
    ));
    if let Some([lo, hi]) = r
        .run
        .scaling
        .as_ref()
        .and_then(|s| s.heap_gauge.as_ref())
        .map(|g| g.height_range_mm)
    {
        invalid.extend(heap_stretches(
            &r.heap,
            |h| h <= lo + RANGE_EDGE_MM || h >= hi - RANGE_EDGE_MM,
            &format!("heap at the gauge's range limit ({lo:.2} or {hi:.2} mm): clipped"),
        ));
    }
    let heap = match (r.heap.first(), r.heap.last()) {
        (Some(a), Some(b)) => Some(Heap {
            first_mm: a.1,
            last_mm: b.1,
            max_mm: r.heap.iter().map(|h| h.1).fold(f64::MIN, f64::max),
            fill_height_mm: h_fill,
        }),
        _ => None,
    };
    RunCheck {
        ending,
        problems,
        invalid,
        amplitude: amplitude(r),
        heap,
    }
}

fn last_time(r: &RunRecord) -> f64 {
    let d = r.displacement.last().map_or(0.0, |s| s.0);
    let h = r.heap.last().map_or(0.0, |s| s.0);
    let e = r.events.last().map_or(0.0, |e| e.t_s);
    d.max(h).max(e)
}

fn ending(r: &RunRecord) -> Ending {
    if !r.events_file {
        return Ending::Unknown;
    }
    let ev = &r.events;
    if let Some(i) = ev.iter().rposition(|e| e.kind == "estop") {
        let reason = ev[..i]
            .iter()
            .rev()
            .find(|e| e.t_s <= ev[i].t_s && e.kind != "estop")
            .map_or("unknown".to_string(), |e| e.kind.clone());
        return Ending::Stopped {
            reason,
            t_s: ev[i].t_s,
            detail: ev[i].detail.clone(),
        };
    }
    let on = ev.iter().find(|e| e.kind == "drive_on");
    let off = ev.iter().rfind(|e| e.kind == "drive_off");
    match (on, off) {
        (Some(on), Some(off)) => Ending::Complete {
            drive_on_s: on.t_s,
            drive_off_s: off.t_s,
        },
        _ => Ending::CutOff {
            last_t_s: last_time(r),
        },
    }
}

/// The channel an event's detail names (`channel 1 (heap gauge): …`).
fn channel_of(e: &Event) -> Option<u8> {
    e.detail
        .strip_prefix("channel ")?
        .split(|c: char| !c.is_ascii_digit())
        .next()?
        .parse()
        .ok()
}

/// Stretches between a sensor's flag going up and coming down (or the end).
fn flagged_stretches(events: &[Event], end_t: f64) -> Vec<Invalid> {
    // (start kind, end kind, what)
    const PAIRS: [(&str, &str, &str); 3] = [
        ("out_of_range", "back_in_range", "out of range"),
        ("sensor_alarm", "alarm_cleared", "sensor alarm"),
        (
            "heap_beyond_fill",
            "heap_within_fill",
            "heap beyond what the fill can make (host's check)",
        ),
    ];
    let mut out = Vec::new();
    for (start, stop, what) in PAIRS {
        for ch in 0..=15u8 {
            let mut open: Option<f64> = None;
            let of_channel = events.iter().filter(|e| {
                (e.kind == start || e.kind == stop)
                    && channel_of(e).unwrap_or(if e.kind.starts_with("heap") { 1 } else { 0 }) == ch
            });
            let file = if ch == 1 {
                "heap.csv"
            } else {
                "displacement.csv"
            };
            for e in of_channel {
                match (e.kind == start, open) {
                    (true, None) => open = Some(e.t_s),
                    (false, Some(from)) => {
                        out.push(Invalid {
                            file,
                            from_s: from,
                            to_s: e.t_s,
                            why: format!("channel {ch}: {what}"),
                        });
                        open = None;
                    }
                    _ => {}
                }
            }
            if let Some(from) = open {
                out.push(Invalid {
                    file,
                    from_s: from,
                    to_s: end_t,
                    why: format!("channel {ch}: {what} (to the end)"),
                });
            }
        }
    }
    out.sort_by(|a, b| a.from_s.total_cmp(&b.from_s));
    out
}

/// Runs of heap rows for which `bad` holds, as stretches.
fn heap_stretches(rows: &[(f64, f64)], bad: impl Fn(f64) -> bool, why: &str) -> Vec<Invalid> {
    let mut out = Vec::new();
    let mut open: Option<(f64, f64)> = None;
    for &(t, h) in rows {
        match (bad(h), open) {
            (true, None) => open = Some((t, t)),
            (true, Some((from, _))) => open = Some((from, t)),
            (false, Some((from, to))) => {
                out.push(Invalid {
                    file: "heap.csv",
                    from_s: from,
                    to_s: to,
                    why: why.to_string(),
                });
                open = None;
            }
            (false, None) => {}
        }
    }
    if let Some((from, to)) = open {
        out.push(Invalid {
            file: "heap.csv",
            from_s: from,
            to_s: to,
            why: why.to_string(),
        });
    }
    out
}

/// The hold: from `ramp_up_done` (plus settling) to `ramp_down`; without them, `None`.
fn hold_window(r: &RunRecord) -> Option<(f64, f64)> {
    let up = r.events.iter().find(|e| e.kind == "ramp_up_done")?.t_s;
    let down = r
        .events
        .iter()
        .find(|e| e.kind == "ramp_down" || e.kind == "estop")
        .map_or(last_time(r), |e| e.t_s);
    (down > up + HOLD_SETTLE_S).then_some((up + HOLD_SETTLE_S, down))
}

fn amplitude(r: &RunRecord) -> Option<Amplitude> {
    let (from, to) = hold_window(r)?;
    let f = r.run.drive.frequency_hz;
    let xs: Vec<(f64, f64)> = r
        .displacement
        .iter()
        .copied()
        .filter(|(t, _)| (from..to).contains(t))
        .collect();
    let measured = fundamental_amplitude(&xs, f)?;
    let response = r.run.sensor.as_ref().map(|s| s.amplitude_response(f));
    Some(Amplitude {
        set_mm: r.run.drive.amplitude_mm,
        frequency_hz: f,
        measured_mm: measured,
        corrected_mm: response.map(|g| measured / g),
        response,
    })
}

/// Amplitude of the component at `f` (least squares on sin, cos and an offset), the mean
/// over chunks of ten periods so that a small frequency error does not smear the phase.
pub fn fundamental_amplitude(xs: &[(f64, f64)], f: f64) -> Option<f64> {
    let period = 1.0 / f;
    let chunk = 10.0 * period;
    let mut amps = Vec::new();
    let mut start = 0;
    while start < xs.len() {
        let t0 = xs[start].0;
        let end = xs[start..]
            .iter()
            .position(|s| s.0 >= t0 + chunk)
            .map_or(xs.len(), |k| start + k);
        let part = &xs[start..end];
        let span = part.last().map_or(0.0, |s| s.0) - t0;
        if span >= 0.9 * chunk || (amps.is_empty() && end == xs.len() && span >= 2.0 * period) {
            if let Some(a) = fit_sine(part, f) {
                amps.push(a);
            }
        }
        start = end;
    }
    (!amps.is_empty()).then(|| amps.iter().sum::<f64>() / amps.len() as f64)
}

/// Least-squares fit of a sin ωt + b cos ωt + c; returns sqrt(a² + b²).
fn fit_sine(xs: &[(f64, f64)], f: f64) -> Option<f64> {
    let w = 2.0 * std::f64::consts::PI * f;
    let mut m = [[0.0f64; 3]; 3];
    let mut v = [0.0f64; 3];
    for &(t, x) in xs {
        let basis = [(w * t).sin(), (w * t).cos(), 1.0];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] += basis[i] * basis[j];
            }
            v[i] += basis[i] * x;
        }
    }
    let det = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(&m);
    if d.abs() < 1e-12 {
        return None;
    }
    let solve = |col: usize| {
        let mut mi = m;
        for row in 0..3 {
            mi[row][col] = v[row];
        }
        det(&mi) / d
    };
    let (a, b) = (solve(0), solve(1));
    Some(a.hypot(b))
}

/// A one-line description of the ending.
pub fn describe_ending(e: &Ending) -> String {
    match e {
        Ending::Complete {
            drive_on_s,
            drive_off_s,
        } => format!("complete run (drive on at {drive_on_s:.3} s, drive off at {drive_off_s:.3} s, normal end)"),
        Ending::Stopped { reason, t_s, detail } => {
            format!("ended by e-stop at {t_s:.3} s: {reason} ({detail})")
        }
        Ending::CutOff { last_t_s } => format!(
            "cut off: no drive_off and no e-stop; the host was killed or lost power (last data at {last_t_s:.3} s)"
        ),
        Ending::Unknown => "unknown ending (no events.csv)".to_string(),
    }
}

/// The report `bench check` prints for one run.
pub fn report(dir: &Path, r: &RunRecord, c: &RunCheck) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let verdict = if c.ok() { "ok" } else { "NOT OK" };
    let _ = writeln!(
        s,
        "{}: {verdict}: {} ({})",
        dir.display(),
        describe_ending(&c.ending),
        r.run.run.id
    );
    let _ = writeln!(
        s,
        "  {} displacement rows, {} heap rows, {} events, {} gap(s)",
        r.displacement.len(),
        r.heap.len(),
        r.events.len(),
        r.gaps.len()
    );
    for p in &c.problems {
        let _ = writeln!(s, "  problem: {p}");
    }
    for i in &c.invalid {
        let _ = writeln!(
            s,
            "  invalid {} {:.3}-{:.3} s: {}",
            i.file, i.from_s, i.to_s, i.why
        );
    }
    if let Some(a) = &c.amplitude {
        let corrected = match (a.corrected_mm, a.response) {
            (Some(c), Some(g)) => format!(
                ", corrected for the laser's response (x{g:.4}) {c:.4} mm ({:+.1} % of set)",
                100.0 * (c / a.set_mm - 1.0)
            ),
            _ => ", no [sensor] table to correct it with".to_string(),
        };
        let _ = writeln!(
            s,
            "  amplitude: set {:.4} mm at {} Hz, measured {:.4} mm{corrected}",
            a.set_mm, a.frequency_hz, a.measured_mm
        );
    }
    if let Some(h) = &c.heap {
        let _ = writeln!(
            s,
            "  heap: {:.3} -> {:.3} mm (max {:.3}; the fill makes {:.3} mm)",
            h.first_mm, h.last_mm, h.max_mm, h.fill_height_mm
        );
    }
    for g in &r.gaps {
        let _ = writeln!(
            s,
            "  gap in {} (line {}): {:.6} s -> {:.6} s",
            g.file, g.line, g.from_s, g.to_s
        );
    }
    for t in &r.torn {
        let _ = writeln!(
            s,
            "  {} line {}: `{}` has no newline (a writer stopped mid-row): left out",
            t.file, t.line, t.text
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fundamental_is_fitted_through_noise_and_a_second_harmonic() {
        let xs: Vec<(f64, f64)> = (0..10_000)
            .map(|i| {
                let t = f64::from(i) / 5000.0;
                let w = 2.0 * std::f64::consts::PI * 50.0;
                let noise = 0.004 * ((i * 7919 % 1000) as f64 / 500.0 - 1.0);
                (
                    t,
                    0.2714 * (w * t + 0.4).sin() + 0.006 * (2.0 * w * t).sin() + 0.01 + noise,
                )
            })
            .collect();
        let a = fundamental_amplitude(&xs, 50.0).expect("fit");
        assert!((a - 0.2714).abs() < 5e-4, "{a}");
        assert_eq!(fundamental_amplitude(&xs[..10], 50.0), None);
    }

    #[test]
    fn stretches_pair_their_flags_per_channel_and_run_to_the_end_when_open() {
        let ev = |t, kind: &str, detail: &str| Event {
            t_s: t,
            kind: kind.into(),
            detail: detail.into(),
        };
        let events = [
            ev(1.0, "out_of_range", "channel 1 (heap gauge): x"),
            ev(2.0, "out_of_range", "channel 0 (laser): x"),
            ev(2.5, "back_in_range", "channel 0 (laser): x"),
            ev(3.0, "sensor_alarm", "channel 1 (heap gauge): x"),
            ev(3.5, "alarm_cleared", "channel 1 (heap gauge): x"),
        ];
        let s = flagged_stretches(&events, 9.0);
        let got: Vec<(&str, f64, f64)> = s.iter().map(|i| (i.file, i.from_s, i.to_s)).collect();
        assert_eq!(
            got,
            [
                ("heap.csv", 1.0, 9.0),
                ("displacement.csv", 2.0, 2.5),
                ("heap.csv", 3.0, 3.5)
            ]
        );
    }
}
