//! A run record and a model file become the DEM case of one seed: the record's trough,
//! fill, silo and drive; the model's materials, contact set and effects; the trough moved
//! by the reconstructed motion (`drive.motion_csv`). The engine's checks apply as to any
//! config, and their complaint is put in the record's words.

use super::model::ModelFile;
use crate::config::{
    DriveSection, FillSection, MaterialSection, MeasuresSection, OutputSection, RunSection,
    SiloSection, SimConfig, TimeSection, TroughSection,
};
use crate::record::{RunRecord, RunToml};
use anyhow::{Context, Result};
use std::path::Path;

/// The config of the twin of the run `r` (its `run.toml` at `origin`) for seed `seed`,
/// its trough moved by the motion in `motion_csv`, simulated to `t_end_s` after the
/// drive starts.
pub fn config(
    r: &RunToml,
    origin: &Path,
    model: &ModelFile,
    motion_csv: &Path,
    seed: u64,
    t_end_s: f64,
) -> Result<SimConfig> {
    let tw = &model.twin;
    let count = r.fill.bead_count as usize;
    let margin = tw.pour_wall_margin_mm;
    let mut cfg = SimConfig {
        run: RunSection {
            name: r.run.id.clone(),
            seed,
            threads: 1,
        },
        time: TimeSection {
            dt_s: tw.dt_s,
            rayleigh_fraction: tw.rayleigh_fraction,
            generation_s: count as f64 / tw.pour_rate_per_s + tw.settle_s,
            vibration_s: t_end_s,
            record_every_s: tw.record_every_s,
        },
        particles: MaterialSection {
            diameter_mm: r.fill.bead_diameter_mm,
            density_kg_m3: model.particles.density_kg_m3,
            shear_modulus_pa: model.particles.shear_modulus_pa,
            poisson_ratio: model.particles.poisson_ratio,
        },
        wall_material: model.wall_material.clone(),
        contact: model.contact.clone(),
        // the trough case, under the earth's gravity, as the bench stands
        hopper: None,
        environment: None,
        trough: TroughSection {
            length_mm: r.trough.length_mm,
            width_mm: r.trough.width_mm,
            inclination_deg: r.trough.inclination_deg,
            asperity_height_mm: Some(r.trough.asperity_height_mm),
            y_h: None,
            tan_alpha: Some(r.trough.tan_alpha),
            y_a: None,
            tan_beta: Some(r.trough.tan_beta),
            y_b: None,
            cover_height_mm: r.trough.cover_height_mm,
            mesh_stl: None,
            mesh_scale_m: 1.0,
        },
        fill: FillSection {
            count,
            region_x_mm: r.fill.region_x_mm,
            region_y_mm: Some([margin, r.trough.width_mm - margin]),
            region_z_mm: tw.pour_region_z_mm,
            rate_per_s: tw.pour_rate_per_s,
            batch_interval_s: tw.pour_batch_interval_s,
            initial_velocity_mm_s: tw.pour_velocity_mm_s,
            bulk_volume_mm3: r.fill.bulk_volume_mm3,
            diameter_spread: model.particles.diameter_spread,
        },
        drive: DriveSection {
            amplitude_mm: r.drive.amplitude_mm,
            frequency_hz: r.drive.frequency_hz,
            phase_deg: 0.0,
            motion_csv: Some(motion_csv.display().to_string()),
            cross_axis: model.trough_motion.section(),
        },
        silo: SiloSection {
            diameter_mm: r.silo.diameter_mm,
        },
        measures: MeasuresSection::default(),
        output: OutputSection::default(),
        effects: model.effects.clone(),
    };
    model.as_built.apply(&mut cfg);
    crate::config::validate(&cfg).with_context(|| {
        format!(
            "{}: the engine refuses this record's set-up (trough, fill or silo) with model '{}'",
            origin.display(),
            model.name
        )
    })?;
    Ok(cfg)
}

/// The config of the run `r` at its operating point as commanded: the trough moved by
/// the commanded sine, not by a measured motion. The diagnosis's signatures are taken on
/// these, so that they hold for every campaign on the same bench at the same points.
pub fn nominal_config(
    r: &RunToml,
    origin: &Path,
    model: &ModelFile,
    seed: u64,
    t_end_s: f64,
) -> Result<SimConfig> {
    let mut cfg = config(r, origin, model, Path::new("-"), seed, t_end_s)?;
    cfg.drive.motion_csv = None;
    Ok(cfg)
}

/// The heap height of the whole fill in the record's silo (mm): eq. 8's V_tot over the
/// silo's cross-section.
pub fn full_heap_mm(record: &RunRecord) -> f64 {
    full_heap_of(&record.run)
}

/// The same from a `run.toml`.
pub fn full_heap_of(r: &RunToml) -> f64 {
    let d = r.silo.diameter_mm;
    r.fill.bulk_volume_mm3 / (std::f64::consts::PI * d * d / 4.0)
}
