//! Reading and validating a run folder against `vibrotwin-run/1`.
//!
//! Every error names the file and, where it applies, the line and the field. Gaps in the
//! sampled series are found and reported, never interpolated over: a gap is a step in
//! time larger than `GAP_FACTOR` times the series' median step, plus any `gap` events
//! the bench itself wrote.
//!
//! Every row ends with a newline; the writer writes whole rows only, but a writer killed
//! in the middle of a `write` (SIGKILL can cut one short) leaves the file's last line
//! without its newline, perhaps cut inside a number. Such a last line is incomplete: it
//! is left out and reported ([`Torn`]), never read as a row.

use std::path::{Path, PathBuf};

use super::run_toml::RunToml;

/// A time step this many times the median step counts as a gap.
pub const GAP_FACTOR: f64 = 3.0;

#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("{path}: cannot read: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    File { path: PathBuf, message: String },
    #[error("{path}: field `{field}`: {message}")]
    Field {
        path: PathBuf,
        field: String,
        message: String,
    },
    #[error("{path}:{line}: column `{field}`: {message}")]
    Line {
        path: PathBuf,
        line: u64,
        field: String,
        message: String,
    },
}

/// A hole in a sampled series (or one the bench reported in `events.csv`).
#[derive(Debug, Clone, PartialEq)]
pub struct Gap {
    pub file: &'static str,
    /// Line of the first sample after the gap (1 = header); 0 for reported gaps.
    pub line: u64,
    pub from_s: f64,
    pub to_s: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    pub t_s: f64,
    pub kind: String,
    pub detail: String,
}

/// A file's last line left out because it has no newline: the tail of a writer that
/// was killed mid-row.
#[derive(Debug, Clone, PartialEq)]
pub struct Torn {
    pub file: &'static str,
    pub line: u64,
    /// What the line held (as text, lossily if it was cut inside a character).
    pub text: String,
}

/// A validated run.
#[derive(Debug, Clone)]
pub struct RunRecord {
    pub dir: PathBuf,
    pub run: RunToml,
    pub displacement: Vec<(f64, f64)>,
    pub heap: Vec<(f64, f64)>,
    pub events: Vec<Event>,
    /// Whether the folder has an `events.csv` (the format lets it be left out).
    pub events_file: bool,
    pub gaps: Vec<Gap>,
    /// Last lines left out for want of a newline (at most one a file).
    pub torn: Vec<Torn>,
}

/// Reads and validates a run folder.
pub fn read_run(dir: &Path) -> Result<RunRecord, ReadError> {
    if !dir.is_dir() {
        return Err(ReadError::File {
            path: dir.to_path_buf(),
            message: "is not a run folder".into(),
        });
    }
    let run = read_run_toml(&dir.join("run.toml"))?;
    let mut torn = Vec::new();
    let mut lines = |file: &'static str| complete_lines(dir, file, &mut torn);
    let displacement = read_series(&lines("displacement.csv")?, super::DISPLACEMENT_HEADER)?;
    let heap = read_series(&lines("heap.csv")?, super::HEAP_HEADER)?;
    let events_file = dir.join("events.csv").exists();
    let events = if events_file {
        read_events(&lines("events.csv")?)?
    } else {
        Vec::new()
    };
    let mut gaps = find_gaps("displacement.csv", &displacement);
    gaps.extend(find_gaps("heap.csv", &heap));
    gaps.extend(events.iter().filter(|e| e.kind == "gap").map(|e| Gap {
        file: "events.csv",
        line: 0,
        from_s: e.t_s,
        to_s: e.t_s,
    }));
    Ok(RunRecord {
        dir: dir.to_path_buf(),
        run,
        displacement: displacement.into_iter().map(|(_, t, v)| (t, v)).collect(),
        heap: heap.into_iter().map(|(_, t, v)| (t, v)).collect(),
        events,
        events_file,
        gaps,
        torn,
    })
}

/// A CSV file of the run, read whole: its path and its complete lines.
struct Csv {
    path: PathBuf,
    bytes: Vec<u8>,
}

/// Reads `file` of the run in `dir`. A last line with no newline after it is cut off and
/// noted in `torn` (see the module's doc), unless it is the only line (a header written
/// without one).
fn complete_lines(dir: &Path, file: &'static str, torn: &mut Vec<Torn>) -> Result<Csv, ReadError> {
    let path = dir.join(file);
    let mut bytes = std::fs::read(&path).map_err(|source| ReadError::Io {
        path: path.clone(),
        source,
    })?;
    if bytes.last().is_some_and(|&b| b != b'\n') {
        if let Some(end) = bytes.iter().rposition(|&b| b == b'\n') {
            let tail = bytes.split_off(end + 1);
            let line = bytes.iter().filter(|&&b| b == b'\n').count() as u64 + 1;
            torn.push(Torn {
                file,
                line,
                text: String::from_utf8_lossy(&tail).into_owned(),
            });
        }
    }
    Ok(Csv { path, bytes })
}

fn read_run_toml(path: &Path) -> Result<RunToml, ReadError> {
    let text = std::fs::read_to_string(path).map_err(|source| ReadError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    // Check the version first so that a future format gets the right complaint.
    let raw: toml::Value = toml::from_str(&text).map_err(|e| ReadError::File {
        path: path.to_path_buf(),
        message: e.to_string().trim_end().to_string(),
    })?;
    match raw.get("format").and_then(|v| v.as_str()) {
        Some(super::FORMAT) => {}
        Some(other) => {
            return Err(ReadError::Field {
                path: path.to_path_buf(),
                field: "format".into(),
                message: format!(
                    "is \"{other}\"; this reader accepts exactly \"{}\"",
                    super::FORMAT
                ),
            })
        }
        None => {
            return Err(ReadError::Field {
                path: path.to_path_buf(),
                field: "format".into(),
                message: format!("missing; expected \"{}\"", super::FORMAT),
            })
        }
    }
    let run: RunToml = toml::from_str(&text).map_err(|e| ReadError::File {
        path: path.to_path_buf(),
        message: e.to_string().trim_end().to_string(),
    })?;
    run.check().map_err(|(field, message)| ReadError::Field {
        path: path.to_path_buf(),
        field,
        message,
    })?;
    Ok(run)
}

/// Reads a two-column numeric series with its exact header; rows are (line, t, value).
fn read_series(csv: &Csv, header: [&str; 2]) -> Result<Vec<(u64, f64, f64)>, ReadError> {
    let path = &csv.path;
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .from_reader(&csv.bytes[..]);
    check_header(path, &mut rdr, &header)?;
    let mut rows = Vec::new();
    let mut prev_t = f64::NEG_INFINITY;
    for rec in rdr.records() {
        let rec = rec.map_err(|e| csv_err(path, &e))?;
        let line = rec.position().map_or(0, |p| p.line());
        if rec.len() != 2 {
            return Err(ReadError::Line {
                path: path.to_path_buf(),
                line,
                field: header[0].into(),
                message: format!("expected 2 columns, found {}", rec.len()),
            });
        }
        let t = number(path, line, header[0], &rec[0])?;
        let v = number(path, line, header[1], &rec[1])?;
        if t <= prev_t {
            return Err(ReadError::Line {
                path: path.to_path_buf(),
                line,
                field: header[0].into(),
                message: format!("time {t} does not increase (previous row: {prev_t})"),
            });
        }
        prev_t = t;
        rows.push((line, t, v));
    }
    Ok(rows)
}

fn read_events(csv: &Csv) -> Result<Vec<Event>, ReadError> {
    let path = &csv.path;
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .from_reader(&csv.bytes[..]);
    check_header(path, &mut rdr, &super::EVENTS_HEADER)?;
    let mut out = Vec::new();
    let mut prev_t = f64::NEG_INFINITY;
    for rec in rdr.records() {
        let rec = rec.map_err(|e| csv_err(path, &e))?;
        let line = rec.position().map_or(0, |p| p.line());
        if rec.len() != 3 {
            return Err(ReadError::Line {
                path: path.to_path_buf(),
                line,
                field: "kind".into(),
                message: format!("expected 3 columns, found {}", rec.len()),
            });
        }
        let t_s = number(path, line, "t_s", &rec[0])?;
        if t_s < prev_t {
            return Err(ReadError::Line {
                path: path.to_path_buf(),
                line,
                field: "t_s".into(),
                message: format!("time {t_s} goes backwards (previous row: {prev_t})"),
            });
        }
        prev_t = t_s;
        if rec[1].trim().is_empty() {
            return Err(ReadError::Line {
                path: path.to_path_buf(),
                line,
                field: "kind".into(),
                message: "is empty".into(),
            });
        }
        out.push(Event {
            t_s,
            kind: rec[1].to_string(),
            detail: rec[2].to_string(),
        });
    }
    Ok(out)
}

fn check_header<R: std::io::Read>(
    path: &Path,
    rdr: &mut csv::Reader<R>,
    want: &[&str],
) -> Result<(), ReadError> {
    let got = rdr.headers().map_err(|e| csv_err(path, &e))?;
    let got: Vec<&str> = got.iter().map(str::trim).collect();
    if got != want {
        return Err(ReadError::Line {
            path: path.to_path_buf(),
            line: 1,
            field: "header".into(),
            message: format!("is `{}`, expected `{}`", got.join(","), want.join(",")),
        });
    }
    Ok(())
}

fn number(path: &Path, line: u64, field: &str, s: &str) -> Result<f64, ReadError> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(ReadError::Line {
            path: path.to_path_buf(),
            line,
            field: field.into(),
            message: format!("`{s}` is not a finite number"),
        }),
    }
}

fn csv_err(path: &Path, e: &csv::Error) -> ReadError {
    let line = e.position().map_or(0, |p| p.line());
    ReadError::Line {
        path: path.to_path_buf(),
        line,
        field: "-".into(),
        message: e.to_string(),
    }
}

fn find_gaps(file: &'static str, rows: &[(u64, f64, f64)]) -> Vec<Gap> {
    if rows.len() < 3 {
        return Vec::new();
    }
    let mut steps: Vec<f64> = rows.windows(2).map(|w| w[1].1 - w[0].1).collect();
    let mid = steps.len() / 2;
    let median = *steps.select_nth_unstable_by(mid, f64::total_cmp).1;
    rows.windows(2)
        .filter(|w| w[1].1 - w[0].1 > GAP_FACTOR * median)
        .map(|w| Gap {
            file,
            line: w[1].0,
            from_s: w[0].1,
            to_s: w[1].1,
        })
        .collect()
}
