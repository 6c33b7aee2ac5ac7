//! VTK snapshots of a run for ParaView: `vtk/particles_NNNNNN.vtk` (beads with radius,
//! velocity and id) and `vtk/trough_NNNNNN.vtk` (the trough surface at its current
//! displacement), with `particles.pvd` and `trough.pvd` collection files that index them
//! by time.
//!
//! The collection files are rewritten (to a temporary file, then renamed) after every
//! snapshot, so a run that is interrupted still leaves a series ParaView opens whole.
//! Times in the collections are those of `timeseries.csv`: seconds from the start of the
//! drive, negative while the trough fills.

use super::vtk::{self, TroughSurface};
use crate::scenario::Scenario;
use anyhow::{bail, Context, Result};
use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Writes a snapshot whenever `every` seconds of simulated time have passed.
#[derive(Debug)]
pub struct Snapshots {
    dir: PathBuf,
    every: f64,
    /// Index of the next snapshot, which is due at world time `next * every`.
    next: u64,
    surface: TroughSurface,
    /// (time, file name) of what was written, for the collection files.
    written: Vec<(f64, String, String)>,
}

impl Snapshots {
    /// Creates `dir` (the run's `vtk/` folder) for snapshots every `every` seconds.
    pub fn create(dir: &Path, every: f64, sc: &Scenario) -> Result<Self> {
        if !(every.is_finite() && every > 0.0) {
            bail!("the VTK snapshot interval must be finite and > 0, got {every}");
        }
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        Ok(Snapshots {
            dir: dir.to_path_buf(),
            every,
            next: 0,
            surface: TroughSurface {
                trough: sc.trough,
                x_offset: 0.0,
            },
            written: Vec::new(),
        })
    }

    /// Writes a snapshot if one is due at the scenario's current time. Called at the
    /// record steps, so snapshots fall on the first record step at or after each multiple
    /// of the interval.
    pub fn maybe_write(&mut self, sc: &Scenario) -> Result<()> {
        let w = sc.sim.world();
        // Half a step of slack so that a multiple reached to rounding counts as reached.
        let now = w.time + 0.5 * w.dt;
        if now < self.next as f64 * self.every {
            return Ok(());
        }
        self.write(sc)?;
        // Skip multiples already passed (an interval shorter than the record interval).
        self.next = (now / self.every).floor() as u64 + 1;
        Ok(())
    }

    /// Number of snapshots written so far.
    pub fn count(&self) -> usize {
        self.written.len()
    }

    fn write(&mut self, sc: &Scenario) -> Result<()> {
        let w = sc.sim.world();
        let t_s = w.time - sc.vibration_start;
        let k = self.written.len();
        let p = &w.particles;
        let pos: Vec<[f64; 3]> = p.pos.iter().map(|v| [v.x, v.y, v.z]).collect();
        let vel: Vec<[f64; 3]> = p.vel.iter().map(|v| [v.x, v.y, v.z]).collect();
        let beads = format!("particles_{k:06}.vtk");
        write_file(&self.dir.join(&beads), |f| {
            vtk::write_particles(
                f,
                &format!("vibrotwin beads t = {t_s:e} s"),
                &pos,
                &p.radius,
                &vel,
                &p.id,
            )
        })?;
        let body = &w.bodies[w.sinks[sc.discharge_sink].body];
        let surface = TroughSurface {
            x_offset: body.disp.x,
            ..self.surface
        };
        let trough = format!("trough_{k:06}.vtk");
        write_file(&self.dir.join(&trough), |f| {
            vtk::write_trough(f, &format!("vibrotwin trough t = {t_s:e} s"), &surface)
        })?;
        self.written.push((t_s, beads, trough));
        self.write_collections()
    }

    fn write_collections(&self) -> Result<()> {
        let beads: Vec<(f64, &str)> = self.written.iter().map(|w| (w.0, w.1.as_str())).collect();
        let trough: Vec<(f64, &str)> = self.written.iter().map(|w| (w.0, w.2.as_str())).collect();
        replace_file(&self.dir.join("particles.pvd"), &collection(&beads))?;
        replace_file(&self.dir.join("trough.pvd"), &collection(&trough))
    }
}

/// A ParaView collection (`.pvd`) listing `files` (relative to it) at their times.
pub fn collection(files: &[(f64, &str)]) -> String {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n\
         <VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
    );
    for (t, f) in files {
        // File names are ours (letters, digits, '_', '.'), so no XML escaping is needed.
        // `{:e}` is the shortest round-trip form, which XML readers parse as a double.
        let _ = writeln!(
            s,
            "    <DataSet timestep=\"{t:e}\" part=\"0\" file=\"{f}\"/>"
        );
    }
    s.push_str("  </Collection>\n</VTKFile>\n");
    s
}

/// Writes a VTK file through a buffer, naming the file in any error.
fn write_file(
    path: &Path,
    body: impl FnOnce(&mut BufWriter<File>) -> Result<(), vtk::VtkError>,
) -> Result<()> {
    let file = File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    let mut buf = BufWriter::new(file);
    body(&mut buf).with_context(|| format!("cannot write {}", path.display()))?;
    buf.flush()
        .with_context(|| format!("cannot write {}", path.display()))
}

/// Replaces `path` by `text` through a temporary file and a rename, so that a reader (or
/// an interrupted run) never sees a half-written collection.
fn replace_file(path: &Path, text: &str) -> Result<()> {
    let tmp = path.with_extension("pvd.tmp");
    std::fs::write(&tmp, text).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path)
        .with_context(|| format!("cannot rename {} to {}", tmp.display(), path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn collection_lists_files_in_order() {
        let text = collection(&[(-0.5, "a_000000.vtk"), (0.01, "a_000001.vtk")]);
        assert!(text.starts_with("<?xml"));
        assert!(text.contains("<VTKFile type=\"Collection\""));
        let sets: Vec<&str> = text.lines().filter(|l| l.contains("<DataSet")).collect();
        assert_eq!(sets.len(), 2);
        assert!(sets[0].contains("timestep=\"-5e-1\"") && sets[0].contains("a_000000.vtk"));
        assert!(sets[1].contains("timestep=\"1e-2\"") && sets[1].contains("a_000001.vtk"));
        assert!(text.trim_end().ends_with("</VTKFile>"));
    }
}
