//! Geometry input: trough surfaces read from STL files.

pub mod stl;
