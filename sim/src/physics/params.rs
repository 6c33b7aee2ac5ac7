//! The parameters of the model's plug-ins (contact parts and body-force effects): how a
//! plug-in declares them ([`Param`]) and how what config gives is checked against that
//! declaration ([`resolve`], [`refuse_unknown`]): unknown names, values out of their
//! bounds and missing values are refused, each error naming the field as the user wrote
//! it; defaults are filled in.

use crate::error::SimError;

/// Model-wide parameters of a plug-in as config gives them, by name.
pub type PartParams = std::collections::BTreeMap<String, f64>;

/// Where a parameter's value comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scope {
    /// One value for the whole model, from the plug-in's table in config
    /// (`normal = { model = "hooke", characteristic_velocity_m_s = 1.0 }`).
    Model,
    /// One value per material pair, from the pair's values (in config `<name>_pp` for
    /// particle-particle and `<name>_pw` for particle-wall contacts): contact parts only.
    Pair,
}

/// The values a parameter may take.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bound {
    /// > 0 and finite.
    Positive,
    /// >= 0 and finite.
    NonNegative,
    /// In (0, 1].
    UnitInterval,
    /// In [0, 1]: a strength or share that may be off.
    Fraction,
}

impl Bound {
    pub fn admits(self, v: f64) -> bool {
        match self {
            Bound::Positive => v > 0.0 && v.is_finite(),
            Bound::NonNegative => v >= 0.0 && v.is_finite(),
            Bound::UnitInterval => v > 0.0 && v <= 1.0,
            Bound::Fraction => (0.0..=1.0).contains(&v),
        }
    }

    pub fn says(self) -> &'static str {
        match self {
            Bound::Positive => "must be > 0",
            Bound::NonNegative => "must be >= 0",
            Bound::UnitInterval => "must lie in (0, 1]",
            Bound::Fraction => "must lie in [0, 1]",
        }
    }
}

/// One parameter of a plug-in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Param {
    /// Its name, with its unit (`characteristic_velocity_m_s`; a ratio has none).
    pub name: &'static str,
    pub scope: Scope,
    pub bound: Bound,
    /// Taken when config gives none; `None`: config must give it.
    pub default: Option<f64>,
    /// A value within the bound, for the tests that build every registered plug-in.
    pub example: f64,
    pub doc: &'static str,
}

/// The checked values of a plug-in's parameters of one scope: every declared one
/// present.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Values {
    values: Vec<(&'static str, f64)>,
}

impl Values {
    /// The value of parameter `name`; an error if the part did not declare it.
    pub fn get(&self, name: &str) -> Result<f64, SimError> {
        self.values
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, v)| *v)
            .ok_or_else(|| {
                SimError::invalid(name, "asked for by a contact part that does not declare it")
            })
    }

    /// The names and values, in the part's order.
    pub fn iter(&self) -> impl Iterator<Item = (&'static str, f64)> + '_ {
        self.values.iter().copied()
    }
}

/// Checks the values `given` gives for the parameters of `scope` among `params` (a
/// value that is not there is `None`), naming each field by `field` and the plug-in by
/// `who` (e.g. "normal 'hooke'"); fills in defaults.
pub(crate) fn resolve(
    who: &str,
    params: &[Param],
    scope: Scope,
    given: impl Fn(&str) -> Option<f64>,
    field: impl Fn(&str) -> String,
) -> Result<Values, SimError> {
    let mut values = Vec::new();
    for p in params.iter().filter(|p| p.scope == scope) {
        let v = match (given(p.name), p.default) {
            (Some(v), _) => v,
            (None, Some(d)) => d,
            (None, None) => {
                return Err(SimError::invalid(
                    field(p.name),
                    format!("required by {who} ({})", p.doc),
                ))
            }
        };
        if !p.bound.admits(v) {
            return Err(SimError::invalid(
                field(p.name),
                format!("{v} {} ({who})", p.bound.says()),
            ));
        }
        values.push((p.name, v));
    }
    Ok(Values { values })
}

/// The model-wide values of a plug-in from what config gives: unknown names refused,
/// then [`resolve`]d; errors name the field by `field` and the plug-in by `who`.
pub(crate) fn model_values(
    who: &str,
    params: &[Param],
    given: &PartParams,
    field: impl Fn(&str) -> String,
) -> Result<Values, SimError> {
    refuse_unknown(who, params, given, &field)?;
    resolve(who, params, Scope::Model, |k| given.get(k).copied(), field)
}

/// Refuses any model-wide parameter in `given` that `params` does not declare.
pub(crate) fn refuse_unknown(
    who: &str,
    params: &[Param],
    given: &PartParams,
    field: impl Fn(&str) -> String,
) -> Result<(), SimError> {
    let known: Vec<&str> = params
        .iter()
        .filter(|p| p.scope == Scope::Model)
        .map(|p| p.name)
        .collect();
    for k in given.keys() {
        if !known.contains(&k.as_str()) {
            let list = if known.is_empty() {
                "it takes none".to_string()
            } else {
                format!("known: {}", known.join(", "))
            };
            return Err(SimError::invalid(
                field(k),
                format!("unknown parameter of {who} ({list})"),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const PARAMS: &[Param] = &[
        Param {
            name: "speed_m_s",
            scope: Scope::Model,
            bound: Bound::Positive,
            default: Some(1.0),
            example: 2.0,
            doc: "a speed",
        },
        Param {
            name: "ratio",
            scope: Scope::Model,
            bound: Bound::UnitInterval,
            default: None,
            example: 0.5,
            doc: "a ratio",
        },
        Param {
            name: "friction",
            scope: Scope::Pair,
            bound: Bound::NonNegative,
            default: None,
            example: 0.5,
            doc: "a pair's",
        },
    ];

    fn field(k: &str) -> String {
        format!("contact.normal.{k}")
    }

    #[test]
    fn defaults_fill_in_and_every_mistake_names_the_field() {
        let mut given = PartParams::new();
        given.insert("ratio".into(), 0.25);
        let v = resolve(
            "normal 'x'",
            PARAMS,
            Scope::Model,
            |k| given.get(k).copied(),
            field,
        )
        .expect("valid");
        assert_eq!((v.get("speed_m_s"), v.get("ratio")), (Ok(1.0), Ok(0.25)));
        // the per-pair one is not among the model's
        assert!(v.get("friction").is_err());
        let err =
            resolve("normal 'x'", PARAMS, Scope::Model, |_| None, field).expect_err("missing");
        assert!(err.to_string().contains("contact.normal.ratio"), "{err}");
        given.insert("ratio".into(), 1.5);
        let err = resolve(
            "normal 'x'",
            PARAMS,
            Scope::Model,
            |k| given.get(k).copied(),
            field,
        )
        .expect_err("out of bounds");
        assert!(err.to_string().contains("(0, 1]"), "{err}");
        given.insert("rattio".into(), 0.5);
        let err = refuse_unknown("normal 'x'", PARAMS, &given, field).expect_err("unknown");
        let msg = err.to_string();
        assert!(
            msg.contains("contact.normal.rattio") && msg.contains("speed_m_s, ratio"),
            "{msg}"
        );
        // a per-pair parameter is not a model-wide one
        let mut pair = PartParams::new();
        pair.insert("friction".into(), 0.5);
        assert!(refuse_unknown("normal 'x'", PARAMS, &pair, field).is_err());
    }
}
