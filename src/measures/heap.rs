//! Heap height in the silo and discharged count, one from the other (seed paper eq. 8).
//!
//! The silo is a cylinder of diameter `d0`; the fill of `n_tot` beads takes the bulk volume
//! `v_tot` (170 mm³ for the paper's 1500 beads, a packing fraction near 0.58), and the heap
//! is taken to pack as the fill did, so height is proportional to count.

use super::{positive, MeasureError};
use std::f64::consts::PI;

/// Cross-section of the silo, `pi d0² / 4` (m²).
pub fn silo_area(d0: f64) -> f64 {
    PI * d0 * d0 / 4.0
}

/// Height of the heap when the whole fill is in the silo, `v_tot / (pi d0² / 4)` (m).
pub fn full_height(v_tot: f64, d0: f64) -> Result<f64, MeasureError> {
    Ok(positive("v_tot", v_tot)? / silo_area(positive("d0", d0)?))
}

/// Heap height after `n_c` of `n_tot` beads were discharged (m).
pub fn heap_height(n_c: f64, n_tot: f64, v_tot: f64, d0: f64) -> Result<f64, MeasureError> {
    Ok(n_c / positive("n_tot", n_tot)? * full_height(v_tot, d0)?)
}

/// Discharged count that gives heap height `h` (the inverse of [`heap_height`]); a real
/// number, since a measured height need not land on a whole bead.
pub fn count_from_height(h: f64, n_tot: f64, v_tot: f64, d0: f64) -> Result<f64, MeasureError> {
    Ok(h / full_height(v_tot, d0)? * positive("n_tot", n_tot)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    const V_TOT: f64 = 170e-9; // 170 mm³
    const D0: f64 = 3e-3;

    #[test]
    fn paper_fill_fully_discharged_is_24_05_mm() {
        let h = heap_height(1500.0, 1500.0, V_TOT, D0).expect("valid");
        let expected = 170.0 / (PI * 2.25) * 1e-3; // 24.050 mm
        assert!((h - expected).abs() < 1e-12, "{h}");
        assert!((h * 1e3 - 24.05).abs() < 0.005, "{h}");
    }

    #[test]
    fn height_is_proportional_and_inverts() {
        let h = heap_height(375.0, 1500.0, V_TOT, D0).expect("valid");
        let full = full_height(V_TOT, D0).expect("valid");
        assert!((h - full / 4.0).abs() < 1e-15);
        let n = count_from_height(h, 1500.0, V_TOT, D0).expect("valid");
        assert!((n - 375.0).abs() < 1e-9, "{n}");
    }

    #[test]
    fn bad_parameters_are_refused() {
        assert!(heap_height(1.0, 0.0, V_TOT, D0).is_err());
        assert!(heap_height(1.0, 1500.0, -1.0, D0).is_err());
        assert!(count_from_height(1.0, 1500.0, V_TOT, f64::NAN).is_err());
    }
}
