//! The first half of a step, over the threads' ranges of particles: the half kick with
//! last step's forces, the drift, the force sums zeroed for this step's evaluation, and
//! the neighbour list's displacement check, in two loops over a range at once
//! (vectorised; the arithmetic of [`crate::physics::integrate`]). It also finds the
//! drift's fastest particle, from which the sleeping pairs' travel grows
//! ([`crate::speed::sleeping_pairs`]).

use crate::particles::{Particles, WriteView};
use crate::physics::integrate::{kick_spins, Kick};
use crate::speed::isa::{widest, Isa};
use crate::speed::pool::{Pool, STAGE_FIRST};
use crate::speed::soa::{Vec3sMut, Vec3sRef};
use crate::stages::neighbor_list::NeighborList;

widest! {
    /// [`first_half_chunk`] on `isa`.
    fn first_half_widest(b: FirstHalf<'_>, dt: f64, lim2: f64) -> Moved = first_half_chunk
}

/// What a first half found: whether a particle moved more than the list allows, and the
/// largest |vx| + |vy| + |vz| of the drift (as the bits of a non-negative f64, or of a
/// NaN, which compare above every number: a bound on each particle's move, for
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

/// One chunk of particles for the first half (index 0 is the chunk's first particle):
/// what the kick works on, the positions, and the list's reference positions (none: no
/// check).
struct FirstHalf<'a> {
    kick: Kick<'a>,
    pos: Vec3sMut<'a>,
    ref_pos: Option<Vec3sRef<'a>>,
}

/// One chunk's first half: kick, drift, zeroing and list check, in two loops over the
/// particles (each array read and written once: as five loops, each re-read the arrays the
/// one before had written). Each particle gets `kick_one`'s operations in its order, so
/// the same bits.
#[inline(always)]
fn first_half_chunk(b: FirstHalf<'_>, dt: f64, lim2: f64) -> Moved {
    match b.ref_pos {
        Some(r) => first_half_loop::<true>(b.kick, b.pos, r, dt, lim2),
        None => first_half_loop::<false>(b.kick, b.pos, Vec3sRef::EMPTY, dt, lim2),
    }
}

/// [`first_half_chunk`]'s loop, with or without (`CHECK`) the list check against `r`.
#[inline(always)]
fn first_half_loop<const CHECK: bool>(
    k: Kick<'_>,
    pos: Vec3sMut<'_>,
    r: Vec3sRef<'_>,
    dt: f64,
    lim2: f64,
) -> Moved {
    let n = k.state.len();
    let h = 0.5 * dt;
    let Kick {
        state:
            WriteView {
                vel,
                mut omega,
                force,
                mut torque,
                spin,
            },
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

/// Kicks and drifts every particle, zeroes its force, torque and spin resistance for the
/// next evaluation, and returns whether one has moved further from its place at the
/// list's last build than the list allows (not checked when the list holds another
/// count of particles) and the drift's largest |vx| + |vy| + |vz| ([`Moved`]). Thread c
/// takes particles `bounds[c]..bounds[c + 1]` (one range: this thread); each particle
/// is computed alone, so the result does not depend on them.
pub(crate) fn run(
    p: &mut Particles,
    dt: f64,
    list: &NeighborList,
    pool: &Pool,
    bounds: &[usize],
) -> Moved {
    let (ref_pos, lim2) = (list.ref_pos(), list.move_limit2());
    let (pos, state, inv_mass, inv_inertia) = p.drift_views();
    let n = pos.len();
    let check = ref_pos.len() == n;
    // the range from particle `a` on: the same on one thread and on several
    let run = |a: usize, pos: Vec3sMut<'_>, state: WriteView<'_>| {
        let m = state.len();
        let b = FirstHalf {
            kick: Kick {
                state,
                inv_mass: &inv_mass[a..a + m],
                inv_inertia: &inv_inertia[a..a + m],
            },
            pos,
            ref_pos: check.then(|| ref_pos.view().range(a, m)),
        };
        first_half_widest(Isa::detected(), b, dt, lim2)
    };
    let count = bounds.len().max(2) - 1;
    if count == 1 || bounds[count] != n {
        return run(0, pos, state);
    }
    let mut pos = pos;
    let parts: Vec<_> = state
        .into_chunks(bounds)
        .into_iter()
        .zip(bounds.windows(2))
        .map(|(s, w)| (pos.take_front(w[1] - w[0]), s))
        .collect();
    pool.map(STAGE_FIRST, parts, &|c, (pos, state)| {
        run(bounds[c], pos, state)
    })
    .into_iter()
    .fold(Moved::default(), Moved::and)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::integrate::kick_one;
    use crate::speed::soa::Vec3s;
    use crate::testing::bits;

    #[test]
    fn first_half_is_kick_drift_and_check_bit_for_bit_at_every_width() {
        let crate::testing::Particles {
            x: x0,
            v: v0,
            w: w0,
            f: f0,
            t: t0,
            refs,
            spin: spin0,
            im,
            ii,
        } = crate::testing::particles(157, 2);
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
                        state: WriteView {
                            vel: v.view_mut(),
                            omega: w.view_mut(),
                            force: f.view_mut(),
                            torque: t.view_mut(),
                            spin: &mut spin,
                        },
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
}
