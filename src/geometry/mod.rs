//! Geometry input: trough surfaces read from STL files.
