//! Config parsing and validation: the shipped configs load, and each kind of mistake is
//! reported with the field's name.

use super::*;

const PAPER: &str = include_str!("../../configs/paper.toml");

fn err(text: &str, overrides: &[&str]) -> String {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    format!(
        "{:#}",
        from_str(text, "test", &o).expect_err("must be refused")
    )
}

#[test]
fn shipped_configs_load() {
    let p = from_str(PAPER, "paper", &[]).expect("paper.toml is valid");
    assert_eq!(p.fill.count, 1500);
    assert_eq!(p.contact.pairs["restitution_pw"].as_float(), Some(0.3));
    let m = from_str(EMBEDDED_MINI, "mini", &[]).expect("mini.toml is valid");
    assert_eq!(m.fill.count, 300);
}

#[test]
fn overrides_are_applied_and_validated() {
    let c = from_str(PAPER, "paper", &["drive.amplitude_mm=0.25".into()]).expect("valid");
    assert_eq!(c.drive.amplitude_mm, 0.25);
    let e = err(PAPER, &["drive.amplitude_mm=-1"]);
    assert!(e.contains("drive.amplitude_mm"), "{e}");
    let e = err(PAPER, &["drive.amplitude_m=0.3"]);
    assert!(e.contains("amplitude_m"), "unknown key named: {e}");
    let e = err(PAPER, &["drive.amplitude_mm"]);
    assert!(e.contains("KEY=VALUE"), "{e}");
}

#[test]
fn unknown_keys_and_wrong_units_are_named() {
    let e = err(
        &PAPER.replace("amplitude_mm = 0.3", "amplitude_um = 300"),
        &[],
    );
    assert!(e.contains("amplitude_um"), "{e}");
    let e = err(
        &PAPER.replace("frequency_hz = 50.0", "frequency_hz = \"50 Hz\""),
        &[],
    );
    assert!(
        e.contains("frequency_hz") || e.contains("invalid type"),
        "{e}"
    );
}

#[test]
fn impossible_geometry_is_refused_by_field() {
    // fill region outside the trough
    let e = err(PAPER, &["fill.region_x_mm=[90.0, 110.0]"]);
    assert!(e.contains("fill.region_x_mm"), "{e}");
    // beads too large for the teeth (phi_a < 0.5)
    let e = err(PAPER, &["particles.diameter_mm=3.0"]);
    assert!(e.contains("tooth spacing"), "{e}");
    // beads wider than the trough
    let e = err(PAPER, &["trough.width_mm=0.4"]);
    assert!(
        e.contains("trough.width_mm") || e.contains("region_y"),
        "{e}"
    );
    // steep face not steeper than the gentle one
    let e = err(PAPER, &["trough.tan_beta=0.2"]);
    assert!(e.contains("trough.tan_beta"), "{e}");
    // both forms of one quantity
    let e = err(PAPER, &["trough.y_h=0.6"]);
    assert!(e.contains("not both"), "{e}");
}

#[test]
fn dimensionless_geometry_is_accepted() {
    let text = PAPER
        .replace("asperity_height_mm = 0.3   # Y_h = 0.6", "y_h = 0.6")
        .replace("tan_alpha = 0.35294117647  # 6/17", "y_a = 0.35294117647");
    let c = from_str(&text, "dimensionless", &[]).expect("valid");
    assert!((c.trough.h_mm(0.5) - 0.3).abs() < 1e-12);
}

#[test]
fn effects_are_chosen_by_name() {
    let text = format!("{PAPER}\n[[effects]]\nname = \"air_drag\"\nviscosity_pa_s = 1.8e-5\n");
    let c = from_str(&text, "with drag", &[]).expect("valid");
    assert_eq!(c.effects.len(), 1);
    let bad = format!("{PAPER}\n[[effects]]\nname = \"magic\"\n");
    let c = from_str(&bad, "bad effect", &[]).expect("parses");
    let e = format!(
        "{:#}",
        crate::scenario::build(&c).expect_err("unknown effect")
    );
    assert!(e.contains("effects[0]") && e.contains("air_drag"), "{e}");
}

#[test]
fn cohesion_parameters_reach_the_part() {
    let text = PAPER.replace(
        "rolling = \"type_a\"",
        "rolling = \"type_a\"\ncohesion = { model = \"sjkr\", energy_density_j_per_m3 = 1000.0 }",
    );
    let c = from_str(&text, "cohesive", &[]).expect("valid");
    crate::scenario::build(&c).expect("sjkr takes its parameter");
    // refused when the config is read, not first when the run is built
    let bad = text.replace("energy_density_j_per_m3", "energy_j_per_m3");
    let e = err(&bad, &[]);
    assert!(e.contains("contact.cohesion.energy_j_per_m3"), "{e}");
}

#[test]
fn stl_trough_is_read_and_errors_name_the_field() {
    use crate::output::vtk::{trough_triangles, TroughSurface};
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("mini.stl");
    // the mini trough as an ASCII STL, the way the peer's make_trough_stl.py writes it
    let c = from_str(EMBEDDED_MINI, "mini", &[]).expect("valid");
    let tris = trough_triangles(&TroughSurface {
        trough: crate::scenario::trough_of(&c),
        x_offset: 0.0,
    })
    .expect("valid trough");
    let mut text = String::from("solid t\n");
    for t in &tris {
        text.push_str("facet normal 0 0 0\n outer loop\n");
        for v in t {
            text.push_str(&format!("  vertex {:e} {:e} {:e}\n", v[0], v[1], v[2]));
        }
        text.push_str(" endloop\nendfacet\n");
    }
    text.push_str("endsolid t\n");
    std::fs::write(&path, text).expect("write stl");
    let o = vec![
        format!("trough.mesh_stl=\"{}\"", path.display()),
        "fill.count=20".into(),
        "time.generation_s=0.03".into(),
        "time.vibration_s=0.0".into(),
    ];
    let c = from_str(EMBEDDED_MINI, "mini", &o).expect("valid");
    let mut sc = crate::scenario::build(&c).expect("mesh trough builds");
    assert_eq!(sc.sim.world().walls.len(), 1);
    sc.sim.run_until(0.03).expect("beads fall onto the mesh");
    // the poured beads rest on the mesh floor, not below it
    let zmin = sc
        .sim
        .world()
        .particles
        .pos
        .iter()
        .map(|p| p.z)
        .fold(f64::MAX, f64::min);
    assert!(zmin > 0.2e-3, "a bead fell through the mesh: z = {zmin}");

    let missing = vec!["trough.mesh_stl=\"/nonexistent/t.stl\"".to_string()];
    let c = from_str(EMBEDDED_MINI, "mini", &missing).expect("parses");
    let e = format!(
        "{:#}",
        crate::scenario::build(&c).expect_err("missing file")
    );
    assert!(e.contains("trough.mesh_stl"), "{e}");
}

/// A value outside `b`'s bounds.
fn out_of(b: sim::physics::params::Bound) -> f64 {
    use sim::physics::params::Bound;
    match b {
        Bound::Positive | Bound::NonNegative => -1.0,
        Bound::UnitInterval | Bound::Fraction => 1.5,
    }
}

#[test]
fn every_registered_part_takes_its_parameters_from_config() {
    // what docs/ARCHITECTURE.md promises: a new part needs no edit on the host side.
    // Each part chosen by name through an override, alone in its model but for the
    // paper's normal part, its model-wide parameters in its category's table and its
    // per-pair values as <name>_pp and <name>_pw; a value out of bounds is refused
    // naming the field, which shows that the value reached the part.
    use sim::physics::contact::{registry, Category, Scope};
    for e in registry::PARTS {
        let cat = e.info.category.name();
        let model: Vec<&sim::physics::params::Param> = e
            .info
            .parameters
            .iter()
            .filter(|p| p.scope == Scope::Model)
            .collect();
        let table = |bad: Option<&str>| {
            let mut t = format!("contact.{cat}={{ model = \"{}\"", e.info.name);
            for p in &model {
                let v = if Some(p.name) == bad {
                    out_of(p.bound)
                } else {
                    p.example
                };
                t.push_str(&format!(", {} = {v:e}", p.name));
            }
            t + " }"
        };
        let mut o: Vec<String> = Category::ALL
            .iter()
            .filter(|c| **c != e.info.category && **c != Category::Normal)
            .map(|c| format!("contact.{}=\"none\"", c.name()))
            .collect();
        o.push(table(None));
        for p in e.info.parameters.iter().filter(|p| p.scope == Scope::Pair) {
            for class in ["pp", "pw"] {
                o.push(format!("contact.{}_{class}={:e}", p.name, p.example));
            }
        }
        let c = from_str(PAPER, "paper", &o).unwrap_or_else(|e| panic!("{o:?}: {e:#}"));
        let sc = crate::scenario::build(&c).expect("builds");
        assert!(
            sc.sim.model().part_names().contains(&e.info.name),
            "{}",
            e.info.name
        );
        for p in &model {
            let mut bad = o.clone();
            bad.push(table(Some(p.name)));
            let msg = err(PAPER, &bad.iter().map(String::as_str).collect::<Vec<_>>());
            let field = format!("contact.{cat}.{}", p.name);
            assert!(msg.contains(&field), "{field}: {msg}");
        }
        for p in e.info.parameters.iter().filter(|p| p.scope == Scope::Pair) {
            let mut bad = o.clone();
            bad.push(format!("contact.{}_pw={:e}", p.name, out_of(p.bound)));
            let msg = err(PAPER, &bad.iter().map(String::as_str).collect::<Vec<_>>());
            let field = format!("contact.{}_pw", p.name);
            assert!(msg.contains(&field), "{field}: {msg}");
        }
    }
}

#[test]
fn every_registered_effect_takes_its_parameters_from_config() {
    use sim::physics::effects::EFFECTS;
    for e in EFFECTS {
        let mut text = format!("{PAPER}\n[[effects]]\nname = \"{}\"\n", e.info.name);
        for p in e.info.parameters {
            text.push_str(&format!("{} = {:e}\n", p.name, p.example));
        }
        let c = from_str(&text, "effect", &[]).expect("valid");
        crate::scenario::build(&c).expect("builds");
        for p in e.info.parameters {
            let bad = text.replace(
                &format!("{} = {:e}", p.name, p.example),
                &format!("{} = {:e}", p.name, out_of(p.bound)),
            );
            let c = from_str(&bad, "effect", &[]).expect("parses");
            let msg = format!(
                "{:#}",
                crate::scenario::build(&c).expect_err("out of bounds")
            );
            let field = format!("effects.{}.{}", e.info.name, p.name);
            assert!(msg.contains(&field), "{field}: {msg}");
        }
    }
}

#[test]
fn the_pair_values_keep_their_names_in_files_and_overrides() {
    // the keys studies set (scripts/orthogonal.sh): each reaches its part, and a bad
    // value is refused naming it
    let ok = [
        "contact.restitution_pw=0.5",
        "contact.restitution_pp=0.7",
        "contact.friction_pp=0.3",
        "contact.friction_pw=0",
        "contact.rolling_friction_pp=0.1",
        "contact.rolling_friction_pw=1",
    ];
    let c = from_str(PAPER, "paper", &ok.map(String::from)).expect("valid");
    assert_eq!(c.contact.pairs["friction_pw"].as_integer(), Some(0));
    crate::scenario::build(&c).expect("builds");
    for (key, bad) in [
        ("restitution_pw", "1.5"),
        ("restitution_pp", "0"),
        ("friction_pw", "-0.1"),
        ("rolling_friction_pp", "-1"),
    ] {
        let e = err(PAPER, &[&format!("contact.{key}={bad}")]);
        assert!(e.contains(&format!("contact.{key}")), "{key}: {e}");
    }
    // a typo, a key without a pair class, a value that is not a number, a missing one
    let e = err(PAPER, &["contact.restitutoin_pw=0.5"]);
    assert!(
        e.contains("contact.restitutoin_pw") && e.contains("restitution"),
        "{e}"
    );
    let e = err(PAPER, &["contact.damping=0.5"]);
    assert!(e.contains("contact.damping") && e.contains("_pp"), "{e}");
    let e = err(PAPER, &["contact.friction_pw=\"high\""]);
    assert!(
        e.contains("contact.friction_pw") && e.contains("number"),
        "{e}"
    );
    let e = err(&PAPER.replace("friction_pw = 0.8\n", ""), &[]);
    assert!(
        e.contains("contact.friction_pw") && e.contains("required"),
        "{e}"
    );
    // a part that cannot work behind the normal part is refused by name
    let e = err(
        PAPER,
        &["contact.normal={ model = \"hooke\", characteristic_velocity_m_s = 0.5 }"],
    );
    assert!(e.contains("mindlin_no_slip") && e.contains("hooke"), "{e}");
}

#[test]
fn the_effective_config_reads_back_as_written() {
    // what a run writes as its config.toml (and a resume reads): the same config
    let text = PAPER.replace(
        "rolling = \"type_a\"",
        "rolling = \"type_a\"\ncohesion = { model = \"sjkr\", energy_density_j_per_m3 = 1000.0 }",
    );
    for t in [PAPER.to_string(), text] {
        let c = from_str(&t, "paper", &["contact.friction_pw=1".into()]).expect("valid");
        let written = toml::to_string(&c).expect("serialises");
        let back = from_str(&written, "written", &[]).expect("reads back");
        assert_eq!(back, c);
    }
}
