//! The live twin's trough motion: laser samples as they arrive become the DEM trough's
//! x(t), v(t) by the replay's reconstruction (`twin::wall_motion`: sliding-window fit,
//! sensor lag and gain corrected), made chunk by chunk. A chunk is reconstructed once the
//! samples reach half a fit window past its end, so the DEM can follow the bench up to
//! that much (plus the chunk) behind the newest sample; each chunk's windows are centred
//! on the same grid as a reconstruction of the whole record, so chunks join where their
//! end windows meet.

use crate::twin::wall_motion::{self, SensorResponse, Settings};
use anyhow::{Context, Result};
use sim::physics::motion::{Tabulated, WallMotion};
use sim::Vec3;
use std::sync::{Arc, RwLock};

/// Record time reconstructed at once (s).
pub const CHUNK_S: f64 = 0.2;

/// The motion the DEM's trough body follows: a table of the nodes the worker hands it
/// for the stretch it is about to simulate (the worker and the engine run on one thread,
/// so the table is never swapped under a step). Before any table, the trough rests.
#[derive(Debug, Clone, Default)]
pub struct LiveMotion {
    table: Arc<RwLock<Option<Tabulated>>>,
}

impl LiveMotion {
    pub fn set(&self, table: Tabulated) {
        if let Ok(mut t) = self.table.write() {
            *t = Some(table);
        }
    }

    fn eval(&self, t: f64) -> (Vec3, Vec3) {
        match self.table.read() {
            Ok(g) => match g.as_ref() {
                Some(m) => (m.displacement(t), m.velocity(t)),
                None => (Vec3::zeros(), Vec3::zeros()),
            },
            Err(_) => (Vec3::zeros(), Vec3::zeros()),
        }
    }
}

impl WallMotion for LiveMotion {
    fn displacement(&self, t: f64) -> Vec3 {
        self.eval(t).0
    }
    fn velocity(&self, t: f64) -> Vec3 {
        self.eval(t).1
    }
}

/// One reconstructed chunk, for the summary: its span and the fundamental's amplitude
/// (corrected, and as read).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ChunkInfo {
    pub from_s: f64,
    pub to_s: f64,
    pub frequency_hz: f64,
    pub amplitude_mm: f64,
    pub read_amplitude_mm: f64,
}

/// Laser samples in, motion nodes out.
#[derive(Debug)]
pub struct MotionFeed {
    nominal_hz: f64,
    sensor: SensorResponse,
    settings: Settings,
    samples: Vec<(f64, f64)>,
    /// Nodes made so far (record time s, m, m/s), in time order.
    pub nodes: Vec<(f64, f64, f64)>,
    /// Record time up to which nodes exist.
    pub done_to_s: f64,
    pub chunks: Vec<ChunkInfo>,
    pub gaps: Vec<wall_motion::BridgedGap>,
    /// The first gap in the samples longer than the reconstruction bridges.
    refused_gap: Option<(f64, f64)>,
}

impl MotionFeed {
    pub fn new(nominal_hz: f64, sensor: SensorResponse, settings: Settings) -> Self {
        Self {
            nominal_hz,
            sensor,
            settings,
            samples: Vec::new(),
            nodes: Vec::new(),
            done_to_s: 0.0,
            chunks: Vec::new(),
            gaps: Vec::new(),
            refused_gap: None,
        }
    }

    pub fn sensor(&self) -> SensorResponse {
        self.sensor
    }

    /// Half a fit window (s): how far past a chunk's end the samples must reach.
    pub fn half_window_s(&self) -> f64 {
        0.5 * self.settings.window_periods / self.nominal_hz
    }

    /// Newest sample's time.
    pub fn last_sample_s(&self) -> Option<f64> {
        self.samples.last().map(|s| s.0)
    }

    /// Appends samples; a sample that does not come after the last is left out (the
    /// record's reader reports such rows; the motion needs increasing time).
    pub fn push(&mut self, samples: &[(f64, f64)]) {
        for &(t, x) in samples {
            if t.is_finite() && x.is_finite() && self.last_sample_s().is_none_or(|l| t > l) {
                if let Some(l) = self.last_sample_s() {
                    if t - l > self.settings.max_gap_s && self.refused_gap.is_none() {
                        self.refused_gap = Some((l, t));
                    }
                }
                self.samples.push((t, x));
            }
        }
    }

    /// Reconstructs every chunk the samples allow; at the end of the record (`last`),
    /// also the rest up to the last sample. Returns whether nodes were added.
    pub fn advance(&mut self, last: bool) -> Result<bool> {
        if let Some((a, b)) = self.refused_gap {
            anyhow::bail!(
                "no laser samples from t = {a:.4} s to {b:.4} s: a gap of {:.4} s, more than \
                 the {} s the twin bridges",
                b - a,
                self.settings.max_gap_s
            );
        }
        let half = self.half_window_s();
        let mut added = false;
        while let Some(newest) = self.last_sample_s() {
            let end = if newest >= self.done_to_s + CHUNK_S + half {
                self.done_to_s + CHUNK_S
            } else if last && newest > self.done_to_s + 1e-6 {
                newest
            } else {
                break;
            };
            self.chunk(end)?;
            added = true;
        }
        Ok(added)
    }

    fn chunk(&mut self, end: f64) -> Result<()> {
        let from = self.done_to_s;
        let r = wall_motion::reconstruct(
            &self.samples,
            self.nominal_hz,
            self.sensor,
            (from, end),
            &self.settings,
        )
        .with_context(|| format!("the trough's motion from t = {from:.3} s to {end:.3} s"))?;
        let skip = usize::from(!self.nodes.is_empty());
        for ((&t, &x), &v) in r.nodes.t.iter().zip(&r.nodes.x).zip(&r.nodes.v).skip(skip) {
            if self.nodes.last().is_none_or(|n| t > n.0) {
                self.nodes.push((t, x, v));
            }
        }
        self.chunks.push(ChunkInfo {
            from_s: from,
            to_s: end,
            frequency_hz: r.frequency_hz,
            amplitude_mm: r.amplitude_mm,
            read_amplitude_mm: r.read_amplitude_mm,
        });
        for g in r.gaps {
            if self.gaps.last() != Some(&g) {
                self.gaps.push(g);
            }
        }
        self.done_to_s = end;
        // Samples further back than a window before the next chunk are not needed again.
        let keep_from = end - 2.0 * self.half_window_s();
        let cut = self.samples.partition_point(|s| s.0 < keep_from);
        self.samples.drain(..cut);
        Ok(())
    }

    /// The nodes covering record times [from, to], one node either side, as a table for
    /// the engine whose drive starts at world time `start`.
    pub fn table(&self, start: f64, from: f64, to: f64) -> Option<Tabulated> {
        let a = self.nodes.partition_point(|n| n.0 < from).saturating_sub(1);
        let b = (self.nodes.partition_point(|n| n.0 <= to) + 1).min(self.nodes.len());
        let part = self.nodes.get(a..b)?;
        if part.len() < 2 {
            return None;
        }
        Tabulated::new(
            Vec3::x(),
            start,
            part.iter().map(|n| n.0).collect(),
            part.iter().map(|n| n.1).collect(),
            part.iter().map(|n| n.2).collect(),
            "the live wall motion",
        )
        .ok()
    }

    /// The wall's displacement (mm) at record time t, from the nodes.
    pub fn x_mm_at(&self, t: f64) -> Option<f64> {
        let k = self.nodes.partition_point(|n| n.0 <= t);
        self.nodes.get(k.checked_sub(1)?).map(|n| n.1 * 1e3)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn chunks_follow_the_samples_and_undo_the_lag() {
        // 0.3 mm at 50 Hz through a 1.5 ms lag (read 9.5 % low), 5 kHz, fed in 10 ms blocks
        let tau = 1.5e-3;
        let w = 2.0 * PI * 50.0;
        let gain = 1.0 / (1.0 + (w * tau).powi(2)).sqrt();
        let lag = (w * tau).atan();
        let sensor = SensorResponse {
            time_constant_s: tau,
            gain: 1.0,
        };
        let mut feed = MotionFeed::new(50.0, sensor, Settings::default());
        let mut made = Vec::new();
        for block in 0..100 {
            let s: Vec<(f64, f64)> = (0..50)
                .map(|i| {
                    let t = f64::from(block * 50 + i) / 5000.0;
                    (t, 0.3 * gain * (w * t - lag).sin())
                })
                .collect();
            feed.push(&s);
            feed.advance(false).expect("reconstructs");
            made.push(feed.done_to_s);
        }
        // 1 s of samples: whole chunks up to a half window + a chunk behind
        assert!(feed.done_to_s >= 1.0 - CHUNK_S - feed.half_window_s() - 1e-9);
        assert!(made.windows(2).all(|w| w[1] >= w[0]));
        feed.advance(true).expect("the rest");
        assert!((feed.done_to_s - 0.9998).abs() < 1e-9, "{}", feed.done_to_s);
        // the nodes are the true motion, not the reading: within 1 % of A, also at joins
        let worst = feed
            .nodes
            .iter()
            .filter(|n| n.0 > 0.05 && n.0 < 0.95)
            .map(|n| (n.1 - 0.3e-3 * (w * n.0).sin()).abs())
            .fold(0.0, f64::max);
        assert!(worst < 3e-6, "worst {worst} m");
        assert!(feed.nodes.windows(2).all(|p| p[1].0 > p[0].0));
        let amp = feed.chunks[2].amplitude_mm;
        assert!((amp - 0.3).abs() < 0.003, "{amp}");
        let tab = feed.table(10.0, 0.5, 0.505).expect("nodes there");
        let (x, v) = tab.eval(10.5025);
        assert!((x - 0.3e-3 * (w * 0.5025).sin()).abs() < 3e-6);
        assert!((v - 0.3e-3 * w * (w * 0.5025).cos()).abs() < 0.03 * 0.3e-3 * w);
    }

    #[test]
    fn a_gap_past_the_limit_is_refused_with_its_time() {
        let mut feed = MotionFeed::new(50.0, SensorResponse::NONE, Settings::default());
        let s: Vec<(f64, f64)> = (0..5000)
            .map(|i| f64::from(i) / 5000.0)
            .filter(|t| !(0.1..0.3).contains(t))
            .map(|t| (t, 0.3 * (2.0 * PI * 50.0 * t).sin()))
            .collect();
        feed.push(&s);
        let err = feed.advance(false).expect_err("a 0.2 s gap");
        let msg = format!("{err:#}");
        assert!(msg.contains("from t = 0.0998 s to 0.3000 s"), "{msg}");
        // one below the limit is bridged and reported
        let mut feed = MotionFeed::new(50.0, SensorResponse::NONE, Settings::default());
        let s: Vec<(f64, f64)> = (0..5000)
            .map(|i| f64::from(i) / 5000.0)
            .filter(|t| !(0.4..0.42).contains(t))
            .map(|t| (t, 0.3 * (2.0 * PI * 50.0 * t).sin()))
            .collect();
        feed.push(&s);
        feed.advance(true).expect("a 20 ms gap is bridged");
        assert_eq!(feed.gaps.len(), 1, "{:?}", feed.gaps);
        assert!(
            (feed.gaps[0].from_s - 0.3998).abs() < 1e-9,
            "{:?}",
            feed.gaps
        );
    }
}
