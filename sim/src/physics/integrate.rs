//! Velocity Verlet for translation and rotation: a half kick, a drift, the force
//! evaluation, a second half kick. The spin resistance (rolling friction) is applied in
//! the kicks, after the other torques, and capped so that it stops a spin without ever
//! reversing it.

use crate::particles::Particles;
use crate::speed::isa::Isa;
use crate::speed::pool::Team;
use crate::speed::soa::{Vec3s, Vec3sMut, Vec3sRef};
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

/// The beads' fields a half kick works on, for one chunk (index 0 is the chunk's first
/// bead).
pub(crate) struct Kick<'a> {
    pub vel: Vec3sMut<'a>,
    pub omega: Vec3sMut<'a>,
    pub force: Vec3sMut<'a>,
    pub torque: Vec3sMut<'a>,
    pub spin: &'a mut [f64],
    pub inv_mass: &'a [f64],
    pub inv_inertia: &'a [f64],
}

/// A half kick of h of every bead of `k`: `kick_one` for each, as loops over all the
/// beads. The first two are branch-free and vectorise: v += F h/m and omega += T h/I.
/// The third caps the spin of the beads a resistance acts on as `kick_spin` does. Each
/// bead gets the same operations in the same order as from `kick_one`, so the same
/// bits. With `ZERO` each loop also zeroes the force, torque and resistance it has read,
/// for the next evaluation.
#[inline(always)]
pub(crate) fn kick_all<const ZERO: bool>(k: &mut Kick<'_>, h: f64) {
    let n = k.spin.len();
    kick3::<ZERO>(&mut k.vel, &mut k.force, &k.inv_mass[..n], h);
    kick_spins::<ZERO>(&mut k.omega, &mut k.torque, k.spin, &k.inv_inertia[..n], h);
}

/// The rotational part of a half kick of h for each of `ii.len()` beads: omega += T h/I,
/// then the spin capped by the resistance as `kick_spin` does (and with `ZERO` the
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

/// u += g (h inv) for each of `inv.len()` beads (and g zeroed with `ZERO`): the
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

/// The spin cap of `kick_spin` for one bead with a resistance `stop` > 0. The loops
/// calling it are vectorised with it (the root and the division taken for every lane
/// and the result kept where a resistance acts): measured faster than a scalar loop that
/// takes them only for the beads in contact, since with rolling friction many are.
#[inline(always)]
fn cap_spin(w: Vec3, stop: f64) -> Vec3 {
    let s = w.norm();
    if s <= stop {
        Vec3::zeros()
    } else {
        w * (1.0 - stop / s)
    }
}

/// Defines `$name(isa, ...)`, which runs the `#[inline(always)]` function `$body`
/// compiled for instruction set `isa` (callers pass [`Isa::detected`]; a level the CPU
/// lacks runs the baseline), so that the loops it inlines are vectorised at that width;
/// the same bits at every width (see [`Isa`]).
///
/// [`Isa`]: crate::speed::isa::Isa
/// [`Isa::detected`]: crate::speed::isa::Isa::detected
macro_rules! widest {
    ($(#[$doc:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) -> $ret:ty = $body:path) => {
        $(#[$doc])*
        #[allow(clippy::too_many_arguments)]
        $vis fn $name(isa: $crate::speed::isa::Isa, $($arg: $ty),*) -> $ret {
            /// The body compiled for AVX-512F; unsafe only because it must not run on
            /// a CPU without it.
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx512f")]
            #[allow(unsafe_code, clippy::too_many_arguments)]
            unsafe fn avx512($($arg: $ty),*) -> $ret {
                $body($($arg),*)
            }
            /// The body compiled for AVX2; unsafe only because it must not run on a
            /// CPU without it.
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2")]
            #[allow(unsafe_code, clippy::too_many_arguments)]
            unsafe fn avx2($($arg: $ty),*) -> $ret {
                $body($($arg),*)
            }
            #[cfg(target_arch = "x86_64")]
            match isa {
                $crate::speed::isa::Isa::Avx512 if isa.supported() => {
                    // SAFETY: the CPU has AVX-512F, checked by `supported` just above.
                    #[allow(unsafe_code)]
                    return unsafe { avx512($($arg),*) };
                }
                $crate::speed::isa::Isa::Avx2 if isa.supported() => {
                    // SAFETY: the CPU has AVX2, checked by `supported` just above.
                    #[allow(unsafe_code)]
                    return unsafe { avx2($($arg),*) };
                }
                _ => {}
            }
            let _ = isa;
            $body($($arg),*)
        }
    };
}
pub(crate) use widest;

widest! {
    /// [`kick_all`] (forces kept) on `isa`.
    pub(crate) fn kick_all_on(k: &mut Kick<'_>, h: f64) -> () = kick_all::<false>
}

widest! {
    /// [`first_half_chunk`] on `isa`.
    fn first_half_widest(b: FirstHalf<'_>, dt: f64, lim2: f64) -> Moved = first_half_chunk
}

/// What a first half found: whether a bead moved more than the list allows, and the
/// largest |vx| + |vy| + |vz| of the drift (as the bits of a non-negative f64, or of a
/// NaN, which compare above every number: a bound on each bead's move, for
/// [`crate::speed::sleeping_pairs`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Moved {
    pub past_limit: bool,
    pub fastest_bits: u64,
}

impl Moved {
    /// The largest |vx| + |vy| + |vz| of the drift (m/s; NaN if a velocity was NaN).
    pub fn fastest(self) -> f64 {
        f64::from_bits(self.fastest_bits)
    }

    /// Combines two chunks' (in any order: the same result).
    pub fn and(self, o: Moved) -> Moved {
        Moved {
            past_limit: self.past_limit | o.past_limit,
            fastest_bits: self.fastest_bits.max(o.fastest_bits),
        }
    }
}

/// One chunk of beads for the first half (index 0 is the chunk's first bead): what the
/// kick works on, the positions, and the list's reference positions (none: no check).
struct FirstHalf<'a> {
    kick: Kick<'a>,
    pos: Vec3sMut<'a>,
    ref_pos: Option<Vec3sRef<'a>>,
}

/// One chunk's first half: kick, drift, zeroing and list check, in two loops over the
/// beads (each array read and written once: as five loops, each re-read the arrays the
/// one before had written). Each bead gets `kick_one`'s operations in its order, so
/// the same bits.
#[inline(always)]
fn first_half_chunk(b: FirstHalf<'_>, dt: f64, lim2: f64) -> Moved {
    match b.ref_pos {
        Some(r) => first_half_loop::<true>(b.kick, b.pos, r, dt, lim2),
        None => first_half_loop::<false>(b.kick, b.pos, NO_REFS, dt, lim2),
    }
}

/// No reference positions: the list is not checked.
const NO_REFS: Vec3sRef<'static> = Vec3sRef {
    x: &[],
    y: &[],
    z: &[],
};

/// [`first_half_chunk`]'s loop, with or without (`CHECK`) the list check against `r`.
#[inline(always)]
fn first_half_loop<const CHECK: bool>(
    k: Kick<'_>,
    pos: Vec3sMut<'_>,
    r: Vec3sRef<'_>,
    dt: f64,
    lim2: f64,
) -> Moved {
    let n = k.spin.len();
    let h = 0.5 * dt;
    let Kick {
        vel,
        mut omega,
        force,
        mut torque,
        spin,
        inv_mass,
        inv_inertia,
    } = k;
    let (vx, vy, vz) = (&mut vel.x[..n], &mut vel.y[..n], &mut vel.z[..n]);
    let (fx, fy, fz) = (&mut force.x[..n], &mut force.y[..n], &mut force.z[..n]);
    let (xx, xy, xz) = (&mut pos.x[..n], &mut pos.y[..n], &mut pos.z[..n]);
    let (im, ii) = (&inv_mass[..n], &inv_inertia[..n]);
    let m = if CHECK { n } else { 0 };
    let (rx, ry, rz) = (&r.x[..m], &r.y[..m], &r.z[..m]);
    // two loops, the spin's and the rest: one loop over all the arrays has more
    // pointers than there are registers and was not vectorised
    kick_spins::<true>(&mut omega, &mut torque, spin, ii, h);
    let mut moved = false;
    // the largest speed bound as bits: for non-negative floats (and NaN, above them) the
    // integers' order is the numbers', and an integer maximum vectorises where a float
    // one (NaN rules) does not
    let mut fastest = 0u64;
    for i in 0..n {
        let a = h * im[i];
        let v = (vx[i] + fx[i] * a, vy[i] + fy[i] * a, vz[i] + fz[i] * a);
        (vx[i], vy[i], vz[i]) = v;
        (fx[i], fy[i], fz[i]) = (0.0, 0.0, 0.0);
        fastest = fastest.max((v.0.abs() + v.1.abs() + v.2.abs()).to_bits());
        let x = (xx[i] + v.0 * dt, xy[i] + v.1 * dt, xz[i] + v.2 * dt);
        (xx[i], xy[i], xz[i]) = x;
        if CHECK {
            let (dx, dy, dz) = (x.0 - rx[i], x.1 - ry[i], x.2 - rz[i]);
            moved |= (dx * dx + dy * dy) + dz * dz > lim2;
        }
    }
    Moved {
        past_limit: moved,
        fastest_bits: fastest,
    }
}

/// First half with the neighbour-list check fused in: kicks and drifts every particle,
/// zeroes its force, torque and spin resistance for the next evaluation, and returns
/// whether one has moved more than sqrt(lim2) from `ref_pos` (not checked when `ref_pos`
/// is not one per particle) and the drift's largest |vx| + |vy| + |vz| ([`Moved`]).
/// Thread c takes beads `bounds[c]..bounds[c + 1]` (one chunk: this thread); each
/// particle is computed alone, so the result does not depend on them.
pub fn first_half_moved(
    p: &mut Particles,
    dt: f64,
    ref_pos: &Vec3s,
    lim2: f64,
    team: &Team,
    bounds: &[usize],
) -> Moved {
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
    let count = bounds.len().max(2) - 1;
    // the chunk from bead `a` on: the same on one thread and on several
    let run = |a: usize,
               pos: Vec3sMut<'_>,
               vel: Vec3sMut<'_>,
               omega: Vec3sMut<'_>,
               force: Vec3sMut<'_>,
               torque: Vec3sMut<'_>,
               spin: &mut [f64]| {
        let m = spin.len();
        let b = FirstHalf {
            kick: Kick {
                vel,
                omega,
                force,
                torque,
                spin,
                inv_mass: &inv_mass[a..a + m],
                inv_inertia: &inv_inertia[a..a + m],
            },
            pos,
            ref_pos: check.then(|| ref_pos.view().range(a, m)),
        };
        first_half_widest(Isa::detected(), b, dt, lim2)
    };
    if count == 1 || bounds[count] != n {
        return run(
            0,
            pos.view_mut(),
            vel.view_mut(),
            omega.view_mut(),
            force.view_mut(),
            torque.view_mut(),
            spin_resist,
        );
    }
    let mut parts = Vec::with_capacity(count);
    let (mut pos, mut vel, mut omega, mut force, mut torque) = (
        pos.view_mut(),
        vel.view_mut(),
        omega.view_mut(),
        force.view_mut(),
        torque.view_mut(),
    );
    let mut spin = &mut spin_resist[..];
    for w in bounds.windows(2) {
        let len = w[1] - w[0];
        parts.push((
            (
                pos.take_front(len),
                vel.take_front(len),
                omega.take_front(len),
            ),
            (force.take_front(len), torque.take_front(len)),
            crate::speed::soa::take_front(&mut spin, len),
        ));
    }
    team.map(crate::speed::pool::STAGE_FIRST, parts, &|c,
                                                       (
        (pos, vel, omega),
        (force, torque),
        spin,
    )| {
        run(bounds[c], pos, vel, omega, force, torque, spin)
    })
    .into_iter()
    .fold(Moved::default(), Moved::and)
}

/// Second half: v += F dt/2m with the new forces. Returns the first particle whose
/// state is not finite or faster than `max_speed`, for the state check to name.
pub fn second_half(p: &mut Particles, dt: f64, max_speed: f64) -> Option<usize> {
    let h = 0.5 * dt;
    let lim2 = max_speed * max_speed;
    let mut k = Kick {
        vel: p.vel.view_mut(),
        omega: p.omega.view_mut(),
        force: p.force.view_mut(),
        torque: p.torque.view_mut(),
        spin: &mut p.spin_resist,
        inv_mass: &p.inv_mass,
        inv_inertia: &p.inv_inertia,
    };
    kick_all_on(Isa::detected(), &mut k, h);
    (0..p.len()).find(|&i| !sane(p.pos.get(i), p.vel.get(i), p.omega.get(i), lim2))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Random beads whose spins cover every way of the cap: no resistance, one that stops
    /// the spin, one that slows it, a NaN one and a negative zero; reference positions
    /// a little off the positions.
    struct Case {
        x: Vec3s,
        v: Vec3s,
        w: Vec3s,
        f: Vec3s,
        t: Vec3s,
        refs: Vec3s,
        spin: Vec<f64>,
        im: Vec<f64>,
        ii: Vec<f64>,
    }

    fn case(n: usize, seed: u64) -> Case {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let vec3 = |rng: &mut rand_pcg::Pcg64| -> Vec3s {
            (0..n)
                .map(|_| {
                    Vec3::new(
                        rng.gen_range(-1.0..1.0),
                        rng.gen_range(-1.0..1.0),
                        rng.gen_range(-1.0..1.0),
                    )
                })
                .collect()
        };
        let (x, v, w, f, t) = (
            vec3(&mut rng),
            vec3(&mut rng),
            vec3(&mut rng),
            vec3(&mut rng),
            vec3(&mut rng),
        );
        let refs = x.iter().zip(f.iter()).map(|(x, f)| x + f * 1e-3).collect();
        let spin = (0..n)
            .map(|k| match k % 5 {
                0 => 0.0,
                1 => 1e3,
                2 => rng.gen_range(0.0..0.1),
                3 => f64::NAN,
                _ => -0.0,
            })
            .collect();
        let im = (0..n).map(|_| rng.gen_range(0.5..2.0)).collect();
        let ii = (0..n).map(|_| rng.gen_range(0.5..2.0)).collect();
        Case {
            x,
            v,
            w,
            f,
            t,
            refs,
            spin,
            im,
            ii,
        }
    }

    fn bits(v: &Vec3s) -> Vec<u64> {
        v.iter()
            .flat_map(|x| [x.x.to_bits(), x.y.to_bits(), x.z.to_bits()])
            .collect()
    }

    #[test]
    fn kick_all_is_kick_one_bit_for_bit_at_every_width() {
        let Case {
            v: v0,
            w: w0,
            f,
            t,
            spin,
            im,
            ii,
            ..
        } = case(203, 1);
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
                vel: v.view_mut(),
                omega: w.view_mut(),
                force: f.view_mut(),
                torque: t.view_mut(),
                spin: &mut spin,
                inv_mass: &im,
                inv_inertia: &ii,
            };
            kick_all_on(isa, &mut k, h);
            assert_eq!(bits(&v), bits(&ve), "{isa:?} velocity");
            assert_eq!(bits(&w), bits(&we), "{isa:?} spin");
        }
    }

    #[test]
    fn first_half_is_kick_drift_and_check_bit_for_bit_at_every_width() {
        let Case {
            x: x0,
            v: v0,
            w: w0,
            f: f0,
            t: t0,
            refs,
            spin: spin0,
            im,
            ii,
        } = case(157, 2);
        let dt = 0.01;
        let (mut xe, mut ve, mut we) = (Vec3s::new(), Vec3s::new(), Vec3s::new());
        let mut worst: f64 = 0.0;
        let mut fastest: f64 = 0.0;
        for i in 0..im.len() {
            let (mut v, mut w) = (v0.get(i), w0.get(i));
            kick_one(
                &mut v,
                &mut w,
                f0.get(i),
                t0.get(i),
                spin0[i],
                0.5 * dt,
                im[i],
                ii[i],
            );
            fastest = fastest.max(v.x.abs() + v.y.abs() + v.z.abs());
            let mut x = x0.get(i);
            x += v * dt;
            worst = worst.max((x - refs.get(i)).norm_squared());
            xe.push(x);
            ve.push(v);
            we.push(w);
        }
        // one limit just below the largest move, one just above
        for (lim2, moved) in [(worst * 0.999, true), (worst * 1.001, false)] {
            for isa in Isa::available() {
                let (mut x, mut v, mut w) = (x0.clone(), v0.clone(), w0.clone());
                let (mut f, mut t, mut spin) = (f0.clone(), t0.clone(), spin0.clone());
                let b = FirstHalf {
                    kick: Kick {
                        vel: v.view_mut(),
                        omega: w.view_mut(),
                        force: f.view_mut(),
                        torque: t.view_mut(),
                        spin: &mut spin,
                        inv_mass: &im,
                        inv_inertia: &ii,
                    },
                    pos: x.view_mut(),
                    ref_pos: Some(refs.view()),
                };
                let m = first_half_widest(isa, b, dt, lim2);
                assert_eq!(m.past_limit, moved, "{isa:?} list check");
                assert_eq!(m.fastest(), fastest, "{isa:?} fastest");
                assert_eq!(bits(&x), bits(&xe), "{isa:?} position");
                assert_eq!(bits(&v), bits(&ve), "{isa:?} velocity");
                assert_eq!(bits(&w), bits(&we), "{isa:?} spin");
                assert_eq!(f, Vec3s::zeros(im.len()), "{isa:?} force zeroed");
                assert_eq!(t, Vec3s::zeros(im.len()));
                assert!(spin.iter().all(|&s| s == 0.0));
            }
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
