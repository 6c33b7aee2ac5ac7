//! Legacy VTK writers (ASCII `.vtk`, read by ParaView and VisIt) for beads, triangle
//! surfaces and the finned trough, in metres.
//!
//! Numbers are written in Rust's shortest round-trip exponent form (`2.5e-4`), so a file
//! read back gives the same `f64`s. Beads carry a `VERTICES` cell each, because some views
//! draw nothing for points without cells. Ids are `vtktypeuint64`, the legacy format's
//! 64-bit unsigned type. Non-finite values are refused rather than written, so every file
//! written is one a reader can load.

use std::io::Write;
use thiserror::Error;

/// Three vertices in metres.
pub type Triangle = [[f64; 3]; 3];

/// Why a VTK file was not written.
#[derive(Debug, Error)]
pub enum VtkError {
    #[error("writing VTK: {0}")]
    Io(#[from] std::io::Error),
    #[error("{what} has {got} entries for {expected} particles")]
    LengthMismatch {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("{what} of entry {index} is not finite")]
    NonFinite { what: &'static str, index: usize },
    #[error("trough parameter {name} = {value} is out of range ({why})")]
    BadTrough {
        name: &'static str,
        value: f64,
        why: &'static str,
    },
}

fn header(w: &mut impl Write, title: &str) -> std::io::Result<()> {
    // The title is one line of at most 256 characters in the legacy format.
    let title: String = title
        .chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .take(255)
        .collect();
    writeln!(w, "# vtk DataFile Version 3.0")?;
    writeln!(w, "{title}")?;
    writeln!(w, "ASCII")?;
    writeln!(w, "DATASET POLYDATA")
}

fn finite3(what: &'static str, v: &[[f64; 3]]) -> Result<(), VtkError> {
    match v.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
        Some(index) => Err(VtkError::NonFinite { what, index }),
        None => Ok(()),
    }
}

/// Beads as POLYDATA points with point data `radius`, `velocity` and `id`.
pub fn write_particles<W: Write>(
    w: &mut W,
    title: &str,
    position: &[[f64; 3]],
    radius: &[f64],
    velocity: &[[f64; 3]],
    id: &[u64],
) -> Result<(), VtkError> {
    let n = position.len();
    for (what, got) in [
        ("radius", radius.len()),
        ("velocity", velocity.len()),
        ("id", id.len()),
    ] {
        if got != n {
            return Err(VtkError::LengthMismatch {
                what,
                expected: n,
                got,
            });
        }
    }
    finite3("position", position)?;
    finite3("velocity", velocity)?;
    if let Some(index) = radius.iter().position(|r| !r.is_finite()) {
        return Err(VtkError::NonFinite {
            what: "radius",
            index,
        });
    }
    header(w, title)?;
    writeln!(w, "POINTS {n} double")?;
    for p in position {
        writeln!(w, "{:e} {:e} {:e}", p[0], p[1], p[2])?;
    }
    writeln!(w, "VERTICES {n} {}", 2 * n)?;
    for i in 0..n {
        writeln!(w, "1 {i}")?;
    }
    writeln!(w, "POINT_DATA {n}")?;
    writeln!(w, "SCALARS radius double 1")?;
    writeln!(w, "LOOKUP_TABLE default")?;
    for r in radius {
        writeln!(w, "{r:e}")?;
    }
    writeln!(w, "VECTORS velocity double")?;
    for v in velocity {
        writeln!(w, "{:e} {:e} {:e}", v[0], v[1], v[2])?;
    }
    writeln!(w, "SCALARS id vtktypeuint64 1")?;
    writeln!(w, "LOOKUP_TABLE default")?;
    for i in id {
        writeln!(w, "{i}")?;
    }
    Ok(())
}

/// A triangle surface as POLYDATA with POLYGONS, three points per triangle.
pub fn write_surface<W: Write>(
    w: &mut W,
    title: &str,
    triangles: &[Triangle],
) -> Result<(), VtkError> {
    if let Some(index) = triangles
        .iter()
        .position(|t| t.iter().flatten().any(|c| !c.is_finite()))
    {
        return Err(VtkError::NonFinite {
            what: "vertex",
            index,
        });
    }
    let n = triangles.len();
    header(w, title)?;
    writeln!(w, "POINTS {} double", 3 * n)?;
    for p in triangles.iter().flatten() {
        writeln!(w, "{:e} {:e} {:e}", p[0], p[1], p[2])?;
    }
    writeln!(w, "POLYGONS {n} {}", 4 * n)?;
    for i in 0..n {
        writeln!(w, "3 {} {} {}", 3 * i, 3 * i + 1, 3 * i + 2)?;
    }
    Ok(())
}

/// The finned trough in its own frame: x along the axis (uphill, open end at `length`),
/// y across (side walls at 0 and `width`), z up from the tooth valleys. Metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TroughSurface {
    /// The engine's trough geometry (the one the simulation runs on).
    pub trough: sim::physics::wall::Trough,
    /// The trough's current displacement along x (the drive's `A sin(2 pi f t)`).
    pub x_offset: f64,
}

/// Most teeth a trough may have; beyond this a parameter is surely wrong, and the
/// triangle list would not fit in memory.
pub const MAX_TEETH: f64 = 1e7;

/// Triangles of the trough, as `make_trough_stl.py` lays them out: the sawtooth floor
/// (valley at x = 0, a rise of h over h/tan_alpha, a drop over h/tan_beta, repeated while a
/// whole tooth fits, then flat to the length), the two side walls and the closed end wall
/// from -h to the cover height, and the cover plate; two triangles per quad.
pub fn trough_triangles(s: &TroughSurface) -> Result<Vec<Triangle>, VtkError> {
    let pos = |name, value: f64| {
        if value.is_finite() && value > 0.0 {
            Ok(value)
        } else {
            Err(VtkError::BadTrough {
                name,
                value,
                why: "must be finite and > 0",
            })
        }
    };
    let l = pos("length", s.trough.length)?;
    let w = pos("width", s.trough.width)?;
    let h = pos("asperity_height", s.trough.asperity_height)?;
    let rise = h / pos("tan_alpha", s.trough.tan_alpha)?;
    let fall = h / pos("tan_beta", s.trough.tan_beta)?;
    let top = pos("cover_height", s.trough.cover_height)?;
    if !s.x_offset.is_finite() {
        return Err(VtkError::BadTrough {
            name: "x_offset",
            value: s.x_offset,
            why: "must be finite",
        });
    }
    let period = rise + fall;
    let teeth = (l / period + 1e-9).floor();
    if !(teeth.is_finite() && teeth <= MAX_TEETH) {
        return Err(VtkError::BadTrough {
            name: "length / tooth length",
            value: l / period,
            why: "more teeth than MAX_TEETH",
        });
    }
    let teeth = teeth as usize;
    let mut profile = Vec::with_capacity(2 * teeth + 2);
    profile.push((0.0, 0.0));
    for k in 0..teeth {
        let x = k as f64 * period;
        profile.push((x + rise, h));
        profile.push((x + period, 0.0));
    }
    if (teeth as f64) * period < l - 1e-9 * period {
        profile.push((l, 0.0));
    }
    let dx = s.x_offset;
    let p = |x: f64, y: f64, z: f64| [x + dx, y, z];
    let mut out = Vec::with_capacity(2 * profile.len() + 8);
    let mut quad = |a, b, c, d| {
        out.push([a, b, c]);
        out.push([a, c, d]);
    };
    for seg in profile.windows(2) {
        let ((x0, z0), (x1, z1)) = (seg[0], seg[1]);
        quad(p(x0, 0.0, z0), p(x1, 0.0, z1), p(x1, w, z1), p(x0, w, z0));
    }
    quad(
        p(0.0, 0.0, -h),
        p(l, 0.0, -h),
        p(l, 0.0, top),
        p(0.0, 0.0, top),
    );
    quad(p(0.0, w, -h), p(0.0, w, top), p(l, w, top), p(l, w, -h));
    quad(
        p(0.0, 0.0, -h),
        p(0.0, 0.0, top),
        p(0.0, w, top),
        p(0.0, w, -h),
    );
    quad(
        p(0.0, 0.0, top),
        p(l, 0.0, top),
        p(l, w, top),
        p(0.0, w, top),
    );
    Ok(out)
}

/// Writes the trough of [`trough_triangles`] as a VTK surface.
pub fn write_trough<W: Write>(w: &mut W, title: &str, s: &TroughSurface) -> Result<(), VtkError> {
    write_surface(w, title, &trough_triangles(s)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper_mini(x_offset: f64) -> TroughSurface {
        TroughSurface {
            trough: sim::physics::wall::Trough {
                length: 0.03,
                width: 0.005,
                asperity_height: 0.3e-3,
                tan_alpha: 6.0 / 17.0,
                tan_beta: 2.0,
                cover_height: 6e-3,
            },
            x_offset,
        }
    }

    /// Counts of (points, cells, point-data entries) found by reading the text back.
    fn parse_back(text: &str) -> (usize, usize, usize) {
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "# vtk DataFile Version 3.0");
        assert_eq!(lines[2], "ASCII");
        assert_eq!(lines[3], "DATASET POLYDATA");
        let mut i = 4;
        let (mut points, mut cells, mut data) = (0, 0, 0);
        while i < lines.len() {
            let t: Vec<&str> = lines[i].split_whitespace().collect();
            let num = |k: usize| t[k].parse::<usize>().expect("count");
            match t[0] {
                "POINTS" => {
                    points = num(1);
                    for l in &lines[i + 1..i + 1 + points] {
                        let v: Vec<f64> = l
                            .split_whitespace()
                            .map(|x| x.parse().expect("float"))
                            .collect();
                        assert_eq!(v.len(), 3);
                    }
                    i += points;
                }
                "POLYGONS" | "VERTICES" => {
                    cells = num(1);
                    let mut size = 0;
                    for l in &lines[i + 1..i + 1 + cells] {
                        let v: Vec<usize> = l
                            .split_whitespace()
                            .map(|x| x.parse().expect("index"))
                            .collect();
                        assert_eq!(v[0] + 1, v.len());
                        assert!(v[1..].iter().all(|&k| k < points));
                        size += v.len();
                    }
                    assert_eq!(size, num(2));
                    i += cells;
                }
                "POINT_DATA" => data = num(1),
                _ => {}
            }
            i += 1;
        }
        (points, cells, data)
    }

    #[test]
    fn two_particles_exact_text() {
        let mut buf = Vec::new();
        write_particles(
            &mut buf,
            "beads t=0.5",
            &[[0.0, 1e-3, -2.5e-4], [0.1, 0.2, 0.3]],
            &[2.5e-4, 2.5e-4],
            &[[1.0, 0.0, -0.5], [0.0, 0.0, 0.0]],
            &[7, 123456789012],
        )
        .expect("write");
        let expected = "# vtk DataFile Version 3.0\nbeads t=0.5\nASCII\nDATASET POLYDATA\n\
            POINTS 2 double\n0e0 1e-3 -2.5e-4\n1e-1 2e-1 3e-1\n\
            VERTICES 2 4\n1 0\n1 1\n\
            POINT_DATA 2\nSCALARS radius double 1\nLOOKUP_TABLE default\n2.5e-4\n2.5e-4\n\
            VECTORS velocity double\n1e0 0e0 -5e-1\n0e0 0e0 0e0\n\
            SCALARS id vtktypeuint64 1\nLOOKUP_TABLE default\n7\n123456789012\n";
        assert_eq!(String::from_utf8(buf.clone()).expect("utf8"), expected);
        assert_eq!(parse_back(expected), (2, 2, 2));
    }

    #[test]
    fn particle_inputs_are_checked() {
        let mut buf = Vec::new();
        let e = write_particles(&mut buf, "x", &[[0.0; 3]], &[], &[[0.0; 3]], &[0])
            .expect_err("short radius");
        assert!(
            matches!(e, VtkError::LengthMismatch { what: "radius", .. }),
            "{e}"
        );
        let e = write_particles(
            &mut buf,
            "x",
            &[[0.0, f64::NAN, 0.0]],
            &[1.0],
            &[[0.0; 3]],
            &[0],
        )
        .expect_err("nan");
        assert!(
            matches!(
                e,
                VtkError::NonFinite {
                    what: "position",
                    index: 0
                }
            ),
            "{e}"
        );
        assert!(buf.is_empty(), "nothing is written before the checks pass");
    }

    #[test]
    fn mini_trough_has_the_peer_scripts_triangle_count() {
        // 30 mm of 1 mm teeth (0.85 mm rise + 0.15 mm drop): 30 teeth, 60 floor quads,
        // plus 4 wall/cover quads: 128 triangles, as make_trough_stl.py writes.
        let t = trough_triangles(&paper_mini(0.0)).expect("valid");
        assert_eq!(t.len(), 128);
        // The first rise ends at the tooth top, h/tan_alpha along.
        assert!(
            (t[0][1][0] - 0.85e-3).abs() < 1e-15 && t[0][1][2] == 0.3e-3,
            "{:?}",
            t[0]
        );
        // A 30.5 mm trough has a flat tail: 2 triangles more.
        let mut s = paper_mini(0.0);
        s.trough.length = 0.0305;
        assert_eq!(trough_triangles(&s).expect("valid").len(), 130);
        // The offset shifts every x and nothing else.
        let moved = trough_triangles(&paper_mini(2e-4)).expect("valid");
        for (a, b) in t.iter().flatten().zip(moved.iter().flatten()) {
            assert!((b[0] - a[0] - 2e-4).abs() < 1e-15 && a[1] == b[1] && a[2] == b[2]);
        }
    }

    #[test]
    fn trough_file_parses_back() {
        let mut buf = Vec::new();
        write_trough(&mut buf, "trough", &paper_mini(1e-4)).expect("write");
        let text = String::from_utf8(buf).expect("utf8");
        assert_eq!(parse_back(&text), (3 * 128, 128, 0));
    }

    #[test]
    fn bad_trough_parameters_are_errors() {
        let with = |f: fn(&mut TroughSurface)| {
            let mut s = paper_mini(0.0);
            f(&mut s);
            s
        };
        for s in [
            with(|s| s.trough.tan_alpha = 0.0),
            with(|s| s.x_offset = f64::INFINITY),
            with(|s| s.trough.asperity_height = 1e-30),
        ] {
            assert!(matches!(
                trough_triangles(&s),
                Err(VtkError::BadTrough { .. })
            ));
        }
    }
}
