//! The end of the wall contacts stage, once a range's forces are complete: gravity, the
//! sinks' test, the second half kick and the quick state check, as loops over the
//! range's particles that vectorise. In the same pass as the wall contacts (so each
//! particle's arrays are read once a step while in cache: docs/PERFORMANCE.md, "One
//! pass per particle").

use crate::particles::{ReadView, WriteView};
use crate::physics::integrate;
use crate::speed::isa::widest;
use crate::speed::soa::Vec3sMut;
use crate::world::Sink;
use crate::Vec3;

/// Adds gravity to the forces of particles of masses `mass`.
#[inline(always)]
fn add_gravity(g: Vec3, mass: &[f64], force: &mut Vec3sMut<'_>) {
    let n = mass.len();
    let (fx, fy, fz) = (&mut force.x[..n], &mut force.y[..n], &mut force.z[..n]);
    for i in 0..n {
        fx[i] += g.x * mass[i];
        fy[i] += g.y * mass[i];
        fz[i] += g.z * mass[i];
    }
}

/// What gravity and the kick read besides the particles.
#[derive(Clone, Copy)]
pub(crate) struct KickInputs<'a> {
    pub gravity: Vec3,
    pub sinks: &'a [Sink],
    pub bodies: &'a [(Vec3, Vec3)],
    pub kick: Option<(f64, f64)>,
}

widest! {
    /// [`gravity_and_kick`] on `isa`.
    pub(crate) fn gravity_and_kick_widest(
        inp: KickInputs<'_>,
        b: &ReadView<'_>,
        first: usize,
        m: &mut WriteView<'_>,
    ) -> (bool, bool) = gravity_and_kick
}

/// Ends the step for particles `first..first + m.spin.len()`, whose forces are complete:
/// adds gravity, notes particles past a sink, gives the second half kick and the state
/// check ([`integrate::kick_all`]). Loops over all the chunk's particles at once, so that
/// they vectorise; each particle gets the same operations as one at a time. Returns
/// whether a particle is past a sink and whether one failed the check.
#[inline(always)]
fn gravity_and_kick(
    inp: KickInputs<'_>,
    b: &ReadView<'_>,
    first: usize,
    m: &mut WriteView<'_>,
) -> (bool, bool) {
    let mut found = (false, false);
    let n = m.spin.len();
    let (mass, radius) = (&b.mass[first..first + n], &b.radius[first..first + n]);
    let (px, py, pz) = (
        &b.pos.x[first..first + n],
        &b.pos.y[first..first + n],
        &b.pos.z[first..first + n],
    );
    for sink in inp.sinks {
        let (d, a) = (inp.bodies[sink.body].0, sink.axis);
        let mut past = false;
        for i in 0..n {
            // Vec3::dot's sum, in its order
            let along = ((px[i] - d.x) * a.x + (py[i] - d.y) * a.y) + (pz[i] - d.z) * a.z;
            past |= along > sink.beyond + radius[i];
        }
        found.0 |= past;
    }
    let Some((h, lim2)) = inp.kick else {
        add_gravity(inp.gravity, &mass[..n], &mut m.force);
        return found;
    };
    // the spin's loop, then one for gravity, the kick and the check: each array read
    // once (as five loops, each re-read what the one before had written)
    integrate::kick_spins::<false>(
        &mut m.omega,
        &mut m.torque,
        m.spin,
        &b.inv_inertia[first..first + n],
        h,
    );
    let g = inp.gravity;
    let im = &b.inv_mass[first..first + n];
    let (fx, fy, fz) = (
        &mut m.force.x[..n],
        &mut m.force.y[..n],
        &mut m.force.z[..n],
    );
    let (vx, vy, vz) = (&mut m.vel.x[..n], &mut m.vel.y[..n], &mut m.vel.z[..n]);
    let (wx, wy, wz) = (&m.omega.x[..n], &m.omega.y[..n], &m.omega.z[..n]);
    let mut bad = false;
    for i in 0..n {
        let f = (
            fx[i] + g.x * mass[i],
            fy[i] + g.y * mass[i],
            fz[i] + g.z * mass[i],
        );
        (fx[i], fy[i], fz[i]) = f;
        let a = h * im[i];
        let v = (vx[i] + f.0 * a, vy[i] + f.1 * a, vz[i] + f.2 * a);
        (vx[i], vy[i], vz[i]) = v;
        // integrate::sane, term by term
        let v2 = (v.0 * v.0 + v.1 * v.1) + v.2 * v.2;
        let sum = px[i] + py[i] + pz[i] + wx[i] + wy[i] + wz[i];
        bad |= !(v2 <= lim2 && sum.is_finite());
    }
    found.1 |= bad;
    found
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::speed::isa::Isa;
    use crate::speed::soa::Vec3s;

    /// Vectors `from..` of `a`.
    fn tail(a: &mut Vec3s, from: usize) -> Vec3sMut<'_> {
        let mut m = a.view_mut();
        let _ = m.take_front(from);
        m
    }

    /// Each particle alone, as the definitions say: gravity added to the force, the
    /// sink's test, `kick_one`, then `sane`.
    #[test]
    fn gravity_and_kick_is_gravity_kick_one_and_sane_bit_for_bit_at_every_width() {
        let n = 203;
        let mut u = crate::testing::uniform(11);
        let mut s = move || 2.0 * u() - 1.0;
        let mut vec3s =
            |k: f64| -> Vec3s { (0..n).map(|_| Vec3::new(s(), s(), s()) * k).collect() };
        let (pos, vel, omega, force, torque) =
            (vec3s(1.0), vec3s(1.0), vec3s(1.0), vec3s(1.0), vec3s(1.0));
        let mut u = crate::testing::uniform(12);
        let radius: Vec<f64> = (0..n).map(|_| 0.1 + 0.1 * u()).collect();
        let mass: Vec<f64> = (0..n).map(|_| 0.5 + u()).collect();
        let inv_mass: Vec<f64> = mass.iter().map(|m| 1.0 / m).collect();
        let inv_inertia: Vec<f64> = (0..n).map(|_| 1.0 + u()).collect();
        // no resistance, some, enough to stop the spin, a NaN, a negative zero
        let spin: Vec<f64> = (0..n)
            .map(|k| match k % 5 {
                0 => 0.0,
                1 => 1e3,
                2 => 0.1 * u(),
                3 => f64::NAN,
                _ => -0.0,
            })
            .collect();
        let id: Vec<u64> = (0..n as u64).collect();
        let material = vec![0; n];
        let (g, h, lim2) = (Vec3::new(0.3, -0.2, -9.81), 0.37, 2.5);
        let bodies = [(Vec3::new(0.01, 0.0, 0.0), Vec3::zeros())];
        let sink = Sink {
            name: "end".into(),
            body: 0,
            axis: Vec3::x(),
            beyond: 0.8,
        };
        let first = 5;
        // per particle, as the definitions say
        let (mut past, mut bad) = (false, false);
        let (mut ve, mut we, mut fe) = (Vec3s::new(), Vec3s::new(), Vec3s::new());
        for i in first..n {
            let f = force.get(i) + g * mass[i];
            let (mut v, mut w) = (vel.get(i), omega.get(i));
            integrate::kick_one(
                &mut v,
                &mut w,
                f,
                torque.get(i),
                spin[i],
                h,
                inv_mass[i],
                inv_inertia[i],
            );
            past |= (pos.get(i) - bodies[0].0).dot(&sink.axis) > sink.beyond + radius[i];
            bad |= !integrate::sane(pos.get(i), v, w, lim2);
            ve.push(v);
            we.push(w);
            fe.push(f);
        }
        assert!(past && bad, "the case must exercise both flags");
        let sinks = [sink];
        for isa in Isa::available() {
            let fixed = ReadView {
                id: &id,
                pos: pos.view(),
                radius: &radius,
                mass: &mass,
                inv_mass: &inv_mass,
                inv_inertia: &inv_inertia,
                material: &material,
            };
            let (mut v, mut w, mut f, mut t) =
                (vel.clone(), omega.clone(), force.clone(), torque.clone());
            let mut sp = spin.clone();
            let mut mv = WriteView {
                vel: tail(&mut v, first),
                omega: tail(&mut w, first),
                force: tail(&mut f, first),
                torque: tail(&mut t, first),
                spin: &mut sp[first..],
            };
            let inp = KickInputs {
                gravity: g,
                sinks: &sinks,
                bodies: &bodies,
                kick: Some((h, lim2)),
            };
            let got = gravity_and_kick_widest(isa, inp, &fixed, first, &mut mv);
            assert_eq!(got, (past, bad), "{isa:?} flags");
            let bits = |a: &Vec3s| {
                a.iter()
                    .skip(first)
                    .map(|v| v.map(f64::to_bits))
                    .collect::<Vec<_>>()
            };
            assert_eq!(
                bits(&v),
                ve.iter().map(|v| v.map(f64::to_bits)).collect::<Vec<_>>(),
                "{isa:?} velocity"
            );
            assert_eq!(
                bits(&w),
                we.iter().map(|v| v.map(f64::to_bits)).collect::<Vec<_>>(),
                "{isa:?} spin"
            );
            assert_eq!(
                bits(&f),
                fe.iter().map(|v| v.map(f64::to_bits)).collect::<Vec<_>>(),
                "{isa:?} force"
            );
        }
    }
}
