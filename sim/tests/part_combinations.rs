//! Every combination of the registered contact parts, one (or none) per category with a
//! normal part always: each one either builds and runs (a particle dropped onto another
//! resting on a floor stays above the floor, every state finite, the same bits with and
//! without the engine's short cuts), or is refused when the model is built, with an
//! error that names the category's field and the parts that do not work together. Built
//! from the registry alone, so a new part is in it as soon as it has its registry line.

mod common;
use common::*;
use sim::physics::contact::{registry, Category, ModelSpec, PartChoice};
use sim::{SimError, Simulation, Vec3};

/// Every model the registry can compose: each normal part, and for each other category
/// none or each of its parts.
fn every_model() -> Vec<ModelSpec> {
    let options = |c: Category| -> Vec<Option<PartChoice>> {
        std::iter::once(None)
            .chain(
                registry::names(c)
                    .into_iter()
                    .map(|n| Some(example_choice(n))),
            )
            .collect()
    };
    let mut out = Vec::new();
    for normal in registry::names(Category::Normal) {
        for cohesion in options(Category::Cohesion) {
            for tangential in options(Category::Tangential) {
                for rolling in options(Category::Rolling) {
                    out.push(ModelSpec {
                        normal: example_choice(normal),
                        tangential: tangential.clone(),
                        rolling: rolling.clone(),
                        cohesion: cohesion.clone(),
                    });
                }
            }
        }
    }
    out
}

/// Two glass particles over a resin floor: one resting on it, one dropped onto it.
fn drop_case(spec: &ModelSpec, short_cuts: bool) -> Result<Simulation, SimError> {
    let pp = every_pair_value(coeffs(0.7, 0.5, 0.05));
    let pw = every_pair_value(coeffs(0.5, 0.5, 0.05));
    let (mut b, g, w) = floor_world(coeffs(0.7, 0.5, 0.05), coeffs(0.5, 0.5, 0.05), gravity());
    b.pair(g, g, pp).pair(g, w, pw.clone()).pair(w, w, pw);
    b.model(spec.clone());
    b.time_step(fixed(0.1));
    b.short_cuts(short_cuts);
    two_beads_colliding(&mut b, g, 30.0);
    b.build()
}

fn gravity() -> Vec3 {
    Vec3::new(0.0, 0.0, -9.81)
}

fn describe(spec: &ModelSpec) -> String {
    spec.choices()
        .iter()
        .map(|(c, p)| format!("{} {}", c.name(), p.name))
        .collect::<Vec<_>>()
        .join(", ")
}

fn bits(sim: &Simulation) -> Vec<u64> {
    let p = &sim.world().particles;
    p.pos
        .iter()
        .chain(p.vel.iter())
        .chain(p.omega.iter())
        .flat_map(|v| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()])
        .collect()
}

#[test]
fn every_registered_combination_works_or_is_refused_by_name() {
    let (mut built, mut refused) = (Vec::new(), Vec::new());
    for spec in every_model() {
        let what = describe(&spec);
        match drop_case(&spec, true) {
            Ok(mut sim) => {
                sim.run_until(0.004)
                    .unwrap_or_else(|e| panic!("{what}: {e}"));
                let p = &sim.world().particles;
                for i in 0..p.len() {
                    let z = p.pos.get(i).z;
                    assert!(
                        z > 0.7 * R && p.vel.get(i).norm().is_finite(),
                        "{what}: particle {i} at z = {z:e}"
                    );
                }
                // the dropped one was stopped by the other (it fell at 0.2 m/s, and
                // would be falling at 0.24 m/s)
                let k = p.index_of(1).expect("still there");
                assert!(p.vel.get(k).z > -0.1, "{what}: {:?}", p.vel.get(k));
                let mut plain = drop_case(&spec, false).expect("builds as before");
                plain.run_until(0.004).expect("runs as before");
                assert_eq!(bits(&sim), bits(&plain), "{what}: short cuts changed a bit");
                built.push(what);
            }
            Err(e) => {
                let msg = e.to_string();
                // the field of the category refused, the part refused and a part before it
                let named = spec.choices().iter().any(|(c, p)| {
                    msg.contains(&format!("contact.{}", c.name())) && msg.contains(&p.name)
                });
                let others = spec
                    .choices()
                    .iter()
                    .filter(|(_, p)| msg.contains(&format!("'{}'", p.name)))
                    .count();
                assert!(named && others >= 2, "{what}: refused unclearly: {msg}");
                refused.push(what);
            }
        }
    }
    // the paper's model works, and a tangential part that needs a Hertzian contact is
    // refused behind a normal part that is not Hertz's
    let paper = "normal hertz, tangential mindlin_no_slip, rolling type_a";
    assert!(built.iter().any(|w| w == paper), "{built:?}");
    assert!(
        refused
            .iter()
            .any(|w| w.contains("normal hooke") && w.contains("mindlin_no_slip")),
        "{refused:?}"
    );
    assert!(
        built.len() + refused.len() >= 2 * 2 * 2 * 2,
        "{built:?} {refused:?}"
    );
}

#[test]
fn the_refusal_says_what_is_missing_and_who_provides_it() {
    let spec = ModelSpec {
        normal: example_choice("hooke"),
        tangential: Some(PartChoice::named("mindlin_no_slip")),
        rolling: None,
        cohesion: None,
    };
    let msg = drop_case(&spec, true).expect_err("refused").to_string();
    for part in [
        "contact.tangential",
        "'mindlin_no_slip'",
        "'hooke'",
        "Hertzian",
        "provide it: hertz",
    ] {
        assert!(msg.contains(part), "{part} not in: {msg}");
    }
}

/// What docs/ARCHITECTURE.md says a new thing takes names files that exist and tests
/// that exist, so that its edit counts stay true as the code moves.
#[test]
fn architecture_md_names_files_and_tests_that_exist() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let doc = std::fs::read_to_string(root.join("docs/ARCHITECTURE.md")).expect("the doc");
    let start = doc.find("## Where a new thing goes").expect("the section");
    let section = &doc[start..start + doc[start..][3..].find("\n## ").expect("its end") + 3];
    // every Rust source of the workspace, for the tests named
    let mut sources = String::new();
    let mut dirs = vec![root.join("sim"), root.join("src")];
    while let Some(d) = dirs.pop() {
        for e in std::fs::read_dir(&d).expect("a folder").flatten() {
            let p = e.path();
            if p.is_dir() && !p.ends_with("target") {
                dirs.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                sources.push_str(&std::fs::read_to_string(&p).expect("a source"));
            }
        }
    }
    let (mut files, mut tests) = (0, 0);
    for token in section.split('`').skip(1).step_by(2) {
        if token.starts_with("sim/") || token.starts_with("src/") {
            // a file to write names its folder; one to edit must exist
            let path = root.join(token);
            let there = if token.contains('<') {
                path.parent().is_some_and(|p| p.is_dir())
            } else {
                path.exists()
            };
            assert!(there, "ARCHITECTURE.md names {token}, which is not there");
            files += 1;
        } else if token.contains('_')
            && token.len() > 20
            && token
                .chars()
                .all(|c| c.is_ascii_lowercase() || c == '_' || c == ':')
        {
            let name = token.rsplit("::").next().unwrap_or(token);
            assert!(
                sources.contains(&format!("fn {name}(")),
                "ARCHITECTURE.md names the test {token}, which is not there"
            );
            tests += 1;
        }
    }
    assert!(files >= 10 && tests >= 6, "{files} files, {tests} tests");
}
