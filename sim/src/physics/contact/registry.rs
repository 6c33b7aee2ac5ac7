//! The one place where contact parts are registered: one line per part. To add a part,
//! write its file (a type implementing [`ContactPart`] and [`Registered`]) and add its
//! line to [`PARTS`]; its name, category and parameters come from its own
//! [`PartInfo`].

use super::{Category, ContactPart, PartInfo, PartParams, Registered, Scope};
use crate::error::SimError;
use crate::physics::params::model_values;

/// A registered part: what it is, and how to make it from checked parameters.
#[derive(Debug, Clone, Copy)]
pub struct Entry {
    pub info: PartInfo,
    make: fn(&super::Values) -> Result<Box<dyn ContactPart>, SimError>,
}

/// The entry of part `P`.
pub const fn entry<P: Registered>() -> Entry {
    Entry {
        info: P::INFO,
        make: make::<P>,
    }
}

fn make<P: Registered>(params: &super::Values) -> Result<Box<dyn ContactPart>, SimError> {
    Ok(Box::new(P::new(params)?))
}

/// Every known part, one line each.
pub const PARTS: &[Entry] = &[
    entry::<super::hertz::Hertz>(),
    entry::<super::hertz_viscoelastic::HertzViscoelastic>(),
    entry::<super::hooke::Hooke>(),
    entry::<super::mindlin_no_slip::MindlinNoSlip>(),
    entry::<super::rolling_type_a::RollingTypeA>(),
    entry::<super::sjkr::Sjkr>(),
];

/// Names of the parts of a category.
pub fn names(category: Category) -> Vec<&'static str> {
    PARTS
        .iter()
        .filter(|e| e.info.category == category)
        .map(|e| e.info.name)
        .collect()
}

/// The entry registered under `name` in `category`.
pub fn find(category: Category, name: &str) -> Result<&'static Entry, SimError> {
    PARTS
        .iter()
        .find(|e| e.info.category == category && e.info.name == name)
        .ok_or_else(|| SimError::UnknownPart {
            category: category.name(),
            name: name.to_string(),
            known: names(category).join(", "),
        })
}

/// Builds the part registered under `name` in `category` from its model-wide
/// parameters, which are checked against its declaration first (errors name the field
/// `contact.<category>.<parameter>`).
pub fn build(
    category: Category,
    name: &str,
    params: &PartParams,
) -> Result<Box<dyn ContactPart>, SimError> {
    let e = find(category, name)?;
    let who = format!("{} '{}'", category.name(), name);
    let field = |k: &str| format!("contact.{}.{k}", category.name());
    (e.make)(&model_values(&who, e.info.parameters, params, field)?)
}

/// Whether some registered part takes a per-pair value of this name.
pub fn is_pair_value(name: &str) -> bool {
    PARTS.iter().any(|e| {
        e.info
            .parameters
            .iter()
            .any(|p| p.scope == Scope::Pair && p.name == name)
    })
}

/// Every per-pair value some registered part takes, each once.
pub fn pair_value_names() -> Vec<&'static str> {
    let mut names: Vec<&str> = PARTS
        .iter()
        .flat_map(|e| e.info.parameters.iter())
        .filter(|p| p.scope == Scope::Pair)
        .map(|p| p.name)
        .collect();
    names.sort_unstable();
    names.dedup();
    names
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_name_lists_the_known_ones() {
        let err = build(Category::Rolling, "type_z", &PartParams::new()).expect_err("unknown");
        let msg = err.to_string();
        assert!(msg.contains("type_z") && msg.contains("type_a"), "{msg}");
    }

    #[test]
    fn every_registered_part_is_unique_builds_and_says_what_it_is() {
        for e in PARTS {
            let i = &e.info;
            assert_eq!(
                PARTS
                    .iter()
                    .filter(|o| o.info.category == i.category && o.info.name == i.name)
                    .count(),
                1,
                "{}",
                i.name
            );
            let mut p = PartParams::new();
            for q in i.parameters.iter().filter(|q| q.scope == Scope::Model) {
                assert!(q.bound.admits(q.example), "{}.{}", i.name, q.name);
                p.insert(q.name.into(), q.example);
            }
            let part = build(i.category, i.name, &p).expect("builds");
            assert_eq!(part.info().name, i.name);
            assert_eq!(part.info().category, i.category);
            // parameters named once, with units where they have one
            for q in i.parameters {
                assert_eq!(i.parameters.iter().filter(|o| o.name == q.name).count(), 1);
                assert!(q.bound.admits(q.example), "{}.{}", i.name, q.name);
            }
        }
    }

    #[test]
    fn a_registered_part_takes_one_line() {
        // what docs/ARCHITECTURE.md promises: one line per part in this file
        let text = include_str!("registry.rs");
        let start = text.find("pub const PARTS").expect("table");
        let table = &text[start..start + text[start..].find("];").expect("end")];
        let lines = table.lines().filter(|l| l.contains("entry::<")).count();
        assert_eq!(lines, PARTS.len());
        assert!(table
            .lines()
            .filter(|l| l.contains("entry::<"))
            .all(|l| l.trim_end().ends_with("(),")));
    }

    #[test]
    fn model_wide_parameters_are_checked_by_field() {
        let err = build(Category::Cohesion, "sjkr", &PartParams::new()).expect_err("missing");
        assert!(
            err.to_string()
                .contains("contact.cohesion.energy_density_j_per_m3"),
            "{err}"
        );
        let mut p = PartParams::new();
        p.insert("energy_density".into(), 1.0);
        let err = build(Category::Cohesion, "sjkr", &p).expect_err("unknown key");
        assert!(
            err.to_string().contains("contact.cohesion.energy_density"),
            "{err}"
        );
        let mut p = PartParams::new();
        p.insert("characteristic_velocity_m_s".into(), 1.0);
        let err = build(Category::Normal, "hertz", &p).expect_err("hertz takes none");
        assert!(err.to_string().contains("it takes none"), "{err}");
    }
}
