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
    format!("{:#}", from_str(text, "test", &o).expect_err("must be refused"))
}

#[test]
fn the_diameter_spread_reaches_the_inserter_and_sizes_the_beads() {
    let c = mini(&["fill.diameter_spread=0.2", "fill.count=40"]).expect("valid");
    let mut sc = crate::scenario::build(&c).expect("builds");
    assert_eq!(sc.sim.inserters()[0].spec.radius_spread, 0.2);
    sc.sim.run_until(0.04).expect("pours");
    let r = &sc.sim.world().particles.radius;
    assert!(r.len() >= 20, "{} beads poured", r.len());
    let (lo, hi) = r.iter().fold((f64::MAX, 0.0_f64), |(a, b), &x| (a.min(x), b.max(x)));
    assert!(lo >= 0.8 * 0.25e-3 && hi <= 1.2 * 0.25e-3, "{lo} .. {hi}");
    assert!(hi - lo > 0.1 * 0.25e-3, "the sizes hardly differ: {lo} .. {hi}");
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
        ("drive.cross_axis.phase_deg=inf", "drive.cross_axis.phase_deg"),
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
    assert_eq!((x.normal_fraction, x.lateral_fraction, x.phase_deg), (-1.0, 0.2, 0.0));
}
