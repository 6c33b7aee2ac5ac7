//! What the live twin shows while it runs: its real-time factor, how far it is behind
//! the bench, predicted against measured heap height and R_c. The line goes into the
//! bench's own status line (through a `bench::live::SharedLine`) and onto the progress
//! bar while the twin finishes after the bench.

/// The twin's state at one moment.
#[derive(Debug, Clone, PartialEq)]
pub struct TwinStatus {
    pub id: String,
    /// Record time the DEM has reached, and may reach with the motion known so far.
    pub sim_s: f64,
    pub goal_s: f64,
    /// Record time simulated per wall second, over the last second.
    pub rtf: f64,
    /// Bench record time minus twin record time.
    pub behind_s: f64,
    /// The newest measured height, and the measured height at the twin's time.
    pub h_measured_mm: Option<f64>,
    pub h_measured_at_sim_mm: Option<f64>,
    pub h_predicted_mm: Option<f64>,
    pub rc_measured: Option<f64>,
    pub rc_predicted: Option<f64>,
    pub failed: bool,
}

impl TwinStatus {
    /// e.g. `twin t 1.23 s, rtf 0.052, 4.1 s behind | h 0.210/0.180 mm (-0.030) | R_c -/0.0123 1/s`:
    /// heights measured/predicted at the twin's time.
    pub fn line(&self) -> String {
        if self.failed {
            return format!("twin {}: stopped (see the log)", self.id);
        }
        let f = |v: Option<f64>, d: usize| v.map_or("-".to_string(), |v| format!("{v:.d$}"));
        let diff = match (self.h_measured_at_sim_mm, self.h_predicted_mm) {
            (Some(m), Some(p)) => format!(" ({:+.3})", p - m),
            _ => String::new(),
        };
        format!(
            "twin t {:.2} s, rtf {:.3}, {:.1} s behind | h {}/{} mm{diff} | R_c {}/{} 1/s",
            self.sim_s,
            self.rtf,
            self.behind_s,
            f(self.h_measured_at_sim_mm, 3),
            f(self.h_predicted_mm, 3),
            f(self.rc_measured, 4),
            f(self.rc_predicted, 4),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_line_says_speed_lag_and_both_heights() {
        let mut s = TwinStatus {
            id: "a".into(),
            sim_s: 1.234,
            goal_s: 1.5,
            rtf: 0.0521,
            behind_s: 4.08,
            h_measured_mm: Some(0.3),
            h_measured_at_sim_mm: Some(0.21),
            h_predicted_mm: Some(0.18),
            rc_measured: None,
            rc_predicted: Some(0.01234),
            failed: false,
        };
        assert_eq!(
            s.line(),
            "twin t 1.23 s, rtf 0.052, 4.1 s behind | h 0.210/0.180 mm (-0.030) | R_c -/0.0123 1/s"
        );
        s.failed = true;
        assert!(s.line().contains("stopped"));
    }
}
