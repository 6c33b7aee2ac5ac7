//! The exchange stage: sinks take out the particles wholly past them (the open
//! discharge end), the histories following the particles' new numbers, then every
//! inserter adds the batch due.

use crate::insertion::Inserter;
use crate::stages::contact_history::remap_pairs;
use crate::stages::neighbor_search::NeighborSearch;
use crate::stages::pair_contacts::PairContacts;
use crate::stages::wall_contacts::WallContacts;
use crate::world::{Removal, World};

/// The stage's state: the inserters, and what the last wall contacts stage saw of the
/// sinks.
#[derive(Debug)]
pub(crate) struct Exchange {
    pub inserters: Vec<Inserter>,
    /// Whether a particle was past a sink at the end of the last step (None: unknown).
    pub past_sink: Option<bool>,
}

impl Exchange {
    /// Takes out particles past the sinks, then inserts the batches due. The last
    /// step's wall contacts stage says whether any particle is past a sink; without that
    /// word (first step, a restored or edited world) every particle is looked at.
    pub fn run(
        &mut self,
        w: &mut World,
        search: &mut NeighborSearch,
        pairs: &mut PairContacts,
        walls: &mut WallContacts,
    ) {
        let look = self.past_sink.take() != Some(false);
        if !w.sinks.is_empty() && look {
            let p = &w.particles;
            let mut remove: Option<Vec<bool>> = None;
            for i in 0..p.len() {
                for (k, s) in w.sinks.iter().enumerate() {
                    let local = p.pos.get(i) - w.bodies[s.body].disp;
                    if local.dot(&s.axis) > s.beyond + p.radius[i] {
                        remove.get_or_insert_with(|| vec![false; p.len()])[i] = true;
                        w.removed.push(Removal {
                            id: p.id[i],
                            time: w.time,
                            sink: k,
                        });
                        break;
                    }
                }
            }
            if let Some(mask) = remove {
                let map = w.particles.retain_mask(&mask);
                remap_pairs(&mut search.list.pairs, &mut pairs.hist, &map);
                walls.join().remap(&map);
                search.list.invalidate();
                search.pairs_dirty = true;
            }
        }
        let mut added = 0;
        for ins in &mut self.inserters {
            let density = w
                .materials
                .material(ins.spec.material)
                .map_or(0.0, |m| m.density);
            added += ins.run(w.time, &mut w.particles, density, w.gravity, &mut w.next_id);
        }
        if added > 0 {
            search.list.invalidate();
        }
    }
}
