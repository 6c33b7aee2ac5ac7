//! The plant: a stand-in for the real bench that makes run records with a known truth.
//! A DEM run of a truth model (which may hold physics the twin's model lacks) gives the
//! true heap height; the true trough motion is what a real exciter does (ramps,
//! harmonics, a frequency error); the sensors turn both into what a bench records.
//! `vibrotwin synth` writes a campaign of such records from a spec
//! (`configs/campaigns/*.toml`); `vibrotwin bench run --simulate --plant dem` has the
//! simulated bench's heap gauge read a DEM run of the recipe (`dem_heap`).

pub mod dem_heap;
pub mod motion;
pub mod sensors;
pub mod synth;
