//! The config fields that name input files. The sweep's cache key hashes these files by
//! content (not by path), so a changed mesh reruns its points and a moved one does not.
//! A new field that names a file (the twin's `drive.motion_csv`, say) gets one line in
//! [`input_files`]; its dotted name is the field's place in the TOML.

use super::SimConfig;
use std::path::PathBuf;

/// A config field that names a file: its dotted name and the path it gives (relative
/// paths are taken from the working directory, as the scenario reads them).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InputFile {
    pub field: &'static str,
    pub path: PathBuf,
}

/// Every input file the config refers to, in a fixed order.
pub fn input_files(cfg: &SimConfig) -> Vec<InputFile> {
    let mut out = Vec::new();
    if let Some(p) = &cfg.trough.mesh_stl {
        out.push(InputFile {
            field: "trough.mesh_stl",
            path: PathBuf::from(p),
        });
    }
    if let Some(p) = &cfg.drive.motion_csv {
        out.push(InputFile {
            field: "drive.motion_csv",
            path: PathBuf::from(p),
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mesh_is_an_input_file_when_set() {
        let plain = super::super::from_str(super::super::EMBEDDED_MINI, "mini", &[])
            .expect("the mini case is valid");
        assert!(input_files(&plain).is_empty());
        let mut meshed = plain.clone();
        meshed.trough.mesh_stl = Some("meshes/t.stl".into());
        assert_eq!(
            input_files(&meshed),
            vec![InputFile {
                field: "trough.mesh_stl",
                path: PathBuf::from("meshes/t.stl")
            }]
        );
        meshed.drive.motion_csv = Some("out/twin/r/wall_motion.csv".into());
        assert_eq!(input_files(&meshed)[1].field, "drive.motion_csv");
    }
}
