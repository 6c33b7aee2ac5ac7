//! `vibrotwin compare`: a simulation's discharge curve beside a reference one (the peer
//! code's, or another run's), with R_c,s of both by the same rule and over given windows.

use crate::measures::rate;
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

/// Compare the discharged count over time of a run with a reference curve.
#[derive(Debug, clap::Args)]
pub struct CompareCmd {
    /// Output folder of `vibrotwin sim` (holds timeseries.csv and config.toml).
    pub run: PathBuf,
    /// Reference CSV with columns t_s,discharged (vibration time, beads out), or another
    /// run's output folder.
    #[arg(long)]
    pub reference: PathBuf,
    /// Table spacing (s).
    #[arg(long, default_value_t = 1.0)]
    pub every_s: f64,
    /// Extra fit windows, e.g. --window 6,10 (repeatable).
    #[arg(long, value_name = "T0,T1", value_parser = parse_window)]
    pub window: Vec<(f64, f64)>,
}

fn parse_window(s: &str) -> Result<(f64, f64), String> {
    let (a, b) = s.split_once(',').ok_or("expected T0,T1")?;
    let a: f64 = a.trim().parse().map_err(|e| format!("T0: {e}"))?;
    let b: f64 = b.trim().parse().map_err(|e| format!("T1: {e}"))?;
    if a.is_nan() || b.is_nan() || a >= b {
        return Err("T0 must be below T1".into());
    }
    Ok((a, b))
}

/// (vibration time, discharged) from a run folder or a reference CSV.
pub fn read_curve(path: &Path) -> Result<Vec<(f64, f64)>> {
    let file = if path.is_dir() {
        path.join("timeseries.csv")
    } else {
        path.to_path_buf()
    };
    let mut r =
        csv::Reader::from_path(&file).with_context(|| format!("cannot read {}", file.display()))?;
    let headers = r
        .headers()
        .with_context(|| format!("{}: no header", file.display()))?;
    let col = |name: &str| {
        headers
            .iter()
            .position(|h| h == name)
            .with_context(|| format!("{}: no column '{name}'", file.display()))
    };
    let (ct, cn) = (col("t_s")?, col("discharged")?);
    let mut out = Vec::new();
    for (k, rec) in r.records().enumerate() {
        let line = k + 2;
        let rec = rec.with_context(|| format!("{}:{line}", file.display()))?;
        let num = |c: usize, name: &str| -> Result<f64> {
            let v: f64 = rec.get(c).unwrap_or("").trim().parse().with_context(|| {
                format!("{}:{line}: column '{name}' is not a number", file.display())
            })?;
            if !v.is_finite() {
                bail!("{}:{line}: column '{name}' is not finite", file.display());
            }
            Ok(v)
        };
        let (t, n) = (num(ct, "t_s")?, num(cn, "discharged")?);
        if let Some(&(tp, _)) = out.last() {
            if t <= tp {
                bail!("{}:{line}: t_s = {t} does not increase", file.display());
            }
        }
        if t >= 0.0 {
            out.push((t, n));
        }
    }
    if out.len() < 2 {
        bail!(
            "{}: fewer than two samples in the vibration",
            file.display()
        );
    }
    Ok(out)
}

fn at(curve: &[(f64, f64)], t: f64) -> Option<f64> {
    if t > curve.last()?.0 + 1e-6 {
        return None;
    }
    let k = curve.partition_point(|&(s, _)| s <= t + 1e-9);
    Some(curve[k.saturating_sub(1)].1)
}

fn n_total(run: &Path) -> Result<f64> {
    let cfg = crate::config::load(&run.join("config.toml"), &[])?;
    Ok(cfg.fill.count as f64)
}

impl CompareCmd {
    pub fn run(self) -> Result<()> {
        if !self.run.is_dir() {
            bail!("{}: not a run folder", self.run.display());
        }
        let n_tot = n_total(&self.run)?;
        let a = read_curve(&self.run)?;
        let b = read_curve(&self.reference)?;
        println!("| t (s) | run | reference | difference |");
        println!("|---:|---:|---:|---:|");
        let end = a
            .last()
            .map_or(0.0, |x| x.0)
            .max(b.last().map_or(0.0, |x| x.0));
        let mut t = 0.0;
        while t <= end + 1e-9 {
            let (x, y) = (at(&a, t), at(&b, t));
            let f = |v: Option<f64>| v.map_or("-".into(), |v| format!("{v:.0}"));
            let d = match (x, y) {
                (Some(x), Some(y)) => format!("{:+.0}", x - y),
                _ => "-".into(),
            };
            println!("| {t:.2} | {} | {} | {d} |", f(x), f(y));
            t += self.every_s;
        }
        let first = |c: &[(f64, f64)]| c.iter().find(|p| p.1 > 0.0).map(|p| p.0);
        println!();
        println!(
            "first bead out: run {} s, reference {} s",
            first(&a).map_or("-".into(), |v| format!("{v:.3}")),
            first(&b).map_or("-".into(), |v| format!("{v:.3}"))
        );
        let rc = |c: &[(f64, f64)], w: Option<(f64, f64)>| -> String {
            let t: Vec<f64> = c.iter().map(|p| p.0).collect();
            let n: Vec<f64> = c.iter().map(|p| p.1).collect();
            let r = match w {
                None => rate::rate_from_count(&t, &n, n_tot, &rate::LinearRule::default()),
                Some((t0, t1)) => rate::rate_from_count_in(&t, &n, n_tot, t0, t1),
            };
            match r {
                Ok(f) => format!(
                    "{:.4} 1/s ({:.2}-{:.2} s, r {:.4})",
                    f.rate, f.fit.t_start, f.fit.t_end, f.fit.r
                ),
                Err(e) => format!("n/a ({e})"),
            }
        };
        println!(
            "R_c,s by the linear-part rule: run {} | reference {}",
            rc(&a, None),
            rc(&b, None)
        );
        for &w in &self.window {
            println!(
                "R_c,s over {:.2}-{:.2} s: run {} | reference {}",
                w.0,
                w.1,
                rc(&a, Some(w)),
                rc(&b, Some(w))
            );
        }
        if let Some(v) = steady_velocity(&self.run)? {
            println!("v_cs of the run's selected set: {v:.2} mm/s (median of v_c)");
        }
        Ok(())
    }
}

/// v_cs from a run folder's time series (the selected set's mean x-velocity).
fn steady_velocity(run: &Path) -> Result<Option<f64>> {
    use crate::measures::conveyance;
    let cfg = crate::config::load(&run.join("config.toml"), &[])?;
    let file = run.join("timeseries.csv");
    let mut r =
        csv::Reader::from_path(&file).with_context(|| format!("cannot read {}", file.display()))?;
    let (mut t, mut v) = (Vec::new(), Vec::new());
    for (k, row) in r.deserialize::<crate::measures::Row>().enumerate() {
        let row = row.with_context(|| format!("{}:{}", file.display(), k + 2))?;
        if row.t_s >= 0.0 {
            t.push(row.t_s);
            v.push(row.set_mean_vx_mm_s * 1e-3);
        }
    }
    let vcs = conveyance::displacement(&t, &v)
        .and_then(|d| conveyance::conveyance_velocity(&t, &d, cfg.drive.frequency_hz))
        .and_then(|vc| conveyance::steady_velocity(&vc, None));
    Ok(vcs.ok().map(|s| s.v_cs * 1e3))
}
