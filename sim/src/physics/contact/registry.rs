//! The one place where contact parts are registered: a category, a name, and a
//! constructor from parameters. To add a part, write its file and add one line here.

use super::kernel::Fused;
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

/// Fused kernels: a model made of exactly these parts (by category order) runs through
/// the fused kernel instead of part by part. Same bits, fewer passes; see
/// [`super::kernel`].
pub const FUSED: &[(&[&str], Fused)] = &[(
    &["hertz", "mindlin_no_slip", "type_a"],
    Fused::HertzMindlinTypeA,
)];

/// The fused kernel for a model of these parts (in category order), if there is one.
pub fn fused_for(parts: &[&str]) -> Option<Fused> {
    FUSED.iter().find(|(p, _)| *p == parts).map(|(_, f)| *f)
}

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
    use crate::physics::contact::{ContactModel, ModelSpec};

    #[test]
    fn default_model_is_the_papers() {
        let m = ContactModel::from_spec(&ModelSpec::default()).expect("builds");
        assert_eq!(m.part_names(), vec!["hertz", "mindlin_no_slip", "type_a"]);
        assert_eq!(m.history_len(), 4);
    }

    #[test]
    fn the_papers_model_is_fused_and_others_are_not() {
        let m = ContactModel::from_spec(&ModelSpec::default()).expect("builds");
        assert_eq!(m.fused(), Some(Fused::HertzMindlinTypeA));
        assert_eq!(m.unfused().fused(), None);
        let mut spec = ModelSpec {
            rolling: None,
            ..Default::default()
        };
        let m = ContactModel::from_spec(&spec).expect("builds");
        assert_eq!(m.fused(), None);
        spec.rolling = Some("type_a".into());
        let mut p = PartParams::new();
        p.insert("energy_density_j_per_m3".into(), 1.0);
        spec.cohesion = Some(("sjkr".into(), p));
        assert_eq!(
            ContactModel::from_spec(&spec).expect("builds").fused(),
            None
        );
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
