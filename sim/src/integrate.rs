//! Velocity Verlet for translation and rotation: a half kick, a drift, the force
//! evaluation, a second half kick. The spin resistance (rolling friction) is applied in
//! the kicks, after the other torques, and capped so that it stops a spin without ever
//! reversing it.

use crate::particles::Particles;
use crate::Vec3;

/// omega after a half kick of h with torque t and spin resistance m, for inverse inertia
/// inv_i.
#[inline]
fn kick_spin(omega: Vec3, torque: Vec3, resist: f64, h_inv_i: f64) -> Vec3 {
    let w = omega + torque * h_inv_i;
    let stop = resist * h_inv_i;
    if stop <= 0.0 {
        return w;
    }
    let s = w.norm();
    if s <= stop {
        Vec3::zeros()
    } else {
        w * (1.0 - stop / s)
    }
}

/// Half kick of particle i over h: v += F h/m, omega by torque and spin resistance.
#[inline(always)]
fn kick(p: &mut Particles, i: usize, h: f64) {
    p.vel[i] += p.force[i] * (h * p.inv_mass[i]);
    p.omega[i] = kick_spin(
        p.omega[i],
        p.torque[i],
        p.spin_resist[i],
        h * p.inv_inertia[i],
    );
}

/// First half: v += F dt/2m, omega likewise, x += v dt.
pub fn first_half(p: &mut Particles, dt: f64) {
    let h = 0.5 * dt;
    for i in 0..p.len() {
        kick(p, i, h);
        p.pos[i] += p.vel[i] * dt;
    }
}

/// Second half: v += F dt/2m with the new forces. Returns the first particle whose
/// state is not finite or faster than `max_speed`, for the state check to name.
pub fn second_half(p: &mut Particles, dt: f64, max_speed: f64) -> Option<usize> {
    let h = 0.5 * dt;
    let lim2 = max_speed * max_speed;
    let mut bad = None;
    for i in 0..p.len() {
        kick(p, i, h);
        // NaN fails every comparison, so the speed test catches a NaN velocity; a NaN or
        // infinity anywhere in position or spin makes their sum non-finite.
        let (x, w) = (p.pos[i], p.omega[i]);
        let ok = p.vel[i].norm_squared() <= lim2 && (x.x + x.y + x.z + w.x + w.y + w.z).is_finite();
        if !ok && bad.is_none() {
            bad = Some(i);
        }
    }
    bad
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resistance_stops_but_never_reverses() {
        let w = Vec3::new(0.0, 1.0, 0.0);
        // a resistance much larger than needed brings the spin exactly to rest
        assert_eq!(kick_spin(w, Vec3::zeros(), 100.0, 1.0), Vec3::zeros());
        // a smaller one slows it along its own direction
        let slowed = kick_spin(w, Vec3::zeros(), 0.25, 1.0);
        assert!((slowed - Vec3::new(0.0, 0.75, 0.0)).norm() < 1e-15);
        // a driving torque below the resistance leaves a resting particle at rest
        assert_eq!(
            kick_spin(Vec3::zeros(), Vec3::new(0.1, 0.0, 0.0), 0.2, 1.0),
            Vec3::zeros()
        );
    }
}
