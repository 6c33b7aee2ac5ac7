//! The engine's source fingerprint: a SHA-256 over the files whose content determines a
//! run's results. `build.rs` includes this file (`#[path]`) and compiles the fingerprint
//! of the tree being built into the binary (`VIBROTWIN_ENGINE_FINGERPRINT`), so that the
//! sweep's cache never mixes results of two engines; the library uses the same code in its
//! tests. Kept free of crate paths for that reason: std and `sha2` only.

use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};

/// Paths, relative to the workspace root, whose content determines results: the engine
/// (`sim/`), the host code that turns a config into a simulation and a run into its
/// measures, and the lock file (a dependency's version can change the arithmetic). Output
/// and visualisation code, the CLI and the sweep itself are left out: they change no
/// number of a run. A new file or folder of physics or measures must be listed here.
pub const ENGINE_SOURCES: &[&str] = &[
    "sim/src",
    "sim/Cargo.toml",
    "Cargo.lock",
    "src/config",
    "src/geometry",
    "src/hopper",
    "src/measures",
    "src/runner",
    "src/scenario.rs",
    // the wall-motion file's reader: what the engine moves the trough by
    "src/twin/motion_file.rs",
];

/// The hex SHA-256 over every file under `sources` (relative to `root`), each entered as
/// its `/`-separated relative path, its length and its bytes, in sorted path order. A
/// missing source is an error (the list went stale).
pub fn fingerprint(root: &Path, sources: &[&str]) -> std::io::Result<String> {
    let mut files = Vec::new();
    for s in sources {
        let p = root.join(s);
        if !p.exists() {
            return Err(std::io::Error::new(
                std::io::ErrorKind::NotFound,
                format!("engine source {} does not exist", p.display()),
            ));
        }
        collect(&p, &mut files)?;
    }
    let mut named: Vec<(String, PathBuf)> = files
        .into_iter()
        .map(|f| {
            let rel = f.strip_prefix(root).unwrap_or(&f);
            let name = rel
                .components()
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect::<Vec<_>>()
                .join("/");
            (name, f)
        })
        .collect();
    named.sort();
    named.dedup_by(|a, b| a.0 == b.0);
    let mut h = Sha256::new();
    for (name, path) in &named {
        let bytes = std::fs::read(path)?;
        h.update(name.as_bytes());
        h.update([0]);
        h.update((bytes.len() as u64).to_le_bytes());
        h.update(&bytes);
    }
    Ok(hex(&h.finalize()))
}

fn collect(p: &Path, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
    if p.is_dir() {
        for e in std::fs::read_dir(p)? {
            collect(&e?.path(), out)?;
        }
    } else if p.is_file() {
        out.push(p.to_path_buf());
    }
    Ok(())
}

/// Lower-case hex of bytes.
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}
