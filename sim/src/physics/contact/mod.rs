//! Contact physics composed of parts: normal, tangential, rolling, cohesion, and whatever
//! later issues add.
//!
//! The engine finds the touching pairs and wall contacts, fills one [`Contact`] per
//! contact with geometry and relative motion, copies in its history, and hands batches of
//! them to each part in turn. A part reads what earlier parts wrote (the normal force,
//! say) and adds its own force, torque or spin resistance. Dispatch is once per part per
//! batch, never per contact, and a new part needs no edit to the engine: write one file
//! with a type that implements [`ContactPart`], and add one line to [`registry`].

pub mod fused;
pub mod hertz;
pub mod kernel;
pub mod mindlin_no_slip;
pub mod registry;
pub mod rolling_type_a;
pub mod sjkr;

use crate::error::SimError;
use crate::physics::material::PairParams;
use crate::Vec3;

/// Per-contact history capacity in f64 slots, summed over all parts of a model: the
/// most that the registered parts need together (the tangential part's 4). Every
/// listed pair keeps this many slots whether it touches or not, so it is kept at what
/// is needed: at 8 the paper case's late fill was 7 % slower (docs/PERFORMANCE.md,
/// round n). A part that needs more raises it (a model that does not fit is refused
/// with a message that says so).
pub const MAX_HISTORY: usize = 4;

/// One contact between particle `i` and a particle `j` or a wall, as the parts see it.
///
/// Conventions: `n` is the unit normal from i's centre towards the other body; forces
/// are those acting on i (the engine applies the opposite to j).
#[derive(Debug, Clone, Copy, Default)]
pub struct Contact {
    pub i: u32,
    /// Other particle, or the wall's index for wall contacts.
    pub j: u32,
    pub is_wall: bool,
    /// Index into the pair parameter table.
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
    /// Normal force magnitude on the pair, positive when repulsive (N). Written by the
    /// normal part, adjusted by cohesion.
    pub fn_total: f64,
    /// The elastic part of the normal force (N).
    pub fn_elastic: f64,
    /// sqrt(R* delta_n), shared by the Hertz-Mindlin stiffnesses (m).
    pub sqrt_rd: f64,
    /// sqrt(sqrt(R* delta_n) m*), shared by the Hertz-Mindlin damping terms.
    pub root_rdm: f64,
    /// Tangential force on i (N).
    pub ft: Vec3,
    /// Torques on i and on j (N m).
    pub torque_i: Vec3,
    pub torque_j: Vec3,
    /// Spin resistance (N m) on i and on j, applied against each particle's own spin.
    pub spin_resist_i: f64,
    pub spin_resist_j: f64,
    /// History of all parts, each at its own offset.
    pub history: [f64; MAX_HISTORY],
}

/// What every part may read besides the contacts.
#[derive(Debug, Clone, Copy)]
pub struct PartContext<'a> {
    pub dt: f64,
    pub pairs: &'a [PairParams],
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
    pub fn name(self) -> &'static str {
        match self {
            Category::Normal => "normal",
            Category::Cohesion => "cohesion",
            Category::Tangential => "tangential",
            Category::Rolling => "rolling",
        }
    }
}

/// One piece of contact physics.
pub trait ContactPart: Send + Sync + std::fmt::Debug {
    /// The name it is chosen by in config.
    fn name(&self) -> &'static str;
    fn category(&self) -> Category;
    /// How many f64 of per-contact history it keeps.
    fn history_len(&self) -> usize {
        0
    }
    /// Acts on a batch of contacts; `history` is this part's offset into
    /// [`Contact::history`].
    fn apply(&self, ctx: &PartContext<'_>, contacts: &mut [Contact], history: usize);

    /// Rewrites this part's history (its own `history_len()` entries) for the same
    /// contact seen from the other particle: i and j swapped, so `n`, the relative motion
    /// and every force on i change sign. Returns whether it could. The engine renumbers
    /// particles for locality only when every part of the model can; the default is
    /// right for parts without history.
    fn mirror_history(&self, _history: &mut [f64]) -> bool {
        self.history_len() == 0
    }
}

/// Free parameters of a part, by name, from config. Parts take what they know and the
/// builder refuses what is left over.
pub type PartParams = std::collections::BTreeMap<String, f64>;

/// The chosen parts of a model and their history layout.
#[derive(Debug)]
pub struct ContactModel {
    parts: Vec<(Box<dyn ContactPart>, usize)>,
    history_len: usize,
    fused: Option<kernel::Fused>,
}

/// Names of the parts of a model, as config gives them. `None` leaves a category out.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelSpec {
    pub normal: String,
    pub tangential: Option<String>,
    pub rolling: Option<String>,
    pub cohesion: Option<(String, PartParams)>,
}

impl Default for ModelSpec {
    /// The seed paper's model: Hertz, no-slip Mindlin with the unloading correction, and
    /// EDEM's type A rolling friction.
    fn default() -> Self {
        ModelSpec {
            normal: "hertz".into(),
            tangential: Some("mindlin_no_slip".into()),
            rolling: Some("type_a".into()),
            cohesion: None,
        }
    }
}

impl ContactModel {
    /// Builds a model from part names, through the registry.
    pub fn from_spec(spec: &ModelSpec) -> Result<Self, SimError> {
        let empty = PartParams::new();
        let mut parts = vec![registry::build(Category::Normal, &spec.normal, &empty)?];
        if let Some(n) = &spec.tangential {
            parts.push(registry::build(Category::Tangential, n, &empty)?);
        }
        if let Some(n) = &spec.rolling {
            parts.push(registry::build(Category::Rolling, n, &empty)?);
        }
        if let Some((n, p)) = &spec.cohesion {
            parts.push(registry::build(Category::Cohesion, n, p)?);
        }
        Self::from_parts(parts)
    }

    /// Builds a model from parts; orders them by category and lays out their history.
    pub fn from_parts(mut parts: Vec<Box<dyn ContactPart>>) -> Result<Self, SimError> {
        parts.sort_by_key(|p| p.category());
        for w in parts.windows(2) {
            if w[0].category() == w[1].category() {
                return Err(SimError::invalid(
                    format!("contact.{}", w[0].category().name()),
                    format!(
                        "two parts of one category ('{}' and '{}')",
                        w[0].name(),
                        w[1].name()
                    ),
                ));
            }
        }
        if parts.first().map(|p| p.category()) != Some(Category::Normal) {
            return Err(SimError::invalid(
                "contact.normal",
                "a normal part is required",
            ));
        }
        let mut offset = 0;
        let mut laid = Vec::with_capacity(parts.len());
        for p in parts {
            let len = p.history_len();
            laid.push((p, offset));
            offset += len;
        }
        if offset > MAX_HISTORY {
            return Err(SimError::invalid(
                "contact",
                format!(
                    "the parts need {offset} history slots, more than the engine's \
                     {MAX_HISTORY} (raise sim::contact::MAX_HISTORY for such a model)"
                ),
            ));
        }
        let names: Vec<&str> = laid.iter().map(|(p, _)| p.name()).collect();
        let fused = registry::fused_for(&names);
        Ok(ContactModel {
            parts: laid,
            history_len: offset,
            fused,
        })
    }

    /// The fused kernel the engine runs this model with, if the registry has one.
    pub fn fused(&self) -> Option<kernel::Fused> {
        self.fused
    }

    /// The same model run part by part (to check or profile the fused kernel).
    pub fn unfused(mut self) -> Self {
        self.fused = None;
        self
    }

    /// Total per-contact history (f64 slots).
    pub fn history_len(&self) -> usize {
        self.history_len
    }

    /// Names of the parts in the order they act.
    pub fn part_names(&self) -> Vec<&'static str> {
        self.parts.iter().map(|(p, _)| p.name()).collect()
    }

    /// Rewrites a pair's history for i and j swapped (see
    /// [`ContactPart::mirror_history`]); false if some part cannot.
    pub fn mirror_history(&self, h: &mut [f64; MAX_HISTORY]) -> bool {
        self.parts.iter().all(|(part, offset)| {
            let end = offset + part.history_len();
            part.mirror_history(&mut h[*offset..end])
        })
    }

    /// Whether every part can mirror its history, so particles may be renumbered.
    pub fn can_mirror(&self) -> bool {
        self.mirror_history(&mut [0.0; MAX_HISTORY])
    }

    /// Runs every part over a batch.
    pub fn apply(&self, ctx: &PartContext<'_>, contacts: &mut [Contact]) {
        for (part, offset) in &self.parts {
            part.apply(ctx, contacts, *offset);
        }
    }
}

/// -2 sqrt(5/6): the factor of the damping terms of eqs. (3) and (4a).
pub const DAMPING_FACTOR: f64 = -1.825_741_858_350_553_8;
