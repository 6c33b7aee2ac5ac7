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
    let bad = text.replace("energy_density_j_per_m3", "energy_j_per_m3");
    let c = from_str(&bad, "cohesive", &[]).expect("parses");
    let e = format!(
        "{:#}",
        crate::scenario::build(&c).expect_err("unknown parameter")
    );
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
