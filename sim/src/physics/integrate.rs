//! Velocity Verlet for translation and rotation, as arithmetic over slices of particles:
//! a half kick, a drift, the force evaluation, a second half kick. The spin resistance
//! (rolling friction) is applied in the kicks, after the other torques, and capped so
//! that it stops a spin without ever reversing it. `kick_one` is the definition of one
//! particle's kick; the loops here are held to it bit for bit. The stages
//! ([`crate::stages::first_half`], [`crate::stages::wall_contacts`]) run them over the
//! threads' ranges.

use crate::particles::WriteView;
use crate::speed::isa::widest;
use crate::speed::soa::Vec3sMut;
use crate::Vec3;

/// omega after a half kick of h with torque t and spin resistance m, for inverse inertia
/// inv_i: the definition [`kick_all`] is held to.
#[cfg(test)]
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

/// Half kick over h of one particle: v += F h/m, omega by torque and spin resistance; the
/// definition [`kick_all`] is held to.
#[cfg(test)]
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

/// Whether a particle's state is finite and not faster than sqrt(lim2).
#[inline(always)]
pub(crate) fn sane(x: Vec3, v: Vec3, w: Vec3, lim2: f64) -> bool {
    // NaN fails every comparison, so the speed test catches a NaN velocity; a NaN or
    // infinity anywhere in position or spin makes their sum non-finite.
    v.norm_squared() <= lim2 && (x.x + x.y + x.z + w.x + w.y + w.z).is_finite()
}

/// What a half kick works on, for a range of particles (index 0 is the range's first):
/// their written view and their inverse masses and inertias.
pub(crate) struct Kick<'a> {
    pub state: WriteView<'a>,
    pub inv_mass: &'a [f64],
    pub inv_inertia: &'a [f64],
}

/// A half kick of h of every particle of `k`: `kick_one` for each, as loops over all the
/// particles. The first two are branch-free and vectorise: v += F h/m and omega += T h/I.
/// The third caps the spin of the particles a resistance acts on as `kick_spin` does. Each
/// particle gets the same operations in the same order as from `kick_one`, so the same
/// bits. With `ZERO` each loop also zeroes the force, torque and resistance it has read,
/// for the next evaluation.
#[inline(always)]
pub(crate) fn kick_all<const ZERO: bool>(k: &mut Kick<'_>, h: f64) {
    let s = &mut k.state;
    let n = s.spin.len();
    kick3::<ZERO>(&mut s.vel, &mut s.force, &k.inv_mass[..n], h);
    kick_spins::<ZERO>(&mut s.omega, &mut s.torque, s.spin, &k.inv_inertia[..n], h);
}

/// The rotational part of a half kick of h for each of `ii.len()` particles:
/// omega += T h/I, then the spin capped by the resistance as `kick_spin` does (and with `ZERO` the
/// torque and resistance zeroed), in one loop that vectorises (the root and the division
/// taken for every lane, the result kept where a resistance acts).
#[inline(always)]
pub(crate) fn kick_spins<const ZERO: bool>(
    omega: &mut Vec3sMut<'_>,
    torque: &mut Vec3sMut<'_>,
    spin: &mut [f64],
    ii: &[f64],
    h: f64,
) {
    let n = ii.len();
    let (wx, wy, wz) = (&mut omega.x[..n], &mut omega.y[..n], &mut omega.z[..n]);
    let (tx, ty, tz) = (&mut torque.x[..n], &mut torque.y[..n], &mut torque.z[..n]);
    let spin = &mut spin[..n];
    for i in 0..n {
        let c = h * ii[i];
        let w = Vec3::new(wx[i] + tx[i] * c, wy[i] + ty[i] * c, wz[i] + tz[i] * c);
        let stop = spin[i] * c;
        if ZERO {
            (tx[i], ty[i], tz[i]) = (0.0, 0.0, 0.0);
            spin[i] = 0.0;
        }
        let w = if resists(stop) { cap_spin(w, stop) } else { w };
        (wx[i], wy[i], wz[i]) = (w.x, w.y, w.z);
    }
}

/// u += g (h inv) for each of `inv.len()` particles (and g zeroed with `ZERO`): the
/// translational or rotational part of `kick_one`.
#[inline(always)]
fn kick3<const ZERO: bool>(u: &mut Vec3sMut<'_>, g: &mut Vec3sMut<'_>, inv: &[f64], h: f64) {
    let n = inv.len();
    let (ux, uy, uz) = (&mut u.x[..n], &mut u.y[..n], &mut u.z[..n]);
    let (gx, gy, gz) = (&mut g.x[..n], &mut g.y[..n], &mut g.z[..n]);
    for i in 0..n {
        let a = h * inv[i];
        ux[i] += gx[i] * a;
        uy[i] += gy[i] * a;
        uz[i] += gz[i] * a;
        if ZERO {
            (gx[i], gy[i], gz[i]) = (0.0, 0.0, 0.0);
        }
    }
}

/// Whether a resistance acts, as `kick_spin` decides it: everything but `stop <= 0`
/// (a NaN included, which then spreads to the spin for the state check to catch).
#[inline(always)]
fn resists(stop: f64) -> bool {
    stop > 0.0 || stop.is_nan()
}

/// The spin cap of `kick_spin` for one particle with a resistance `stop` > 0. The loops
/// calling it are vectorised with it (the root and the division taken for every lane
/// and the result kept where a resistance acts): measured faster than a scalar loop that
/// takes them only for the particles in contact, since with rolling friction many are.
#[inline(always)]
fn cap_spin(w: Vec3, stop: f64) -> Vec3 {
    let s = w.norm();
    if s <= stop {
        Vec3::zeros()
    } else {
        w * (1.0 - stop / s)
    }
}

widest! {
    /// [`kick_all`] (forces kept) on `isa`.
    pub(crate) fn kick_all_on(k: &mut Kick<'_>, h: f64) -> () = kick_all::<false>
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::speed::isa::Isa;
    use crate::speed::soa::Vec3s;
    use crate::testing::bits;

    #[test]
    fn kick_all_is_kick_one_bit_for_bit_at_every_width() {
        let crate::testing::Particles {
            v: v0,
            w: w0,
            f,
            t,
            spin,
            im,
            ii,
            ..
        } = crate::testing::particles(203, 1);
        let h = 0.37;
        let (mut ve, mut we) = (Vec3s::new(), Vec3s::new());
        for i in 0..im.len() {
            let (mut v, mut w) = (v0.get(i), w0.get(i));
            kick_one(&mut v, &mut w, f.get(i), t.get(i), spin[i], h, im[i], ii[i]);
            ve.push(v);
            we.push(w);
        }
        for isa in Isa::available() {
            let (mut v, mut w) = (v0.clone(), w0.clone());
            let (mut f, mut t, mut spin) = (f.clone(), t.clone(), spin.clone());
            let mut k = Kick {
                state: WriteView {
                    vel: v.view_mut(),
                    omega: w.view_mut(),
                    force: f.view_mut(),
                    torque: t.view_mut(),
                    spin: &mut spin,
                },
                inv_mass: &im,
                inv_inertia: &ii,
            };
            kick_all_on(isa, &mut k, h);
            assert_eq!(bits(&v), bits(&ve), "{isa:?} velocity");
            assert_eq!(bits(&w), bits(&we), "{isa:?} spin");
        }
    }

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
