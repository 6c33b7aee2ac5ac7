//! Cross-axis motion: a trough driven along its axis (x) also moves, a little and a
//! little late, along its floor's normal (z) and across itself (y), as an exciter's
//! mount that is not perfectly stiff lets it. The cross motions are copies of the axial
//! motion's x component, scaled and delayed, so a measured axial motion (a tabulated
//! one) carries its own wave shape into them.

use super::WallMotion;
use crate::error::SimError;
use crate::Vec3;

/// An axial motion with delayed, scaled copies of its x component along z and y:
/// with a(t) the axial displacement,
/// `d(t) = a(t) + (0, lateral * a_x(t - delay), normal * a_x(t - delay))`,
/// and the velocity likewise from the axial velocity. A negative delay makes the copies
/// lead. Before the axial motion starts the copies rest where it rests, so they start
/// `delay` after it.
#[derive(Debug)]
pub struct CrossAxis {
    axial: Box<dyn WallMotion>,
    normal: f64,
    lateral: f64,
    delay: f64,
}

impl CrossAxis {
    /// `normal` and `lateral`: the fractions of the axial displacement along z and y;
    /// `delay` (s): how far the copies lag it.
    pub fn new(
        axial: Box<dyn WallMotion>,
        normal: f64,
        lateral: f64,
        delay: f64,
    ) -> Result<Self, SimError> {
        for (v, name) in [
            (normal, "normal_fraction"),
            (lateral, "lateral_fraction"),
            (delay, "delay"),
        ] {
            if !v.is_finite() {
                return Err(SimError::invalid(
                    format!("motion.cross_axis.{name}"),
                    format!("must be finite, got {v}"),
                ));
            }
        }
        Ok(CrossAxis {
            axial,
            normal,
            lateral,
            delay,
        })
    }

    fn across(&self, x: f64) -> Vec3 {
        Vec3::new(0.0, self.lateral * x, self.normal * x)
    }
}

impl WallMotion for CrossAxis {
    fn displacement(&self, t: f64) -> Vec3 {
        let late = self.axial.displacement(t - self.delay).x;
        self.axial.displacement(t) + self.across(late)
    }

    fn velocity(&self, t: f64) -> Vec3 {
        let late = self.axial.velocity(t - self.delay).x;
        self.axial.velocity(t) + self.across(late)
    }
}

#[cfg(test)]
mod tests {
    use super::super::{Harmonic, HarmonicTerm};
    use super::*;
    use std::f64::consts::PI;

    /// The lab drive from `start` (phase `phi`) along `axis`.
    fn sine(start: f64, axis: Vec3, phi: f64) -> Harmonic {
        Harmonic::new(
            start,
            vec![HarmonicTerm {
                axis,
                amplitude: 0.3e-3,
                frequency: 50.0,
                phase: phi,
            }],
        )
        .expect("valid")
    }

    #[test]
    fn a_sine_drive_becomes_three_sines_with_the_phase_lag() {
        // x = A sin(w tau + phi), y = l A sin(w tau + phi - psi), z = n A sin(...) with
        // psi = w delay, once tau > delay; each to 1e-12 (m, m/s: the values are 3e-4 m
        // and 0.09 m/s, so this is rounding)
        let (a, w, phi) = (0.3e-3, 2.0 * PI * 50.0, 0.4);
        let (n, l, psi) = (0.3, -0.1, 40f64.to_radians());
        let delay = psi / w;
        let m = CrossAxis::new(Box::new(sine(1.0, Vec3::x(), phi)), n, l, delay).expect("ok");
        for k in 0..500 {
            let tau = delay + 1e-5 + k as f64 * 1.37e-4;
            let (t, th, tl) = (1.0 + tau, w * tau + phi, w * tau + phi - psi);
            let d = m.displacement(t);
            let v = m.velocity(t);
            let expect_d = Vec3::new(a * th.sin(), l * a * tl.sin(), n * a * tl.sin());
            let expect_v = Vec3::new(a * w * th.cos(), l * a * w * tl.cos(), n * a * w * tl.cos());
            assert!(
                (d - expect_d).amax() < 1e-12,
                "{tau}: {d:?} vs {expect_d:?}"
            );
            assert!(
                (v - expect_v).amax() < 1e-12,
                "{tau}: {v:?} vs {expect_v:?}"
            );
        }
        // within the first `delay` of the drive the copies still rest where the drive
        // rested (at A sin(phi), at rest)
        let t = 1.0 + 0.5 * delay;
        assert!((m.displacement(t).z - n * a * phi.sin()).abs() < 1e-18);
        assert_eq!(m.velocity(t).z, 0.0);
    }

    #[test]
    fn only_the_axial_motion_s_x_is_copied() {
        // an axial motion along (1, 1, 0)/sqrt 2: its own y stays, the copies add to it
        let axis = Vec3::new(1.0, 1.0, 0.0);
        let axial = sine(0.0, axis, 0.0);
        let m = CrossAxis::new(Box::new(sine(0.0, axis, 0.0)), 0.5, 0.2, 1e-3).expect("ok");
        let t = 0.0123;
        let (own, late) = (axial.displacement(t), axial.displacement(t - 1e-3));
        let d = m.displacement(t);
        assert_eq!(d.x, own.x);
        assert!((d.y - (own.y + 0.2 * late.x)).abs() < 1e-18);
        assert!((d.z - 0.5 * late.x).abs() < 1e-18);
    }

    #[test]
    fn zero_fractions_leave_the_axial_motion_as_it_is() {
        let m = CrossAxis::new(Box::new(sine(0.0, Vec3::x(), 0.0)), 0.0, 0.0, 2e-3).expect("ok");
        let s = sine(0.0, Vec3::x(), 0.0);
        for t in [0.0, 0.0031, 0.017] {
            assert_eq!(m.displacement(t), s.displacement(t));
            assert_eq!(m.velocity(t), s.velocity(t));
        }
    }

    #[test]
    fn a_fraction_that_is_not_finite_is_refused_by_name() {
        let err = CrossAxis::new(Box::new(sine(0.0, Vec3::x(), 0.0)), f64::NAN, 0.0, 0.0)
            .expect_err("nan");
        assert!(err.to_string().contains("normal_fraction"), "{err}");
    }
}
