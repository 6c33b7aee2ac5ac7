//! The wall-motion file the twin hands the engine: `t_s,x_mm,v_mm_s,a_mm_s2`, time from
//! the drive's start, the trough's position along its axis, its velocity and its
//! acceleration, at the nodes of the reconstruction (`drive.motion_csv` in a config).
//! The engine moves the trough by position and velocity; the acceleration is there for
//! people (plots, checks). Written here and read here, so its format lives in one place.

use anyhow::{bail, Context, Result};
use std::io::Write;
use std::path::Path;

/// The file's header.
pub const HEADER: [&str; 4] = ["t_s", "x_mm", "v_mm_s", "a_mm_s2"];

/// Nodes of a motion in SI units: times (s), positions (m), velocities (m/s),
/// accelerations (m/s^2).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MotionNodes {
    pub t: Vec<f64>,
    pub x: Vec<f64>,
    pub v: Vec<f64>,
    pub a: Vec<f64>,
}

/// Writes the nodes (converted to mm) in the shortest form that reads back as the same
/// mm value, so the only change on the way back is the conversion's last-bit rounding.
pub fn write(path: &Path, m: &MotionNodes) -> Result<()> {
    let mut out = String::with_capacity(m.t.len() * 48);
    out.push_str(&HEADER.join(","));
    out.push('\n');
    for k in 0..m.t.len() {
        out.push_str(&format!(
            "{:e},{:e},{:e},{:e}\n",
            m.t[k],
            m.x[k] * 1e3,
            m.v[k] * 1e3,
            m.a[k] * 1e3
        ));
    }
    let tmp = path.with_extension("csv.part");
    let mut f =
        std::fs::File::create(&tmp).with_context(|| format!("cannot write {}", tmp.display()))?;
    f.write_all(out.as_bytes())
        .and_then(|_| f.sync_all())
        .with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

/// Reads a motion file; every error names the file, the line and the column.
pub fn read(path: &Path) -> Result<MotionNodes> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .from_reader(&bytes[..]);
    let got = rdr
        .headers()
        .with_context(|| format!("{}: cannot read the header", path.display()))?;
    let got: Vec<&str> = got.iter().map(str::trim).collect();
    if got != HEADER {
        bail!(
            "{}:1: header is `{}`, expected `{}`",
            path.display(),
            got.join(","),
            HEADER.join(",")
        );
    }
    let mut m = MotionNodes::default();
    for rec in rdr.records() {
        let rec = rec.with_context(|| format!("{}: cannot read a row", path.display()))?;
        let line = rec.position().map_or(0, |p| p.line());
        if rec.len() != HEADER.len() {
            bail!(
                "{}:{line}: expected 4 columns, found {}",
                path.display(),
                rec.len()
            );
        }
        let mut vals = [0.0; 4];
        for (c, v) in vals.iter_mut().enumerate() {
            *v = match rec[c].trim().parse::<f64>() {
                Ok(v) if v.is_finite() => v,
                _ => bail!(
                    "{}:{line}: column `{}`: `{}` is not a finite number",
                    path.display(),
                    HEADER[c],
                    &rec[c]
                ),
            };
        }
        if m.t.last().is_some_and(|&last| vals[0] <= last) {
            bail!(
                "{}:{line}: column `t_s`: time {} does not increase",
                path.display(),
                vals[0]
            );
        }
        m.t.push(vals[0]);
        m.x.push(vals[1] * 1e-3);
        m.v.push(vals[2] * 1e-3);
        m.a.push(vals[3] * 1e-3);
    }
    if m.t.len() < 2 {
        bail!("{}: needs at least two rows of motion", path.display());
    }
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn written_nodes_read_back_within_one_rounding() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("m.csv");
        let m = MotionNodes {
            t: vec![0.0, 1e-4, 2e-4],
            x: vec![0.0, 9.42e-6 / 3.0, 1.7e-5],
            v: vec![0.0942, 0.0941, -1.0 / 3.0],
            a: vec![29.6, -29.6, 1e-3],
        };
        write(&p, &m).expect("write");
        let back = read(&p).expect("read");
        assert_eq!(back.t, m.t);
        let close = |a: &[f64], b: &[f64]| {
            a.iter()
                .zip(b)
                .all(|(a, b)| (a - b).abs() <= 2.0 * f64::EPSILON * b.abs())
        };
        assert!(
            close(&back.x, &m.x) && close(&back.v, &m.v) && close(&back.a, &m.a),
            "{back:?}"
        );
    }

    #[test]
    fn bad_rows_are_named_by_line_and_column() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("m.csv");
        let cases = [
            ("t_s,x_mm\n0,0\n", ":1: header"),
            (
                "t_s,x_mm,v_mm_s,a_mm_s2\n0,0,0,0\n1e-4,abc,0,0\n",
                ":3: column `x_mm`",
            ),
            (
                "t_s,x_mm,v_mm_s,a_mm_s2\n0,0,0,0\n0,0,0,0\n",
                ":3: column `t_s`",
            ),
            (
                "t_s,x_mm,v_mm_s,a_mm_s2\n0,0,NaN,0\n1,0,0,0\n",
                ":2: column `v_mm_s`",
            ),
            (
                "t_s,x_mm,v_mm_s,a_mm_s2\n0,0,0,0\n1,0,0\n",
                ":3: expected 4 columns",
            ),
            ("t_s,x_mm,v_mm_s,a_mm_s2\n0,0,0,0\n", "at least two rows"),
        ];
        for (text, want) in cases {
            std::fs::write(&p, text).expect("write");
            let err = format!("{:#}", read(&p).expect_err(text));
            assert!(err.contains(want), "{text:?}: {err}");
        }
    }
}
