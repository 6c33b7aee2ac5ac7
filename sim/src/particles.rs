//! Particle storage: spheres in struct-of-arrays form, so that each stage streams only the
//! fields it needs, and the two views the stages take of them: what a stage only reads
//! ([`ReadView`]) and what it writes ([`WriteView`]), cut into the threads' ranges.

use crate::physics::material::MaterialId;
use crate::speed::soa::{take_front, Vec3s, Vec3sMut, Vec3sRef};
use crate::Vec3;

/// All particles of a simulation. Index `i` addresses the same particle in every array;
/// `id` is the stable identity that survives removal and reordering.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct Particles {
    pub id: Vec<u64>,
    pub pos: Vec3s,
    pub vel: Vec3s,
    pub omega: Vec3s,
    /// Total force of the last evaluation (contacts plus body forces).
    pub force: Vec3s,
    /// Total torque of the last evaluation, without the rolling resistance.
    pub torque: Vec3s,
    /// Magnitude of the torque resisting the particle's own spin (N m); applied by the
    /// integrator so that it can stop a spin but never reverse it.
    pub spin_resist: Vec<f64>,
    pub radius: Vec<f64>,
    pub mass: Vec<f64>,
    pub inv_mass: Vec<f64>,
    pub inv_inertia: Vec<f64>,
    pub material: Vec<MaterialId>,
}

/// A particle to add.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewParticle {
    pub pos: Vec3,
    pub vel: Vec3,
    pub omega: Vec3,
    pub radius: f64,
    pub material: MaterialId,
}

impl Particles {
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Appends a solid sphere of the given density.
    pub fn push(&mut self, id: u64, p: &NewParticle, density: f64) {
        let r = p.radius;
        let mass = density * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        let inertia = 0.4 * mass * r * r;
        self.id.push(id);
        self.pos.push(p.pos);
        self.vel.push(p.vel);
        self.omega.push(p.omega);
        self.force.push(Vec3::zeros());
        self.torque.push(Vec3::zeros());
        self.spin_resist.push(0.0);
        self.radius.push(r);
        self.mass.push(mass);
        self.inv_mass.push(1.0 / mass);
        self.inv_inertia.push(1.0 / inertia);
        self.material.push(p.material);
    }

    /// Removes the particles for which `remove[i]` is true, keeping the order of the rest.
    /// Returns the map from old to new index (`u32::MAX` for removed ones).
    pub fn retain_mask(&mut self, remove: &[bool]) -> Vec<u32> {
        let n = self.len();
        let mut map = vec![u32::MAX; n];
        let mut k = 0usize;
        for i in 0..n {
            if !remove[i] {
                map[i] = k as u32;
                if k != i {
                    self.id[k] = self.id[i];
                    self.pos.copy_within(i, k);
                    self.vel.copy_within(i, k);
                    self.omega.copy_within(i, k);
                    self.force.copy_within(i, k);
                    self.torque.copy_within(i, k);
                    self.spin_resist[k] = self.spin_resist[i];
                    self.radius[k] = self.radius[i];
                    self.mass[k] = self.mass[i];
                    self.inv_mass[k] = self.inv_mass[i];
                    self.inv_inertia[k] = self.inv_inertia[i];
                    self.material[k] = self.material[i];
                }
                k += 1;
            }
        }
        self.id.truncate(k);
        self.pos.truncate(k);
        self.vel.truncate(k);
        self.omega.truncate(k);
        self.force.truncate(k);
        self.torque.truncate(k);
        self.spin_resist.truncate(k);
        self.radius.truncate(k);
        self.mass.truncate(k);
        self.inv_mass.truncate(k);
        self.inv_inertia.truncate(k);
        self.material.truncate(k);
        map
    }

    /// Puts the particles in a new order: new index k holds old particle `order[k]`
    /// (`order` is a permutation of the indices).
    pub fn permute(&mut self, order: &[u32]) {
        fn apply<T: Copy>(v: &mut Vec<T>, order: &[u32]) {
            let moved: Vec<T> = order.iter().map(|&o| v[o as usize]).collect();
            *v = moved;
        }
        apply(&mut self.id, order);
        for v in [
            &mut self.pos,
            &mut self.vel,
            &mut self.omega,
            &mut self.force,
            &mut self.torque,
        ] {
            *v = v.permuted(order);
        }
        apply(&mut self.spin_resist, order);
        apply(&mut self.radius, order);
        apply(&mut self.mass, order);
        apply(&mut self.inv_mass, order);
        apply(&mut self.inv_inertia, order);
        apply(&mut self.material, order);
    }

    /// Translational plus rotational kinetic energy (J).
    pub fn kinetic_energy(&self) -> f64 {
        let mut e = 0.0;
        for i in 0..self.len() {
            e += 0.5 * self.mass[i] * self.vel.get(i).norm_squared()
                + 0.5 / self.inv_inertia[i] * self.omega.get(i).norm_squared();
        }
        e
    }

    /// Index of the particle with the given stable id.
    pub fn index_of(&self, id: u64) -> Option<usize> {
        self.id.iter().position(|&x| x == id)
    }
}

/// What the stages only read of the particles: constants of each particle, and the
/// positions outside the first half.
#[derive(Debug, Clone, Copy)]
pub(crate) struct ReadView<'a> {
    pub id: &'a [u64],
    pub pos: Vec3sRef<'a>,
    pub radius: &'a [f64],
    pub mass: &'a [f64],
    pub inv_mass: &'a [f64],
    pub inv_inertia: &'a [f64],
    pub material: &'a [MaterialId],
}

/// What the stages write of a range of the particles (index 0 is the range's first):
/// velocities, spins and the force sums.
#[derive(Debug)]
pub(crate) struct WriteView<'a> {
    pub vel: Vec3sMut<'a>,
    pub omega: Vec3sMut<'a>,
    pub force: Vec3sMut<'a>,
    pub torque: Vec3sMut<'a>,
    pub spin: &'a mut [f64],
}

impl<'a> WriteView<'a> {
    #[inline]
    pub fn len(&self) -> usize {
        self.spin.len()
    }

    /// The first `n` particles' view, for as long as this one; `self` keeps the rest.
    #[inline]
    pub fn take_front(&mut self, n: usize) -> WriteView<'a> {
        WriteView {
            vel: self.vel.take_front(n),
            omega: self.omega.take_front(n),
            force: self.force.take_front(n),
            torque: self.torque.take_front(n),
            spin: take_front(&mut self.spin, n),
        }
    }

    /// The view cut into the ranges `bounds[c]..bounds[c + 1]` (from 0 to the end).
    #[inline]
    pub fn into_chunks(mut self, bounds: &[usize]) -> Vec<WriteView<'a>> {
        bounds
            .windows(2)
            .map(|w| self.take_front(w[1] - w[0]))
            .collect()
    }

    /// Every view cut to the first `n`, so that each index is checked once.
    #[inline]
    pub fn cut(&mut self, n: usize) -> WriteView<'_> {
        WriteView {
            vel: self.vel.cut(n),
            omega: self.omega.cut(n),
            force: self.force.cut(n),
            torque: self.torque.cut(n),
            spin: &mut self.spin[..n],
        }
    }
}

impl Particles {
    /// What a step only reads (the positions among it) and what it writes.
    #[inline]
    pub(crate) fn views(&mut self) -> (ReadView<'_>, WriteView<'_>) {
        let (pos, mut read, write) = self.split();
        read.pos = pos.into_ref();
        (read, write)
    }

    /// What the first half writes: the positions and the written view, with the inverse
    /// masses and inertias it reads.
    #[inline]
    pub(crate) fn drift_views(&mut self) -> (Vec3sMut<'_>, WriteView<'_>, &[f64], &[f64]) {
        let (pos, read, write) = self.split();
        (pos, write, read.inv_mass, read.inv_inertia)
    }

    /// The positions, the read view without them, and the written view.
    #[inline]
    fn split(&mut self) -> (Vec3sMut<'_>, ReadView<'_>, WriteView<'_>) {
        let Particles {
            id,
            pos,
            vel,
            omega,
            force,
            torque,
            spin_resist,
            radius,
            mass,
            inv_mass,
            inv_inertia,
            material,
        } = self;
        (
            pos.view_mut(),
            ReadView {
                id,
                pos: Vec3sRef::EMPTY,
                radius,
                mass,
                inv_mass,
                inv_inertia,
                material,
            },
            WriteView {
                vel: vel.view_mut(),
                omega: omega.view_mut(),
                force: force.view_mut(),
                torque: torque.view_mut(),
                spin: spin_resist,
            },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn retain_keeps_order_and_maps_indices() {
        let mut p = Particles::default();
        for k in 0..5 {
            p.push(
                k,
                &NewParticle {
                    pos: Vec3::new(k as f64, 0.0, 0.0),
                    vel: Vec3::zeros(),
                    omega: Vec3::zeros(),
                    radius: 1.0,
                    material: 0,
                },
                1.0,
            );
        }
        let map = p.retain_mask(&[false, true, false, true, false]);
        assert_eq!(p.id, vec![0, 2, 4]);
        assert_eq!(map, vec![0, u32::MAX, 1, u32::MAX, 2]);
        assert_eq!(p.pos.get(2).x, 4.0);
        // solid sphere: m = rho 4/3 pi r^3, I = 2/5 m r^2
        assert!((p.mass[0] - 4.0 / 3.0 * std::f64::consts::PI).abs() < 1e-12);
        assert!((1.0 / p.inv_inertia[0] - 0.4 * p.mass[0]).abs() < 1e-12);
    }
}
