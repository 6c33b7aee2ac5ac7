//! The config's shape. Lengths in mm, times in s, angles in degrees, as the names say;
//! the scenario converts to SI at the edge.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimConfig {
    #[serde(default)]
    pub run: RunSection,
    pub time: TimeSection,
    pub particles: MaterialSection,
    pub wall_material: WallMaterialSection,
    pub contact: ContactSection,
    pub trough: TroughSection,
    pub fill: FillSection,
    pub drive: DriveSection,
    pub silo: SiloSection,
    #[serde(default)]
    pub measures: MeasuresSection,
    #[serde(default)]
    pub output: OutputSection,
    /// Physical effects beyond the contact law, by name (`sim::physics::effects`), e.g.
    /// `[[effects]] name = "air_drag"`.
    #[serde(default)]
    pub effects: Vec<EffectSection>,
    /// The angle-of-repose test instead of the trough case (`crate::config::hopper`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hopper: Option<super::hopper::HopperSection>,
    /// Gravity (default 9.81 m/s^2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub environment: Option<super::hopper::EnvironmentSection>,
}

// No deny_unknown_fields: serde cannot combine it with `flatten`; the part or
// effect refuses parameters it does not know, by name.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EffectSection {
    pub name: String,
    #[serde(flatten)]
    pub params: std::collections::BTreeMap<String, f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSection {
    #[serde(default = "default_name")]
    pub name: String,
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Worker threads (results are identical for any count).
    #[serde(default = "default_threads")]
    pub threads: usize,
}

fn default_name() -> String {
    "run".into()
}
fn default_seed() -> u64 {
    32452843
}
fn default_threads() -> usize {
    1
}

impl Default for RunSection {
    fn default() -> Self {
        RunSection {
            name: default_name(),
            seed: default_seed(),
            threads: default_threads(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimeSection {
    /// Fixed time step; or give `rayleigh_fraction`.
    pub dt_s: Option<f64>,
    pub rayleigh_fraction: Option<f64>,
    /// Fill and settling before the drive starts.
    pub generation_s: f64,
    pub vibration_s: f64,
    pub record_every_s: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSection {
    pub diameter_mm: f64,
    pub density_kg_m3: f64,
    pub shear_modulus_pa: f64,
    pub poisson_ratio: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallMaterialSection {
    pub density_kg_m3: f64,
    pub shear_modulus_pa: f64,
    pub poisson_ratio: f64,
}

/// The contact model (see [`crate::config::contact`]): one part per category, each a
/// name (`normal = "hertz"`; `"none"` leaves a category out) or a table of the name and
/// the part's model-wide parameters (`normal = { model = "hooke",
/// characteristic_velocity_m_s = 0.5 }`), and the values set per material pair as
/// `<name>_pp` (particle-particle) and `<name>_pw` (particle-wall): `restitution_pp`,
/// `friction_pw`, and whatever a part declares. Raw TOML values here, so that a mistake
/// is reported with its field's name when the section is read
/// ([`crate::config::contact::ContactSpec::of`]).
// No deny_unknown_fields: serde cannot combine it with `flatten`; an unknown key is
// refused by name when the section is read.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactSection {
    #[serde(default = "default_normal")]
    pub normal: toml::Value,
    #[serde(default = "default_tangential")]
    pub tangential: toml::Value,
    #[serde(default = "default_rolling")]
    pub rolling: toml::Value,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cohesion: Option<toml::Value>,
    /// Pair values of the beads on the trough's side walls and cover plate where they
    /// differ from the floor's `_pw` ones, by name without the class suffix, e.g.
    /// `side_walls = { friction = 0.4 }`; the rest are the `_pw` values.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub side_walls: Option<toml::Table>,
    /// The values per material pair, `<name>_pp` and `<name>_pw`.
    #[serde(flatten)]
    pub pairs: std::collections::BTreeMap<String, toml::Value>,
}

fn default_normal() -> toml::Value {
    toml::Value::String("hertz".into())
}
fn default_tangential() -> toml::Value {
    toml::Value::String("mindlin_no_slip".into())
}
fn default_rolling() -> toml::Value {
    toml::Value::String("type_a".into())
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TroughSection {
    pub length_mm: f64,
    pub width_mm: f64,
    pub inclination_deg: f64,
    /// h, or give `y_h` = h / d_p (eq. 11).
    pub asperity_height_mm: Option<f64>,
    pub y_h: Option<f64>,
    /// tan(alpha), or give `y_a`.
    pub tan_alpha: Option<f64>,
    pub y_a: Option<f64>,
    /// tan(beta), or give `y_b`.
    pub tan_beta: Option<f64>,
    pub y_b: Option<f64>,
    pub cover_height_mm: f64,
    /// Use this STL triangle mesh (e.g. the peer's `make_trough_stl.py` output) for all
    /// trough walls instead of the analytic floor and planes. Relative paths are taken
    /// from the working directory. The teeth above still set phi_a and the discharge end.
    #[serde(default)]
    pub mesh_stl: Option<String>,
    /// Metres per STL unit (1.0 for the peer's files, 1e-3 for files in mm).
    #[serde(default = "default_mesh_scale")]
    pub mesh_scale_m: f64,
}

fn default_mesh_scale() -> f64 {
    1.0
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FillSection {
    pub count: usize,
    pub region_x_mm: [f64; 2],
    /// Defaults to the trough's width.
    pub region_y_mm: Option<[f64; 2]>,
    pub region_z_mm: [f64; 2],
    pub rate_per_s: f64,
    #[serde(default = "default_batch")]
    pub batch_interval_s: f64,
    #[serde(default = "default_fill_velocity")]
    pub initial_velocity_mm_s: [f64; 3],
    /// Bulk volume V_tot of the fill (eq. 8).
    pub bulk_volume_mm3: f64,
    /// Polydispersity: each bead's diameter is drawn uniformly within
    /// `particles.diameter_mm * (1 +- diameter_spread)`; 0 (the default) is one size.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub diameter_spread: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

fn default_batch() -> f64 {
    0.01
}
fn default_fill_velocity() -> [f64; 3] {
    [0.0, 0.0, -50.0]
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveSection {
    pub amplitude_mm: f64,
    pub frequency_hz: f64,
    #[serde(default)]
    pub phase_deg: f64,
    /// The trough's motion along its axis from a file instead of the sine: a CSV
    /// `t_s,x_mm,v_mm_s` of time from the drive's start, position and velocity (the
    /// twin's reconstruction of a measured motion writes it). `amplitude_mm` and
    /// `frequency_hz` then only describe the commanded drive. Relative paths are taken
    /// from the working directory.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub motion_csv: Option<String>,
    /// The trough's motion across its axis, locked to the axial one (an exciter's
    /// mount is never perfectly stiff); none by default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cross_axis: Option<CrossAxisSection>,
}

/// Cross-axis motion: along the floor's normal and across the trough, each a fraction
/// of the axial displacement, delayed by `phase_deg` of the drive's period:
/// `z(t) = normal_fraction * x(t - phase / (2 pi f))`, likewise `y` with
/// `lateral_fraction`; with a motion file the axial motion is the file's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CrossAxisSection {
    #[serde(default)]
    pub normal_fraction: f64,
    #[serde(default)]
    pub lateral_fraction: f64,
    #[serde(default)]
    pub phase_deg: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SiloSection {
    pub diameter_mm: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeasuresSection {
    /// Vibration times at which the coordination distribution is taken.
    #[serde(default)]
    pub coordination_times_s: Vec<f64>,
    #[serde(default = "default_critical")]
    pub critical_distance_dp: f64,
    /// The selected particle set (SP) of eq. 12: beads whose x lies in this range when
    /// the drive starts. Defaults to all beads.
    #[serde(default)]
    pub set_x_mm: Option<[f64; 2]>,
    /// The steady velocity v_cs is the median of v_c over these vibration times (the
    /// paper's 1.5-6.5 s, §4.1); over the whole run if absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vcs_window_s: Option<[f64; 2]>,
}

fn default_critical() -> f64 {
    1.73
}

impl Default for MeasuresSection {
    fn default() -> Self {
        MeasuresSection {
            coordination_times_s: Vec::new(),
            critical_distance_dp: default_critical(),
            set_x_mm: None,
            vcs_window_s: None,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// Seconds between VTK snapshots; none if absent.
    #[serde(default)]
    pub vtk_every_s: Option<f64>,
    /// Seconds between bead frames in a rerun recording (`vibrotwin sim --rrd`); 0.01 if
    /// absent. The recording's time series take every record step regardless.
    #[serde(default)]
    pub rrd_every_s: Option<f64>,
}

impl TroughSection {
    /// h in mm, from `asperity_height_mm` or `y_h` d_p.
    pub fn h_mm(&self, d_p_mm: f64) -> f64 {
        self.asperity_height_mm
            .or(self.y_h.map(|y| y * d_p_mm))
            .unwrap_or(f64::NAN)
    }
    pub fn tan_a(&self) -> f64 {
        self.tan_alpha.or(self.y_a).unwrap_or(f64::NAN)
    }
    pub fn tan_b(&self) -> f64 {
        self.tan_beta.or(self.y_b).unwrap_or(f64::NAN)
    }
}
