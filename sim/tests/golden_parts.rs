//! Golden force files, one per registered contact part, in the habit of LAMMPS's unit
//! tests: `tests/golden/<part>.toml` holds a short load-unload sequence of one
//! particle-particle and one particle-wall contact (the inputs: materials, pair values,
//! parameters, each step's geometry and relative motion) and, per step, the force, the
//! torques, the spin resistances and the history the part's model gave, with the
//! tolerance the comparison allows (`epsilon`, relative to the largest value of each
//! output). The test runs the inputs of each file again and compares.
//!
//! A part's file runs the part in the smallest model it works in: alone if it is a
//! normal part, else behind the first registered normal part that provides what it
//! needs. A change of a part's arithmetic shows as a failure here; when the change is
//! meant, write the files again and review their diff:
//!
//!     VIBROTWIN_REGENERATE_GOLDEN=1 cargo test -p sim --test golden_parts
//!
//! A new part without a file fails until its file is written that way.

mod common;
use common::*;
use serde::{Deserialize, Serialize};
use sim::physics::contact::{
    registry, Category, Contact, ContactModel, Geometry, History, ModelSpec, PartChoice,
    PartContext, PartParams,
};
use sim::physics::material::{Material, MaterialTable, PairValues};
use sim::Vec3;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Switch: write the files instead of comparing.
const REGENERATE: &str = "VIBROTWIN_REGENERATE_GOLDEN";

/// Relative tolerance of a fresh file: above the last bit, far below any change of the
/// physics (a libm `pow` may differ by an ulp between platforms).
const EPSILON: f64 = 1e-12;

/// Steps of the sequence: load to the largest overlap and unload.
const STEPS: usize = 16;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Golden {
    part: String,
    /// The model's parts, in the order they act, with their model-wide parameters.
    model: Vec<(String, String, BTreeMap<String, f64>)>,
    epsilon: f64,
    dt_s: f64,
    /// (density, Young's modulus, Poisson ratio) of the particle and the wall material.
    particle_material: [f64; 3],
    wall_material: [f64; 3],
    pp: BTreeMap<String, f64>,
    pw: BTreeMap<String, f64>,
    contacts: Vec<Sequence>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Sequence {
    is_wall: bool,
    r_i: f64,
    r_j: f64,
    m_i: f64,
    m_j: f64,
    steps: Vec<Step>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Step {
    // inputs
    n: [f64; 3],
    overlap: f64,
    /// Relative velocity of i with respect to j at the contact point.
    vrel: [f64; 3],
    // outputs
    force: [f64; 3],
    torque_i: [f64; 3],
    torque_j: [f64; 3],
    spin_i: f64,
    spin_j: f64,
    history: Vec<f64>,
}

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

/// The smallest model that runs `part`: alone if it is a normal part, else behind the
/// first registered normal part that gives what it needs.
fn model_for(part: &str) -> ModelSpec {
    let e = registry::PARTS
        .iter()
        .find(|e| e.info.name == part)
        .expect("registered");
    let normal = if e.info.category == Category::Normal {
        part
    } else {
        registry::PARTS
            .iter()
            .filter(|n| n.info.category == Category::Normal)
            .find(|n| e.info.needs.iter().all(|q| n.info.provides.contains(q)))
            .map(|n| n.info.name)
            .expect("a normal part gives what it needs")
    };
    let mut spec = ModelSpec {
        normal: example_choice(normal),
        tangential: None,
        rolling: None,
        cohesion: None,
    };
    let choice = Some(example_choice(part));
    match e.info.category {
        Category::Normal => {}
        Category::Cohesion => spec.cohesion = choice,
        Category::Tangential => spec.tangential = choice,
        Category::Rolling => spec.rolling = choice,
    }
    spec
}

/// The inputs of a fresh file for `part`, outputs empty.
fn fresh(part: &str) -> Golden {
    let mass = |r: f64| 2468.0 * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
    let glass = Material::from_shear_modulus(2468.0, 5e7, 0.23);
    let resin = Material::from_shear_modulus(1070.0, 8.63e8, 0.39);
    let m3 = |m: Material| [m.density, m.youngs_modulus, m.poisson_ratio];
    let spec = model_for(part);
    let sequence = |is_wall: bool| {
        let (r_i, r_j) = (0.25e-3, if is_wall { 0.0 } else { 0.2e-3 });
        let dmax = 3e-6;
        let dt = 2e-6;
        let steps = (0..STEPS)
            .map(|k| {
                // loading to dmax and unloading, the normal turning a little, a sliding
                // then sticking tangential motion and a spin
                let s = std::f64::consts::PI * (k + 1) as f64 / (STEPS + 1) as f64;
                let a = 0.03 * k as f64;
                let n = Vec3::new(a.sin(), 0.1 * a.sin(), -a.cos()).normalize();
                let speed = dmax * std::f64::consts::PI / (STEPS + 1) as f64 / dt;
                let along = Vec3::new(1.0, 0.3, 0.0);
                let t = (along - n * along.dot(&n)) * (2e-3 * (1.0 - k as f64 / 6.0));
                let vrel = n * (speed * s.cos()) + t;
                Step {
                    n: [n.x, n.y, n.z],
                    overlap: dmax * s.sin(),
                    vrel: [vrel.x, vrel.y, vrel.z],
                    force: [0.0; 3],
                    torque_i: [0.0; 3],
                    torque_j: [0.0; 3],
                    spin_i: 0.0,
                    spin_j: 0.0,
                    history: Vec::new(),
                }
            })
            .collect();
        Sequence {
            is_wall,
            r_i,
            r_j,
            m_i: mass(r_i),
            m_j: if is_wall { 0.0 } else { mass(r_j) },
            steps,
        }
    };
    Golden {
        part: part.to_string(),
        model: spec
            .choices()
            .iter()
            .map(|(c, p)| (c.name().to_string(), p.name.clone(), p.params.clone()))
            .collect(),
        epsilon: EPSILON,
        dt_s: 2e-6,
        particle_material: m3(glass),
        wall_material: m3(resin),
        pp: every_pair_value(coeffs(0.9, 0.5, 0.03)).values,
        pw: every_pair_value(coeffs(0.3, 0.4, 0.05)).values,
        contacts: vec![sequence(false), sequence(true)],
    }
}

/// The file's model and materials.
fn build(g: &Golden) -> ContactModel {
    let choice = |cat: &str| {
        g.model
            .iter()
            .find(|(c, _, _)| c == cat)
            .map(|(_, name, params)| PartChoice {
                name: name.clone(),
                params: params
                    .iter()
                    .map(|(k, v)| (k.clone(), *v))
                    .collect::<PartParams>(),
            })
    };
    let spec = ModelSpec {
        normal: choice("normal").expect("a normal part"),
        tangential: choice("tangential"),
        rolling: choice("rolling"),
        cohesion: choice("cohesion"),
    };
    let mut t = MaterialTable::default();
    let mat = |m: [f64; 3]| Material {
        density: m[0],
        youngs_modulus: m[1],
        poisson_ratio: m[2],
    };
    let p = t.add(mat(g.particle_material));
    let w = t.add(mat(g.wall_material));
    let values = |v: &BTreeMap<String, f64>| PairValues {
        values: v.clone(),
        field: None,
    };
    t.set_pair(p, p, values(&g.pp));
    t.set_pair(p, w, values(&g.pw));
    t.set_pair(w, w, values(&g.pw));
    ContactModel::build(&spec, &t).expect("the file's model builds")
}

/// Runs the file's inputs: each sequence's steps in turn, the history carried over.
fn run(g: &Golden) -> Golden {
    let model = build(g);
    let ctx = PartContext { dt: g.dt_s };
    let mut out = g.clone();
    for seq in &mut out.contacts {
        let pair = if seq.is_wall { 1 } else { 0 };
        let (r_eff, m_eff) = if seq.is_wall {
            (seq.r_i, seq.m_i)
        } else {
            (
                seq.r_i * seq.r_j / (seq.r_i + seq.r_j),
                seq.m_i * seq.m_j / (seq.m_i + seq.m_j),
            )
        };
        let mut history: History = Default::default();
        for s in &mut seq.steps {
            let v = |a: [f64; 3]| Vec3::new(a[0], a[1], a[2]);
            let geo = Geometry::new(
                0,
                1,
                seq.is_wall,
                pair,
                v(s.n),
                s.overlap,
                r_eff,
                m_eff,
                seq.r_i,
                seq.r_j,
                v(s.vrel),
            );
            let mut c = [Contact::new(
                geo,
                &model.coefficients()[pair as usize],
                &history,
            )];
            model.apply(&ctx, &mut c);
            let c = c[0];
            let a = |x: Vec3| [x.x, x.y, x.z];
            s.force = a(c.force());
            s.torque_i = a(c.torque_i);
            s.torque_j = a(c.torque_j);
            s.spin_i = c.spin_resist_i;
            s.spin_j = c.spin_resist_j;
            s.history = c.history[..model.history_len()].to_vec();
            history = c.history;
        }
    }
    out
}

/// Every output of a file, by name, step by step.
fn outputs(g: &Golden) -> BTreeMap<String, Vec<f64>> {
    let mut m: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for (k, seq) in g.contacts.iter().enumerate() {
        for s in &seq.steps {
            let mut put = |name: &str, xs: &[f64]| {
                m.entry(format!("contacts[{k}].{name}"))
                    .or_default()
                    .extend_from_slice(xs)
            };
            put("force", &s.force);
            put("torque_i", &s.torque_i);
            put("torque_j", &s.torque_j);
            put("spin_i", &[s.spin_i]);
            put("spin_j", &[s.spin_j]);
            put("history", &s.history);
        }
    }
    m
}

#[test]
fn every_registered_part_gives_its_golden_forces() {
    let regenerate = std::env::var_os(REGENERATE).is_some();
    for e in registry::PARTS {
        let path = dir().join(format!("{}.toml", e.info.name));
        if regenerate {
            let g = run(&fresh(e.info.name));
            let text = toml::to_string(&g).expect("serialises");
            let head = format!(
                "# Golden forces of contact part '{}' (sim/tests/golden_parts.rs): a \
                 load-unload sequence\n# of a particle-particle and a particle-wall \
                 contact. Written by\n#   {REGENERATE}=1 cargo test -p sim --test \
                 golden_parts\n",
                e.info.name
            );
            std::fs::create_dir_all(dir()).expect("folder");
            std::fs::write(&path, head + &text).expect("written");
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap_or_else(|_| {
            panic!(
                "no golden file {} for part '{}': write it with {REGENERATE}=1 cargo test \
                 -p sim --test golden_parts, and review it",
                path.display(),
                e.info.name
            )
        });
        let want: Golden = toml::from_str(&text).expect("a golden file");
        assert_eq!(want.part, e.info.name);
        // the file runs the part in the model the test would choose today
        assert_eq!(
            want.model,
            fresh(e.info.name).model,
            "{}: the model changed (regenerate)",
            e.info.name
        );
        let got = run(&want);
        let (w, g) = (outputs(&want), outputs(&got));
        for (name, ws) in &w {
            let gs = &g[name];
            assert_eq!(ws.len(), gs.len(), "{}: {name}", e.info.name);
            let scale = ws.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            for (k, (a, b)) in gs.iter().zip(ws).enumerate() {
                assert!(
                    (a - b).abs() <= want.epsilon * scale,
                    "{} {name}[{k}]: {a:e}, golden {b:e} (epsilon {} of {scale:e})",
                    e.info.name,
                    want.epsilon
                );
            }
        }
        // the sequence loads and unloads a force that is really there
        let force = &w["contacts[0].force"];
        assert!(force.iter().any(|f| f.abs() > 0.0), "{}", e.info.name);
    }
}

#[test]
fn a_changed_force_is_caught() {
    // the comparison can fail: a force off by a part in a billion is caught
    let mut g = run(&fresh("hertz"));
    g.contacts[0].steps[5].force[2] *= 1.0 + 1e-9;
    let (w, got) = (outputs(&g), outputs(&run(&g)));
    let name = "contacts[0].force";
    let scale = w[name].iter().fold(0.0f64, |m, x| m.max(x.abs()));
    assert!(w[name]
        .iter()
        .zip(&got[name])
        .any(|(a, b)| (a - b).abs() > EPSILON * scale));
}
