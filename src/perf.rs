//! The speed benchmark: the paper's trough, drive and contact set with a packed bed of N
//! beads (a longer and wider trough for larger N), stepped for a fixed count and timed
//! per pipeline stage. The bed starts as a touching simple-cubic stack above the teeth,
//! about three contacts a bead like a settled fill, and is vibrated from the first step.

use crate::config::SimConfig;
use crate::scenario;
use anyhow::{Context, Result};
use serde::Serialize;
use sim::particles::NewParticle;
use sim::stages::Stage;
use sim::Vec3;
use std::time::Instant;

/// One measured configuration.
#[derive(Debug, Clone, Serialize)]
pub struct Measurement {
    pub beads: usize,
    pub threads: usize,
    pub steps: u64,
    /// Averages over the timed steps (sampled every [`SAMPLE_EVERY`] steps).
    pub pairs_listed: f64,
    pub contacts_pp: f64,
    pub contacts_pw: f64,
    pub us_per_step: f64,
    pub particle_steps_per_s: f64,
    /// (stage, microseconds per step)
    pub stages: Vec<(String, f64)>,
    /// Each split stage's parts on the threads, µs per split step (none on one thread;
    /// see [`crate::runner::Summary::thread_parts`]).
    pub thread_parts: std::collections::BTreeMap<String, crate::runner::ThreadParts>,
}

impl Measurement {
    /// The threads' parts of the first kick, the pair contacts and the wall contacts,
    /// µs per split step, as "a/b kick · a/b pairs · a/b walls" ("-" on one thread).
    pub fn parts_cell(&self) -> String {
        let cell: Vec<String> = [
            (Stage::FirstHalf, "kick"),
            (Stage::PairContacts, "pairs"),
            (Stage::WallContacts, "walls"),
        ]
        .iter()
        .filter_map(|(stage, short)| {
            let p = self.thread_parts.get(stage.name())?;
            let each: Vec<String> = p
                .us_per_split_step
                .iter()
                .map(|u| format!("{u:.1}"))
                .collect();
            Some(format!("{} {short}", each.join("/")))
        })
        .collect();
        if cell.is_empty() {
            "-".to_string()
        } else {
            cell.join(" · ")
        }
    }
}

/// The paper's case scaled to `beads`: trough length and width grow by sqrt(N / 1500).
pub fn bed_config(paper: &SimConfig, beads: usize) -> SimConfig {
    let mut c = paper.clone();
    let k = (beads as f64 / 1500.0).sqrt().max(1.0);
    c.trough.length_mm *= k;
    c.trough.width_mm *= k;
    c.time.generation_s = 1e-9;
    c
}

/// Builds the bed: beads stacked touching in the middle fifth of the trough.
pub fn build_bed(c: &SimConfig, beads: usize, threads: usize) -> Result<scenario::Scenario> {
    let (mut b, glass) = scenario::builder(c)?;
    let d = c.particles.diameter_mm * 1e-3;
    let t = scenario::trough_of(c);
    let nx = ((0.2 * t.length) / d).floor().max(1.0) as usize;
    let ny = ((t.width - d) / d).floor().max(1.0) as usize;
    // Neighbours overlap by 20 nm, about what a bead's weight presses out of a settled
    // stack, so the contacts are there from the first step without a blast.
    let a = d - 2e-8;
    let x0 = 0.4 * t.length + 0.5 * d;
    let z0 = t.asperity_height + 0.5 * d - 2e-8;
    let mut n = 0usize;
    'fill: for iz in 0.. {
        for iy in 0..ny {
            for ix in 0..nx {
                if n == beads {
                    break 'fill;
                }
                let z = z0 + iz as f64 * a;
                if z + 0.5 * d > t.cover_height {
                    anyhow::bail!("{beads} beads do not fit under the cover of the bench trough");
                }
                b.particle(NewParticle {
                    pos: Vec3::new(x0 + ix as f64 * a, 0.5 * d + 1e-7 + iy as f64 * a, z),
                    vel: Vec3::zeros(),
                    omega: Vec3::zeros(),
                    radius: 0.5 * d,
                    material: glass,
                });
                n += 1;
            }
        }
    }
    b.threads(threads);
    scenario::finish(c, b, beads)
}

/// Steps between two samples of the contact counts (the counting is not timed).
pub const SAMPLE_EVERY: u64 = 50;

/// Steps a bed `warmup` then `steps` times and reports the timed part.
pub fn measure(
    c: &SimConfig,
    beads: usize,
    threads: usize,
    warmup: u64,
    steps: u64,
) -> Result<Measurement> {
    let mut sc = build_bed(c, beads, threads)?;
    sc.sim.run_steps(warmup).context("warm-up")?;
    sc.sim.reset_timers();
    let (mut listed, mut pp, mut pw, mut samples) = (0.0, 0.0, 0.0, 0.0);
    let mut wall = 0.0;
    let mut left = steps;
    while left > 0 {
        let now = left.min(SAMPLE_EVERY);
        let t0 = Instant::now();
        sc.sim.run_steps(now).context("timed steps")?;
        wall += t0.elapsed().as_secs_f64();
        left -= now;
        let (a, b) = sc.sim.contact_counts();
        listed += sc.sim.listed_pairs() as f64;
        pp += a as f64;
        pw += b as f64;
        samples += 1.0;
    }
    let samples: f64 = f64::max(samples, 1.0);
    let timers = sc.sim.timers();
    let per = |s: Stage| timers.get(s).as_secs_f64() * 1e6 / steps as f64;
    let stages = vec![
        ("neighbour search".to_string(), per(Stage::NeighborSearch)),
        ("pair contacts".to_string(), per(Stage::PairContacts)),
        (
            "wall contacts, gravity, second kick (one pass)".to_string(),
            per(Stage::WallContacts),
        ),
        (
            "first half, body forces, state check".to_string(),
            per(Stage::FirstHalf) + per(Stage::BodyForces) + per(Stage::StateCheck),
        ),
        (
            "other (exchange, wall motion, observers)".to_string(),
            per(Stage::Exchange) + per(Stage::WallMotion) + per(Stage::Observers),
        ),
    ];
    Ok(Measurement {
        beads,
        threads,
        steps,
        pairs_listed: listed / samples,
        contacts_pp: pp / samples,
        contacts_pw: pw / samples,
        us_per_step: wall * 1e6 / steps as f64,
        particle_steps_per_s: beads as f64 * steps as f64 / wall,
        stages,
        thread_parts: crate::runner::thread_parts(&sc.sim),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_threads_report_each_thread_s_part_of_the_split_stages() {
        let paper = crate::config::load(std::path::Path::new("configs/paper.toml"), &[])
            .expect("the paper config loads");
        // above sim's PARALLEL_MIN_PARTICLES, so that the bed is split
        let n = 2 * sim::simulation::PARALLEL_MIN_PARTICLES;
        let cfg = bed_config(&paper, n);
        let m = measure(&cfg, n, 2, 5, SAMPLE_EVERY).expect("runs");
        let names = [
            Stage::FirstHalf.name(),
            Stage::PairContacts.name(),
            Stage::WallContacts.name(),
        ];
        assert_eq!(
            m.thread_parts
                .keys()
                .map(String::as_str)
                .collect::<Vec<_>>(),
            {
                let mut k = names.to_vec();
                k.sort_unstable();
                k
            }
        );
        for (name, p) in &m.thread_parts {
            assert_eq!(p.split_steps, SAMPLE_EVERY, "{name}");
            assert_eq!(p.us_per_split_step.len(), 2, "{name}");
            assert!(
                p.us_per_split_step.iter().all(|&u| u > 0.0),
                "{name}: {p:?}"
            );
        }
        let cell = m.parts_cell();
        assert_eq!(cell.matches('/').count(), 3, "{cell}");
        assert!(cell.contains("kick") && cell.contains("pairs") && cell.contains("walls"));
    }

    #[test]
    fn a_small_bed_is_measured_and_its_counts_are_averaged() {
        let paper = crate::config::load(std::path::Path::new("configs/paper.toml"), &[])
            .expect("the paper config loads");
        let cfg = bed_config(&paper, 300);
        // the trough is not scaled below the paper's size
        assert_eq!(cfg.trough.length_mm, paper.trough.length_mm);
        let m = measure(&cfg, 300, 1, 5, 2 * SAMPLE_EVERY + 7).expect("runs");
        assert_eq!((m.beads, m.threads, m.steps), (300, 1, 107));
        // a touching stack: every bead listed with its neighbours, most of them touching
        assert!(m.pairs_listed > 300.0, "{}", m.pairs_listed);
        assert!(m.contacts_pp > 0.0 && m.contacts_pp <= m.pairs_listed);
        assert!(m.us_per_step > 0.0 && m.particle_steps_per_s > 0.0);
        let staged: f64 = m.stages.iter().map(|(_, v)| v).sum();
        assert!(
            staged > 0.0 && staged <= 1.05 * m.us_per_step,
            "{staged} {}",
            m.us_per_step
        );
        // one thread: no parts
        assert!(m.thread_parts.is_empty() && m.parts_cell() == "-");
        let scaled = bed_config(&paper, 15_000);
        assert!((scaled.trough.length_mm / paper.trough.length_mm - 10f64.sqrt()).abs() < 1e-12);
    }
}
