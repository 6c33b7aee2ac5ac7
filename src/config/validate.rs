//! Whole-config checks. Each failure names the field as it is written in the file.

use super::schema::SimConfig;
use anyhow::{bail, Result};

/// Tooth spacing below this many bead diameters is refused: a bead would then span
/// more than two teeth and the floor would no longer act as teeth on it. The paper's
/// smallest case is phi_a = 0.9 (Y_h 0.4, Y_a 0.5, Y_b 4).
pub const MIN_PHI_A: f64 = 0.5;

fn positive(v: f64, field: &str) -> Result<()> {
    if !(v > 0.0 && v.is_finite()) {
        bail!("{field} = {v}: must be a positive number");
    }
    Ok(())
}

fn non_negative(v: f64, field: &str) -> Result<()> {
    if !(v >= 0.0 && v.is_finite()) {
        bail!("{field} = {v}: must be zero or positive");
    }
    Ok(())
}

fn poisson(v: f64, field: &str) -> Result<()> {
    if !(v > -1.0 && v < 0.5) {
        bail!("{field} = {v}: a Poisson ratio must lie in (-1, 0.5)");
    }
    Ok(())
}

fn one_of(a: Option<f64>, b: Option<f64>, fa: &str, fb: &str) -> Result<f64> {
    match (a, b) {
        (Some(_), Some(_)) => bail!("give either {fa} or {fb}, not both"),
        (None, None) => bail!("{fa} (or {fb}) is missing"),
        (Some(v), None) => positive(v, fa).map(|_| v),
        (None, Some(v)) => positive(v, fb).map(|_| v),
    }
}

fn range(r: [f64; 2], lo: f64, hi: f64, field: &str, what: &str) -> Result<()> {
    if !(r[0].is_finite() && r[1].is_finite() && r[0] < r[1]) {
        bail!("{field} = {r:?}: must be [low, high] with low < high");
    }
    if r[0] < lo - 1e-9 || r[1] > hi + 1e-9 {
        bail!("{field} = {r:?}: lies outside {what} [{lo}, {hi}]");
    }
    Ok(())
}

/// Checks a parsed config.
pub fn validate(c: &SimConfig) -> Result<()> {
    let t = &c.time;
    match (t.dt_s, t.rayleigh_fraction) {
        (Some(_), Some(_)) => bail!("give either time.dt_s or time.rayleigh_fraction, not both"),
        (None, None) => bail!("time.dt_s (or time.rayleigh_fraction) is missing"),
        (Some(v), None) => positive(v, "time.dt_s")?,
        (None, Some(v)) => positive(v, "time.rayleigh_fraction")?,
    }
    positive(t.generation_s, "time.generation_s")?;
    non_negative(t.vibration_s, "time.vibration_s")?;
    positive(t.record_every_s, "time.record_every_s")?;
    if c.run.threads == 0 {
        bail!("run.threads = 0: must be at least 1");
    }

    let p = &c.particles;
    positive(p.diameter_mm, "particles.diameter_mm")?;
    positive(p.density_kg_m3, "particles.density_kg_m3")?;
    positive(p.shear_modulus_pa, "particles.shear_modulus_pa")?;
    poisson(p.poisson_ratio, "particles.poisson_ratio")?;
    let w = &c.wall_material;
    positive(w.density_kg_m3, "wall_material.density_kg_m3")?;
    positive(w.shear_modulus_pa, "wall_material.shear_modulus_pa")?;
    poisson(w.poisson_ratio, "wall_material.poisson_ratio")?;

    let spread = c.fill.diameter_spread;
    if !(0.0..0.5).contains(&spread) {
        bail!(
            "fill.diameter_spread = {spread}: must lie in [0, 0.5) (a fraction of \
             particles.diameter_mm either way)"
        );
    }

    // the parts, their parameters and the pair values, by the engine's registry
    super::contact::check(c)?;
    super::hopper::validate_environment(c)?;
    if let Some(h) = &c.hopper {
        // the angle-of-repose test: no trough, drive or silo
        return super::hopper::validate(c, h);
    }

    let tr = &c.trough;
    let d = p.diameter_mm;
    positive(tr.length_mm, "trough.length_mm")?;
    positive(tr.width_mm, "trough.width_mm")?;
    if tr.inclination_deg.is_nan() || tr.inclination_deg.abs() >= 90.0 {
        bail!(
            "trough.inclination_deg = {}: must lie in (-90, 90)",
            tr.inclination_deg
        );
    }
    let y_h = tr.y_h;
    let h = one_of(
        tr.asperity_height_mm,
        y_h.map(|y| y * d),
        "trough.asperity_height_mm",
        "trough.y_h",
    )?;
    let ta = one_of(tr.tan_alpha, tr.y_a, "trough.tan_alpha", "trough.y_a")?;
    let tb = one_of(tr.tan_beta, tr.y_b, "trough.tan_beta", "trough.y_b")?;
    if tb <= ta {
        bail!(
            "trough.tan_beta ({tb}) must be larger than trough.tan_alpha ({ta}): the steep \
             face is the one that drops"
        );
    }
    let period = h * (1.0 / ta + 1.0 / tb);
    if period > tr.length_mm {
        bail!(
            "trough.length_mm = {}: shorter than one tooth ({period:.3} mm)",
            tr.length_mm
        );
    }
    if period < MIN_PHI_A * d {
        bail!(
            "trough: the tooth spacing d_a = {period:.3} mm is below {MIN_PHI_A} bead \
             diameters (particles.diameter_mm = {d}); the beads are too large for the teeth \
             (phi_a = {:.2})",
            period / d
        );
    }
    if d >= tr.width_mm {
        bail!(
            "particles.diameter_mm = {d}: not smaller than trough.width_mm = {}",
            tr.width_mm
        );
    }
    if tr.cover_height_mm < h + d {
        bail!(
            "trough.cover_height_mm = {}: leaves no room for a bead above the teeth \
             (needs at least h + d_p = {:.3} mm)",
            tr.cover_height_mm,
            h + d
        );
    }

    positive(tr.mesh_scale_m, "trough.mesh_scale_m")?;
    if tr.mesh_stl.is_some() && c.contact.side_walls.is_some() {
        bail!("contact.side_walls: {}", crate::scenario::MESH_HAS_NO_SIDES);
    }

    let f = &c.fill;
    if f.count == 0 {
        bail!("fill.count = 0: at least one bead is needed");
    }
    range(
        f.region_x_mm,
        0.0,
        tr.length_mm,
        "fill.region_x_mm",
        "the trough length",
    )?;
    if let Some(y) = f.region_y_mm {
        range(y, 0.0, tr.width_mm, "fill.region_y_mm", "the trough width")?;
    }
    range(
        f.region_z_mm,
        h,
        tr.cover_height_mm,
        "fill.region_z_mm",
        "the space between the tooth tips and the cover",
    )?;
    let ry = f.region_y_mm.unwrap_or([0.0, tr.width_mm]);
    // the largest bead a spread fill may draw must fit
    let d_max = d * (1.0 + spread);
    for (r, name) in [
        (f.region_x_mm, "fill.region_x_mm"),
        (ry, "fill.region_y_mm"),
        (f.region_z_mm, "fill.region_z_mm"),
    ] {
        if r[1] - r[0] < d_max {
            bail!("{name} = {r:?}: narrower than one bead ({d_max} mm)");
        }
    }
    positive(f.rate_per_s, "fill.rate_per_s")?;
    positive(f.batch_interval_s, "fill.batch_interval_s")?;
    positive(f.bulk_volume_mm3, "fill.bulk_volume_mm3")?;
    if f.initial_velocity_mm_s.iter().any(|v| !v.is_finite()) {
        bail!("fill.initial_velocity_mm_s: must be finite");
    }
    let fill_time = f.count as f64 / f.rate_per_s;
    if fill_time > t.generation_s {
        bail!(
            "time.generation_s = {}: shorter than the fill takes at fill.rate_per_s \
             ({fill_time:.3} s)",
            t.generation_s
        );
    }

    non_negative(c.drive.amplitude_mm, "drive.amplitude_mm")?;
    positive(c.drive.frequency_hz, "drive.frequency_hz")?;
    if !c.drive.phase_deg.is_finite() {
        bail!("drive.phase_deg: must be finite");
    }
    if let Some(x) = &c.drive.cross_axis {
        for (v, name) in [
            (x.normal_fraction, "normal_fraction"),
            (x.lateral_fraction, "lateral_fraction"),
        ] {
            if !(v.is_finite() && v.abs() <= 1.0) {
                bail!(
                    "drive.cross_axis.{name} = {v}: must lie in [-1, 1] (a fraction of the \
                     axial displacement)"
                );
            }
        }
        if !x.phase_deg.is_finite() {
            bail!(
                "drive.cross_axis.phase_deg = {}: must be finite",
                x.phase_deg
            );
        }
    }
    positive(c.silo.diameter_mm, "silo.diameter_mm")?;
    positive(
        c.measures.critical_distance_dp,
        "measures.critical_distance_dp",
    )?;
    // Times past the end of a shortened run are simply not reached; negative ones are
    // a mistake.
    for (i, &tc) in c.measures.coordination_times_s.iter().enumerate() {
        if !(tc >= 0.0 && tc.is_finite()) {
            bail!("measures.coordination_times_s[{i}] = {tc}: must be a vibration time >= 0 s");
        }
    }
    if let Some(x) = c.measures.set_x_mm {
        range(
            x,
            0.0,
            tr.length_mm,
            "measures.set_x_mm",
            "the trough length",
        )?;
    }
    if let Some(w) = c.measures.vcs_window_s {
        range(
            w,
            0.0,
            f64::INFINITY,
            "measures.vcs_window_s",
            "vibration times",
        )?;
    }
    if let Some(v) = c.output.vtk_every_s {
        positive(v, "output.vtk_every_s")?;
    }
    Ok(())
}
