//! The `[contact]` section as the engine takes it. Each category (`normal`, `tangential`,
//! `rolling`, `cohesion`) names its part, or is a table of the part's name (`model`) and
//! its model-wide parameters; every other key is a value set per material pair, its
//! name ending in the pair's class: `_pp` for particle-particle contacts, `_pw` for
//! particle-wall contacts. Nothing here knows a part: the engine's registry says which
//! parts exist, which parameters and pair values each takes, and refuses the rest by
//! field name, so a new part's parameters reach it with no edit here.
//!
//! ```toml
//! [contact]
//! normal = { model = "hooke", characteristic_velocity_m_s = 0.5 }
//! tangential = "none"
//! rolling = "type_a"
//! cohesion = { model = "sjkr", energy_density_j_per_m3 = 1000.0 }
//! restitution_pp = 0.9
//! restitution_pw = 0.3
//! rolling_friction_pp = 0.03
//! rolling_friction_pw = 0.03
//! side_walls = { friction = 0.4 }
//! ```
//!
//! `side_walls` (optional) gives the beads' values on the trough's side walls and cover
//! where they differ from the `_pw` ones (keys without the class suffix); the case then
//! puts those walls in a third material, elastically the walls' own, whose pairs with the
//! beads take the `_pw` values with these in their place (with the walls, `_pw`).

use super::schema::{ContactSection, SimConfig};
use anyhow::{bail, Result};
use sim::physics::contact::{registry, Category, ContactModel, ModelSpec, PartChoice, PartParams};
use sim::physics::material::{Material, MaterialId, MaterialTable, PairValues};

/// The pair classes: the suffix of a per-pair key and what it stands for.
pub const PAIR_CLASSES: [(&str, &str); 2] = [("pp", "particle-particle"), ("pw", "particle-wall")];

/// The `[contact]` section read: the model's parts and the values of each pair class.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactSpec {
    pub model: ModelSpec,
    /// Particle-particle values, errors naming them `contact.<name>_pp`.
    pub pp: PairValues,
    /// Particle-wall values, errors naming them `contact.<name>_pw`.
    pub pw: PairValues,
    /// The side walls' own values (`contact.side_walls`), if given, errors naming them
    /// `contact.side_walls.<name>`.
    pub side: Option<PairValues>,
}

impl ContactSpec {
    /// Reads the section; every error names the field.
    pub fn of(c: &ContactSection) -> Result<Self> {
        let model = ModelSpec {
            normal: match part(&c.normal, "normal")? {
                Some(p) => p,
                None => bail!(
                    "contact.normal = \"none\": a normal part is required (known: {})",
                    registry::names(Category::Normal).join(", ")
                ),
            },
            tangential: part(&c.tangential, "tangential")?,
            rolling: part(&c.rolling, "rolling")?,
            cohesion: match &c.cohesion {
                Some(v) => part(v, "cohesion")?,
                None => None,
            },
        };
        let mut pp = PairValues::default().named("contact.{}_pp");
        let mut pw = PairValues::default().named("contact.{}_pw");
        for (key, v) in &c.pairs {
            let field = format!("contact.{key}");
            let Some((name, class)) = key.rsplit_once('_') else {
                bail!("{field}: {}", UNKNOWN_KEY);
            };
            let values = match class {
                "pp" => &mut pp,
                "pw" => &mut pw,
                _ => bail!("{field}: {}", UNKNOWN_KEY),
            };
            values.values.insert(name.to_string(), number(v, &field)?);
        }
        let side = match &c.side_walls {
            None => None,
            Some(t) => {
                let mut side = PairValues::default().named(SIDE_FIELD);
                for (key, v) in t {
                    let field = SIDE_FIELD.replace("{}", key);
                    side.values.insert(key.clone(), number(v, &field)?);
                }
                Some(side)
            }
        };
        Ok(ContactSpec {
            model,
            pp,
            pw,
            side,
        })
    }

    /// The beads' values with the side walls, if `side_walls` is given: the `_pw` values
    /// with its values in their place. Errors name every value `contact.side_walls.<name>`:
    /// a bad `_pw` one is refused first by its own name (on the pair with the walls'
    /// material), so what the side-wall pair alone refuses comes of `side_walls`.
    pub fn side_values(&self) -> Option<PairValues> {
        let side = self.side.as_ref()?;
        let mut v = self.pw.clone().named(SIDE_FIELD);
        v.values
            .extend(side.values.iter().map(|(k, x)| (k.clone(), *x)));
        Some(v)
    }
}

/// How errors name a `side_walls` value.
const SIDE_FIELD: &str = "contact.side_walls.{}";

const UNKNOWN_KEY: &str = "unknown key (a part is chosen by normal, tangential, rolling or \
     cohesion; a value per material pair ends in _pp (particle-particle) or _pw \
     (particle-wall))";

/// A category's part: `"name"`, `"none"` (left out) or `{ model = "name", ... }`.
fn part(v: &toml::Value, category: &str) -> Result<Option<PartChoice>> {
    let field = format!("contact.{category}");
    match v {
        toml::Value::String(name) if name == "none" => Ok(None),
        toml::Value::String(name) => Ok(Some(PartChoice::named(name))),
        toml::Value::Table(t) => {
            let Some(model) = t.get("model") else {
                bail!("{field}: a table needs `model`, the part's name");
            };
            let toml::Value::String(name) = model else {
                bail!("{field}.model = {model}: must be a part's name, in quotes");
            };
            let mut params = PartParams::new();
            for (k, p) in t.iter().filter(|(k, _)| *k != "model") {
                params.insert(k.clone(), number(p, &format!("{field}.{k}"))?);
            }
            if name == "none" {
                if let Some(k) = params.keys().next() {
                    bail!("{field}.{k}: no part is chosen (model = \"none\")");
                }
                return Ok(None);
            }
            Ok(Some(PartChoice {
                name: name.clone(),
                params,
            }))
        }
        other => bail!(
            "{field} = {other}: must be a part's name (e.g. \"hertz\") or a table \
             {{ model = \"...\", <parameter> = <value>, ... }}"
        ),
    }
}

fn number(v: &toml::Value, field: &str) -> Result<f64> {
    match v {
        toml::Value::Float(x) => Ok(*x),
        toml::Value::Integer(i) => Ok(*i as f64),
        other => bail!("{field} = {other}: must be a number"),
    }
}

/// The particles' and the walls' materials of a config.
pub fn materials(c: &SimConfig) -> (Material, Material) {
    (
        Material::from_shear_modulus(
            c.particles.density_kg_m3,
            c.particles.shear_modulus_pa,
            c.particles.poisson_ratio,
        ),
        Material::from_shear_modulus(
            c.wall_material.density_kg_m3,
            c.wall_material.shear_modulus_pa,
            c.wall_material.poisson_ratio,
        ),
    )
}

impl ContactSpec {
    /// Sets the pair values of the particles' (`particles`) and the walls' (`walls`)
    /// material: particle-particle for the particles with themselves, particle-wall for
    /// the pairs with the walls' material.
    pub fn set_pairs(
        &self,
        mut set: impl FnMut(MaterialId, MaterialId, PairValues),
        particles: MaterialId,
        walls: MaterialId,
    ) {
        set(particles, particles, self.pp.clone());
        set(particles, walls, self.pw.clone());
        set(walls, walls, self.pw.clone());
    }

    /// With `side_walls`: the pairs of the side walls' material (`side`): the side
    /// values with the particles, `_pw` with the walls and with itself.
    pub fn set_side_pairs(
        &self,
        mut set: impl FnMut(MaterialId, MaterialId, PairValues),
        particles: MaterialId,
        walls: MaterialId,
        side: MaterialId,
    ) {
        if let Some(v) = self.side_values() {
            set(particles, side, v);
            set(walls, side, self.pw.clone());
            set(side, side, self.pw.clone());
        }
    }
}

/// Checks the section against the engine's parts: the parts exist and work together,
/// and each takes its parameters and pair values, within their bounds.
pub fn check(c: &SimConfig) -> Result<()> {
    let (particle, wall) = materials(c);
    check_section(&c.contact, particle, wall)
}

/// [`check`] for a `[contact]` section and the two materials it joins.
pub fn check_section(c: &ContactSection, particle: Material, wall: Material) -> Result<()> {
    let spec = ContactSpec::of(c)?;
    let mut t = MaterialTable::default();
    let (p, w) = (t.add(particle), t.add(wall));
    spec.set_pairs(|a, b, v| t.set_pair(a, b, v), p, w);
    if spec.side.is_some() {
        let s = t.add(wall);
        spec.set_side_pairs(|a, b, v| t.set_pair(a, b, v), p, w, s);
    }
    ContactModel::build(&spec.model, &t)?;
    Ok(())
}
