//! Contact physics composed of parts: normal, cohesion, tangential and rolling, one file
//! each, chosen by name in config.
//!
//! The engine finds the touching pairs and wall contacts and fills one [`Contact`] per
//! contact: its geometry and relative motion, the shared Hertz geometry sqrt(R* delta)
//! (computed once, by the engine, not by a part), the pair's coefficients and the
//! contact's history. It hands batches of them to each part in turn. A part reads what
//! earlier parts wrote (the normal force, say) and adds its own force, torque or spin
//! resistance. Dispatch is once per part per batch, never per contact.
//!
//! A part stands alone: it declares (in its [`PartInfo`]) its parameters, the quantities
//! of the record it needs from earlier parts and those it provides, and derives its own
//! per-pair coefficients from the materials and the pair's values
//! ([`ContactPart::pair_coefficients`]). A model whose parts cannot work together (a
//! tangential part that needs a Hertzian normal part, behind another normal part) is
//! refused when it is built, naming the parts ([`ContactModel::build`]).
//!
//! To add a part: write one file with a type that implements [`ContactPart`] and
//! [`Registered`], and add one line to [`registry::PARTS`]. Its parameters then come from
//! config (model-wide ones from its category's table, per-pair ones as
//! `<name>_pp`/`<name>_pw`) with no other edit.

pub mod damping;
pub mod fused;
pub mod hertz;
pub mod hertz_viscoelastic;
pub mod hooke;
pub mod kernel;
pub mod mindlin_no_slip;
mod model;
pub mod registry;
pub mod rolling_type_a;
pub mod sjkr;

pub use crate::physics::params::{Bound, Param, PartParams, Scope, Values};
pub use model::{ContactModel, ModelSpec, PartChoice};

use crate::error::SimError;
use crate::physics::material::Material;
use crate::Vec3;

/// Per-contact history capacity in f64 slots, summed over all parts of a model: the
/// most that the registered parts need together (the tangential part's 4). Every
/// listed pair keeps this many slots whether it touches or not, so it is kept at what
/// is needed (see docs/PERFORMANCE.md, "History slots"). A part that needs more raises
/// it (a model that does not fit is refused with a message that says so).
pub const MAX_HISTORY: usize = 4;

/// Per-pair coefficient capacity in f64 slots, summed over all parts of a model: the
/// most a registered composition needs (`hertz_viscoelastic` 3, Mindlin 3, type A 1; the
/// paper's model needs 6). Each contact copies them into the kernel's block, so it is
/// kept at what is needed; a part that needs more raises it (a model that does not fit
/// is refused with a message that says so).
pub const MAX_COEFFICIENTS: usize = 7;

/// A contact's history, each part's slots at its own offset ([`Slots::history`]).
pub type History = [f64; MAX_HISTORY];

/// A material pair's coefficients, each part's at its own offset
/// ([`Slots::coefficients`]).
pub type Coefficients = [f64; MAX_COEFFICIENTS];

/// Geometry and relative motion of one contact between particle `i` and a particle `j`
/// or a wall.
///
/// Conventions: `n` is the unit normal from i's centre towards the other body; forces
/// are those acting on i (the engine applies the opposite to j).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Geometry {
    pub i: u32,
    /// Other particle, or the wall's index for wall contacts.
    pub j: u32,
    pub is_wall: bool,
    /// Index of the material pair (into the model's coefficient table).
    pub pair: u32,
    pub n: Vec3,
    /// Normal overlap delta_n > 0 (m).
    pub overlap: f64,
    /// Equivalent radius R* and mass m* (for walls R_i and m_i).
    pub r_eff: f64,
    pub m_eff: f64,
    pub r_i: f64,
    /// Radius of j (zero for walls).
    pub r_j: f64,
    /// Approach speed (v_i - v_j) . n; positive while closing (m/s).
    pub vn: f64,
    /// Tangential relative velocity of i with respect to j at the contact point (m/s).
    pub vt: Vec3,
}

impl Geometry {
    /// Splits the relative velocity `vrel` of i with respect to j at the contact point
    /// into its normal and tangential parts.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        i: u32,
        j: u32,
        is_wall: bool,
        pair: u32,
        n: Vec3,
        overlap: f64,
        r_eff: f64,
        m_eff: f64,
        r_i: f64,
        r_j: f64,
        vrel: Vec3,
    ) -> Self {
        let vn = vrel.dot(&n);
        Geometry {
            i,
            j,
            is_wall,
            pair,
            n,
            overlap,
            r_eff,
            m_eff,
            r_i,
            r_j,
            vn,
            vt: vrel - n * vn,
        }
    }
}

/// One contact as the parts see it: what the engine filled in, then what the parts
/// write, each output starting at zero.
#[derive(Debug, Clone, Copy, Default)]
pub struct Contact {
    pub geometry: Geometry,
    /// sqrt(R* delta_n) (m): the Hertz contact radius, computed by the engine.
    pub sqrt_rd: f64,
    /// sqrt(sqrt(R* delta_n) m*), the root the Hertz-Mindlin damping terms share,
    /// computed by the engine.
    pub root_rdm: f64,
    /// The pair's coefficients of every part, each at its own offset.
    pub coefficients: Coefficients,
    /// History of every part, each at its own offset.
    pub history: History,
    /// Normal force magnitude on the pair, positive when repulsive (N)
    /// ([`Quantity::NormalForce`]).
    pub fn_total: f64,
    /// The elastic part of the normal force (N) ([`Quantity::ElasticNormalForce`]).
    pub fn_elastic: f64,
    /// Tangential force on i (N).
    pub ft: Vec3,
    /// Torques on i and on j (N m).
    pub torque_i: Vec3,
    pub torque_j: Vec3,
    /// Spin resistance (N m) on i and on j, applied against each particle's own spin.
    pub spin_resist_i: f64,
    pub spin_resist_j: f64,
}

impl Contact {
    /// A contact before any part has acted: the shared geometry computed from `g`, the
    /// outputs zero.
    #[inline(always)]
    pub fn new(g: Geometry, coefficients: &Coefficients, history: &History) -> Self {
        let sqrt_rd = (g.r_eff * g.overlap).sqrt();
        Contact {
            geometry: g,
            sqrt_rd,
            root_rdm: (sqrt_rd * g.m_eff).sqrt(),
            coefficients: *coefficients,
            history: *history,
            ..Default::default()
        }
    }

    /// The total force on i: the tangential force less the normal force along n.
    #[inline]
    pub fn force(&self) -> Vec3 {
        self.ft - self.geometry.n * self.fn_total
    }
}

/// Where a part's slots lie in the record: its history and its coefficients.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Slots {
    pub history: usize,
    pub coefficients: usize,
}

/// What every part may read besides the contacts.
#[derive(Debug, Clone, Copy)]
pub struct PartContext {
    pub dt: f64,
}

/// The category of a part; a model has at most one part of each, applied in this order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Category {
    Normal,
    Cohesion,
    Tangential,
    Rolling,
}

impl Category {
    /// Every category, in the order their parts act.
    pub const ALL: [Category; 4] = [
        Category::Normal,
        Category::Cohesion,
        Category::Tangential,
        Category::Rolling,
    ];

    /// The name it has in config (`[contact] normal = ...`).
    pub fn name(self) -> &'static str {
        match self {
            Category::Normal => "normal",
            Category::Cohesion => "cohesion",
            Category::Tangential => "tangential",
            Category::Rolling => "rolling",
        }
    }
}

/// A quantity of the contact record that a part writes and later parts read; parts
/// declare which they need and provide, and a model is built only if every need is met
/// by an earlier part.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// [`Contact::fn_total`]: the normal force.
    NormalForce,
    /// [`Contact::fn_elastic`]: the elastic part of the normal force.
    ElasticNormalForce,
    /// The normal force is Hertz's, so the contact radius is sqrt(R* delta)
    /// ([`Contact::sqrt_rd`]): what Mindlin's tangential stiffness 8 G* a assumes.
    HertzianContact,
}

impl Quantity {
    pub fn describe(self) -> &'static str {
        match self {
            Quantity::NormalForce => "the normal force",
            Quantity::ElasticNormalForce => "the elastic normal force",
            Quantity::HertzianContact => {
                "a Hertzian normal contact (contact radius sqrt(R* delta))"
            }
        }
    }
}

/// What a part is, as the registry and the model read it.
#[derive(Debug, Clone, Copy)]
pub struct PartInfo {
    /// The name it is chosen by in config.
    pub name: &'static str,
    pub category: Category,
    /// Its parameters: model-wide ones and per-pair ones ([`Param::scope`]).
    pub parameters: &'static [Param],
    /// Quantities earlier parts must have written.
    pub needs: &'static [Quantity],
    /// Quantities it writes for later parts.
    pub provides: &'static [Quantity],
    /// f64 of per-contact history it keeps.
    pub history: usize,
    /// f64 of per-pair coefficients it derives.
    pub coefficients: usize,
}

/// One material pair as a part derives its coefficients from it: the two materials and
/// the pair's values of the part's per-pair parameters (checked against the part's
/// declaration, defaults filled in).
#[derive(Debug, Clone, Copy)]
pub struct PairInput<'a> {
    pub a: &'a Material,
    pub b: &'a Material,
    pub values: &'a Values,
}

/// One piece of contact physics.
pub trait ContactPart: Send + Sync + std::fmt::Debug {
    fn info(&self) -> &'static PartInfo;

    /// Writes this part's coefficients of one material pair (its `info().coefficients`
    /// slots) into `out`, from the materials and the pair's values.
    fn pair_coefficients(&self, _pair: &PairInput<'_>, _out: &mut [f64]) -> Result<(), SimError> {
        Ok(())
    }

    /// Acts on a batch of contacts; `at` gives this part's offsets into
    /// [`Contact::history`] and [`Contact::coefficients`].
    fn apply(&self, ctx: &PartContext, contacts: &mut [Contact], at: Slots);

    /// Rewrites this part's history (its own `info().history` entries) for the same
    /// contact seen from the other particle: i and j swapped, so `n`, the relative motion
    /// and every force on i change sign. Returns whether it could. The engine renumbers
    /// particles for locality only when every part of the model can; the default is
    /// right for parts without history.
    fn mirror_history(&self, _history: &mut [f64]) -> bool {
        self.info().history == 0
    }
}

/// A part the registry can make: its description and its constructor from its
/// model-wide parameters (checked against [`PartInfo::parameters`] first).
pub trait Registered: ContactPart + Sized + 'static {
    const INFO: PartInfo;
    fn new(params: &Values) -> Result<Self, SimError>;
}
