//! Compiles the engine's source fingerprint into the binary (see src/sweep/fingerprint.rs):
//! the sweep's cache keys results by it, so results of two engines never mix.

#[path = "src/sweep/fingerprint.rs"]
#[allow(dead_code)]
mod fingerprint;

fn main() {
    let root = std::path::PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default());
    for s in fingerprint::ENGINE_SOURCES {
        println!("cargo:rerun-if-changed={s}");
    }
    match fingerprint::fingerprint(&root, fingerprint::ENGINE_SOURCES) {
        Ok(fp) => println!("cargo:rustc-env=VIBROTWIN_ENGINE_FINGERPRINT={fp}"),
        Err(e) => {
            eprintln!("build.rs: cannot fingerprint the engine's sources: {e}");
            std::process::exit(1);
        }
    }
}
