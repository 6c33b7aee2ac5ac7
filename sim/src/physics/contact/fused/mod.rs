//! Fused kernels.

pub mod hertz_mindlin_type_a;
