//! Output files for viewers: legacy VTK particles and surfaces.

pub mod vtk;
