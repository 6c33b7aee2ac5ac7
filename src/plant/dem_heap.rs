//! The simulated bench's heap from a DEM run (`vibrotwin bench run --simulate --plant dem`):
//! before the bench starts, one DEM run per setpoint of the recipe (its trough, fill and
//! silo; its amplitude, frequency, ramps and hold; a truth model that may hold physics the
//! twin's model lacks) is made or taken from the sweep cache, and the fake heap gauge then
//! reads h(t) by eq. 8 from the run's discharged count, interpolated, following the drive
//! as it goes on and the operator emptying the silo.
//!
//! A recipe that empties the silo between setpoints gets one run per setpoint, each a new
//! pour; one that does not gets one run of all its setpoints in a row (the drive off for
//! `tail_s` between them), so each setpoint finds the heap and the fill the last one left.

use super::motion::{MotionSpec, TrueMotion};
use crate::bench::config::Recipe;
use crate::bench::Plan;
use crate::config::SimConfig;
use crate::devices::fake::truth::{DriveNow, HeapTruth};
use crate::record::run_toml::{Drive, RunInfo, RunToml};
use crate::twin::model::ModelFile;
use crate::twin::motion_file::{self, MotionNodes};
use crate::twin::runs::{self, DemOptions};
use anyhow::{Context, Result};
use std::path::Path;

/// Above this amplitude (mm) the plant takes the drive to be on: the box's output decays
/// towards zero after a stop and never reaches it exactly.
pub const DRIVE_ON_MM: f64 = 1e-3;

/// Step of the tabulated wall motion handed to the engine (s): 200 nodes a period at 50 Hz.
const MOTION_STEP_S: f64 = 1e-4;

/// What the plant's DEM runs are made of besides the recipe.
#[derive(Debug, Clone)]
pub struct PlantSettings {
    /// The truth model (materials, contact set, effects): the extra physics, if any.
    pub model: ModelFile,
    /// The pour's seed (one per run, from this one).
    pub seed: u64,
    /// DEM time after each drive-off (s): beads in flight reach the silo, and a bench
    /// drive that runs a little longer than planned stays covered.
    pub tail_s: f64,
    /// Harmonics of the true motion, [order, ratio, phase (rad)], as the simulated laser
    /// sees them (`SimOptions`' `Harmonic`: 2 % of the second).
    pub harmonics: Vec<[f64; 3]>,
}

impl PlantSettings {
    pub fn new(model: ModelFile) -> Self {
        let seed = model.twin.seed ^ 0x9_1A47;
        Self {
            model,
            seed,
            tail_s: 0.4,
            harmonics: vec![[2.0, 0.02, 0.0]],
        }
    }
}

/// The stretch of one heap curve that one setpoint reads, in DEM time (s from the start
/// of the run's drive).
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    pub curve: usize,
    pub start_s: f64,
    pub end_s: f64,
    /// The record this setpoint writes.
    pub run_id: String,
}

/// One DEM run the plant needs: its case and the true motion of each setpoint in it
/// (with the DEM time its drive goes on).
#[derive(Debug, Clone)]
pub struct PlantRun {
    pub id: String,
    pub run: RunToml,
    pub motions: Vec<(f64, TrueMotion)>,
    pub t_end_s: f64,
}

/// The runs and the segments of a recipe's plan, without running anything.
pub fn layout(recipe: &Recipe, plan: &Plan, s: &PlantSettings) -> (Vec<PlantRun>, Vec<Segment>) {
    let todo: Vec<_> = plan.setpoints.iter().filter(|p| p.skip.is_none()).collect();
    let motion = |p: &crate::bench::run::Planned| TrueMotion {
        spec: MotionSpec {
            ramp_s: p.ramp_s,
            hold_s: p.hold_s,
            harmonics: s.harmonics.clone(),
            frequency_error: 0.0,
            amplitude_ratio: 1.0,
        },
        amplitude_mm: p.amplitude_mm,
        frequency_hz: p.frequency_hz,
    };
    let run_toml = |id: &str, a: f64, f: f64| {
        RunToml::new(
            RunInfo {
                id: id.into(),
                notes: format!("the simulated bench's DEM plant ({})", recipe.id_prefix),
            },
            Drive {
                amplitude_mm: a,
                frequency_hz: f,
            },
            recipe.trough.clone(),
            recipe.fill.clone(),
            recipe.silo.clone(),
        )
    };
    let mut runs = Vec::new();
    let mut segments = Vec::new();
    if recipe.procedure.empty_silo_between_setpoints {
        for p in &todo {
            let m = motion(p);
            let end = m.spec.drive_off_s() + s.tail_s;
            segments.push(Segment {
                curve: runs.len(),
                start_s: 0.0,
                end_s: end,
                run_id: p.id.clone(),
            });
            runs.push(PlantRun {
                id: format!("plant_{}", p.id),
                run: run_toml(&p.id, p.amplitude_mm, p.frequency_hz),
                motions: vec![(0.0, m)],
                t_end_s: end,
            });
        }
    } else if !todo.is_empty() {
        let mut t = 0.0;
        let mut motions = Vec::new();
        for p in &todo {
            let m = motion(p);
            let end = t + m.spec.drive_off_s() + s.tail_s;
            segments.push(Segment {
                curve: 0,
                start_s: t,
                end_s: end,
                run_id: p.id.clone(),
            });
            motions.push((t, m));
            t = end;
        }
        // The engine's checks (time step, contact speeds) see the fastest drive.
        let fastest = todo
            .iter()
            .max_by(|a, b| {
                let g = |p: &&&crate::bench::run::Planned| p.amplitude_mm * p.frequency_hz.powi(2);
                g(a).total_cmp(&g(b))
            })
            .map_or((0.0, 0.0), |p| (p.amplitude_mm, p.frequency_hz));
        runs.push(PlantRun {
            id: format!("plant_{}", recipe.id_prefix),
            run: run_toml(&recipe.id_prefix, fastest.0, fastest.1),
            motions,
            t_end_s: t,
        });
    }
    (runs, segments)
}

impl PlantRun {
    /// Position, velocity, acceleration (mm, mm/s, mm/s^2) of the trough at DEM time t.
    fn at(&self, t: f64) -> (f64, f64, f64) {
        self.motions
            .iter()
            .filter(|(t0, m)| t >= *t0 && t <= t0 + m.spec.drive_off_s())
            .map(|(t0, m)| m.at(t - t0))
            .fold((0.0, 0.0, 0.0), |s, v| (s.0 + v.0, s.1 + v.1, s.2 + v.2))
    }

    /// The motion at the engine's nodes (SI), to the last drive-off.
    fn nodes(&self) -> MotionNodes {
        let off = self
            .motions
            .iter()
            .map(|(t0, m)| t0 + m.spec.drive_off_s())
            .fold(0.0, f64::max);
        super::motion::tabulate(|t| self.at(t), off, MOTION_STEP_S)
    }
}

/// The DEM cases of the plan's runs, their motion files written into `scratch`; every
/// case goes through the engine's checks, so a recipe it refuses fails here, before the
/// bench starts.
pub fn cases(
    runs: &[PlantRun],
    s: &PlantSettings,
    recipe_path: &Path,
    scratch: &Path,
) -> Result<Vec<(String, SimConfig)>> {
    std::fs::create_dir_all(scratch)
        .with_context(|| format!("cannot create {}", scratch.display()))?;
    let mut out = Vec::new();
    for (k, r) in runs.iter().enumerate() {
        let motion = std::path::absolute(scratch.join(format!("{}.csv", r.id)))
            .context("the plant's scratch folder")?;
        motion_file::write(&motion, &r.nodes())?;
        let seed = s.model.twin.seed_k(k) ^ s.seed;
        let cfg =
            crate::twin::case::config(&r.run, recipe_path, &s.model, &motion, seed, r.t_end_s)
                .with_context(|| format!("--plant dem: the DEM run of {}", r.run.run.id))?;
        out.push((r.id.clone(), cfg));
    }
    Ok(out)
}

/// Makes (or takes from the cache) the plan's DEM runs and returns the heap they give.
pub fn precompute(
    recipe: &Recipe,
    recipe_path: &Path,
    plan: &Plan,
    s: &PlantSettings,
    dem: &DemOptions,
) -> Result<DemHeap> {
    let (runs, segments) = layout(recipe, plan, s);
    if runs.is_empty() {
        // every setpoint recorded before (a resumed recipe): nothing to drive
        return Ok(DemHeap::new(Vec::new(), segments));
    }
    let scratch = std::env::temp_dir().join(format!("vibrotwin-plant-{}", std::process::id()));
    let made = cases(&runs, s, recipe_path, &scratch).and_then(|c| runs::run_all(c, dem));
    std::fs::remove_dir_all(&scratch).ok();
    let made = made.context("the DEM plant's runs")?;
    let curves = runs
        .iter()
        .zip(made)
        .map(|(r, (rows, _))| heap_curve(&r.run, &rows))
        .collect();
    let mut heap = DemHeap::new(curves, segments);
    heap.model_toml = toml::to_string(&s.model).context("serialising the truth model")?;
    Ok(heap)
}

/// Eq. 8: the heap height (mm) of each row's discharged count in the run's silo, from the
/// drive's start on.
pub fn heap_curve(run: &RunToml, rows: &[crate::measures::Row]) -> Vec<(f64, f64)> {
    let full = crate::twin::case::full_heap_of(run);
    let n = (run.fill.bead_count as f64).max(1.0);
    rows.iter()
        .filter(|r| r.t_s >= -1e-9)
        .map(|r| (r.t_s.max(0.0), r.discharged as f64 / n * full))
        .collect()
}

/// Linear interpolation in a curve sorted by time, holding its ends.
pub fn interpolate(curve: &[(f64, f64)], t: f64) -> f64 {
    let i = curve.partition_point(|p| p.0 <= t);
    match (i.checked_sub(1).and_then(|j| curve.get(j)), curve.get(i)) {
        (Some(&(t0, h0)), Some(&(t1, h1))) if t1 > t0 => h0 + (h1 - h0) * (t - t0) / (t1 - t0),
        (Some(&(_, h)), _) | (None, Some(&(_, h))) => h,
        (None, None) => 0.0,
    }
}

/// The heap the fake gauge reads: segment by segment of the DEM's heap curves, each
/// started when the drive goes on.
#[derive(Debug, Clone)]
pub struct DemHeap {
    curves: Vec<Vec<(f64, f64)>>,
    segments: Vec<Segment>,
    /// The current segment, or the next one while `t_on` is `None`.
    seg: usize,
    /// Device time its drive went on.
    t_on: Option<f64>,
    on: bool,
    /// The heap the operator took away (chained runs).
    base_mm: f64,
    /// More drive-ons than setpoints: the heap stays where it was then.
    frozen: Option<f64>,
    last_t: Option<f64>,
    /// The truth model as TOML, written beside the records.
    model_toml: String,
}

impl DemHeap {
    pub fn new(curves: Vec<Vec<(f64, f64)>>, segments: Vec<Segment>) -> Self {
        Self {
            curves,
            segments,
            seg: 0,
            t_on: None,
            on: false,
            base_mm: 0.0,
            frozen: None,
            last_t: None,
            model_toml: String::new(),
        }
    }

    /// Writes each recorded setpoint's true heap beside its record: `<run>/truth/` holds
    /// `heap_true.csv` (`t_s` from its drive-on, `h_mm` by eq. 8) and the truth model,
    /// which no reader of records uses. Setpoints not recorded (no `run.toml`) and runs
    /// that have their truth already (resumed recipes) are left out.
    pub fn write_truth(&self, out: &Path) -> Result<Vec<std::path::PathBuf>> {
        let mut written = Vec::new();
        for (k, s) in self.segments.iter().enumerate() {
            let run = out.join(&s.run_id);
            let dir = run.join("truth");
            if !run.join("run.toml").is_file() || dir.exists() {
                continue;
            }
            std::fs::create_dir_all(&dir)
                .with_context(|| format!("cannot create {}", dir.display()))?;
            let mut csv = String::from("t_s,h_mm\n");
            for (t, h) in self.segment_curve(k) {
                csv.push_str(&format!("{t:.6},{h:.6}\n"));
            }
            crate::twin::report::write_whole(&dir.join("heap_true.csv"), &csv)?;
            crate::twin::report::write_whole(&dir.join("model.toml"), &self.model_toml)?;
            written.push(dir);
        }
        Ok(written)
    }

    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// The curve of segment `k` in its own time (s from its drive-on): the true heap of
    /// its record (a chained setpoint's starts with the heap the last one left).
    pub fn segment_curve(&self, k: usize) -> Vec<(f64, f64)> {
        let Some(s) = self.segments.get(k) else {
            return Vec::new();
        };
        self.curves[s.curve]
            .iter()
            .filter(|p| p.0 >= s.start_s && p.0 <= s.end_s)
            .map(|&(t, h)| (t - s.start_s, h))
            .collect()
    }

    fn value(&self, t: f64) -> f64 {
        if let Some(h) = self.frozen {
            return h;
        }
        let Some(s) = self.segments.get(self.seg) else {
            return 0.0;
        };
        let tau = match self.t_on {
            Some(t0) => s.start_s + (t - t0),
            None => s.start_s,
        };
        interpolate(&self.curves[s.curve], tau.clamp(s.start_s, s.end_s)) - self.base_mm
    }

    /// The next setpoint's segment becomes the pending one.
    fn advance(&mut self) {
        if self.t_on.is_none() {
            return;
        }
        if self.seg + 1 < self.segments.len() {
            self.seg += 1;
            self.t_on = None;
        } else if self.frozen.is_none() {
            tracing::warn!(
                "DEM plant: the drive went on more often than the recipe has setpoints; the heap stays where it is"
            );
            self.frozen = Some(self.value(self.last_t.unwrap_or(0.0)));
        }
    }
}

impl HeapTruth for DemHeap {
    fn h_mm(&mut self, t_s: f64, drive: DriveNow) -> f64 {
        // A rebooted gateway counts from zero again: the segment's own time goes on.
        if let (Some(last), Some(t0)) = (self.last_t, self.t_on.as_mut()) {
            if t_s < last {
                *t0 -= last - t_s;
            }
        }
        self.last_t = Some(t_s);
        let driving = drive.amplitude_mm > DRIVE_ON_MM;
        if driving && !self.on {
            self.advance();
            if self.t_on.is_none() {
                self.t_on = Some(t_s);
            }
        }
        self.on = driving;
        self.value(t_s)
    }

    fn empty(&mut self) {
        if self.frozen.is_some() {
            self.frozen = Some(0.0);
            return;
        }
        let Some(s) = self.segments.get(self.seg) else {
            return;
        };
        if self.t_on.is_some() && self.seg + 1 >= self.segments.len() {
            // after the last setpoint: the silo stays empty
            self.frozen = Some(0.0);
            return;
        }
        let chained = self
            .segments
            .get(self.seg + 1)
            .is_some_and(|n| n.curve == s.curve);
        let t = self.last_t.unwrap_or(0.0);
        let now = self.value(t) + self.base_mm;
        self.advance();
        self.base_mm = if chained { now } else { 0.0 };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn drive(a: f64) -> DriveNow {
        DriveNow {
            amplitude_mm: a,
            frequency_hz: 50.0,
        }
    }

    fn ramp_curve(rate: f64, end: f64) -> Vec<(f64, f64)> {
        (0..=100)
            .map(|k| {
                let t = end * f64::from(k) / 100.0;
                (t, rate * t)
            })
            .collect()
    }

    #[test]
    fn interpolation_is_linear_between_rows_and_holds_the_ends() {
        let c = [(0.0, 0.0), (1.0, 2.0), (2.0, 2.0), (3.0, 5.0)];
        assert_eq!(interpolate(&c, -1.0), 0.0);
        assert!((interpolate(&c, 0.25) - 0.5).abs() < 1e-12);
        assert_eq!(interpolate(&c, 1.5), 2.0);
        assert!((interpolate(&c, 2.5) - 3.5).abs() < 1e-12);
        assert_eq!(interpolate(&c, 9.0), 5.0);
        assert_eq!(interpolate(&[], 1.0), 0.0);
        // a repeated time (two rows at one instant) takes the later row
        assert_eq!(interpolate(&[(0.0, 1.0), (0.0, 3.0)], 0.0), 3.0);
    }

    #[test]
    fn each_setpoint_reads_its_own_run_from_its_drive_on_and_emptying_clears_the_silo() {
        let seg = |curve, end| Segment {
            curve,
            start_s: 0.0,
            end_s: end,
            run_id: format!("r{curve}"),
        };
        let mut h = DemHeap::new(
            vec![ramp_curve(1.0, 2.0), ramp_curve(3.0, 2.0)],
            vec![seg(0, 2.0), seg(1, 2.0)],
        );
        // before the drive: the pour's heap (none)
        assert_eq!(h.h_mm(5.0, drive(0.0)), 0.0);
        // the drive goes on at 10 s: the curve's time starts there
        assert_eq!(h.h_mm(10.0, drive(0.01)), 0.0);
        assert!((h.h_mm(11.0, drive(0.3)) - 1.0).abs() < 1e-9);
        // drive off: the run's tail, then its end is held
        assert!((h.h_mm(11.5, drive(0.0)) - 1.5).abs() < 1e-9);
        assert!((h.h_mm(30.0, drive(0.0)) - 2.0).abs() < 1e-9);
        h.empty();
        assert_eq!(h.h_mm(31.0, drive(0.0)), 0.0, "the emptied silo");
        // the second setpoint's own run, from its own drive-on
        assert_eq!(h.h_mm(40.0, drive(0.002)), 0.0);
        assert!((h.h_mm(40.5, drive(0.3)) - 1.5).abs() < 1e-9);
        // a drive flicker within a setpoint (amplitude dips and returns) is a new drive-on:
        // past the last setpoint the heap holds
        assert!((h.h_mm(41.0, drive(0.0)) - 3.0).abs() < 1e-9);
        let held = h.h_mm(41.1, drive(0.3));
        assert!((held - 3.3).abs() < 1e-9, "{held}");
        assert_eq!(h.h_mm(50.0, drive(0.3)), held);
        h.empty();
        assert_eq!(h.h_mm(51.0, drive(0.0)), 0.0);
    }

    #[test]
    fn chained_setpoints_continue_one_run_and_a_reboot_keeps_the_segment_time() {
        // one run, two setpoints: [0, 2) and [2, 4) of the same curve
        let c = ramp_curve(1.0, 4.0);
        let seg = |start: f64, id: &str| Segment {
            curve: 0,
            start_s: start,
            end_s: start + 2.0,
            run_id: id.into(),
        };
        let mut h = DemHeap::new(vec![c], vec![seg(0.0, "a"), seg(2.0, "b")]);
        let _ = h.h_mm(1.0, drive(0.3));
        assert!((h.h_mm(2.0, drive(0.3)) - 1.0).abs() < 1e-9);
        // the gateway reboots: device time starts from 0 again, and the run's time goes
        // on from where it was (not back to 0.5 s)
        assert!((h.h_mm(0.5, drive(0.3)) - 1.0).abs() < 1e-9);
        assert!((h.h_mm(1.0, drive(0.3)) - 1.5).abs() < 1e-9);
        // drive off past the segment's end: held at its end (2 mm), not the next one's
        assert!((h.h_mm(5.0, drive(0.0)) - 2.0).abs() < 1e-9);
        // next drive-on: the same run goes on, the heap the last setpoint left included
        let _ = h.h_mm(8.0, drive(0.3));
        assert!((h.h_mm(9.0, drive(0.3)) - 3.0).abs() < 1e-9);
        // emptied by hand in a chained run: what was there is taken away
        let _ = h.h_mm(12.0, drive(0.0));
        h.empty();
        assert!(h.h_mm(12.1, drive(0.0)).abs() < 1e-9);
    }

    #[test]
    fn a_segment_curve_starts_at_its_drive_on_with_the_heap_the_silo_holds() {
        let c = ramp_curve(1.0, 4.0);
        let h = DemHeap::new(
            vec![c],
            vec![Segment {
                curve: 0,
                start_s: 2.0,
                end_s: 4.0,
                run_id: "b".into(),
            }],
        );
        let s = h.segment_curve(0);
        assert!(s
            .first()
            .is_some_and(|p| p.0.abs() < 1e-12 && (p.1 - 2.0).abs() < 1e-12));
        assert!(s
            .last()
            .is_some_and(|p| (p.0 - 2.0).abs() < 1e-12 && (p.1 - 4.0).abs() < 1e-12));
        assert!(h.segment_curve(1).is_empty());
    }
}
