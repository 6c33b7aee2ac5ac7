//! Physical effects that are not contact laws: body forces chosen by name in config
//! (`[[effects]] name = "air_drag"`), registered in one place, each declaring its
//! parameters as the contact parts do. To add an effect, write one file with a type that
//! implements [`BodyForce`] and [`Registered`], and add one line to [`EFFECTS`]; its
//! parameters then come from its `[[effects]]` table with no other edit.

pub mod air_drag;

use crate::error::SimError;
use crate::hooks::BodyForce;
use crate::physics::params::{model_values, Param, PartParams, Values};

/// What an effect is, as the registry reads it.
#[derive(Debug, Clone, Copy)]
pub struct EffectInfo {
    /// The name it is chosen by in config.
    pub name: &'static str,
    /// Its parameters (all model-wide).
    pub parameters: &'static [Param],
}

/// An effect the registry can make: its description and its constructor from its
/// parameters (checked against [`EffectInfo::parameters`] first).
pub trait Registered: BodyForce + Sized + 'static {
    const INFO: EffectInfo;
    fn new(params: &Values) -> Result<Self, SimError>;
}

/// A registered effect.
#[derive(Debug, Clone, Copy)]
pub struct Entry {
    pub info: EffectInfo,
    make: fn(&Values) -> Result<Box<dyn BodyForce>, SimError>,
}

/// The entry of effect `E`.
pub const fn entry<E: Registered>() -> Entry {
    Entry {
        info: E::INFO,
        make: make::<E>,
    }
}

fn make<E: Registered>(params: &Values) -> Result<Box<dyn BodyForce>, SimError> {
    Ok(Box::new(E::new(params)?))
}

/// Every known effect, one line each.
pub const EFFECTS: &[Entry] = &[entry::<air_drag::AirDrag>()];

/// Builds the effect registered under `name` from its parameters, which are checked
/// against its declaration first (errors name the field `effects.<name>.<parameter>`).
pub fn build(name: &str, params: &PartParams) -> Result<Box<dyn BodyForce>, SimError> {
    let Some(e) = EFFECTS.iter().find(|e| e.info.name == name) else {
        let known: Vec<&str> = EFFECTS.iter().map(|e| e.info.name).collect();
        return Err(SimError::invalid(
            format!("effects.{name}"),
            format!("unknown effect (known: {})", known.join(", ")),
        ));
    };
    let who = format!("effect '{name}'");
    let field = |k: &str| format!("effects.{name}.{k}");
    (e.make)(&model_values(&who, e.info.parameters, params, field)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::params::Scope;

    #[test]
    fn every_registered_effect_builds_from_its_examples_and_takes_one_line() {
        for e in EFFECTS {
            assert_eq!(
                EFFECTS
                    .iter()
                    .filter(|o| o.info.name == e.info.name)
                    .count(),
                1
            );
            let mut p = PartParams::new();
            for q in e.info.parameters {
                assert_eq!(q.scope, Scope::Model, "{}.{}", e.info.name, q.name);
                assert!(q.bound.admits(q.example), "{}.{}", e.info.name, q.name);
                p.insert(q.name.into(), q.example);
            }
            let f = build(e.info.name, &p).expect("builds");
            assert_eq!(f.name(), e.info.name);
        }
        // what docs/ARCHITECTURE.md promises: one line per effect in this file
        let text = include_str!("mod.rs");
        let start = text.find("pub const EFFECTS").expect("table");
        let table = &text[start..start + text[start..].find("];").expect("end") + 2];
        assert_eq!(table.matches("entry::<").count(), EFFECTS.len());
        assert!(table.lines().all(|l| l.matches("entry::<").count() <= 1));
    }
}
