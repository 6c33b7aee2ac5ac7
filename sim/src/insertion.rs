//! Insertion: particles go into a box region at a given rate, in batches, at random
//! positions that overlap neither existing particles nor each other (as LIGGGHTS's
//! `insert/rate/region` does). The random stream is seeded, so a run is repeatable.
//! Beads of one size, or of sizes drawn uniformly about it (polydispersity,
//! [`InsertionSpec::radius_spread`]).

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
    /// Polydispersity: each particle's radius is drawn uniformly within
    /// `radius * (1 +- radius_spread)`, in [0, 0.5); 0 (the default) is one size, and
    /// then no random number is drawn for the radius, so the stream of positions is
    /// that of a one-size fill.
    #[serde(default)]
    pub radius_spread: f64,
    pub material: MaterialId,
    pub velocity: Vec3,
    pub seed: u64,
    /// Random tries per particle before the rest of the batch waits for the next one.
    pub attempts: u32,
}

impl InsertionSpec {
    /// The smallest radius a particle may be drawn with.
    pub fn radius_min(&self) -> f64 {
        self.radius * (1.0 - self.radius_spread)
    }

    /// The largest radius a particle may be drawn with.
    pub fn radius_max(&self) -> f64 {
        self.radius * (1.0 + self.radius_spread)
    }

    pub fn validate(&self) -> Result<(), SimError> {
        let f = "insertion";
        if !(self.radius > 0.0 && self.radius.is_finite()) {
            return Err(SimError::invalid(format!("{f}.radius"), "must be > 0"));
        }
        if !(self.radius_spread >= 0.0 && self.radius_spread < 0.5) {
            return Err(SimError::invalid(
                format!("{f}.radius_spread"),
                format!("must lie in [0, 0.5), got {}", self.radius_spread),
            ));
        }
        let inner = self.region_hi - self.region_lo - Vec3::repeat(2.0 * self.radius_max());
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
        // the region shrunk by the largest radius, so that any drawn size fits
        let r_max = s.radius_max();
        let (lo, hi) = (
            s.region_lo + Vec3::repeat(r_max),
            s.region_hi - Vec3::repeat(r_max),
        );
        self.near.clear();
        let reach = Vec3::repeat(r_max + particles.radius.iter().cloned().fold(r_max, f64::max));
        let (blo, bhi) = (s.region_lo - reach, s.region_hi + reach);
        for i in 0..particles.len() {
            let p = particles.pos.get(i);
            if (0..3).all(|k| p[k] >= blo[k] && p[k] <= bhi[k]) {
                self.near.push((p, particles.radius[i]));
            }
        }
        let mut placed = 0;
        'each: for _ in 0..want {
            // one size per particle, kept over its tries (drawn per try, the small ones
            // would be favoured in a dense fill)
            let r = if s.radius_spread > 0.0 {
                let e = s.radius_spread;
                s.radius * (1.0 + self.rng.gen_range(-e..=e))
            } else {
                s.radius
            };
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
            radius_spread: 0.0,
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

    /// Two batches of `s`, the particles as placed.
    fn two_batches(s: InsertionSpec) -> Particles {
        let mut ins = Inserter::new(s).expect("valid");
        let mut p = Particles::default();
        let mut id = 0;
        ins.run(0.0, &mut p, 2468.0, Vec3::zeros(), &mut id);
        ins.run(0.01, &mut p, 2468.0, Vec3::zeros(), &mut id);
        p
    }

    #[test]
    fn one_size_fill_places_as_before_the_spread_existed() {
        // positions (bits) of particles 0, 1, 14 and 29 of two batches, taken from the
        // inserter before `radius_spread` was added: spread 0 draws no radius, so the
        // stream of positions is the same to the bit
        let golden: [(usize, [u64; 3]); 4] = [
            (
                0,
                [0x3fa49cf1992e0ac2, 0x3f640d0e3bf0e89e, 0x3f71e24c348ab329],
            ),
            (
                1,
                [0x3facf1dc8bb45c90, 0x3f742821f7611053, 0x3f69df636cd81f4d],
            ),
            (
                14,
                [0x3fae7e4040d0bf34, 0x3f6380650ca4ff06, 0x3f6c20c5d58fa6f1],
            ),
            (
                29,
                [0x3facb466b2b30777, 0x3f757f93037ff516, 0x3f5b4f649d48ea1e],
            ),
        ];
        let p = two_batches(spec());
        assert_eq!(p.len(), 30);
        for (i, bits) in golden {
            let q = p.pos.get(i);
            assert_eq!([q.x, q.y, q.z].map(f64::to_bits), bits, "particle {i}");
            assert_eq!(p.radius[i], 0.25e-3);
        }
    }

    #[test]
    fn spread_radii_are_uniform_within_bounds_without_overlap() {
        let mut s = spec();
        s.radius_spread = 0.2;
        s.rate = 30_000.0; // 300 a batch
        let (r, e) = (s.radius, s.radius_spread);
        let p = two_batches(s.clone());
        let n = p.len();
        assert_eq!(n, 600);
        for i in 0..n {
            let ri = p.radius[i];
            assert!(ri >= r * (1.0 - e) && ri <= r * (1.0 + e), "radius {ri}");
            // inside the region by its own radius (by the largest one, in fact)
            let q = p.pos.get(i);
            for k in 0..3 {
                assert!(q[k] - ri >= s.region_lo[k] && q[k] + ri <= s.region_hi[k]);
            }
            for j in i + 1..n {
                let d = (q - p.pos.get(j)).norm();
                assert!(d >= ri + p.radius[j], "{i} and {j} overlap");
            }
        }
        // uniform on r (1 +- e): mean r, standard deviation r e / sqrt(3); with 600
        // draws the sample's are within 1 % (4 sigma: sigma = r e / sqrt(3 * 600)) and
        // 10 % (about 4 sigma) of them
        let mean = p.radius.iter().sum::<f64>() / n as f64;
        let sd = (p.radius.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
        let sd_uniform = r * e / 3f64.sqrt();
        assert!((mean - r).abs() < 0.01 * r, "mean {mean}");
        assert!(
            (sd - sd_uniform).abs() < 0.1 * sd_uniform,
            "sd {sd} vs {sd_uniform}"
        );
        // the mass follows each particle's own size
        let m = |i: usize| 2468.0 * 4.0 / 3.0 * std::f64::consts::PI * p.radius[i].powi(3);
        assert!((p.mass[7] - m(7)).abs() < 1e-12 * m(7));
    }

    #[test]
    fn spread_outside_its_range_is_refused_by_name() {
        for bad in [-0.1, 0.5, f64::NAN] {
            let mut s = spec();
            s.radius_spread = bad;
            let err = Inserter::new(s).expect_err("bad spread");
            assert!(err.to_string().contains("insertion.radius_spread"), "{err}");
        }
    }

    #[test]
    fn region_smaller_than_a_particle_is_refused() {
        let mut s = spec();
        s.region_hi.z = s.region_lo.z + 0.3e-3;
        let err = Inserter::new(s).expect_err("too thin");
        assert!(err.to_string().contains("insertion.region"));
    }
}
