//! The contact stages: find touching pairs and wall overlaps, fill [`Contact`]s with
//! geometry, relative motion and history, run the contact model over them (in parallel
//! batches; each contact is independent, so threads cannot change the result), store the
//! history back, and sum the forces onto particles in a fixed order.

use crate::contact::{Contact, ContactModel, PartContext, MAX_HISTORY};
use crate::history::{PairHistory, WallCursor, WallHistory, WallKey};
use crate::wall::WallHit;
use crate::world::World;
use crate::Vec3;
use rayon::prelude::*;

/// Default contacts per parallel batch. The batch size never depends on the thread
/// count, and each contact is computed alone, so neither changes a single bit.
pub const DEFAULT_BATCH: usize = 512;

/// Scratch reused from step to step.
#[derive(Debug, Default)]
pub struct Scratch {
    pub contacts: Vec<Contact>,
    pub slots: Vec<u32>,
    pub hits: Vec<WallHit>,
    pub wall_next: WallHistory,
    /// Largest overlap / radius seen in the last evaluation, and which particle.
    pub worst_overlap: (f64, u64),
    /// Contacts per parallel batch (0 means [`DEFAULT_BATCH`]).
    pub batch: usize,
}

fn run_model(
    model: &ContactModel,
    ctx: &PartContext<'_>,
    contacts: &mut [Contact],
    batch: usize,
    pool: &rayon::ThreadPool,
) {
    let batch = if batch == 0 { DEFAULT_BATCH } else { batch };
    if contacts.len() > batch && pool.current_num_threads() > 1 {
        pool.install(|| {
            contacts
                .par_chunks_mut(batch)
                .for_each(|c| model.apply(ctx, c))
        });
    } else {
        model.apply(ctx, contacts);
    }
}

/// Zeroes forces, torques and spin resistance before the contact stages.
pub fn clear_forces(world: &mut World) {
    let p = &mut world.particles;
    p.force.iter_mut().for_each(|f| *f = Vec3::zeros());
    p.torque.iter_mut().for_each(|f| *f = Vec3::zeros());
    p.spin_resist.iter_mut().for_each(|f| *f = 0.0);
}

fn note_overlap(s: &mut Scratch, overlap: f64, r: f64, id: u64) {
    let f = overlap / r;
    if f > s.worst_overlap.0 {
        s.worst_overlap = (f, id);
    }
}

/// Particle-particle contacts over the Verlet list.
pub fn pair_contacts(
    world: &mut World,
    pairs: &[[u32; 2]],
    hist: &mut PairHistory,
    model: &ContactModel,
    s: &mut Scratch,
    pool: &rayon::ThreadPool,
) {
    let stride = hist.stride;
    s.contacts.clear();
    s.slots.clear();
    let p = &world.particles;
    let table = &world.materials;
    for (k, &[i, j]) in pairs.iter().enumerate() {
        let (iu, ju) = (i as usize, j as usize);
        let d = p.pos[ju] - p.pos[iu];
        let (ri, rj) = (p.radius[iu], p.radius[ju]);
        let rs = ri + rj;
        let dist2 = d.norm_squared();
        if dist2 < rs * rs && dist2 > 0.0 {
            let dist = dist2.sqrt();
            let n = d / dist;
            let vrel = p.vel[iu] - p.vel[ju] + (p.omega[iu] * ri + p.omega[ju] * rj).cross(&n);
            let vn = vrel.dot(&n);
            let mut c = Contact {
                i,
                j,
                is_wall: false,
                pair: table.pair_index(p.material[iu], p.material[ju]),
                n,
                overlap: rs - dist,
                r_eff: ri * rj / rs,
                m_eff: p.mass[iu] * p.mass[ju] / (p.mass[iu] + p.mass[ju]),
                r_i: ri,
                r_j: rj,
                vn,
                vt: vrel - n * vn,
                ..Default::default()
            };
            c.history[..stride].copy_from_slice(&hist.data[k * stride..(k + 1) * stride]);
            let (o, id) = (c.overlap, p.id[iu]);
            s.contacts.push(c);
            s.slots.push(k as u32);
            note_overlap(s, o, ri.min(rj), id);
        } else if hist.touching[k] {
            hist.clear_slot(k);
        }
    }
    let ctx = PartContext {
        dt: world.dt,
        pairs: table.params(),
    };
    run_model(model, &ctx, &mut s.contacts, s.batch, pool);
    let p = &mut world.particles;
    for (c, &k) in s.contacts.iter().zip(&s.slots) {
        let k = k as usize;
        hist.data[k * stride..(k + 1) * stride].copy_from_slice(&c.history[..stride]);
        hist.touching[k] = true;
        let f = c.ft - c.n * c.fn_total;
        let (i, j) = (c.i as usize, c.j as usize);
        p.force[i] += f;
        p.force[j] -= f;
        p.torque[i] += c.torque_i;
        p.torque[j] += c.torque_j;
        p.spin_resist[i] += c.spin_resist_i;
        p.spin_resist[j] += c.spin_resist_j;
    }
}

/// Particle-wall contacts; every wall is asked for every particle (walls are few, and
/// each answers in O(1) or through its own grid).
pub fn wall_contacts(
    world: &mut World,
    hist: &mut WallHistory,
    model: &ContactModel,
    s: &mut Scratch,
    pool: &rayon::ThreadPool,
) {
    let stride = hist.stride;
    s.contacts.clear();
    s.wall_next.stride = stride;
    s.wall_next.keys.clear();
    s.wall_next.data.clear();
    let p = &world.particles;
    let table = &world.materials;
    let mut cursor = WallCursor::new(hist);
    for i in 0..p.len() {
        let (pos, r) = (p.pos[i], p.radius[i]);
        for (w, wall) in world.walls.iter().enumerate() {
            let body = &world.bodies[wall.body];
            s.hits.clear();
            wall.shape.hits(pos - body.disp, r, &mut s.hits);
            for h in &s.hits {
                let n = h.normal;
                let vrel = p.vel[i] - body.vel + (p.omega[i] * r).cross(&n);
                let vn = vrel.dot(&n);
                let key = WallKey {
                    particle: i as u32,
                    wall: w as u32,
                    feature: h.feature,
                };
                let mut history = [0.0; MAX_HISTORY];
                if let Some(old) = cursor.find(key) {
                    history[..stride].copy_from_slice(old);
                }
                s.contacts.push(Contact {
                    i: i as u32,
                    j: w as u32,
                    is_wall: true,
                    pair: table.pair_index(p.material[i], wall.material),
                    n,
                    overlap: h.overlap,
                    r_eff: r,
                    m_eff: p.mass[i],
                    r_i: r,
                    r_j: 0.0,
                    vn,
                    vt: vrel - n * vn,
                    history,
                    ..Default::default()
                });
                s.wall_next.keys.push(key);
                let f = h.overlap / r;
                if f > s.worst_overlap.0 {
                    s.worst_overlap = (f, p.id[i]);
                }
            }
        }
    }
    let ctx = PartContext {
        dt: world.dt,
        pairs: table.params(),
    };
    run_model(model, &ctx, &mut s.contacts, s.batch, pool);
    let p = &mut world.particles;
    for c in &s.contacts {
        s.wall_next.data.extend_from_slice(&c.history[..stride]);
        let i = c.i as usize;
        p.force[i] += c.ft - c.n * c.fn_total;
        p.torque[i] += c.torque_i;
        p.spin_resist[i] += c.spin_resist_i;
    }
    std::mem::swap(hist, &mut s.wall_next);
}
