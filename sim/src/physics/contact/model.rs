//! A contact model: the chosen parts in category order, checked to work together, with
//! the layout of their history and coefficient slots and the table of every material
//! pair's coefficients.

use super::fused::{self, FusedKernel};
use super::{
    registry, Category, Coefficients, Contact, ContactPart, PairInput, PartContext, PartParams,
    Quantity, Scope, Slots, MAX_COEFFICIENTS, MAX_HISTORY,
};
use crate::error::SimError;
use crate::physics::material::MaterialTable;
use crate::physics::params::resolve;

/// One part as config chooses it: its name and its model-wide parameters.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PartChoice {
    pub name: String,
    pub params: PartParams,
}

impl PartChoice {
    /// The part of this name, without parameters.
    pub fn named(name: &str) -> Self {
        PartChoice {
            name: name.to_string(),
            params: PartParams::new(),
        }
    }
}

/// The parts of a model, as config gives them. `None` leaves a category out.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelSpec {
    pub normal: PartChoice,
    pub tangential: Option<PartChoice>,
    pub rolling: Option<PartChoice>,
    pub cohesion: Option<PartChoice>,
}

impl Default for ModelSpec {
    /// The seed paper's model: Hertz, no-slip Mindlin with the unloading correction, and
    /// EDEM's type A rolling friction.
    fn default() -> Self {
        ModelSpec {
            normal: PartChoice::named("hertz"),
            tangential: Some(PartChoice::named("mindlin_no_slip")),
            rolling: Some(PartChoice::named("type_a")),
            cohesion: None,
        }
    }
}

impl ModelSpec {
    /// The chosen part of each category, in the order the parts act.
    pub fn choices(&self) -> Vec<(Category, &PartChoice)> {
        [
            (Category::Normal, Some(&self.normal)),
            (Category::Cohesion, self.cohesion.as_ref()),
            (Category::Tangential, self.tangential.as_ref()),
            (Category::Rolling, self.rolling.as_ref()),
        ]
        .into_iter()
        .filter_map(|(c, p)| p.map(|p| (c, p)))
        .collect()
    }
}

/// The chosen parts of a model, their slots, and every material pair's coefficients.
#[derive(Debug)]
pub struct ContactModel {
    parts: Vec<(Box<dyn ContactPart>, Slots)>,
    history_len: usize,
    coefficients_len: usize,
    /// Per material pair (by [`MaterialTable::pair_index`]), every part's coefficients.
    table: Vec<Coefficients>,
    fused: Option<&'static FusedKernel>,
}

impl ContactModel {
    /// Builds a model from part names, through the registry, for the pairs of
    /// `materials` (checked with [`MaterialTable::finalize`]).
    pub fn build(spec: &ModelSpec, materials: &MaterialTable) -> Result<Self, SimError> {
        let parts = spec
            .choices()
            .into_iter()
            .map(|(c, p)| registry::build(c, &p.name, &p.params))
            .collect::<Result<Vec<_>, _>>()?;
        Self::from_parts(parts, materials)
    }

    /// Builds a model from parts: orders them by category, checks that each finds what
    /// it needs from the parts before it, lays out their slots and derives every pair's
    /// coefficients.
    pub fn from_parts(
        mut parts: Vec<Box<dyn ContactPart>>,
        materials: &MaterialTable,
    ) -> Result<Self, SimError> {
        parts.sort_by_key(|p| p.info().category);
        let who = |p: &dyn ContactPart| format!("{} '{}'", p.info().category.name(), p.info().name);
        for w in parts.windows(2) {
            if w[0].info().category == w[1].info().category {
                return Err(SimError::invalid(
                    format!("contact.{}", w[0].info().category.name()),
                    format!(
                        "two parts of one category ({} and {})",
                        who(&*w[0]),
                        who(&*w[1])
                    ),
                ));
            }
        }
        if parts.first().map(|p| p.info().category) != Some(Category::Normal) {
            return Err(SimError::invalid(
                "contact.normal",
                "a normal part is required",
            ));
        }
        check_needs(&parts)?;
        let (mut history, mut coefficients) = (0, 0);
        let mut laid = Vec::with_capacity(parts.len());
        for p in parts {
            let at = Slots {
                history,
                coefficients,
            };
            history += p.info().history;
            coefficients += p.info().coefficients;
            laid.push((p, at));
        }
        if history > MAX_HISTORY {
            return Err(SimError::invalid(
                "contact",
                format!(
                    "the parts need {history} history slots, more than the engine's \
                     {MAX_HISTORY} (raise sim::physics::contact::MAX_HISTORY for such a model)"
                ),
            ));
        }
        if coefficients > MAX_COEFFICIENTS {
            return Err(SimError::invalid(
                "contact",
                format!(
                    "the parts need {coefficients} coefficient slots per pair, more than the \
                     engine's {MAX_COEFFICIENTS} (raise \
                     sim::physics::contact::MAX_COEFFICIENTS for such a model)"
                ),
            ));
        }
        let names: Vec<&str> = laid.iter().map(|(p, _)| p.info().name).collect();
        let mut model = ContactModel {
            fused: fused::find(&names),
            parts: laid,
            history_len: history,
            coefficients_len: coefficients,
            table: Vec::new(),
        };
        model.table = model.derive(materials)?;
        Ok(model)
    }

    /// Every material pair's coefficients, each part's from its own per-pair parameters.
    fn derive(&self, materials: &MaterialTable) -> Result<Vec<Coefficients>, SimError> {
        materials.finalize()?;
        let n = materials.len();
        let mut table = vec![[0.0; MAX_COEFFICIENTS]; n * n];
        for a in 0..n {
            for b in 0..n {
                let (ma, mb) = (a as u16, b as u16);
                let (Some(m1), Some(m2), Some(values)) = (
                    materials.material(ma),
                    materials.material(mb),
                    materials.pair(ma, mb),
                ) else {
                    continue;
                };
                let field = |k: &str| values.field_of(k, a, b);
                for k in values.values.keys() {
                    let known = registry::is_pair_value(k)
                        || self.parts.iter().any(|(p, _)| {
                            p.info()
                                .parameters
                                .iter()
                                .any(|q| q.scope == Scope::Pair && q.name == k)
                        });
                    if !known {
                        return Err(SimError::invalid(
                            field(k),
                            format!(
                                "no contact part takes a per-pair value '{k}' (known: {})",
                                registry::pair_value_names().join(", ")
                            ),
                        ));
                    }
                }
                let row = &mut table[materials.pair_index(ma, mb) as usize];
                for (part, at) in &self.parts {
                    let info = part.info();
                    let who = format!("{} '{}'", info.category.name(), info.name);
                    let resolved = resolve(
                        &who,
                        info.parameters,
                        Scope::Pair,
                        |k| values.values.get(k).copied(),
                        field,
                    )?;
                    let input = PairInput {
                        a: m1,
                        b: m2,
                        values: &resolved,
                    };
                    let slots = &mut row[at.coefficients..at.coefficients + info.coefficients];
                    // a part names a pair value it refuses by its own name; the user
                    // wrote it as the pair's field
                    part.pair_coefficients(&input, slots).map_err(|e| match e {
                        SimError::Invalid { field: f, reason }
                            if info
                                .parameters
                                .iter()
                                .any(|q| q.scope == Scope::Pair && q.name == f) =>
                        {
                            SimError::invalid(field(f.as_str()), reason)
                        }
                        e => e,
                    })?;
                }
            }
        }
        Ok(table)
    }

    /// The fused kernel the engine runs this model with, if there is one.
    pub fn fused(&self) -> Option<&'static FusedKernel> {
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

    /// Total per-pair coefficients (f64 slots).
    pub fn coefficients_len(&self) -> usize {
        self.coefficients_len
    }

    /// Every material pair's coefficients, by [`MaterialTable::pair_index`].
    pub fn coefficients(&self) -> &[Coefficients] {
        &self.table
    }

    /// Names of the parts in the order they act.
    pub fn part_names(&self) -> Vec<&'static str> {
        self.parts.iter().map(|(p, _)| p.info().name).collect()
    }

    /// The parts in the order they act, with their slots.
    pub fn parts(&self) -> impl Iterator<Item = (&dyn ContactPart, Slots)> {
        self.parts.iter().map(|(p, at)| (&**p, *at))
    }

    /// Rewrites a pair's history for i and j swapped (see
    /// [`ContactPart::mirror_history`]); false if some part cannot.
    pub fn mirror_history(&self, h: &mut [f64; MAX_HISTORY]) -> bool {
        self.parts.iter().all(|(part, at)| {
            let end = at.history + part.info().history;
            part.mirror_history(&mut h[at.history..end])
        })
    }

    /// Whether every part can mirror its history, so particles may be renumbered.
    pub fn can_mirror(&self) -> bool {
        self.mirror_history(&mut [0.0; MAX_HISTORY])
    }

    /// Runs every part over a batch.
    pub fn apply(&self, ctx: &PartContext, contacts: &mut [Contact]) {
        for (part, at) in &self.parts {
            part.apply(ctx, contacts, *at);
        }
    }
}

/// Refuses a model in which a part needs a quantity that no part before it provides,
/// naming the parts.
fn check_needs(parts: &[Box<dyn ContactPart>]) -> Result<(), SimError> {
    let mut have: Vec<Quantity> = Vec::new();
    for (k, p) in parts.iter().enumerate() {
        let i = p.info();
        if let Some(need) = i.needs.iter().find(|q| !have.contains(q)) {
            let before: Vec<String> = parts[..k]
                .iter()
                .map(|o| {
                    let oi = o.info();
                    let gives: Vec<&str> = oi.provides.iter().map(|q| q.describe()).collect();
                    format!(
                        "{} '{}' provides {}",
                        oi.category.name(),
                        oi.name,
                        if gives.is_empty() {
                            "nothing".to_string()
                        } else {
                            gives.join(", ")
                        }
                    )
                })
                .collect();
            let providers: Vec<&str> = registry::PARTS
                .iter()
                .filter(|e| e.info.provides.contains(need))
                .map(|e| e.info.name)
                .collect();
            return Err(SimError::invalid(
                format!("contact.{}", i.category.name()),
                format!(
                    "{} '{}' needs {}, which no part before it provides ({}); parts that \
                     provide it: {}",
                    i.category.name(),
                    i.name,
                    need.describe(),
                    before.join("; "),
                    providers.join(", ")
                ),
            ));
        }
        have.extend_from_slice(i.provides);
    }
    Ok(())
}
