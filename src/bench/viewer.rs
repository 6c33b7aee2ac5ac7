//! `bench run --viewer`: the run live in the rerun viewer (built with `--features rerun`
//! only). A [`LiveSink`] that logs, on the `record_time` timeline (s from drive-on):
//! `laser/x_mm` (every sample), `heap/h_mm` (every heap row), and once a second
//! `status/amplitude_mm`, `status/set_amplitude_mm`, `status/frequency_hz`,
//! `status/heap_rate_mm_per_s`, `status/sample_rate_hz`; events as `events` text logs.

use anyhow::{Context, Result};

use super::live::{LiveSink, LiveStatus};
use crate::record::RunToml;

const TIMELINE: &str = "record_time";

pub struct Viewer {
    rec: rerun::RecordingStream,
    failed: bool,
}

impl Viewer {
    /// Starts a rerun viewer (the `rerun` executable on PATH) and streams to it.
    pub fn spawn() -> Result<Self> {
        let rec = rerun::RecordingStreamBuilder::new("vibrotwin-bench")
            .spawn()
            .context("--viewer: cannot start the rerun viewer (is `rerun` on PATH?)")?;
        Ok(Self { rec, failed: false })
    }

    fn at(&self, t_s: f64) {
        self.rec.set_time(
            TIMELINE,
            rerun::TimeCell::from_duration_nanos((t_s * 1e9).round() as i64),
        );
    }

    fn scalar(&mut self, path: &str, v: f64) {
        if let Err(e) = self.rec.log(path, &rerun::Scalars::single(v)) {
            if !std::mem::replace(&mut self.failed, true) {
                tracing::warn!("rerun viewer: {e}; the run goes on without it");
            }
        }
    }
}

impl LiveSink for Viewer {
    fn begin(&mut self, run: &RunToml) {
        self.rec
            .set_time(TIMELINE, rerun::TimeCell::from_duration_nanos(0));
        let _ = self.rec.log(
            "events",
            &rerun::TextLog::new(format!("{}: record started", run.run.id)),
        );
    }

    fn displacement(&mut self, samples: &[(f64, f64)]) {
        for &(t, x) in samples {
            self.at(t);
            self.scalar("laser/x_mm", x);
        }
    }

    fn heap(&mut self, rows: &[(f64, f64)]) {
        for &(t, h) in rows {
            self.at(t);
            self.scalar("heap/h_mm", h);
        }
    }

    fn event(&mut self, t_s: f64, kind: &str, detail: &str) {
        self.at(t_s);
        let _ = self
            .rec
            .log("events", &rerun::TextLog::new(format!("{kind}: {detail}")));
    }

    fn status(&mut self, s: &LiveStatus) {
        self.at(s.t_s);
        self.scalar("status/set_amplitude_mm", s.set_amplitude_mm);
        if let Some(a) = s.amplitude_mm {
            self.scalar("status/amplitude_mm", a);
        }
        if let Some(f) = s.frequency_hz {
            self.scalar("status/frequency_hz", f);
        }
        if let Some(r) = s.heap_rate_mm_per_s {
            self.scalar("status/heap_rate_mm_per_s", r);
        }
        self.scalar("status/sample_rate_hz", s.sample_rate_hz);
    }
}
