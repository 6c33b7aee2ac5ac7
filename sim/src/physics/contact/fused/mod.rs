//! Fused kernels: each does the arithmetic of one composition of parts in one
//! straight-line loop over a block, and is chosen, whenever a model is made of exactly
//! those parts, from its line in [`FUSED`] alone. Its tests hold it to the parts bit for
//! bit, so the part files stay the definition of the physics and choosing it changes
//! only the speed (see docs/PERFORMANCE.md, "Fused kernel").
//!
//! To add one: write its file (a `KERNEL` naming the parts and its `run` over a
//! [`Block`]) and add its line to [`FUSED`].

pub mod hertz_mindlin_type_a;

use super::kernel::{Block, Kernel};
use super::PartContext;

/// A fused kernel: the parts it stands for (in the order they act) and its loop.
#[derive(Debug, Clone, Copy)]
pub struct FusedKernel {
    pub name: &'static str,
    pub parts: &'static [&'static str],
    pub run: fn(&PartContext, &mut Block),
}

impl Kernel for FusedKernel {
    #[inline(always)]
    fn run(&self, ctx: &PartContext, b: &mut Block) {
        (self.run)(ctx, b)
    }
}

/// Every fused kernel, one line each.
pub const FUSED: &[FusedKernel] = &[hertz_mindlin_type_a::KERNEL];

/// The fused kernel for a model of these parts (in the order they act), if there is one.
pub fn find(parts: &[&str]) -> Option<&'static FusedKernel> {
    FUSED.iter().find(|f| f.parts == parts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::contact::registry;

    #[test]
    fn every_fused_kernel_names_registered_parts_in_their_order() {
        for f in FUSED {
            let cats: Vec<_> = f
                .parts
                .iter()
                .map(|n| {
                    registry::PARTS
                        .iter()
                        .find(|e| e.info.name == *n)
                        .map(|e| e.info.category)
                        .unwrap_or_else(|| panic!("{}: no part '{n}'", f.name))
                })
                .collect();
            assert!(cats.windows(2).all(|w| w[0] < w[1]), "{}", f.name);
            assert_eq!(FUSED.iter().filter(|g| g.parts == f.parts).count(), 1);
        }
    }
}
