//! Insertion: particles go into a box region at a given rate, in batches, at random
//! positions that overlap neither existing particles nor each other (as LIGGGHTS's
//! `insert/rate/region` does). The random stream is seeded, so a run is repeatable.

use crate::error::SimError;
use crate::particles::{NewParticle, Particles};
use crate::physics::material::MaterialId;
use crate::Vec3;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct InsertionSpec {
    /// Corners of the region (the centres keep a radius inside it).
    pub region_lo: Vec3,
    pub region_hi: Vec3,
    pub count: usize,
    /// Particles per second.
    pub rate: f64,
    pub start: f64,
    /// Time between batches (s).
    pub interval: f64,
    pub radius: f64,
    pub material: MaterialId,
    pub velocity: Vec3,
    pub seed: u64,
    /// Random tries per particle before the rest of the batch waits for the next one.
    pub attempts: u32,
}

impl InsertionSpec {
    pub fn validate(&self) -> Result<(), SimError> {
        let f = "insertion";
        if !(self.radius > 0.0 && self.radius.is_finite()) {
            return Err(SimError::invalid(format!("{f}.radius"), "must be > 0"));
        }
        let inner = self.region_hi - self.region_lo - Vec3::repeat(2.0 * self.radius);
        if inner.iter().any(|&c| c.is_nan() || c < 0.0) {
            return Err(SimError::invalid(
                format!("{f}.region"),
                "is smaller than one particle in some direction",
            ));
        }
        if !(self.rate > 0.0 && self.rate.is_finite()) {
            return Err(SimError::invalid(format!("{f}.rate"), "must be > 0"));
        }
        if !(self.interval > 0.0 && self.interval.is_finite()) {
            return Err(SimError::invalid(format!("{f}.interval"), "must be > 0"));
        }
        if self.attempts == 0 {
            return Err(SimError::invalid(format!("{f}.attempts"), "must be > 0"));
        }
        Ok(())
    }
}

#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Inserter {
    pub spec: InsertionSpec,
    rng: Pcg64,
    pub inserted: usize,
    batch: u64,
    /// Particles that found no free place in their batch (they were retried later).
    pub deferred: usize,
    #[serde(skip)]
    near: Vec<(Vec3, f64)>,
}

impl Inserter {
    pub fn new(spec: InsertionSpec) -> Result<Self, SimError> {
        spec.validate()?;
        Ok(Inserter {
            rng: Pcg64::seed_from_u64(spec.seed),
            spec,
            inserted: 0,
            batch: 0,
            deferred: 0,
            near: Vec::new(),
        })
    }

    pub fn done(&self) -> bool {
        self.inserted >= self.spec.count
    }

    /// Time by which every particle should be in, at the set rate.
    pub fn end_time(&self) -> f64 {
        self.spec.start + self.spec.count as f64 / self.spec.rate
    }

    /// Inserts the batch due at `time`, if any; returns how many were placed.
    pub fn run(
        &mut self,
        time: f64,
        particles: &mut Particles,
        density: f64,
        gravity: Vec3,
        next_id: &mut u64,
    ) -> usize {
        if self.done() {
            return 0;
        }
        let s = &self.spec;
        let t_batch = s.start + self.batch as f64 * s.interval;
        if time + 1e-12 < t_batch {
            return 0;
        }
        self.batch += 1;
        let target = ((s.rate * s.interval * self.batch as f64).round() as usize).min(s.count);
        if target <= self.inserted {
            return 0;
        }
        let want = target - self.inserted;
        let r = s.radius;
        let (lo, hi) = (s.region_lo + Vec3::repeat(r), s.region_hi - Vec3::repeat(r));
        self.near.clear();
        let reach = Vec3::repeat(r + particles.radius.iter().cloned().fold(r, f64::max));
        let (blo, bhi) = (s.region_lo - reach, s.region_hi + reach);
        for i in 0..particles.len() {
            let p = particles.pos.get(i);
            if (0..3).all(|k| p[k] >= blo[k] && p[k] <= bhi[k]) {
                self.near.push((p, particles.radius[i]));
            }
        }
        let mut placed = 0;
        'each: for _ in 0..want {
            for _ in 0..s.attempts {
                let p = Vec3::new(
                    self.rng.gen_range(lo.x..=hi.x),
                    self.rng.gen_range(lo.y..=hi.y),
                    self.rng.gen_range(lo.z..=hi.z),
                );
                let free = self.near.iter().all(|(q, rq)| {
                    let d = r + rq;
                    (p - q).norm_squared() >= d * d
                });
                if free {
                    let id = *next_id;
                    *next_id += 1;
                    particles.push(
                        id,
                        &NewParticle {
                            pos: p,
                            vel: s.velocity,
                            omega: Vec3::zeros(),
                            radius: r,
                            material: s.material,
                        },
                        density,
                    );
                    let k = particles.len() - 1;
                    // the first half kick sees gravity, as a settled force would give
                    particles.force.set(k, gravity * particles.mass[k]);
                    self.near.push((p, r));
                    placed += 1;
                    continue 'each;
                }
            }
            self.deferred += want - placed;
            break;
        }
        self.inserted += placed;
        placed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> InsertionSpec {
        InsertionSpec {
            region_lo: Vec3::new(0.04, 0.0, 0.0006),
            region_hi: Vec3::new(0.06, 0.01, 0.005),
            count: 1500,
            rate: 1500.0,
            start: 0.0,
            interval: 0.01,
            radius: 0.25e-3,
            material: 0,
            velocity: Vec3::new(0.0, 0.0, -0.05),
            seed: 7,
            attempts: 1000,
        }
    }

    #[test]
    fn batches_follow_the_rate_without_overlap() {
        let mut ins = Inserter::new(spec()).expect("valid");
        let mut p = Particles::default();
        let mut id = 0;
        // 15 per 10 ms batch; nothing between batches
        assert_eq!(ins.run(0.0, &mut p, 2468.0, Vec3::zeros(), &mut id), 15);
        assert_eq!(ins.run(0.005, &mut p, 2468.0, Vec3::zeros(), &mut id), 0);
        assert_eq!(ins.run(0.01, &mut p, 2468.0, Vec3::zeros(), &mut id), 15);
        for i in 0..p.len() {
            for j in i + 1..p.len() {
                assert!((p.pos.get(i) - p.pos.get(j)).norm() >= 0.5e-3);
            }
        }
    }

    #[test]
    fn same_seed_same_positions() {
        let run = || {
            let mut ins = Inserter::new(spec()).expect("valid");
            let mut p = Particles::default();
            let mut id = 0;
            ins.run(0.0, &mut p, 2468.0, Vec3::zeros(), &mut id);
            p.pos
        };
        assert_eq!(run(), run());
    }

    #[test]
    fn region_smaller_than_a_particle_is_refused() {
        let mut s = spec();
        s.region_hi.z = s.region_lo.z + 0.3e-3;
        let err = Inserter::new(s).expect_err("too thin");
        assert!(err.to_string().contains("insertion.region"));
    }
}
