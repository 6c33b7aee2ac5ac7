//! The speed and threading machinery: how the stages are made fast. None of it changes a
//! result (every short cut here is held bit for bit to the plain way by a test); each
//! piece stands for a design decision of docs/PERFORMANCE.md with its measured gain.
//!
//! - [`pool`]: the fixed pool of threads the split stages run on.
//! - [`split`]: how the particles and the pair list are shared among the threads.
//! - [`sleeping_pairs`]: listed pairs that provably cannot touch yet are not tested.
//! - [`reorder`]: particles renumbered in space order for cache locality.
//! - [`floor_lists`]: the sawtooth floor's candidate segments listed per particle and
//!   tested in one vectorised loop.
//! - [`floor_lanes`]: the sawtooth floor's query, four segments at a time in one vector.
//! - [`isa`]: the instruction-set levels loops are compiled for, picked at run time.
//! - [`soa`]: per-particle vectors stored by component, so loops vectorise.
//! - [`alloc`]: a global allocator that puts large blocks on cache lines.

pub mod alloc;
pub(crate) mod floor_lanes;
pub(crate) mod floor_lists;
pub(crate) mod isa;
pub mod pool;
pub(crate) mod reorder;
pub(crate) mod sleeping_pairs;
pub mod soa;
pub(crate) mod split;
pub(crate) mod threads;

pub use floor_lists::WallLists;
