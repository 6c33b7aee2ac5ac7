//! Cache keys: what makes two runs the same run.
//!
//! A point's key is the SHA-256 (first 32 hex digits) of
//! - the cache layout version ([`LAYOUT`]),
//! - the engine's version: the crate version and the fingerprint of the source that
//!   determines results ([`EngineVersion`], compiled in by `build.rs`),
//! - the canonical effective config: the config as the engine sees it, serialised as
//!   JSON with sorted keys (so `50` and `50.0`, or a reordered file, give one key), less
//!   the settings that change no result: `run.threads` (results are bitwise the same on
//!   any thread count), `run.name` (a label) and the whole `[output]` table (VTK and
//!   rerun frames; the sweep writes neither); every field that names an input file
//!   ([`crate::config::input_files`]) is replaced by the SHA-256 of the file's bytes.
//!
//! The same recipe without the engine gives the *content key*, under which the cache keeps
//! the last wall time of a config across engine versions (to start long points first).

use super::fingerprint::hex;
use crate::config::{input_files, SimConfig};
use sha2::{Digest, Sha256};
use std::path::PathBuf;
use thiserror::Error;

/// Version of the cache's layout and of this key recipe; a cache of another layout is
/// refused.
pub const LAYOUT: u32 = 1;

/// Why a key could not be made.
#[derive(Debug, Error)]
pub enum KeyError {
    #[error("{field}: cannot read input file {path}")]
    Input {
        field: &'static str,
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("the config cannot be serialised: {0}")]
    Serialise(String),
}

/// Which engine made a result: the crate version and the source fingerprint.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct EngineVersion {
    pub crate_version: String,
    /// Hex SHA-256 of the engine's sources ([`super::fingerprint::ENGINE_SOURCES`]).
    pub fingerprint: String,
}

impl EngineVersion {
    /// The engine of this binary.
    pub fn current() -> Self {
        EngineVersion {
            crate_version: env!("CARGO_PKG_VERSION").to_string(),
            fingerprint: env!("VIBROTWIN_ENGINE_FINGERPRINT").to_string(),
        }
    }

    /// The name of this engine's folder in a cache: `<crate version>-<16 hex digits>`.
    pub fn id(&self) -> String {
        let short: String = self.fingerprint.chars().take(16).collect();
        format!("{}-{short}", self.crate_version)
    }
}

/// The canonical effective config (see the module doc), as JSON text.
pub fn canonical_config(cfg: &SimConfig) -> Result<String, KeyError> {
    let mut tree = toml::Value::try_from(cfg).map_err(|e| KeyError::Serialise(e.to_string()))?;
    let toml::Value::Table(top) = &mut tree else {
        return Err(KeyError::Serialise("not a table".into()));
    };
    if let Some(toml::Value::Table(run)) = top.get_mut("run") {
        run.remove("threads");
        run.remove("name");
    }
    top.remove("output");
    for f in input_files(cfg) {
        let bytes = std::fs::read(&f.path).map_err(|source| KeyError::Input {
            field: f.field,
            path: f.path.clone(),
            source,
        })?;
        let digest = format!("sha256:{}", hex(&Sha256::digest(&bytes)));
        set_dotted(top, f.field, toml::Value::String(digest));
    }
    serde_json::to_string(&tree).map_err(|e| KeyError::Serialise(e.to_string()))
}

fn set_dotted(table: &mut toml::Table, dotted: &str, value: toml::Value) {
    let mut keys = dotted.split('.').peekable();
    let mut t = table;
    while let Some(k) = keys.next() {
        if keys.peek().is_none() {
            t.insert(k.to_string(), value);
            return;
        }
        match t.get_mut(k) {
            Some(toml::Value::Table(inner)) => t = inner,
            _ => return,
        }
    }
}

fn digest(parts: &[&str]) -> String {
    let mut h = Sha256::new();
    for p in parts {
        h.update(p.as_bytes());
        h.update([b'\n']);
    }
    hex(&h.finalize())[..32].to_string()
}

/// The key of a config's results under `engine`.
pub fn key_for(cfg: &SimConfig, engine: &EngineVersion) -> Result<String, KeyError> {
    let canonical = canonical_config(cfg)?;
    Ok(digest(&[
        "vibrotwin sweep key",
        &LAYOUT.to_string(),
        &engine.crate_version,
        &engine.fingerprint,
        &canonical,
    ]))
}

/// The key of a config without the engine (for timings kept across engine versions).
pub fn content_key(cfg: &SimConfig) -> Result<String, KeyError> {
    let canonical = canonical_config(cfg)?;
    Ok(digest(&["vibrotwin sweep content", &canonical]))
}

/// The cache key of a config's results under this binary's engine.
pub fn cache_key(config: &SimConfig) -> anyhow::Result<String> {
    Ok(key_for(config, &EngineVersion::current())?)
}
