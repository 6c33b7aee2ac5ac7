//! The contact stages: find touching pairs and wall overlaps, fill [`Contact`]s with
//! geometry, relative motion and history, run the contact model over them (in parallel
//! batches; each contact is independent, so threads cannot change the result), store the
//! history back, and sum the forces onto particles in a fixed order.

use crate::contact::{Contact, ContactModel, PartContext, MAX_HISTORY};
use crate::history::{History, PairHistory, WallCursor, WallHistory, WallKey};
use crate::wall::WallHit;
use crate::world::World;
use crate::Vec3;
use rayon::prelude::*;

/// Fewer contacts than this in a block are computed on the calling thread: below it,
/// waking the pool costs more than it saves.
pub const PARALLEL_MIN_CONTACTS: usize = 4096;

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
    let enough = contacts.len() >= PARALLEL_MIN_CONTACTS || batch < DEFAULT_BATCH;
    if contacts.len() > batch && enough && pool.current_num_threads() > 1 {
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

/// A contact with its geometry and motion set and every output zeroed.
#[inline]
#[allow(clippy::too_many_arguments)]
fn fresh(
    i: u32,
    j: u32,
    is_wall: bool,
    pair: u32,
    n: Vec3,
    overlap: f64,
    r_eff: f64,
    m_eff: f64,
    r_i: f64,
    r_j: f64,
    vrel: Vec3,
    history: History,
) -> Contact {
    let vn = vrel.dot(&n);
    Contact {
        i,
        j,
        is_wall,
        pair,
        n,
        overlap,
        r_eff,
        m_eff,
        r_i,
        r_j,
        vn,
        vt: vrel - n * vn,
        fn_total: 0.0,
        fn_elastic: 0.0,
        sqrt_rd: 0.0,
        ft: Vec3::zeros(),
        torque_i: Vec3::zeros(),
        torque_j: Vec3::zeros(),
        spin_resist_i: 0.0,
        spin_resist_j: 0.0,
        history,
    }
}

/// Contacts gathered before the model runs over them: small enough to stay in the L1/L2
/// cache between the parts' passes, large enough that dispatch per part is negligible.
pub const BLOCK: usize = 128;

/// Contacts gathered per block: cache-sized on one thread, large enough to split with
/// several.
fn block_size(s: &Scratch, pool: &rayon::ThreadPool) -> usize {
    if pool.current_num_threads() > 1 {
        (4 * s.batch.max(1)).max(2 * PARALLEL_MIN_CONTACTS)
    } else {
        BLOCK
    }
}

/// Runs the model over the gathered pair contacts, stores their history and sums their
/// forces; then empties the block.
fn flush_pairs(
    world: &mut World,
    hist: &mut PairHistory,
    model: &ContactModel,
    s: &mut Scratch,
    pool: &rayon::ThreadPool,
) {
    let ctx = PartContext {
        dt: world.dt,
        pairs: world.materials.params(),
    };
    run_model(model, &ctx, &mut s.contacts, s.batch, pool);
    let p = &mut world.particles;
    for (c, &k) in s.contacts.iter().zip(&s.slots) {
        let k = k as usize;
        hist.data[k] = c.history;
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
    s.contacts.clear();
    s.slots.clear();
}

/// Particle-particle contacts over the Verlet list, in blocks of [`BLOCK`] (or the
/// parallel batch size, when larger).
pub fn pair_contacts(
    world: &mut World,
    pairs: &[[u32; 2]],
    hist: &mut PairHistory,
    model: &ContactModel,
    s: &mut Scratch,
    pool: &rayon::ThreadPool,
) {
    s.contacts.clear();
    s.slots.clear();
    let block = block_size(s, pool);
    for (k, &[i, j]) in pairs.iter().enumerate() {
        let p = &world.particles;
        let (iu, ju) = (i as usize, j as usize);
        let d = p.pos[ju] - p.pos[iu];
        let (ri, rj) = (p.radius[iu], p.radius[ju]);
        let rs = ri + rj;
        let dist2 = d.norm_squared();
        if dist2 < rs * rs && dist2 > 0.0 {
            let dist = dist2.sqrt();
            let n = d / dist;
            let vrel = p.vel[iu] - p.vel[ju] + (p.omega[iu] * ri + p.omega[ju] * rj).cross(&n);
            let overlap = rs - dist;
            let (mi, mj) = (p.mass[iu], p.mass[ju]);
            s.contacts.push(fresh(
                i,
                j,
                false,
                world.materials.pair_index(p.material[iu], p.material[ju]),
                n,
                overlap,
                ri * rj / rs,
                mi * mj / (mi + mj),
                ri,
                rj,
                vrel,
                hist.data[k],
            ));
            s.slots.push(k as u32);
            let f = overlap / ri.min(rj);
            if f > s.worst_overlap.0 {
                s.worst_overlap = (f, p.id[iu]);
            }
            if s.contacts.len() == block {
                flush_pairs(world, hist, model, s, pool);
            }
        } else if hist.touching[k] {
            hist.clear_slot(k);
        }
    }
    flush_pairs(world, hist, model, s, pool);
}

/// Runs the model over the gathered wall contacts, keeps their history for the next step
/// and sums their forces; then empties the block.
fn flush_walls(world: &mut World, model: &ContactModel, s: &mut Scratch, pool: &rayon::ThreadPool) {
    let ctx = PartContext {
        dt: world.dt,
        pairs: world.materials.params(),
    };
    run_model(model, &ctx, &mut s.contacts, s.batch, pool);
    let p = &mut world.particles;
    for c in &s.contacts {
        s.wall_next.data.push(c.history);
        let i = c.i as usize;
        p.force[i] += c.ft - c.n * c.fn_total;
        p.torque[i] += c.torque_i;
        p.spin_resist[i] += c.spin_resist_i;
    }
    s.contacts.clear();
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
    s.contacts.clear();
    s.wall_next.stride = hist.stride;
    s.wall_next.keys.clear();
    s.wall_next.data.clear();
    let block = block_size(s, pool);
    let mut cursor = WallCursor::new(hist);
    for i in 0..world.particles.len() {
        let p = &world.particles;
        let (pos, r) = (p.pos[i], p.radius[i]);
        for (w, wall) in world.walls.iter().enumerate() {
            let body = &world.bodies[wall.body];
            s.hits.clear();
            wall.shape.hits(pos - body.disp, r, &mut s.hits);
            for h in &s.hits {
                let n = h.normal;
                let vrel = p.vel[i] - body.vel + (p.omega[i] * r).cross(&n);
                let key = WallKey {
                    particle: i as u32,
                    wall: w as u32,
                    feature: h.feature,
                };
                let history = cursor.find(key).copied().unwrap_or([0.0; MAX_HISTORY]);
                s.contacts.push(fresh(
                    i as u32,
                    w as u32,
                    true,
                    world.materials.pair_index(p.material[i], wall.material),
                    n,
                    h.overlap,
                    r,
                    p.mass[i],
                    r,
                    0.0,
                    vrel,
                    history,
                ));
                s.wall_next.keys.push(key);
                let f = h.overlap / r;
                if f > s.worst_overlap.0 {
                    s.worst_overlap = (f, p.id[i]);
                }
            }
        }
        if s.contacts.len() >= block {
            flush_walls(world, model, s, pool);
        }
    }
    flush_walls(world, model, s, pool);
    std::mem::swap(hist, &mut s.wall_next);
}
