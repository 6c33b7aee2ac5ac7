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
//! ```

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
        Ok(ContactSpec { model, pp, pw })
    }
}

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
    ContactModel::build(&spec.model, &t)?;
    Ok(())
}
