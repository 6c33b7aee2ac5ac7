//! vibrotwin's DEM engine (work in progress).
