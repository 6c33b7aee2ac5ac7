//! The engine knobs of the diagnosis's candidate effects, from config to engine:
//! polydispersity (`fill.diameter_spread`), cross-axis trough motion
//! (`drive.cross_axis`) and the side walls' own pair values (`contact.side_walls`).
//! Each reaches the engine, and a bad value is refused naming its field.

use super::*;

const AOR: &str = include_str!("../../configs/aor.toml");

fn mini(set: &[&str]) -> Result<SimConfig> {
    let o: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    from_str(EMBEDDED_MINI, "mini", &o)
}

fn refused(text: &str, set: &[&str]) -> String {
    let o: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    format!(
        "{:#}",
        from_str(text, "test", &o).expect_err("must be refused")
    )
}

#[test]
fn the_diameter_spread_reaches_the_inserter_and_sizes_the_beads() {
    let c = mini(&["fill.diameter_spread=0.2", "fill.count=40"]).expect("valid");
    let mut sc = crate::scenario::build(&c).expect("builds");
    assert_eq!(sc.sim.inserters()[0].spec.radius_spread, 0.2);
    sc.sim.run_until(0.04).expect("pours");
    let r = &sc.sim.world().particles.radius;
    assert!(r.len() >= 20, "{} beads poured", r.len());
    let (lo, hi) = r
        .iter()
        .fold((f64::MAX, 0.0_f64), |(a, b), &x| (a.min(x), b.max(x)));
    assert!(lo >= 0.8 * 0.25e-3 && hi <= 1.2 * 0.25e-3, "{lo} .. {hi}");
    assert!(
        hi - lo > 0.1 * 0.25e-3,
        "the sizes hardly differ: {lo} .. {hi}"
    );
    // the hopper test draws its sizes alike (its region narrowed for the larger beads)
    let o = [
        "fill.diameter_spread=0.1",
        "fill.region_x_mm=[-2.0, 2.0]",
        "fill.region_y_mm=[-2.0, 2.0]",
    ];
    let h = from_str(AOR, "aor", &o.map(String::from)).expect("valid");
    let hc = crate::hopper::build(&h).expect("builds");
    assert_eq!(hc.sim.inserters()[0].spec.radius_spread, 0.1);
}

#[test]
fn a_diameter_spread_outside_its_range_is_refused_by_name() {
    for bad in ["-0.1", "0.5", "nan"] {
        let e = refused(EMBEDDED_MINI, &[&format!("fill.diameter_spread={bad}")]);
        assert!(e.contains("fill.diameter_spread"), "{bad}: {e}");
        let e = refused(AOR, &[&format!("fill.diameter_spread={bad}")]);
        assert!(e.contains("fill.diameter_spread"), "hopper, {bad}: {e}");
    }
    // the largest bead must fit the fill region
    let e = refused(
        EMBEDDED_MINI,
        &["fill.diameter_spread=0.4", "fill.region_z_mm=[0.6, 1.2]"],
    );
    assert!(e.contains("fill.region_z_mm"), "{e}");
}

#[test]
fn bad_cross_axis_values_are_refused_by_name() {
    for (set, field) in [
        (
            "drive.cross_axis.normal_fraction=1.5",
            "drive.cross_axis.normal_fraction",
        ),
        (
            "drive.cross_axis.lateral_fraction=nan",
            "drive.cross_axis.lateral_fraction",
        ),
        (
            "drive.cross_axis.phase_deg=inf",
            "drive.cross_axis.phase_deg",
        ),
        ("drive.cross_axis.normal=0.2", "normal"),
    ] {
        let e = refused(EMBEDDED_MINI, &[set]);
        assert!(e.contains(field), "{set}: {e}");
    }
    let c = mini(&[
        "drive.cross_axis.normal_fraction=-1.0",
        "drive.cross_axis.lateral_fraction=0.2",
    ])
    .expect("fractions within [-1, 1]");
    let x = c.drive.cross_axis.expect("a section");
    assert_eq!(
        (x.normal_fraction, x.lateral_fraction, x.phase_deg),
        (-1.0, 0.2, 0.0)
    );
}

#[test]
fn side_wall_values_go_to_the_side_walls_and_cover_only() {
    let c = mini(&["contact.side_walls.friction=0.4"]).expect("valid");
    let sc = crate::scenario::build(&c).expect("builds");
    let w = sc.sim.world();
    let (glass, resin, sides) = (0, 1, 2);
    assert_eq!(w.materials.len(), 3);
    for wall in &w.walls {
        let side = sim::physics::wall::Trough::SIDES_AND_COVER.contains(&wall.name.as_str());
        let expect = if side { sides } else { resin };
        assert_eq!(wall.material, expect, "{}", wall.name);
    }
    let value = |a, b, k: &str| w.materials.pair(a, b).expect("set").values[k];
    assert_eq!(value(glass, sides, "friction"), 0.4);
    assert_eq!(
        value(glass, sides, "restitution"),
        0.3,
        "the rest are the _pw ones"
    );
    assert_eq!(value(glass, resin, "friction"), 0.8);
    for (a, b) in [(resin, sides), (sides, sides)] {
        assert_eq!(value(a, b, "friction"), 0.8, "wall-wall pairs take _pw");
    }
    // the value reached the parts' coefficients: the side pair's differ from the floor's,
    // and with the floor's friction they are the same
    let k = sc.sim.model().coefficients();
    let m = &w.materials;
    let row = |a, b| k[m.pair_index(a, b) as usize];
    assert_ne!(row(glass, sides), row(glass, resin));
    let same = mini(&["contact.side_walls.friction=0.8"]).expect("valid");
    let sc = crate::scenario::build(&same).expect("builds");
    let (k, m) = (sc.sim.model().coefficients(), &sc.sim.world().materials);
    assert_eq!(
        k[m.pair_index(glass, sides) as usize],
        k[m.pair_index(glass, resin) as usize]
    );
    // without the table: two materials, as before
    let plain = crate::scenario::build(&mini(&[]).expect("valid")).expect("builds");
    assert_eq!(plain.sim.world().materials.len(), 2);
    // the effective config reads back as written
    let written = toml::to_string(&c).expect("serialises");
    assert_eq!(from_str(&written, "written", &[]).expect("reads back"), c);
}

#[test]
fn bad_side_wall_values_are_refused_by_name() {
    for (set, field) in [
        (
            "contact.side_walls.frction=0.4",
            "contact.side_walls.frction",
        ),
        (
            "contact.side_walls.friction_pw=0.4",
            "contact.side_walls.friction_pw",
        ),
        (
            "contact.side_walls.friction=\"high\"",
            "contact.side_walls.friction",
        ),
        (
            "contact.side_walls.friction=-0.1",
            "contact.side_walls.friction",
        ),
        (
            "contact.side_walls.restitution=1.5",
            "contact.side_walls.restitution",
        ),
    ] {
        let e = refused(EMBEDDED_MINI, &[set]);
        assert!(e.contains(field), "{set}: {e}");
    }
    // a bad _pw value keeps its own name with side walls set
    let e = refused(
        EMBEDDED_MINI,
        &[
            "contact.side_walls.friction=0.4",
            "contact.restitution_pw=1.5",
        ],
    );
    assert!(e.contains("contact.restitution_pw"), "{e}");
    // a mesh trough and the hopper test have no side walls to give them to
    let e = refused(
        EMBEDDED_MINI,
        &[
            "contact.side_walls.friction=0.4",
            "trough.mesh_stl=\"t.stl\"",
        ],
    );
    assert!(
        e.contains("contact.side_walls") && e.contains("mesh"),
        "{e}"
    );
    let e = refused(AOR, &["contact.side_walls.friction=0.4"]);
    assert!(
        e.contains("contact.side_walls") && e.contains("hopper"),
        "{e}"
    );
}
