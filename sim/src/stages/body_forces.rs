//! The body-forces stage: every [`BodyForce`] acts on the particles, then the second
//! half kick, which the wall contacts stage leaves to this one whenever there are body
//! forces (otherwise it gives the kick itself, in the same pass as gravity).

use crate::hooks::BodyForce;
use crate::particles::Particles;
use crate::physics::integrate::{kick_all_on, sane, Kick};
use crate::speed::isa::Isa;

/// Applies `forces` at time `time`, then the second half kick of a step of `dt`. Returns
/// whether some particle's state is not finite or faster than `max_speed` after it.
pub(crate) fn run(
    forces: &[Box<dyn BodyForce>],
    time: f64,
    p: &mut Particles,
    dt: f64,
    max_speed: f64,
) -> bool {
    for f in forces {
        f.apply(time, p);
    }
    let lim2 = max_speed * max_speed;
    let (_, state, inv_mass, inv_inertia) = p.drift_views();
    let mut k = Kick {
        state,
        inv_mass,
        inv_inertia,
    };
    kick_all_on(Isa::detected(), &mut k, 0.5 * dt);
    (0..p.len()).any(|i| !sane(p.pos.get(i), p.vel.get(i), p.omega.get(i), lim2))
}
