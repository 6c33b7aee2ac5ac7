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

/// Half kick over h of one particle: v += F h/m, omega by torque and spin resistance.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn kick_one(
    v: &mut Vec3,
    w: &mut Vec3,
    force: Vec3,
    torque: Vec3,
    resist: f64,
    h: f64,
    inv_mass: f64,
    inv_inertia: f64,
) {
    *v += force * (h * inv_mass);
    *w = kick_spin(*w, torque, resist, h * inv_inertia);
}

/// Half kick of particle i over h.
#[inline(always)]
fn kick(p: &mut Particles, i: usize, h: f64) {
    let (mut v, mut w) = (p.vel[i], p.omega[i]);
    kick_one(
        &mut v,
        &mut w,
        p.force[i],
        p.torque[i],
        p.spin_resist[i],
        h,
        p.inv_mass[i],
        p.inv_inertia[i],
    );
    p.vel[i] = v;
    p.omega[i] = w;
}

/// Whether a particle's state is finite and not faster than sqrt(lim2).
#[inline(always)]
pub(crate) fn sane(x: Vec3, v: Vec3, w: Vec3, lim2: f64) -> bool {
    // NaN fails every comparison, so the speed test catches a NaN velocity; a NaN or
    // infinity anywhere in position or spin makes their sum non-finite.
    v.norm_squared() <= lim2 && (x.x + x.y + x.z + w.x + w.y + w.z).is_finite()
}

/// First half with the neighbour-list check fused in: kicks and drifts every particle,
/// zeroes its force, torque and spin resistance for the next evaluation, and returns
/// whether one has moved more than sqrt(lim2) from `ref_pos` (not checked when `ref_pos`
/// is not one per particle). Threads take `chunks` contiguous chunks;
/// each particle is computed alone, so the result does not depend on them.
pub fn first_half_moved(
    p: &mut Particles,
    dt: f64,
    ref_pos: &[Vec3],
    lim2: f64,
    chunks: usize,
) -> bool {
    let Particles {
        pos,
        vel,
        omega,
        force,
        torque,
        spin_resist,
        inv_mass,
        inv_inertia,
        ..
    } = p;
    let n = pos.len();
    let check = ref_pos.len() == n;
    let h = 0.5 * dt;
    let run = |first: usize,
               pos: &mut [Vec3],
               vel: &mut [Vec3],
               omega: &mut [Vec3],
               force: &mut [Vec3],
               torque: &mut [Vec3],
               spin: &mut [f64]| {
        let mut moved = false;
        for li in 0..pos.len() {
            let i = first + li;
            let (mut v, mut w) = (vel[li], omega[li]);
            kick_one(
                &mut v,
                &mut w,
                force[li],
                torque[li],
                spin[li],
                h,
                inv_mass[i],
                inv_inertia[i],
            );
            force[li] = Vec3::zeros();
            torque[li] = Vec3::zeros();
            spin[li] = 0.0;
            vel[li] = v;
            omega[li] = w;
            pos[li] += v * dt;
            if check && (pos[li] - ref_pos[i]).norm_squared() > lim2 {
                moved = true;
            }
        }
        moved
    };
    let chunks = chunks.clamp(1, n.max(1));
    if chunks == 1 {
        return run(0, pos, vel, omega, force, torque, spin_resist);
    }
    use rayon::prelude::*;
    let len = n.div_ceil(chunks).max(1);
    pos.par_chunks_mut(len)
        .zip(vel.par_chunks_mut(len))
        .zip(omega.par_chunks_mut(len))
        .zip(force.par_chunks_mut(len))
        .zip(torque.par_chunks_mut(len))
        .zip(spin_resist.par_chunks_mut(len))
        .enumerate()
        .map(|(c, (((((pos, vel), omega), force), torque), spin))| {
            run(c * len, pos, vel, omega, force, torque, spin)
        })
        .reduce(|| false, |a, b| a || b)
}

/// Second half: v += F dt/2m with the new forces. Returns the first particle whose
/// state is not finite or faster than `max_speed`, for the state check to name.
pub fn second_half(p: &mut Particles, dt: f64, max_speed: f64) -> Option<usize> {
    let h = 0.5 * dt;
    let lim2 = max_speed * max_speed;
    let mut bad = None;
    for i in 0..p.len() {
        kick(p, i, h);
        if !sane(p.pos[i], p.vel[i], p.omega[i], lim2) && bad.is_none() {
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
