//! Study specs: a TOML file that names a base and its points.
//!
//! ```toml
//! name = "throughput_mini"              # optional; default: the file's stem
//! description = "..."                   # optional
//! seeds = [32452843, 15485867]          # optional: one more axis (sets run.seed)
//! id = "A{drive.amplitude_mm}_f{drive.frequency_hz}"   # optional id template
//!
//! [base]
//! config = "../mini.toml"               # relative to this file
//! set = ["time.vibration_s=5"]          # optional, on every point
//!
//! # exactly one of:
//! [grid]                                # every combination of the axes
//! drive.amplitude_mm = [0.25, 0.30, 0.35]
//! drive.frequency_hz = [40, 50]
//!
//! [[point]]                             # an explicit list (repeat the table)
//! id = "a30f50"
//! set = { drive.amplitude_mm = 0.30, drive.frequency_hz = 50 }
//!
//! [csv]                                 # one point per row
//! path = "orthogonal_L16.csv"           # relative to this file
//! columns = { e_pt = "contact.restitution_pw", mu_s = ["contact.friction_pp", "contact.friction_pw"] }
//! ```
//!
//! Keys are `--set` keys (dotted config paths); values are TOML. A CSV column whose
//! header is a dotted key sets it; `columns` maps other headers to one or more keys;
//! unmapped columns are carried into the results table as inputs (e.g. a paper's value).
//! Ids: `id` for list points; for a grid or CSV the `id` template (`{key}`, `{column}`,
//! `{seed}`), else `key=value` joined by `_` (grid) or `row<N>` (CSV). With `seeds`,
//! `_seed<N>` is appended unless the template uses `{seed}`. Unknown keys, an empty grid
//! or list, a CSV column that does not exist are refused, naming the field.
//! `table_columns = ["phi_a", "vcs_mm_per_s"]` (optional) picks the summary fields of the
//! Markdown table (results.csv has them all). `[reference]` (optional) adds a discharge curve to compare each point with
//! ([`super::table::Reference`]). `[bands]` (optional) adds one measure's seed bands
//! beside a paper's values ([`super::bands`]).

use super::table::Reference;
use super::Point;
use anyhow::{bail, Context, Result};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SpecFile {
    name: Option<String>,
    description: Option<String>,
    base: BaseFile,
    seeds: Option<Vec<u64>>,
    id: Option<String>,
    grid: Option<toml::Table>,
    point: Option<Vec<ListPoint>>,
    csv: Option<CsvFile>,
    reference: Option<ReferenceFile>,
    table_columns: Option<Vec<String>>,
    bands: Option<super::bands::Bands>,
}

/// The spec's `[base]` table. A new kind of base adds its fields here (all optional,
/// exactly one kind given) and its variant in [`Base`].
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct BaseFile {
    config: Option<PathBuf>,
    #[serde(default)]
    set: Vec<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ListPoint {
    id: String,
    #[serde(default)]
    set: toml::Table,
}

#[derive(Debug, Deserialize)]
#[serde(untagged)]
enum OneOrMany {
    One(String),
    Many(Vec<String>),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CsvFile {
    path: PathBuf,
    #[serde(default)]
    columns: BTreeMap<String, OneOrMany>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ReferenceFile {
    csv: PathBuf,
    #[serde(default)]
    windows_s: Vec<[f64; 2]>,
}

/// What a study's configs start from.
#[derive(Debug, Clone, PartialEq)]
pub enum Base {
    /// A config file (`[base] config = "..."`).
    Config { path: PathBuf },
}

impl Base {
    /// The base config as TOML text and a name for it in errors. A base of another kind
    /// (a run record with a model file) produces its config text here.
    pub fn toml_text(&self) -> Result<(String, String)> {
        match self {
            Base::Config { path } => {
                let text = std::fs::read_to_string(path)
                    .with_context(|| format!("base.config: cannot read {}", path.display()))?;
                Ok((text, path.display().to_string()))
            }
        }
    }
}

/// One point of a study before its config is made.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyPoint {
    pub id: String,
    /// `--set` overrides, in order (`key=value`, the value TOML).
    pub sets: Vec<String>,
    /// What the results table shows as this point's inputs (column, value).
    pub inputs: Vec<(String, String)>,
}

/// A loaded spec.
#[derive(Debug, Clone)]
pub struct Study {
    pub name: String,
    pub description: Option<String>,
    pub spec_path: PathBuf,
    pub base: Base,
    /// Overrides on every point (the spec's `base.set`).
    pub base_set: Vec<String>,
    pub points: Vec<StudyPoint>,
    /// The input columns of the results table, in order.
    pub input_columns: Vec<String>,
    pub reference: Option<Reference>,
    /// The summary fields the Markdown table shows (default: [`super::table::MD_MEASURES`]).
    pub table_columns: Vec<String>,
    /// Seed bands of one measure ([`super::bands`]), when the spec asks for them.
    pub bands: Option<super::bands::Bands>,
}

/// A TOML value as it reads in an id or a table cell (strings without quotes).
fn plain(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// Flattens nested tables into dotted keys (`[grid] drive.amplitude_mm = [...]` and
/// `"drive.amplitude_mm" = [...]` are the same axis).
fn flatten(prefix: &str, t: &toml::Table, out: &mut Vec<(String, toml::Value)>) {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(inner) => flatten(&key, inner, out),
            other => out.push((key, other.clone())),
        }
    }
}

fn fill_template(template: &str, values: &BTreeMap<String, String>) -> Result<String> {
    let mut out = String::new();
    let mut rest = template;
    while let Some(open) = rest.find('{') {
        out.push_str(&rest[..open]);
        let Some(close) = rest[open..].find('}') else {
            bail!("id: '{template}' has a '{{' without '}}'");
        };
        let name = &rest[open + 1..open + close];
        let Some(v) = values.get(name) else {
            let known: Vec<&str> = values.keys().map(String::as_str).collect();
            bail!(
                "id: '{{{name}}}' in '{template}' is none of {}",
                known.join(", ")
            );
        };
        out.push_str(v);
        rest = &rest[open + close + 1..];
    }
    out.push_str(rest);
    Ok(out)
}

impl Study {
    /// Reads and checks a spec file.
    pub fn load(path: &Path) -> Result<Study> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read spec {}", path.display()))?;
        Study::from_str(&text, path).with_context(|| format!("spec {}", path.display()))
    }

    /// Parses a spec; relative paths in it are taken from `path`'s folder.
    pub fn from_str(text: &str, path: &Path) -> Result<Study> {
        let f: SpecFile = toml::from_str(text).map_err(|e| anyhow::anyhow!("{e}"))?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let rel = |p: &Path| {
            if p.is_absolute() || dir.as_os_str().is_empty() {
                p.to_path_buf()
            } else {
                dir.join(p)
            }
        };
        let base = match &f.base.config {
            Some(c) => Base::Config { path: rel(c) },
            None => bail!("base: give `config` (the path of a config file)"),
        };
        let name = match f.name {
            Some(n) => n,
            None => path
                .file_stem()
                .map_or("sweep".into(), |s| s.to_string_lossy().into_owned()),
        };
        if let Some(s) = &f.seeds {
            if s.is_empty() {
                bail!("seeds: an empty list (leave `seeds` out to keep the base's seed)");
            }
        }
        let kinds = [
            ("[grid]", f.grid.is_some()),
            ("[[point]]", f.point.is_some()),
            ("[csv]", f.csv.is_some()),
        ];
        let given: Vec<&str> = kinds.iter().filter(|k| k.1).map(|k| k.0).collect();
        if given.len() != 1 {
            bail!(
                "give exactly one of [grid], [[point]], [csv] (found {})",
                if given.is_empty() {
                    "none".to_string()
                } else {
                    given.join(", ")
                }
            );
        }
        let template = f.id.as_deref();
        let (mut points, mut input_columns, per_row): (Vec<PointDraft>, Vec<String>, bool) =
            if let Some(g) = &f.grid {
                let (p, c) = grid_points(g)?;
                (p, c, true)
            } else if let Some(list) = &f.point {
                if template.is_some() {
                    bail!(
                        "id: a template is for [grid] and [csv]; list points give their own `id`"
                    );
                }
                let (p, c) = list_points(list)?;
                (p, c, false)
            } else if let Some(c) = &f.csv {
                let (p, cols) = csv_points(c, &rel(&c.path))?;
                (p, cols, true)
            } else {
                bail!("no points");
            };
        // ids and seeds
        let mut out = Vec::new();
        let seeds: Vec<Option<u64>> = match &f.seeds {
            Some(s) => s.iter().map(|&x| Some(x)).collect(),
            None => vec![None],
        };
        if f.seeds.is_some() {
            input_columns.push("run.seed".into());
        }
        for d in points.drain(..) {
            for seed in &seeds {
                let mut values = d.template_values.clone();
                if let Some(s) = seed {
                    values.insert("seed".into(), s.to_string());
                }
                let mut id = match (template, per_row) {
                    (Some(t), true) => fill_template(t, &values)?,
                    _ => d.default_id.clone(),
                };
                let uses_seed = template.is_some_and(|t| t.contains("{seed}"));
                let mut sets = d.sets.clone();
                let mut inputs = d.inputs.clone();
                if let Some(s) = seed {
                    if !uses_seed {
                        id = format!("{id}_seed{s}");
                    }
                    sets.push(format!("run.seed={s}"));
                    inputs.push(("run.seed".into(), s.to_string()));
                }
                super::check_id(&id)?;
                out.push(StudyPoint { id, sets, inputs });
            }
        }
        super::check_ids(out.iter().map(|p| p.id.as_str()))?;
        let reference = match &f.reference {
            Some(r) => Some(Reference::load(&rel(&r.csv), &r.windows_s).context("reference")?),
            None => None,
        };
        if let Some(b) = &f.bands {
            b.check(&input_columns)?;
        }
        Ok(Study {
            bands: f.bands,
            name,
            description: f.description,
            spec_path: path.to_path_buf(),
            base,
            base_set: f.base.set,
            points: out,
            input_columns,
            reference,
            table_columns: f.table_columns.unwrap_or_else(|| {
                super::table::MD_MEASURES
                    .iter()
                    .map(|s| s.to_string())
                    .collect()
            }),
        })
    }

    /// Each point's effective config: the base, then the spec's `base.set`, then `extra`
    /// (the command line's `--set`), then the point's own overrides. Every refused point
    /// is named in one error.
    pub fn configs(&self, extra: &[String]) -> Result<Vec<Point>> {
        let (text, origin) = self.base.toml_text()?;
        let mut points = Vec::new();
        let mut refused = Vec::new();
        for p in &self.points {
            let mut o: Vec<String> = self.base_set.clone();
            o.extend(extra.iter().cloned());
            o.extend(p.sets.iter().cloned());
            match crate::config::from_str(&text, &format!("base {origin}"), &o) {
                Ok(config) => points.push(Point {
                    id: p.id.clone(),
                    config,
                }),
                Err(e) => refused.push(format!("point {} ({}): {e:#}", p.id, p.sets.join(" "))),
            }
        }
        if !refused.is_empty() {
            bail!(
                "{} of {} points refused, nothing run:\n  {}",
                refused.len(),
                self.points.len(),
                refused.join("\n  ")
            );
        }
        Ok(points)
    }
}

/// A point before seeds: overrides, table inputs, values for the id template.
#[derive(Debug, Clone)]
struct PointDraft {
    default_id: String,
    sets: Vec<String>,
    inputs: Vec<(String, String)>,
    template_values: BTreeMap<String, String>,
}

fn grid_points(g: &toml::Table) -> Result<(Vec<PointDraft>, Vec<String>)> {
    let mut axes = Vec::new();
    flatten("", g, &mut axes);
    if axes.is_empty() {
        bail!("grid: no axes (an empty grid); give e.g. drive.amplitude_mm = [0.25, 0.30]");
    }
    let mut lists = Vec::new();
    for (k, v) in &axes {
        match v {
            toml::Value::Array(a) if !a.is_empty() => lists.push((k.clone(), a.clone())),
            toml::Value::Array(_) => bail!("grid.{k}: an empty list of values"),
            _ => bail!("grid.{k}: a grid axis is a list of values, e.g. [0.25, 0.30]"),
        }
    }
    let mut drafts = vec![PointDraft {
        default_id: String::new(),
        sets: Vec::new(),
        inputs: Vec::new(),
        template_values: BTreeMap::new(),
    }];
    for (k, values) in &lists {
        let last = k.rsplit('.').next().unwrap_or(k);
        let mut next = Vec::new();
        for d in &drafts {
            for v in values {
                let mut e = d.clone();
                let shown = plain(v);
                if !e.default_id.is_empty() {
                    e.default_id.push('_');
                }
                e.default_id.push_str(&format!("{last}={shown}"));
                e.sets.push(format!("{k}={v}"));
                e.inputs.push((k.clone(), shown.clone()));
                e.template_values.insert(k.clone(), shown);
                next.push(e);
            }
        }
        drafts = next;
    }
    Ok((drafts, lists.into_iter().map(|l| l.0).collect()))
}

fn list_points(list: &[ListPoint]) -> Result<(Vec<PointDraft>, Vec<String>)> {
    if list.is_empty() {
        bail!("point: an empty list");
    }
    let mut columns: Vec<String> = Vec::new();
    let mut drafts = Vec::new();
    for p in list {
        let mut sets = Vec::new();
        flatten("", &p.set, &mut sets);
        let mut d = PointDraft {
            default_id: p.id.clone(),
            sets: Vec::new(),
            inputs: Vec::new(),
            template_values: BTreeMap::new(),
        };
        for (k, v) in sets {
            if !columns.contains(&k) {
                columns.push(k.clone());
            }
            d.sets.push(format!("{k}={v}"));
            d.inputs.push((k, plain(&v)));
        }
        drafts.push(d);
    }
    Ok((drafts, columns))
}

fn csv_points(c: &CsvFile, path: &Path) -> Result<(Vec<PointDraft>, Vec<String>)> {
    let mut r = csv::Reader::from_path(path)
        .with_context(|| format!("csv.path: cannot read {}", path.display()))?;
    let headers: Vec<String> = r
        .headers()
        .with_context(|| format!("{}: no header line", path.display()))?
        .iter()
        .map(|h| h.trim().to_string())
        .collect();
    for col in c.columns.keys() {
        if !headers.contains(col) {
            bail!(
                "csv.columns.{col}: {} has no column '{col}' (its columns: {})",
                path.display(),
                headers.join(", ")
            );
        }
    }
    let keys_of = |h: &str| -> Vec<String> {
        match c.columns.get(h) {
            Some(OneOrMany::One(k)) => vec![k.clone()],
            Some(OneOrMany::Many(ks)) => ks.clone(),
            None if h.contains('.') => vec![h.to_string()],
            None => Vec::new(),
        }
    };
    let mut drafts = Vec::new();
    for (n, rec) in r.records().enumerate() {
        let line = n + 2;
        let rec = rec.with_context(|| format!("{}:{line}", path.display()))?;
        let mut d = PointDraft {
            default_id: format!("row{}", n + 1),
            sets: Vec::new(),
            inputs: Vec::new(),
            template_values: BTreeMap::new(),
        };
        for (h, cell) in headers.iter().zip(rec.iter()) {
            let cell = cell.trim();
            for k in keys_of(h) {
                if cell.is_empty() {
                    bail!("{}:{line}: column '{h}' is empty", path.display());
                }
                d.sets.push(format!("{k}={cell}"));
            }
            d.inputs.push((h.clone(), cell.to_string()));
            d.template_values.insert(h.clone(), cell.to_string());
        }
        drafts.push(d);
    }
    if drafts.is_empty() {
        bail!("{}: no rows (an empty list of points)", path.display());
    }
    Ok((drafts, headers))
}
