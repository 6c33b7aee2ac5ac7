//! The trough-axis force on a set of beads (seed paper eq. 12) and its asymmetry.
//!
//! With x along the trough axis, uphill, `m_ps a_x = F_x - m_ps g sin(theta)`, where `F_x`
//! is what the trough and the other beads exert; gravity is taken out separately. The
//! fins make `F_x` asymmetric over each vibration period: its positive peak `F_x,u` is
//! larger than the magnitude of its negative peak `F_x,d`.

use super::{check_series, positive, MeasureError};

/// Standard gravity (m/s²).
pub const STANDARD_GRAVITY: f64 = 9.806_65;

/// `F_x = m_ps a_x + m_ps g sin(theta)`: the trough-and-bead force on a set of mass `m_ps`
/// (kg) whose centre of mass accelerates at `a_x` (m/s²) on an incline of `theta` (rad).
pub fn contact_force_x(m_ps: f64, a_x: f64, g: f64, theta: f64) -> f64 {
    m_ps * a_x + m_ps * g * theta.sin()
}

/// The same from the summed total x-force on the set (gravity included, `= m_ps a_x`).
pub fn contact_force_from_total(total_x: f64, m_ps: f64, g: f64, theta: f64) -> f64 {
    total_x + m_ps * g * theta.sin()
}

/// `a_x` from `F_x` (eq. 12 solved for the acceleration).
pub fn acceleration_x(f_x: f64, m_ps: f64, g: f64, theta: f64) -> Result<f64, MeasureError> {
    Ok(f_x / positive("m_ps", m_ps)? - g * theta.sin())
}

/// The peaks of `F_x` in one vibration period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodPeaks {
    /// Start of the period (s).
    pub t_start: f64,
    /// `F_x,u`: the largest `F_x` in the period (N).
    pub up: f64,
    /// `F_x,d`: the magnitude of the most negative `F_x` in the period (N); `-min F_x`, so
    /// negative if `F_x` stayed positive all period.
    pub down: f64,
}

impl PeriodPeaks {
    /// `F_x,u / F_x,d`: above 1 when the push uphill beats the pull downhill.
    pub fn ratio(&self) -> f64 {
        self.up / self.down
    }
}

/// `F_x,u` and `F_x,d` in each whole vibration period of frequency `frequency` (Hz),
/// counted from the first sample; a period needs at least two samples.
pub fn peaks_per_period(
    t: &[f64],
    f_x: &[f64],
    frequency: f64,
) -> Result<Vec<PeriodPeaks>, MeasureError> {
    let period = 1.0 / positive("frequency", frequency)?;
    check_series("force", t, f_x, 1)?;
    let t0 = t[0];
    let whole = ((t[t.len() - 1] - t0) / period + 1e-9).floor();
    let n = if whole.is_finite() && whole > 0.0 {
        whole as usize
    } else {
        0
    };
    let mut out = Vec::with_capacity(n);
    let mut lo = 0;
    for k in 0..n {
        let end = t0 + (k as f64 + 1.0) * period;
        let hi = if k + 1 == n {
            t.partition_point(|&v| v <= end + 1e-9 * period)
        } else {
            t.partition_point(|&v| v < end)
        };
        let w = &f_x[lo..hi];
        if w.len() < 2 {
            return Err(MeasureError::TooFewSamples {
                what: "vibration period",
                needed: 2,
                got: w.len(),
            });
        }
        let up = w.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let min = w.iter().copied().fold(f64::INFINITY, f64::min);
        out.push(PeriodPeaks {
            t_start: t0 + k as f64 * period,
            up,
            down: -min,
        });
        lo = hi;
    }
    Ok(out)
}

/// Mean `F_x,u` and mean `F_x,d` over the periods; `None` for none.
pub fn mean_peaks(peaks: &[PeriodPeaks]) -> Option<(f64, f64)> {
    if peaks.is_empty() {
        return None;
    }
    let n = peaks.len() as f64;
    Some((
        peaks.iter().map(|p| p.up).sum::<f64>() / n,
        peaks.iter().map(|p| p.down).sum::<f64>() / n,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn eq_12_round_trips() {
        // Paper's SP mass 1.91e-5 kg at rest on a 10 deg incline: F_x = m g sin 10°.
        let (m, th) = (1.91e-5, 10f64.to_radians());
        let f = contact_force_x(m, 0.0, STANDARD_GRAVITY, th);
        assert!((f - 1.91e-5 * 9.80665 * 0.173_648_18).abs() < 1e-12, "{f}");
        let f = contact_force_x(m, 2.0, STANDARD_GRAVITY, th);
        let a = acceleration_x(f, m, STANDARD_GRAVITY, th).expect("mass > 0");
        assert!((a - 2.0).abs() < 1e-9);
        let total = m * 2.0;
        assert!((contact_force_from_total(total, m, STANDARD_GRAVITY, th) - f).abs() < 1e-15);
        assert!(acceleration_x(f, 0.0, STANDARD_GRAVITY, th).is_err());
    }

    #[test]
    fn asymmetric_force_gives_peaks_per_period() {
        // F = 2 + 3 sin(2 pi 50 t): up = 5, down = 1 in each period, within the sampling's
        // 1e-3 relative miss of the peak.
        let f = 50.0;
        let t: Vec<f64> = (0..=10_000).map(|i| f64::from(i) * 1e-5).collect();
        let fx: Vec<f64> = t
            .iter()
            .map(|&x| 2.0 + 3.0 * (2.0 * PI * f * x).sin())
            .collect();
        let p = peaks_per_period(&t, &fx, f).expect("valid");
        assert_eq!(p.len(), 5);
        for q in &p {
            assert!((q.up - 5.0).abs() < 1e-3, "{q:?}");
            assert!((q.down - 1.0).abs() < 1e-3, "{q:?}");
            assert!((q.ratio() - 5.0).abs() < 1e-2);
        }
        let (u, d) = mean_peaks(&p).expect("periods");
        assert!((u - 5.0).abs() < 1e-3 && (d - 1.0).abs() < 1e-3);
        assert!(peaks_per_period(&t[..3], &fx[..3], 1e5).is_err());
        assert_eq!(mean_peaks(&[]), None);
    }
}
