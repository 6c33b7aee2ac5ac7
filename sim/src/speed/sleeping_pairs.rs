//! Which listed pairs the pair stage may skip: a pair found apart by a gap g cannot touch
//! before its two particles have moved g between them, and no particle moves faster than
//! the fastest one. [`PairWake`] sums, step by step, a bound on how far any one particle
//! can have moved since the list was made (its *travel*); a pair tested at travel T and
//! found apart by g sleeps while the travel stays below T + g/2, less margins for
//! rounding.
//!
//! A sleeping pair is one that provably does not touch, and every awake pair gets the
//! pair stage's own test, so the contacts found, their order and every result are the
//! same bits as testing every listed pair each step; only the work changes. In a paper
//! run the bed's fastest particle moves about half a micrometre a step and most listed
//! pairs are tens of micrometres apart, so each is tested every few tens of steps instead
//! of each step (docs/PERFORMANCE.md, "Sleeping pairs").

use crate::speed::soa::Vec3sRef;

/// Relative margin on every bound (far above the 1e-16 of one rounding).
const REL: f64 = 1e-9;

/// Absolute margin on a gap (m): covers the rounding of the distance's differences of
/// coordinates (1e-16 of a coordinate) many times over.
const ABS: f64 = 1e-12;

/// The travel bound and each listed pair's wake-up travel, made again whenever the
/// list changes.
#[derive(Debug, Clone, Default)]
pub struct PairWake {
    /// Bound on how far any one particle has moved since the last reset (m).
    pub travel: f64,
    /// Per listed pair, the travel from which it must be tested again (0: now).
    pub wake: Vec<f64>,
    /// Added to the travel each step: a bound on a drift's rounding (m).
    slack: f64,
}

impl PairWake {
    /// Every one of `pairs` listed pairs awake, the travel at zero. The rounding slack
    /// is sized for coordinates up to the largest now plus `skin` and a metre (particles
    /// stay within half a skin of the list's positions until it is made again).
    pub fn reset(&mut self, pairs: usize, pos: Vec3sRef<'_>, skin: f64) {
        self.travel = 0.0;
        self.wake.clear();
        self.wake.resize(pairs, 0.0);
        let largest = pos
            .x
            .iter()
            .chain(pos.y)
            .chain(pos.z)
            .fold(0.0f64, |m, c| m.max(c.abs()));
        // a drift rounds each coordinate by at most half an ulp, at most |x| 2^-53
        self.slack = 2.0 * (largest + skin.abs() + 1.0) * f64::EPSILON;
    }

    /// Listed pairs asleep at the present travel.
    pub fn asleep(&self) -> usize {
        self.wake
            .iter()
            .filter(|&&w| !awake(self.travel, w))
            .count()
    }

    /// Whether the wake-ups are for a list of `pairs` pairs.
    pub fn fits(&self, pairs: usize) -> bool {
        self.wake.len() == pairs
    }

    /// Adds one step's drift: no particle moved more than `fastest` (its largest
    /// |vx| + |vy| + |vz|, a bound on |v|) times `dt`. A NaN makes the travel NaN, and
    /// then every pair is awake until the next reset.
    pub fn advance(&mut self, fastest: f64, dt: f64) {
        self.travel += fastest * dt.abs() * (1.0 + REL) + self.slack;
    }
}

/// Whether a pair with wake-up travel `wake` must be tested at `travel` (NaN-safe: a NaN
/// on either side says yes).
#[inline(always)]
#[allow(clippy::neg_cmp_op_on_partial_ord)] // the negation is the point: NaN wakes
pub fn awake(travel: f64, wake: f64) -> bool {
    !(travel < wake)
}

/// The wake-up travel of a pair found at distance `dist` with radii summing to `rs`,
/// at `travel`: each particle may move half the gap before the pair must be tested again.
#[inline(always)]
pub fn wake_at(travel: f64, dist: f64, rs: f64) -> f64 {
    travel + 0.5 * (dist - rs) * (1.0 - REL) - (REL * rs + ABS)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::speed::soa::Vec3s;
    use crate::Vec3;

    /// Two particles closing head on at the fastest speed the bound allows never touch
    /// while the pair sleeps: the first step on which they touch finds it awake.
    #[test]
    fn a_sleeping_pair_never_touches() {
        let (r, dt) = (0.25e-3, 1.5e-6);
        let cases = [(1e-4, 0.3), (3e-6, 2.0), (1e-9, 0.05), (5e-5, 1e-4)];
        // along an axis the bound is tight (|v|_1 = |v|), on the diagonal it is not
        let dirs = [
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 1.0, 1.0).normalize(),
        ];
        for ((gap, speed), dir) in cases.into_iter().flat_map(|c| dirs.map(|d| (c, d))) {
            let mut a = Vec3::new(0.1, -0.02, 0.05);
            let mut b = a + dir * (2.0 * r + gap);
            // the particles' velocities: each along the line, |v|_1 = speed
            let v = dir * (speed / (dir.x.abs() + dir.y.abs() + dir.z.abs()));
            let mut pos = Vec3s::new();
            pos.push(a);
            pos.push(b);
            let mut w = PairWake::default();
            w.reset(1, pos.view(), 0.1e-3);
            let d0 = (b - a).norm();
            w.wake[0] = wake_at(w.travel, d0, 2.0 * r);
            let mut touched_asleep = false;
            let mut woke = false;
            for _ in 0..200_000 {
                a += v * dt;
                b -= v * dt;
                w.advance(speed, dt);
                let d2 = (b - a).norm_squared();
                let touching = d2 < (2.0 * r) * (2.0 * r);
                let up = awake(w.travel, w.wake[0]);
                touched_asleep |= touching && !up;
                if up {
                    woke = true;
                    break;
                }
            }
            assert!(woke, "gap {gap} speed {speed}: never woke");
            assert!(!touched_asleep, "gap {gap} speed {speed}: touched asleep");
        }
    }

    #[test]
    fn the_wake_up_comes_near_half_the_gap() {
        // found 10 um apart: sleeps until the travel is about 5 um, not much less
        let w = wake_at(2e-6, 0.5e-3 + 10e-6, 0.5e-3);
        assert!(w < 7e-6 && w > 6.99e-6, "{w}");
        // a pair already touching (or coincident) is awake at once
        assert!(awake(2e-6, wake_at(2e-6, 0.49e-3, 0.5e-3)));
        assert!(awake(0.0, wake_at(0.0, 0.0, 0.5e-3)));
    }

    #[test]
    fn nan_wakes_every_pair() {
        let mut pos = Vec3s::new();
        pos.push(Vec3::new(1.0, 2.0, -3.0));
        let mut w = PairWake::default();
        w.reset(3, pos.view(), 1e-4);
        assert!(w.fits(3) && !w.fits(2));
        w.wake.fill(1.0);
        w.advance(1e-3, 1e-6);
        assert!(!awake(w.travel, w.wake[0]));
        w.advance(f64::NAN, 1e-6);
        assert!(awake(w.travel, w.wake[0]));
        assert!(awake(0.5, f64::NAN));
        // the slack covers a coordinate of 3 m, the skin and a metre
        assert!(w.slack >= 2.0 * 4.0 * f64::EPSILON);
    }
}
