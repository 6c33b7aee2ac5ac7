//! The time series of a run: one row per record interval, written to CSV as it is taken.

use crate::config::SimConfig;
use crate::measures::Row;
use crate::scenario::Scenario;
use anyhow::{Context, Result};
use std::collections::HashSet;
use std::path::Path;

pub struct Recorder {
    writer: csv::Writer<std::fs::File>,
    rows: Vec<Row>,
    set: Option<HashSet<u64>>,
    set_range: Option<[f64; 2]>,
    heap_per_bead_mm: f64,
    unflushed: usize,
}

impl Recorder {
    pub fn create(path: &Path, cfg: &SimConfig, sc: &Scenario) -> Result<Self> {
        let writer = csv::Writer::from_path(path)
            .with_context(|| format!("cannot create {}", path.display()))?;
        let area = std::f64::consts::PI * cfg.silo.diameter_mm.powi(2) / 4.0;
        Ok(Recorder {
            writer,
            rows: Vec::new(),
            set: None,
            set_range: cfg.measures.set_x_mm,
            heap_per_bead_mm: cfg.fill.bulk_volume_mm3 / sc.n_total as f64 / area,
            unflushed: 0,
        })
    }

    /// Reopens the time series of a run being resumed: keeps its first `rows` rows (those
    /// the checkpoint covers) and drops any written after it.
    pub fn resume(
        path: &Path,
        cfg: &SimConfig,
        sc: &Scenario,
        rows: usize,
        set: Option<Vec<u64>>,
    ) -> Result<Self> {
        let mut reader = csv::Reader::from_path(path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        let mut kept = Vec::with_capacity(rows);
        for (k, r) in reader.deserialize::<Row>().take(rows).enumerate() {
            kept.push(r.with_context(|| format!("{}: row {}", path.display(), k + 2))?);
        }
        if kept.len() < rows {
            anyhow::bail!(
                "{} holds {} rows, fewer than the {rows} the checkpoint covers",
                path.display(),
                kept.len()
            );
        }
        let mut me = Self::create(path, cfg, sc)?;
        for r in &kept {
            me.writer.serialize(r).context("rewriting timeseries.csv")?;
        }
        me.writer.flush().context("flushing timeseries.csv")?;
        me.rows = kept;
        me.set = set.map(|v| v.into_iter().collect());
        Ok(me)
    }

    pub fn rows(&self) -> &[Row] {
        &self.rows
    }

    /// The selected set, sorted, once it has been chosen.
    pub fn set_ids(&self) -> Option<Vec<u64>> {
        self.set.as_ref().map(|s| {
            let mut v: Vec<u64> = s.iter().copied().collect();
            v.sort_unstable();
            v
        })
    }

    pub fn flush(&mut self) -> Result<()> {
        self.writer.flush().context("flushing timeseries.csv")?;
        self.unflushed = 0;
        Ok(())
    }

    pub fn sample(&mut self, sc: &Scenario) -> Result<()> {
        let w = sc.sim.world();
        let p = &w.particles;
        let t_s = w.time - sc.vibration_start;
        let body = &w.bodies[w.sinks[sc.discharge_sink].body];
        if self.set.is_none() && t_s >= -1e-12 {
            let range = self.set_range.map(|r| [r[0] * 1e-3, r[1] * 1e-3]);
            self.set = Some(
                (0..p.len())
                    .filter(|&i| range.is_none_or(|r| p.pos.x[i] >= r[0] && p.pos.x[i] <= r[1]))
                    .map(|i| p.id[i])
                    .collect(),
            );
        }
        let (mut vx, mut set_vx, mut set_fx, mut set_n) = (0.0, 0.0, 0.0, 0usize);
        for i in 0..p.len() {
            vx += p.vel.x[i];
            if self.set.as_ref().is_some_and(|s| s.contains(&p.id[i])) {
                set_n += 1;
                set_vx += p.vel.x[i];
                // eq. 12: F_x is what the trough and other beads exert, without gravity
                set_fx += p.force.x[i] - p.mass[i] * sc.gravity.x;
            }
        }
        let n = p.len().max(1) as f64;
        let discharged = sc.discharged();
        let (pp, pw) = sc.sim.contact_counts();
        let row = Row {
            t_s,
            discharged,
            in_trough: p.len(),
            heap_height_mm: discharged as f64 * self.heap_per_bead_mm,
            trough_x_mm: body.disp.x * 1e3,
            trough_vx_mm_s: body.vel.x * 1e3,
            mean_vx_mm_s: vx / n * 1e3,
            set_count: set_n,
            set_mean_vx_mm_s: if set_n > 0 {
                set_vx / set_n as f64 * 1e3
            } else {
                0.0
            },
            set_fx_n: set_fx,
            contacts_pp: pp,
            contacts_pw: pw,
        };
        self.writer
            .serialize(row)
            .context("writing timeseries.csv")?;
        self.unflushed += 1;
        if self.unflushed >= 100 {
            self.writer.flush().context("flushing timeseries.csv")?;
            self.unflushed = 0;
        }
        self.rows.push(row);
        Ok(())
    }

    /// The row taken last, for the viewer outputs.
    pub fn last(&self) -> Option<&Row> {
        self.rows.last()
    }

    pub fn finish(mut self) -> Result<Vec<Row>> {
        self.writer.flush().context("flushing timeseries.csv")?;
        Ok(self.rows)
    }
}
