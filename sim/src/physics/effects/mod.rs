//! Physical effects that are not contact laws: body forces chosen by name in config and
//! registered in one place (the same habit as the contact parts). To add an effect, write
//! one file with a type that implements [`crate::hooks::BodyForce`] and add one line to
//! [`EFFECTS`].

pub mod air_drag;

use crate::error::SimError;
use crate::hooks::BodyForce;
use crate::physics::contact::PartParams;

type Constructor = fn(&PartParams) -> Result<Box<dyn BodyForce>, SimError>;

/// Every known effect: name, constructor from parameters.
pub const EFFECTS: &[(&str, Constructor)] = &[("air_drag", |p| {
    Ok(Box::new(air_drag::AirDrag::from_params(p)?))
})];

/// Builds the effect registered under `name`.
pub fn build(name: &str, params: &PartParams) -> Result<Box<dyn BodyForce>, SimError> {
    EFFECTS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, make)| make(params))
        .unwrap_or_else(|| {
            Err(SimError::invalid(
                format!("effects.{name}"),
                format!(
                    "unknown effect (known: {})",
                    EFFECTS
                        .iter()
                        .map(|(n, _)| *n)
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ))
        })
}
