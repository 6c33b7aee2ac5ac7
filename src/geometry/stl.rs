//! STL reader, ASCII and binary, told apart by content.
//!
//! STL has no units, so the caller gives the factor that turns file coordinates into
//! metres (1 for the peer's `make_trough_stl.py`, 1e-3 for a CAD export in millimetres).
//! Facet normals are read past and not kept: the engine takes a triangle's side from its
//! vertex order, and exporters often write zero or stale normals.
//!
//! A file is binary when it is at least 84 bytes long and its length is exactly
//! `84 + 50 * count` for the count in bytes 80..84; otherwise it is ASCII when it begins
//! with `solid`, and binary (and then wrong in size) when not. Some binary exporters begin
//! the header with `solid`, which is why the size is checked first.

use std::path::{Path, PathBuf};
use thiserror::Error;

/// Three vertices, in file order, scaled to metres.
pub type Triangle = [[f64; 3]; 3];

/// Why an STL file could not be read.
#[derive(Debug, Error)]
pub enum StlError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("scale factor {0} must be finite and > 0")]
    BadScale(f64),
    #[error("line {line}: expected {expected}, found `{found}`")]
    Unexpected {
        line: usize,
        expected: &'static str,
        found: String,
    },
    #[error("line {line}: `{token}` is not a number")]
    BadNumber { line: usize, token: String },
    #[error("line {line}: vertex coordinate is not finite")]
    NonFiniteAscii { line: usize },
    #[error("line {line}: a facet loop has {count} vertices, not 3")]
    VertexCount { line: usize, count: usize },
    #[error("truncated ASCII STL: the file ends at line {line} inside {inside}")]
    Truncated { line: usize, inside: &'static str },
    #[error("binary STL of {len} bytes is shorter than its 84-byte header")]
    TooShort { len: usize },
    #[error("binary STL says {count} triangles, which take {expected} bytes, but has {actual}")]
    SizeMismatch {
        count: u32,
        expected: u64,
        actual: usize,
    },
    #[error("triangle {index}: vertex coordinate is not finite")]
    NonFiniteBinary { index: usize },
}

/// Reads an STL file from `path`, multiplying coordinates by `scale`.
pub fn read_stl(path: &Path, scale: f64) -> Result<Vec<Triangle>, StlError> {
    let bytes = std::fs::read(path).map_err(|source| StlError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_stl(&bytes, scale)
}

/// Parses STL bytes of either kind (see the module docs for how they are told apart).
pub fn parse_stl(bytes: &[u8], scale: f64) -> Result<Vec<Triangle>, StlError> {
    if is_binary(bytes) {
        return parse_binary(bytes, scale);
    }
    let text = String::from_utf8_lossy(bytes);
    if text.trim_start().starts_with("solid") {
        parse_ascii(&text, scale)
    } else {
        parse_binary(bytes, scale)
    }
}

fn is_binary(bytes: &[u8]) -> bool {
    match binary_count(bytes) {
        Some(count) => 84 + 50 * u64::from(count) == bytes.len() as u64,
        None => false,
    }
}

fn binary_count(bytes: &[u8]) -> Option<u32> {
    let b = bytes.get(80..84)?;
    Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
}

fn check_scale(scale: f64) -> Result<f64, StlError> {
    if scale.is_finite() && scale > 0.0 {
        Ok(scale)
    } else {
        Err(StlError::BadScale(scale))
    }
}

/// Parses a binary STL.
pub fn parse_binary(bytes: &[u8], scale: f64) -> Result<Vec<Triangle>, StlError> {
    let scale = check_scale(scale)?;
    let count = binary_count(bytes).ok_or(StlError::TooShort { len: bytes.len() })?;
    let expected = 84 + 50 * u64::from(count);
    if expected != bytes.len() as u64 {
        return Err(StlError::SizeMismatch {
            count,
            expected,
            actual: bytes.len(),
        });
    }
    let mut out = Vec::with_capacity(count as usize);
    for (index, rec) in bytes[84..].chunks_exact(50).enumerate() {
        let mut tri = [[0.0; 3]; 3];
        for (v, vertex) in tri.iter_mut().enumerate() {
            for (c, coord) in vertex.iter_mut().enumerate() {
                // Bytes 0..12 are the normal; vertices follow, three f32 each.
                let at = 12 + 12 * v + 4 * c;
                let raw = f32::from_le_bytes([rec[at], rec[at + 1], rec[at + 2], rec[at + 3]]);
                if !raw.is_finite() {
                    return Err(StlError::NonFiniteBinary { index });
                }
                *coord = f64::from(raw) * scale;
            }
        }
        out.push(tri);
    }
    Ok(out)
}

#[derive(Clone, Copy)]
enum State {
    Start,
    Solid,
    Facet,
    Loop(usize),
    EndLoop,
    Done,
}

/// Parses an ASCII STL (one or more `solid ... endsolid` blocks).
pub fn parse_ascii(text: &str, scale: f64) -> Result<Vec<Triangle>, StlError> {
    let scale = check_scale(scale)?;
    let mut out = Vec::new();
    let mut state = State::Start;
    let mut tri = [[0.0; 3]; 3];
    let mut last_line = 0;
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        last_line = line;
        let mut tokens = raw.split_whitespace();
        let Some(word) = tokens.next() else {
            continue;
        };
        let unexpected = |expected| StlError::Unexpected {
            line,
            expected,
            found: raw.trim().chars().take(60).collect(),
        };
        state = match (state, word) {
            (State::Start | State::Done, "solid") => State::Solid,
            (State::Start | State::Done, _) => return Err(unexpected("`solid`")),
            (State::Solid, "facet") => State::Facet,
            (State::Solid, "endsolid") => State::Done,
            (State::Solid, _) => return Err(unexpected("`facet` or `endsolid`")),
            (State::Facet, "outer") if tokens.next() == Some("loop") => State::Loop(0),
            (State::Facet, _) => return Err(unexpected("`outer loop`")),
            (State::Loop(n), "vertex") => {
                if n >= 3 {
                    return Err(StlError::VertexCount { line, count: n + 1 });
                }
                tri[n] = vertex(line, &mut tokens, scale)?;
                State::Loop(n + 1)
            }
            (State::Loop(3), "endloop") => State::EndLoop,
            (State::Loop(n), "endloop") => {
                return Err(StlError::VertexCount { line, count: n });
            }
            (State::Loop(_), _) => return Err(unexpected("`vertex` or `endloop`")),
            (State::EndLoop, "endfacet") => {
                out.push(tri);
                State::Solid
            }
            (State::EndLoop, _) => return Err(unexpected("`endfacet`")),
        };
    }
    let inside = match state {
        State::Done => return Ok(out),
        State::Start => "an empty file",
        State::Solid => "a solid (no `endsolid`)",
        State::Facet | State::Loop(_) | State::EndLoop => "a facet",
    };
    Err(StlError::Truncated {
        line: last_line,
        inside,
    })
}

fn vertex<'a>(
    line: usize,
    tokens: &mut impl Iterator<Item = &'a str>,
    scale: f64,
) -> Result<[f64; 3], StlError> {
    let mut v = [0.0; 3];
    for c in &mut v {
        let token = tokens.next().ok_or(StlError::Unexpected {
            line,
            expected: "three vertex coordinates",
            found: "end of line".to_string(),
        })?;
        let x: f64 = token.parse().map_err(|_| StlError::BadNumber {
            line,
            token: token.chars().take(40).collect(),
        })?;
        if !x.is_finite() {
            return Err(StlError::NonFiniteAscii { line });
        }
        *c = x * scale;
    }
    if let Some(extra) = tokens.next() {
        return Err(StlError::Unexpected {
            line,
            expected: "end of line after three coordinates",
            found: extra.chars().take(40).collect(),
        });
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    const ASCII: &str = "solid two\n\
        facet normal 0 0 1\n outer loop\n  vertex 0 0 0\n  vertex 1 0 0\n  vertex 1 1 0\n \
        endloop\nendfacet\n\
        facet normal 0 0 1\n outer loop\n  vertex 0 0 0\n  vertex 1.0e0 1 0\n  vertex 0 1 0.5\n \
        endloop\nendfacet\nendsolid two\n";

    fn expected(scale: f64) -> Vec<Triangle> {
        let t: Vec<Triangle> = vec![
            [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]],
            [[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.5]],
        ];
        t.into_iter()
            .map(|tri| tri.map(|v| v.map(|c| c * scale)))
            .collect()
    }

    fn binary(tris: &[Triangle], header: &[u8]) -> Vec<u8> {
        let mut b = vec![0u8; 80];
        b[..header.len()].copy_from_slice(header);
        b.extend_from_slice(&(tris.len() as u32).to_le_bytes());
        for tri in tris {
            b.extend_from_slice(&[0u8; 12]);
            for v in tri {
                for c in v {
                    b.extend_from_slice(&(*c as f32).to_le_bytes());
                }
            }
            b.extend_from_slice(&[0u8; 2]);
        }
        b
    }

    #[test]
    fn ascii_solid_is_read_and_scaled() {
        let t = parse_stl(ASCII.as_bytes(), 1e-3).expect("valid");
        // Exact: 1e-3 times small integers and 0.5.
        assert_eq!(t, expected(1e-3));
    }

    #[test]
    fn binary_solid_is_read_even_with_a_solid_header() {
        let b = binary(&expected(1.0), b"binary");
        assert_eq!(parse_stl(&b, 2.0).expect("valid"), expected(2.0));
        let b = binary(&expected(1.0), b"solid but binary");
        assert_eq!(parse_stl(&b, 1.0).expect("valid"), expected(1.0));
    }

    #[test]
    fn file_on_disk_round_trips() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("t.stl");
        std::fs::write(&p, ASCII).expect("write");
        assert_eq!(read_stl(&p, 1.0).expect("valid").len(), 2);
        let missing = read_stl(&dir.path().join("none.stl"), 1.0).expect_err("missing");
        assert!(matches!(missing, StlError::Io { .. }), "{missing}");
    }

    #[test]
    fn truncated_ascii_names_the_line() {
        let cut: String = ASCII.lines().take(10).collect::<Vec<_>>().join("\n");
        let e = parse_stl(cut.as_bytes(), 1.0).expect_err("truncated");
        assert!(
            matches!(
                e,
                StlError::Truncated {
                    line: 10,
                    inside: "a facet"
                }
            ),
            "{e}"
        );
        let no_end = ASCII.replace("endsolid two\n", "");
        let e = parse_stl(no_end.as_bytes(), 1.0).expect_err("truncated");
        assert!(matches!(e, StlError::Truncated { line: 15, .. }), "{e}");
        let e = parse_ascii("", 1.0).expect_err("empty");
        assert!(matches!(e, StlError::Truncated { .. }), "{e}");
    }

    #[test]
    fn bad_numbers_and_nan_in_ascii_name_the_line() {
        let bad = ASCII.replace("vertex 1 0 0", "vertex 1 0x 0");
        let e = parse_stl(bad.as_bytes(), 1.0).expect_err("bad number");
        assert!(
            matches!(e, StlError::BadNumber { line: 5, ref token } if token == "0x"),
            "{e}"
        );
        let nan = ASCII.replace("vertex 1 0 0", "vertex 1 NaN 0");
        let e = parse_stl(nan.as_bytes(), 1.0).expect_err("nan");
        assert!(matches!(e, StlError::NonFiniteAscii { line: 5 }), "{e}");
        let short = ASCII.replace("vertex 1 0 0", "vertex 1 0");
        let e = parse_stl(short.as_bytes(), 1.0).expect_err("short");
        assert!(matches!(e, StlError::Unexpected { line: 5, .. }), "{e}");
        let two = ASCII.replacen("  vertex 1 1 0\n", "", 1);
        let e = parse_stl(two.as_bytes(), 1.0).expect_err("two vertices");
        assert!(
            matches!(e, StlError::VertexCount { line: 6, count: 2 }),
            "{e}"
        );
        let garbage = ASCII.replace("endfacet", "endfacet oops\nwhat");
        let e = parse_stl(garbage.as_bytes(), 1.0).expect_err("garbage");
        assert!(matches!(e, StlError::Unexpected { line: 9, .. }), "{e}");
    }

    #[test]
    fn malformed_binary_is_an_error() {
        let good = binary(&expected(1.0), b"bin");
        let e = parse_stl(&good[..good.len() - 1], 1.0).expect_err("cut");
        assert!(
            matches!(
                e,
                StlError::SizeMismatch {
                    count: 2,
                    expected: 184,
                    actual: 183
                }
            ),
            "{e}"
        );
        let e = parse_stl(&good[..40], 1.0).expect_err("short");
        assert!(matches!(e, StlError::TooShort { len: 40 }), "{e}");
        // A huge count must not allocate or overflow.
        let mut huge = good.clone();
        huge[80..84].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(matches!(
            parse_stl(&huge, 1.0),
            Err(StlError::SizeMismatch { .. })
        ));
        let mut nan = good.clone();
        // Triangle 1, vertex 2, y.
        let at = 84 + 50 + 12 + 24 + 4;
        nan[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
        let e = parse_stl(&nan, 1.0).expect_err("nan");
        assert!(matches!(e, StlError::NonFiniteBinary { index: 1 }), "{e}");
        assert!(matches!(parse_stl(&good, 0.0), Err(StlError::BadScale(_))));
    }
}
