//! `dotted.path=value` overrides on a TOML tree. The value is TOML (a number, a string
//! in quotes, an array); a bare word is taken as a string.

use anyhow::{bail, Result};

/// Sets `path` to `value` in the tree, creating tables on the way.
pub fn apply_override(tree: &mut toml::Table, spec: &str) -> Result<()> {
    let Some((path, raw)) = spec.split_once('=') else {
        bail!("expected KEY=VALUE, e.g. drive.amplitude_mm=0.25");
    };
    let path = path.trim();
    if path.is_empty() || path.split('.').any(|p| p.trim().is_empty()) {
        bail!("empty key in '{path}'");
    }
    let raw = raw.trim();
    let value = match toml::from_str::<toml::Table>(&format!("v = {raw}")) {
        Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(raw.into())),
        Err(_) => toml::Value::String(raw.into()),
    };
    let keys: Vec<&str> = path.split('.').map(str::trim).collect();
    let mut table = tree;
    for k in &keys[..keys.len() - 1] {
        let entry = table
            .entry(k.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        table = match entry {
            toml::Value::Table(t) => t,
            _ => bail!("'{k}' in '{path}' is not a table"),
        };
    }
    let last = keys[keys.len() - 1];
    table.insert(last.to_string(), value);
    Ok(())
}
