//! The angle-of-repose test's config (`[hopper]`, seed paper §3.2, Fig. 8) and the
//! environment (`[environment]`: gravity, for the trough on the Moon).
//!
//! A config with a `[hopper]` table is the hopper test instead of the trough case: a
//! conical hopper with a straight part above it stands with its lower rim on a
//! horizontal floor, is filled (`[fill]`, its region given in the hopper's frame: x and y
//! from the hopper's axis, z from the floor), then hoisted at `lift_speed_mm_s` by
//! `lift_height_mm` while the beads run out into a pile. The trough-case tables
//! `[trough]`, `[drive]` and `[silo]` mean nothing to it: they may be left out (the
//! reader puts fixed stand-ins in their place, which nothing reads) and are not checked.
//! `time.vibration_s` is the time after the fill: the lift and the settling after it.
//!
//! ```toml
//! [hopper]
//! outlet_diameter_mm = 4.0
//! top_diameter_mm = 12.0
//! cone_height_mm = 6.93
//! straight_height_mm = 4.0
//! lift_speed_mm_s = 5.0
//! lift_height_mm = 8.0
//!
//! [environment]
//! gravity_m_s2 = 1.62     # the Moon; default 9.81
//! ```

use super::schema::{FillSection, SimConfig};
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};

/// Standard gravity (m/s^2), the default of `environment.gravity_m_s2`.
pub const STANDARD_GRAVITY: f64 = 9.81;

/// Where the test runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentSection {
    /// Magnitude of gravity; the trough case tilts it by `trough.inclination_deg`.
    #[serde(default = "default_gravity")]
    pub gravity_m_s2: f64,
}

fn default_gravity() -> f64 {
    STANDARD_GRAVITY
}

/// The hopper of the angle-of-repose test (see the module doc).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HopperSection {
    /// Inner diameter of the outlet, at the lower rim.
    pub outlet_diameter_mm: f64,
    /// Inner diameter at the top of the cone and of the straight part above it.
    pub top_diameter_mm: f64,
    /// Height of the cone, from the rim to where the straight part starts.
    pub cone_height_mm: f64,
    /// Height of the straight (cylindrical) part; 0 for none.
    #[serde(default)]
    pub straight_height_mm: f64,
    /// Hoisting speed.
    pub lift_speed_mm_s: f64,
    /// How far the hopper is hoisted; then it stops.
    pub lift_height_mm: f64,
    /// Flat facets around the hopper's triangle mesh.
    #[serde(default = "default_segments")]
    pub segments: usize,
    /// The pile's flanks are fitted where the surface lies within this band of the
    /// pile's height (fractions), `crate::measures::repose`.
    #[serde(default = "default_band")]
    pub fit_band: [f64; 2],
    /// Sectors around the pile's axis, each fitted on its own (4: both sides of two
    /// perpendicular views).
    #[serde(default = "default_sectors")]
    pub sectors: usize,
}

fn default_segments() -> usize {
    48
}
fn default_band() -> [f64; 2] {
    [0.2, 0.8]
}
fn default_sectors() -> usize {
    4
}

impl HopperSection {
    /// The hopper's inner radius (mm) at height `z` (mm) above its lower rim, within its
    /// height.
    pub fn radius_at_mm(&self, z: f64) -> f64 {
        let (ro, rt) = (0.5 * self.outlet_diameter_mm, 0.5 * self.top_diameter_mm);
        if z >= self.cone_height_mm {
            rt
        } else {
            ro + (rt - ro) * (z.max(0.0) / self.cone_height_mm)
        }
    }

    /// Height of the whole hopper (mm).
    pub fn height_mm(&self) -> f64 {
        self.cone_height_mm + self.straight_height_mm
    }

    /// Time the lift takes (s).
    pub fn lift_s(&self) -> f64 {
        self.lift_height_mm / self.lift_speed_mm_s
    }
}

/// The magnitude of gravity of a config (m/s^2).
pub fn gravity_m_s2(c: &SimConfig) -> f64 {
    c.environment
        .as_ref()
        .map_or(STANDARD_GRAVITY, |e| e.gravity_m_s2)
}

/// Stand-ins for the trough-case tables a hopper config leaves out. Nothing reads them.
const UNUSED_TROUGH_CASE: &str = r#"
[trough]
length_mm = 100.0
width_mm = 10.0
inclination_deg = 0.0
asperity_height_mm = 0.3
tan_alpha = 0.35294117647
tan_beta = 2.0
cover_height_mm = 6.0

[drive]
amplitude_mm = 0.0
frequency_hz = 50.0

[silo]
diameter_mm = 3.0
"#;

/// For a hopper config (a `hopper` table in the tree), puts the stand-ins in place of
/// the trough-case tables it leaves out.
pub(crate) fn fill_in_trough_case(tree: &mut toml::Table) -> Result<()> {
    if !tree.contains_key("hopper") {
        return Ok(());
    }
    let stand_ins: toml::Table = toml::from_str(UNUSED_TROUGH_CASE)?;
    for (k, v) in stand_ins {
        tree.entry(k).or_insert(v);
    }
    Ok(())
}

/// Drops the stand-ins again (for the effective config a hopper run writes).
pub fn without_trough_case(tree: &mut toml::Table) {
    if tree.contains_key("hopper") {
        for k in ["trough", "drive", "silo"] {
            tree.remove(k);
        }
    }
}

/// Checks `[environment]`.
pub(crate) fn validate_environment(c: &SimConfig) -> Result<()> {
    if let Some(e) = &c.environment {
        if !(e.gravity_m_s2 > 0.0 && e.gravity_m_s2.is_finite()) {
            bail!(
                "environment.gravity_m_s2 = {}: must be a positive number",
                e.gravity_m_s2
            );
        }
    }
    Ok(())
}

fn positive(v: f64, field: &str) -> Result<()> {
    if !(v > 0.0 && v.is_finite()) {
        bail!("{field} = {v}: must be a positive number");
    }
    Ok(())
}

/// Checks a hopper config's hopper, fill and times (the rest is checked as for the
/// trough case).
pub(crate) fn validate(c: &SimConfig, h: &HopperSection) -> Result<()> {
    let d = c.particles.diameter_mm;
    positive(h.outlet_diameter_mm, "hopper.outlet_diameter_mm")?;
    positive(h.top_diameter_mm, "hopper.top_diameter_mm")?;
    positive(h.cone_height_mm, "hopper.cone_height_mm")?;
    if !(h.straight_height_mm >= 0.0 && h.straight_height_mm.is_finite()) {
        bail!(
            "hopper.straight_height_mm = {}: must be zero or positive",
            h.straight_height_mm
        );
    }
    if h.top_diameter_mm < h.outlet_diameter_mm {
        bail!(
            "hopper.top_diameter_mm = {}: smaller than hopper.outlet_diameter_mm = {} (the \
             hopper widens upwards)",
            h.top_diameter_mm,
            h.outlet_diameter_mm
        );
    }
    if h.outlet_diameter_mm < 3.0 * d {
        bail!(
            "hopper.outlet_diameter_mm = {}: under 3 bead diameters ({:.2} mm); the beads \
             would arch over the outlet and never run out",
            h.outlet_diameter_mm,
            3.0 * d
        );
    }
    if c.contact.side_walls.is_some() {
        bail!(
            "contact.side_walls: the hopper test has no side walls or cover (its floor and \
             hopper take the _pw values); leave side_walls out"
        );
    }
    positive(h.lift_speed_mm_s, "hopper.lift_speed_mm_s")?;
    positive(h.lift_height_mm, "hopper.lift_height_mm")?;
    if !(3..=4096).contains(&h.segments) {
        bail!("hopper.segments = {}: must lie in 3..=4096", h.segments);
    }
    let [lo, hi] = h.fit_band;
    if !(lo >= 0.0 && hi <= 1.0 && lo < hi) {
        bail!(
            "hopper.fit_band = {:?}: must be [low, high] with 0 <= low < high <= 1",
            h.fit_band
        );
    }
    if !(1..=64).contains(&h.sectors) {
        bail!("hopper.sectors = {}: must lie in 1..=64", h.sectors);
    }
    // the largest bead a spread fill may draw must fit
    validate_fill(&c.fill, h, d * (1.0 + c.fill.diameter_spread))?;
    let t = &c.time;
    let fill_time = c.fill.count as f64 / c.fill.rate_per_s;
    if fill_time > t.generation_s {
        bail!(
            "time.generation_s = {}: shorter than the fill takes at fill.rate_per_s \
             ({fill_time:.3} s)",
            t.generation_s
        );
    }
    if c.fill.initial_velocity_mm_s.iter().any(|v| !v.is_finite()) {
        bail!("fill.initial_velocity_mm_s: must be finite");
    }
    if let Some(v) = c.output.vtk_every_s {
        positive(v, "output.vtk_every_s")?;
    }
    if t.vibration_s < h.lift_s() {
        bail!(
            "time.vibration_s = {}: shorter than the lift (hopper.lift_height_mm / \
             hopper.lift_speed_mm_s = {:.3} s); in the hopper test it is the time after \
             the fill: the lift and the settling after it",
            t.vibration_s,
            h.lift_s()
        );
    }
    Ok(())
}

/// The fill region must lie inside the hopper, a bead radius clear of its wall (`d`: the
/// diameter of the largest bead the fill may draw).
fn validate_fill(f: &FillSection, h: &HopperSection, d: f64) -> Result<()> {
    let ry = f
        .region_y_mm
        .unwrap_or([-0.5 * h.top_diameter_mm, 0.5 * h.top_diameter_mm]);
    for (r, name) in [
        (f.region_x_mm, "fill.region_x_mm"),
        (ry, "fill.region_y_mm"),
        (f.region_z_mm, "fill.region_z_mm"),
    ] {
        if !(r[0].is_finite() && r[1].is_finite() && r[1] - r[0] >= d) {
            bail!("{name} = {r:?}: must be [low, high] at least one bead ({d} mm) wide");
        }
    }
    let [z_lo, z_hi] = f.region_z_mm;
    if z_lo < 0.5 * d || z_hi > h.height_mm() {
        bail!(
            "fill.region_z_mm = {:?}: must lie between a bead radius above the floor and \
             the hopper's top ({} mm)",
            f.region_z_mm,
            h.height_mm()
        );
    }
    // the hopper is narrowest at the region's bottom
    let reach = f
        .region_x_mm
        .iter()
        .flat_map(|x| ry.iter().map(move |y| (x * x + y * y).sqrt()))
        .fold(0.0_f64, f64::max);
    let room = h.radius_at_mm(z_lo) - 0.5 * d;
    if reach > room {
        bail!(
            "fill.region_x_mm = {:?}, fill.region_y_mm = {ry:?}: a corner lies {reach:.2} mm \
             from the hopper's axis, outside the hopper (room {room:.2} mm at the region's \
             bottom, z = {z_lo} mm); the region is in the hopper's frame (x, y from its \
             axis, z from the floor)",
            f.region_x_mm
        );
    }
    if f.count == 0 {
        bail!("fill.count = 0: at least one bead is needed");
    }
    positive(f.rate_per_s, "fill.rate_per_s")?;
    positive(f.batch_interval_s, "fill.batch_interval_s")?;
    positive(f.bulk_volume_mm3, "fill.bulk_volume_mm3")?;
    let cone_volume = std::f64::consts::PI * h.cone_height_mm / 3.0
        * (h.radius_at_mm(0.0).powi(2)
            + h.radius_at_mm(0.0) * h.radius_at_mm(h.cone_height_mm)
            + h.radius_at_mm(h.cone_height_mm).powi(2));
    let volume = cone_volume
        + std::f64::consts::PI * (0.5 * h.top_diameter_mm).powi(2) * h.straight_height_mm;
    if f.bulk_volume_mm3 > volume {
        bail!(
            "fill.bulk_volume_mm3 = {}: more than the hopper holds ({volume:.1} mm3)",
            f.bulk_volume_mm3
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use crate::config::from_str;

    const AOR: &str = include_str!("../../configs/aor.toml");

    fn err(set: &[&str]) -> String {
        let o: Vec<String> = set.iter().map(|s| s.to_string()).collect();
        let e = from_str(AOR, "aor.toml", &o).expect_err("must be refused");
        format!("{e:#}")
    }

    #[test]
    fn the_shipped_config_is_a_hopper_test_without_trough_tables() {
        let c = from_str(AOR, "aor.toml", &[]).expect("aor.toml is valid");
        let h = c.hopper.as_ref().expect("a hopper");
        assert!((h.lift_s() - h.lift_height_mm / h.lift_speed_mm_s).abs() < 1e-15);
        assert_eq!(super::gravity_m_s2(&c), super::STANDARD_GRAVITY);
        let mut tree = toml::Table::try_from(&c).expect("serialises");
        super::without_trough_case(&mut tree);
        assert!(!tree.contains_key("trough") && !tree.contains_key("silo"));
        assert!(tree.contains_key("hopper"));
    }

    #[test]
    fn bad_hopper_values_name_their_field() {
        for (set, field) in [
            (
                "hopper.outlet_diameter_mm=-1.0",
                "hopper.outlet_diameter_mm",
            ),
            ("hopper.outlet_diameter_mm=1.0", "hopper.outlet_diameter_mm"),
            ("hopper.top_diameter_mm=2.5", "hopper.top_diameter_mm"),
            (
                "hopper.straight_height_mm=-2.0",
                "hopper.straight_height_mm",
            ),
            ("hopper.lift_speed_mm_s=0.0", "hopper.lift_speed_mm_s"),
            ("hopper.segments=2", "hopper.segments"),
            ("hopper.fit_band=[0.9, 0.1]", "hopper.fit_band"),
            ("hopper.sectors=0", "hopper.sectors"),
            ("time.vibration_s=0.3", "time.vibration_s"),
            ("time.generation_s=0.05", "time.generation_s"),
            ("fill.region_x_mm=[-6.0, 6.0]", "fill.region_x_mm"),
            ("fill.region_z_mm=[5.0, 30.0]", "fill.region_z_mm"),
            ("fill.bulk_volume_mm3=5000.0", "fill.bulk_volume_mm3"),
            ("environment.gravity_m_s2=-1.62", "environment.gravity_m_s2"),
        ] {
            let e = err(&[set]);
            assert!(e.contains(field), "{set}: {e}");
        }
        let e = err(&["hopper.lift_speed=5.0"]);
        assert!(e.contains("lift_speed"), "an unknown key is named: {e}");
    }

    #[test]
    fn lunar_gravity_is_taken() {
        let c =
            from_str(AOR, "aor.toml", &["environment.gravity_m_s2=1.62".into()]).expect("valid");
        assert_eq!(super::gravity_m_s2(&c), 1.62);
    }
}
