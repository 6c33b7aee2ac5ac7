//! Velocity-dependent restitution: real beads are viscoelastic, so a fast impact loses
//! more of its normal speed than a slow one ((1 - e) grows as v^(1/5) for weak
//! dissipation, Brilliantov et al. 1996), while the paper's model keeps e the same at
//! every speed. The effect blends the engine's `hertz_viscoelastic` normal part into the
//! paper's damping by its strength s; the restitution stays the pair's configured e at
//! the reference speed, 0.1 m/s, about the trough's peak speed in the lab's drive
//! (2 pi 50 Hz x 0.3 mm = 0.094 m/s), so e_pp and e_pt keep their meaning and the effect
//! changes only how e varies with the impact speed: beads that hop higher (faster
//! impacts) lose more, slow contacts in the heap lose less. It composes with the base
//! parameter e_pt, which moves the pair's e: in either order the model is the same.

use super::{Effect, EffectInfo};
use crate::twin::model::ModelFile;
use anyhow::{bail, Result};

pub struct RestitutionSpeed;

/// The engine's part, its strength and reference speed as config names them.
const PART: &str = "hertz_viscoelastic";
const STRENGTH: &str = "velocity_dependence";
const REFERENCE: &str = "reference_speed_m_s";
/// The impact speed (m/s) at which the pair's e holds.
const REFERENCE_SPEED: f64 = 0.1;

impl Effect for RestitutionSpeed {
    fn info(&self) -> EffectInfo {
        EffectInfo {
            name: "restitution_speed",
            title: "velocity-dependent restitution (viscoelastic beads)",
            mechanism: "the normal damping of a viscoelastic sphere: e falls with the \
                        impact speed, equal to the pair's e at 0.1 m/s, so fast hops and \
                        hard hits on the teeth lose more energy and slow contacts less",
            strength: "share s of the viscoelastic damping in the normal damping (0: the \
                       paper's constant e, 1: the viscoelastic law alone)",
            probe: 0.5,
            bounds: (0.0, 1.0),
            isolate: "drop tests of single beads on the trough's resin and on a bead bed \
                      from several heights (impact speeds 0.02-1 m/s): e against speed, \
                      flat for the paper's model",
            prior_sd: None,
        }
    }

    fn apply(&self, model: &mut ModelFile, strength: f64) -> Result<()> {
        if strength == 0.0 {
            return Ok(());
        }
        let normal = &mut model.contact.normal;
        let name = match &*normal {
            toml::Value::String(n) => Some(n.as_str()),
            toml::Value::Table(t) => t.get("model").and_then(|m| m.as_str()),
            _ => None,
        };
        let (had, reference) = match (name, &*normal) {
            (Some("hertz"), _) => (0.0, REFERENCE_SPEED),
            (Some(PART), toml::Value::Table(t)) => (
                number(t, STRENGTH).unwrap_or(1.0),
                number(t, REFERENCE).unwrap_or(REFERENCE_SPEED),
            ),
            (Some(PART), _) => (1.0, REFERENCE_SPEED),
            _ => bail!(
                "contact.normal = {normal}: the restitution_speed effect blends viscoelastic \
                 damping into Hertz's, and the model's normal part is another"
            ),
        };
        let s = had + strength;
        if !(0.0..=1.0).contains(&s) {
            bail!("contact.normal.{STRENGTH} would be {s}: must lie in [0, 1]");
        }
        let mut t = toml::Table::new();
        t.insert("model".into(), toml::Value::String(PART.into()));
        t.insert(STRENGTH.into(), toml::Value::Float(s));
        t.insert(REFERENCE.into(), toml::Value::Float(reference));
        *normal = toml::Value::Table(t);
        Ok(())
    }
}

/// A number in a part's table, if it is there.
fn number(t: &toml::Table, key: &str) -> Option<f64> {
    t.get(key)
        .and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnose::effects::base::WallRestitution;

    #[test]
    fn it_composes_with_e_pt_in_either_order_and_adds_up() {
        let base = ModelFile::load(None, &[]).expect("paper");
        let mut a = base.clone();
        RestitutionSpeed.apply(&mut a, 0.5).expect("on");
        WallRestitution.apply(&mut a, 0.1).expect("e_pt");
        let mut b = base.clone();
        WallRestitution.apply(&mut b, 0.1).expect("e_pt");
        RestitutionSpeed.apply(&mut b, 0.5).expect("on");
        assert_eq!(a, b);
        // the model the twin reads back takes both: the part, and e_pt's new value
        let back = ModelFile::from_str(&toml::to_string(&a).expect("toml"), "t", &[])
            .expect("a valid model");
        let t = back.contact.normal.as_table().expect("a table");
        assert_eq!(t.get("model").and_then(|m| m.as_str()), Some(PART));
        assert_eq!(number(t, STRENGTH), Some(0.5));
        assert_eq!(number(t, REFERENCE), Some(REFERENCE_SPEED));
        let e_pw = crate::diagnose::effects::pair_value(&back, "restitution_pw").expect("e");
        assert!((e_pw - 0.4).abs() < 1e-12, "{e_pw}");
        // strengths add, within [0, 1]
        RestitutionSpeed.apply(&mut a, 0.25).expect("more");
        let t = a.contact.normal.as_table().expect("a table");
        assert_eq!(number(t, STRENGTH), Some(0.75));
        let e = RestitutionSpeed.apply(&mut a, 0.5).expect_err("past 1");
        assert!(e.to_string().contains("velocity_dependence"), "{e}");
        // another normal part is refused by name
        let mut h = ModelFile::load(
            None,
            &[
                "contact.normal={ model = \"hooke\", characteristic_velocity_m_s = 0.5 }".into(),
                "contact.tangential=\"none\"".into(),
            ],
        )
        .expect("hooke");
        let e = RestitutionSpeed.apply(&mut h, 0.5).expect_err("not hertz");
        assert!(e.to_string().contains("contact.normal"), "{e}");
    }
}
