//! The one place where contact parts are registered: a category, a name, and a
//! constructor from parameters. To add a part, write its file and add one line here.

use super::{Category, ContactPart, PartParams};
use crate::error::SimError;

type Constructor = fn(&PartParams) -> Result<Box<dyn ContactPart>, SimError>;

/// Every known part.
pub const PARTS: &[(Category, &str, Constructor)] = &[
    (Category::Normal, "hertz", |p| plain(p, super::hertz::Hertz)),
    (Category::Tangential, "mindlin_no_slip", |p| {
        plain(p, super::mindlin_no_slip::MindlinNoSlip)
    }),
    (Category::Rolling, "type_a", |p| {
        plain(p, super::rolling_type_a::RollingTypeA)
    }),
    (Category::Cohesion, "sjkr", |p| {
        Ok(Box::new(super::sjkr::Sjkr::from_params(p)?))
    }),
];

/// A part that takes no parameters refuses any it is given.
fn plain<P: ContactPart + 'static>(
    params: &PartParams,
    part: P,
) -> Result<Box<dyn ContactPart>, SimError> {
    if let Some(k) = params.keys().next() {
        return Err(SimError::invalid(
            format!("contact.{}.{k}", part.category().name()),
            format!("part '{}' takes no parameters", part.name()),
        ));
    }
    Ok(Box::new(part))
}

/// Names of the parts of a category.
pub fn names(category: Category) -> Vec<&'static str> {
    PARTS
        .iter()
        .filter(|(c, _, _)| *c == category)
        .map(|(_, n, _)| *n)
        .collect()
}

/// Builds the part registered under `name` in `category`.
pub fn build(
    category: Category,
    name: &str,
    params: &PartParams,
) -> Result<Box<dyn ContactPart>, SimError> {
    PARTS
        .iter()
        .find(|(c, n, _)| *c == category && *n == name)
        .map(|(_, _, make)| make(params))
        .unwrap_or_else(|| {
            Err(SimError::UnknownPart {
                category: category.name(),
                name: name.to_string(),
                known: names(category).join(", "),
            })
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::{ContactModel, ModelSpec};

    #[test]
    fn default_model_is_the_papers() {
        let m = ContactModel::from_spec(&ModelSpec::default()).expect("builds");
        assert_eq!(m.part_names(), vec!["hertz", "mindlin_no_slip", "type_a"]);
        assert_eq!(m.history_len(), 4);
    }

    #[test]
    fn unknown_name_lists_the_known_ones() {
        let err = build(Category::Rolling, "type_z", &PartParams::new()).expect_err("unknown");
        let msg = err.to_string();
        assert!(msg.contains("type_z") && msg.contains("type_a"), "{msg}");
    }

    #[test]
    fn every_registered_name_is_unique_and_builds_its_category() {
        for (cat, name, _) in PARTS {
            assert_eq!(PARTS.iter().filter(|(_, n, _)| n == name).count(), 1);
            let mut p = PartParams::new();
            if *name == "sjkr" {
                p.insert("energy_density_j_per_m3".into(), 1.0);
            }
            let part = build(*cat, name, &p).expect("builds");
            assert_eq!(part.category(), *cat);
            assert_eq!(part.name(), *name);
        }
    }
}
