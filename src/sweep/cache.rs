//! The result cache on disk (see the module doc of [`super`] for the layout). Every
//! change is a rename of a complete folder or file, so a reader never sees half a result
//! and several processes (local workers, Slurm tasks on a shared folder) can share one
//! cache: two that finish the same key keep the first (their results are the same bits).

use super::key::{EngineVersion, LAYOUT};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use thiserror::Error;

/// Why a cache cannot be used.
#[derive(Debug, Error)]
pub enum CacheError {
    #[error(
        "cache folder {0} is not empty and is not a sweep cache (no CACHE.toml): give another \
         --cache, or an empty or new folder"
    )]
    NotACache(PathBuf),
    #[error(
        "cache folder {dir} was written with cache layout {found}, this vibrotwin writes layout \
         {expected}: its results are not mixed with this version's; give another --cache (or \
         remove the folder)"
    )]
    OtherLayout {
        dir: PathBuf,
        found: String,
        expected: u32,
    },
    #[error(
        "cache folder {dir} holds results of engine {found}, not of this engine {expected}, \
         although its name says otherwise: refused (remove the folder)"
    )]
    OtherEngine {
        dir: PathBuf,
        found: String,
        expected: String,
    },
    #[error("{path}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {msg}")]
    Bad { path: PathBuf, msg: String },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> CacheError + '_ {
    move |source| CacheError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// What the cache keeps beside a finished run's files (`point.json`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PointRecord {
    pub key: String,
    /// The id of the point that first ran it (other points with the same key share it).
    pub id: String,
    pub engine: EngineVersion,
    pub canonical_config: String,
    pub wall_s: f64,
    pub host: String,
    pub finished_unix_s: u64,
}

#[derive(Debug, Serialize, Deserialize)]
struct CacheMarker {
    layout: toml::Value,
}

#[derive(Debug, Serialize, Deserialize)]
struct EngineMarker {
    crate_version: String,
    fingerprint: String,
    sources: Vec<String>,
}

#[derive(Debug, Serialize, Deserialize)]
struct Timing {
    wall_s: f64,
}

/// An open cache, for one engine.
#[derive(Debug, Clone)]
pub struct Cache {
    root: PathBuf,
    engine_dir: PathBuf,
    /// Engine folders of other versions found in the cache (kept apart, never read).
    pub other_engines: Vec<String>,
}

static SEQ: AtomicU64 = AtomicU64::new(0);

/// This host's name, for folder names and records.
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "host".into())
        .replace(|c: char| !(c.is_ascii_alphanumeric() || c == '-'), "_")
}

/// Writes `bytes` to `path` through a temporary file and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), CacheError> {
    let tmp = path.with_extension(format!(
        "tmp.{}.{}",
        std::process::id(),
        SEQ.fetch_add(1, Ordering::Relaxed)
    ));
    std::fs::write(&tmp, bytes).map_err(io(&tmp))?;
    std::fs::rename(&tmp, path).map_err(io(path))
}

impl Cache {
    /// Opens (creating it if needed) the cache at `root` for `engine`; refuses a folder
    /// that is not a cache, a cache of another layout, and an engine folder whose marker
    /// names another engine.
    pub fn open(root: &Path, engine: &EngineVersion) -> Result<Cache, CacheError> {
        let marker = root.join("CACHE.toml");
        if !check_layout(root)? {
            std::fs::create_dir_all(root).map_err(io(root))?;
            let text = format!(
                "# A vibrotwin sweep cache (docs/CLUSTER.md). Safe to delete when no sweep runs.\n\
                 layout = {LAYOUT}\n"
            );
            write_atomic(&marker, text.as_bytes())?;
        }
        let engine_dir = root.join(engine.id());
        let em = engine_dir.join("ENGINE.toml");
        if !check_engine(&engine_dir, engine)? {
            let m = EngineMarker {
                crate_version: engine.crate_version.clone(),
                fingerprint: engine.fingerprint.clone(),
                sources: super::fingerprint::ENGINE_SOURCES
                    .iter()
                    .map(|s| s.to_string())
                    .collect(),
            };
            let text = toml::to_string(&m).map_err(|e| CacheError::Bad {
                path: em.clone(),
                msg: e.to_string(),
            })?;
            std::fs::create_dir_all(&engine_dir).map_err(io(&engine_dir))?;
            write_atomic(&em, text.as_bytes())?;
        }
        for d in [
            engine_dir.join("points"),
            engine_dir.join("partial"),
            root.join("timings"),
        ] {
            std::fs::create_dir_all(&d).map_err(io(&d))?;
        }
        let cache = Cache {
            root: root.to_path_buf(),
            other_engines: other_engines(root, engine)?,
            engine_dir,
        };
        cache.remove_dead_partials();
        Ok(cache)
    }

    /// Opens an existing cache without writing anything (for a dry run): `None` when
    /// `root` holds no cache yet. Refuses what [`Cache::open`] refuses.
    pub fn peek(root: &Path, engine: &EngineVersion) -> Result<Option<Cache>, CacheError> {
        if !check_layout(root)? {
            return Ok(None);
        }
        let engine_dir = root.join(engine.id());
        check_engine(&engine_dir, engine)?;
        Ok(Some(Cache {
            root: root.to_path_buf(),
            other_engines: other_engines(root, engine)?,
            engine_dir,
        }))
    }

    /// The folder of this engine's results.
    pub fn engine_dir(&self) -> &Path {
        &self.engine_dir
    }

    /// The finished result of `key`, if the cache has it.
    pub fn lookup(&self, key: &str) -> Option<(PathBuf, PointRecord)> {
        let dir = self.engine_dir.join("points").join(key);
        let text = std::fs::read_to_string(dir.join("point.json")).ok()?;
        let rec: PointRecord = serde_json::from_str(&text).ok()?;
        (rec.key == key && dir.join("summary.json").is_file()).then_some((dir, rec))
    }

    /// A folder to run `key` in: a stopped run of it left by an earlier sweep (taken over
    /// by a rename, so two processes never take the same one), then `true`; else a new
    /// empty one, then `false`.
    pub fn work_dir(&self, key: &str) -> Result<(PathBuf, bool), CacheError> {
        let partial = self.engine_dir.join("partial");
        let mine = partial.join(format!(
            "{key}.{}.{}.{}",
            host_name(),
            std::process::id(),
            SEQ.fetch_add(1, Ordering::Relaxed)
        ));
        let prefix = format!("{key}.");
        if let Ok(entries) = std::fs::read_dir(&partial) {
            for e in entries.flatten() {
                let name = e.file_name().to_string_lossy().into_owned();
                if name.starts_with(&prefix)
                    && is_stopped_run(&e.path())
                    && std::fs::rename(e.path(), &mine).is_ok()
                {
                    // no longer a stopped run: no other process takes it over while it
                    // runs (the runner writes a new summary at its end)
                    let _ = std::fs::remove_file(mine.join("summary.json"));
                    return Ok((mine, true));
                }
            }
        }
        std::fs::create_dir_all(&mine).map_err(io(&mine))?;
        Ok((mine, false))
    }

    /// Moves a finished run into the cache as `key` and returns its folder. If another
    /// process finished the same key meanwhile, its folder is kept and this one dropped.
    pub fn commit(&self, work: &Path, rec: &PointRecord) -> Result<PathBuf, CacheError> {
        let ck = work.join("checkpoint.bin");
        if ck.exists() {
            std::fs::remove_file(&ck).map_err(io(&ck))?;
        }
        let json = serde_json::to_string_pretty(rec).map_err(|e| CacheError::Bad {
            path: work.to_path_buf(),
            msg: e.to_string(),
        })?;
        write_atomic(&work.join("point.json"), json.as_bytes())?;
        let dest = self.engine_dir.join("points").join(&rec.key);
        match std::fs::rename(work, &dest) {
            Ok(()) => Ok(dest),
            Err(e) => {
                if self.lookup(&rec.key).is_some() {
                    let _ = std::fs::remove_dir_all(work);
                    Ok(dest)
                } else {
                    Err(io(&dest)(e))
                }
            }
        }
    }

    /// Drops a work folder (after a failure).
    pub fn discard(&self, work: &Path) {
        let _ = std::fs::remove_dir_all(work);
    }

    /// The last known wall time of a config (by content key, any engine).
    pub fn timing(&self, content_key: &str) -> Option<f64> {
        let p = self
            .root
            .join("timings")
            .join(format!("{content_key}.json"));
        let t: Timing = serde_json::from_str(&std::fs::read_to_string(p).ok()?).ok()?;
        (t.wall_s.is_finite() && t.wall_s >= 0.0).then_some(t.wall_s)
    }

    /// Keeps the wall time of a finished run of a config.
    pub fn set_timing(&self, content_key: &str, wall_s: f64) -> Result<(), CacheError> {
        let p = self
            .root
            .join("timings")
            .join(format!("{content_key}.json"));
        let json = serde_json::to_string(&Timing { wall_s }).map_err(|e| CacheError::Bad {
            path: p.clone(),
            msg: e.to_string(),
        })?;
        write_atomic(&p, json.as_bytes())
    }

    /// Removes work folders of this host whose process is gone and that hold no stopped
    /// run to resume (a process killed outright leaves them). Where a process table cannot
    /// be read, nothing is removed.
    fn remove_dead_partials(&self) {
        if !Path::new("/proc/self").exists() {
            return;
        }
        let host = host_name();
        let Ok(entries) = std::fs::read_dir(self.engine_dir.join("partial")) else {
            return;
        };
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let parts: Vec<&str> = name.split('.').collect();
            let [_, h, pid, _] = parts[..] else { continue };
            if h == host
                && Path::new("/proc").join(pid).exists().eq(&false)
                && !is_stopped_run(&e.path())
            {
                let _ = std::fs::remove_dir_all(e.path());
            }
        }
    }
}

/// `true` when `root` is a cache of this layout, `false` when there is no cache there
/// (nothing, or an empty folder); an error for anything else.
fn check_layout(root: &Path) -> Result<bool, CacheError> {
    let marker = root.join("CACHE.toml");
    if !marker.is_file() {
        if root.is_dir() && std::fs::read_dir(root).map_err(io(root))?.next().is_some() {
            return Err(CacheError::NotACache(root.to_path_buf()));
        }
        return Ok(false);
    }
    let text = std::fs::read_to_string(&marker).map_err(io(&marker))?;
    let m: CacheMarker = toml::from_str(&text).map_err(|e| CacheError::Bad {
        path: marker.clone(),
        msg: e.message().to_string(),
    })?;
    if m.layout.as_integer() != Some(i64::from(LAYOUT)) {
        return Err(CacheError::OtherLayout {
            dir: root.to_path_buf(),
            found: m.layout.to_string(),
            expected: LAYOUT,
        });
    }
    Ok(true)
}

/// `true` when the engine folder exists and is this engine's, `false` when it does not
/// exist; an error when its marker names another engine.
fn check_engine(engine_dir: &Path, engine: &EngineVersion) -> Result<bool, CacheError> {
    let em = engine_dir.join("ENGINE.toml");
    if !em.is_file() {
        return Ok(false);
    }
    let text = std::fs::read_to_string(&em).map_err(io(&em))?;
    let m: EngineMarker = toml::from_str(&text).map_err(|e| CacheError::Bad {
        path: em.clone(),
        msg: e.message().to_string(),
    })?;
    if m.crate_version != engine.crate_version || m.fingerprint != engine.fingerprint {
        return Err(CacheError::OtherEngine {
            dir: engine_dir.to_path_buf(),
            found: format!("{} {}", m.crate_version, m.fingerprint),
            expected: format!("{} {}", engine.crate_version, engine.fingerprint),
        });
    }
    Ok(true)
}

/// Engine folders of other versions in the cache.
fn other_engines(root: &Path, engine: &EngineVersion) -> Result<Vec<String>, CacheError> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(root).map_err(io(root))? {
        let e = e.map_err(io(root))?;
        let name = e.file_name().to_string_lossy().into_owned();
        if e.path().join("ENGINE.toml").is_file() && name != engine.id() {
            out.push(name);
        }
    }
    out.sort();
    Ok(out)
}

/// A run folder left by a stop: a checkpoint, and a summary that says it was interrupted.
fn is_stopped_run(dir: &Path) -> bool {
    let Ok(text) = std::fs::read_to_string(dir.join("summary.json")) else {
        return false;
    };
    let interrupted = serde_json::from_str::<serde_json::Value>(&text)
        .ok()
        .and_then(|v| v.get("interrupted").and_then(|b| b.as_bool()));
    interrupted == Some(true) && dir.join("checkpoint.bin").is_file()
}
