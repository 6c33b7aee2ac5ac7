//! The library of candidate effects: named, documented mechanisms the base model may be
//! missing, each with a strength parameter that is off (zero) by default. An effect
//! changes the model file (`crate::twin::model::ModelFile`) wherever the mechanism
//! belongs: a contact part, a body force, the trough's motion or shape, the beads'
//! sizes, the heap gauge's reading. The diagnosis takes each one's signature (the twin
//! with it minus the twin without it) and ranks them (`super::ranking`).
//!
//! One file and one registry line each: a new effect implements [`Effect`] in its own
//! file here and is named in [`LIBRARY`] (docs/ADDING-AN-EFFECT.md walks through one).
//! The base contact parameters the calibration tunes (e_pt, mu_s, mu_r) are written the
//! same way in [`base`], so that what re-tuning them absorbs is set aside alike.

pub mod air_drag;
pub mod base;
pub mod cohesion;
pub mod cross_axis;
pub mod gauge;
pub mod polydispersity;
pub mod restitution_speed;
pub mod side_walls;
pub mod teeth;

use crate::twin::model::ModelFile;
use anyhow::{bail, Result};

/// What an effect is, for the report and the fit.
#[derive(Debug, Clone, Copy)]
pub struct EffectInfo {
    /// Its name on the command line and in the JSON (`--apply NAME`).
    pub name: &'static str,
    /// One line for people.
    pub title: &'static str,
    /// The mechanism: how it changes the conveying or the reading.
    pub mechanism: &'static str,
    /// What the strength is, with its unit.
    pub strength: &'static str,
    /// The strength its signature is taken at: plausible, and large enough to stand out
    /// of the seed noise.
    pub probe: f64,
    /// The strengths that are physically possible.
    pub bounds: (f64, f64),
    /// A measurement (not an operating point) that would tell it apart from the others.
    pub isolate: &'static str,
    /// The prior standard deviation of the strength, for the base parameters the
    /// calibration set (None for a candidate: nothing is known of it beforehand).
    pub prior_sd: Option<f64>,
}

/// A candidate effect (or a base parameter): a direction in which the model can change.
pub trait Effect: Send + Sync {
    fn info(&self) -> EffectInfo;
    /// `model` with the effect at `strength` added to what it already has.
    fn apply(&self, model: &mut ModelFile, strength: f64) -> Result<()>;
}

/// The candidate effects the diagnosis tries, one line each.
pub static LIBRARY: &[&dyn Effect] = &[
    &cross_axis::CrossAxisMotion,
    &polydispersity::Polydispersity,
    &cohesion::Cohesion,
    &restitution_speed::RestitutionSpeed,
    &side_walls::SideWallFriction,
    &air_drag::AirDrag,
    &teeth::ToothHeight,
    &teeth::FlankSlopes,
    &gauge::GaugeGain,
    &gauge::GaugeOffset,
    &gauge::GaugeLag,
    &gauge::SiloPacking,
];

/// The effect of that name in `library`, or an error listing the names there are.
pub fn find<'a>(library: &[&'a dyn Effect], name: &str) -> Result<&'a dyn Effect> {
    match library.iter().find(|e| e.info().name == name) {
        Some(e) => Ok(*e),
        None => bail!(
            "no effect '{name}' in the library (known: {})",
            library
                .iter()
                .map(|e| e.info().name)
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// The effects named in a comma-separated list, in the library's order.
pub fn select<'a>(library: &[&'a dyn Effect], names: &str) -> Result<Vec<&'a dyn Effect>> {
    let wanted: Vec<&str> = names
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .collect();
    for w in &wanted {
        find(library, w)?;
    }
    Ok(library
        .iter()
        .copied()
        .filter(|e| wanted.contains(&e.info().name))
        .collect())
}

/// A pair value of the model's `[contact]` (e.g. `friction_pw`), which must be there.
pub(crate) fn pair_value(model: &ModelFile, key: &str) -> Result<f64> {
    match model.contact.pairs.get(key) {
        Some(toml::Value::Float(x)) => Ok(*x),
        Some(toml::Value::Integer(i)) => Ok(*i as f64),
        Some(other) => bail!("contact.{key} = {other}: must be a number"),
        None => bail!("contact.{key}: the model has no such value to change"),
    }
}

/// Sets a pair value of the model's `[contact]`.
pub(crate) fn set_pair_value(model: &mut ModelFile, key: &str, v: f64) {
    model
        .contact
        .pairs
        .insert(key.to_string(), toml::Value::Float(v));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_effect_is_off_at_zero_and_changes_the_model_at_its_probe() {
        let base = ModelFile::load(None, &[]).expect("paper");
        for e in LIBRARY.iter().chain(base::BASE) {
            let i = e.info();
            let mut m = base.clone();
            e.apply(&mut m, 0.0).expect("zero");
            assert_eq!(
                m, base,
                "{}: strength 0 must leave the model as it is",
                i.name
            );
            let mut m = base.clone();
            e.apply(&mut m, i.probe).expect("probe");
            assert_ne!(m, base, "{}: the probe must change the model", i.name);
            assert!(i.bounds.0 <= 0.0 && 0.0 <= i.bounds.1, "{}", i.name);
            assert!(i.bounds.0 <= i.probe && i.probe <= i.bounds.1, "{}", i.name);
            // what an effect writes is a model file the twin reads back
            let text = toml::to_string(&m).expect("serialises");
            let back = ModelFile::from_str(&text, i.name, &[]).expect("reads back");
            assert_eq!(back, m, "{}", i.name);
        }
    }

    #[test]
    fn names_are_unique_and_found() {
        let mut names: Vec<&str> = LIBRARY.iter().map(|e| e.info().name).collect();
        names.sort_unstable();
        let n = names.len();
        names.dedup();
        assert_eq!(names.len(), n);
        assert_eq!(
            find(LIBRARY, "cohesion").expect("there").info().name,
            "cohesion"
        );
        let e = find(LIBRARY, "magic").err().expect("unknown").to_string();
        assert!(e.contains("magic") && e.contains("cohesion"), "{e}");
        let s = select(LIBRARY, "gauge_gain, cohesion").expect("two");
        assert_eq!(s.len(), 2);
    }
}
