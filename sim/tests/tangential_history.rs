//! Tests 7 and 8 of the engine issue: the stored tangential force follows eqs. (4b)/(4c)
//! under an oblique load-unload sequence (numbers worked by hand below), and follows a
//! contact that rotates rigidly.

use sim::physics::contact::mindlin_no_slip::MindlinNoSlip;
use sim::physics::contact::{
    Coefficients, Contact, ContactModel, ContactPart, Geometry, ModelSpec, PartChoice, PartContext,
    Slots,
};
use sim::physics::material::{Material, MaterialTable, PairCoefficients};
use sim::Vec3;

/// The tangential part's coefficients and slots in a Hertz-Mindlin model of one
/// material with G* = 1e6 Pa (E = 8e6 Pa, nu = 0), e = 1 (no damping, so the elastic
/// force is the whole force) and friction `mu`.
fn mindlin(mu: f64) -> (Coefficients, Slots) {
    let mut t = MaterialTable::default();
    let m = t.add(Material {
        density: 1000.0,
        youngs_modulus: 8e6,
        poisson_ratio: 0.0,
    });
    t.set_pair(
        m,
        m,
        PairCoefficients {
            restitution: 1.0,
            friction: mu,
            rolling_friction: 0.0,
        },
    );
    let spec = ModelSpec {
        normal: PartChoice::named("hertz"),
        tangential: Some(PartChoice::named("mindlin_no_slip")),
        rolling: None,
        cohesion: None,
    };
    let model = ContactModel::build(&spec, &t).expect("builds");
    let slots = model
        .parts()
        .find(|(p, _)| p.info().name == "mindlin_no_slip")
        .map(|(_, s)| s)
        .expect("in the model");
    (model.coefficients()[0], slots)
}

/// A contact with R* = 1 m, so sqrt(R* delta) = sqrt(delta).
fn contact(overlap: f64, vt: Vec3, fn_total: f64, k: &Coefficients) -> Contact {
    let g = Geometry {
        n: Vec3::z(),
        overlap,
        r_eff: 1.0,
        m_eff: 1.0,
        r_i: 1.0,
        vt,
        ..Default::default()
    };
    Contact {
        fn_total,
        ..Contact::new(g, k, &Default::default())
    }
}

#[test]
fn load_unload_sequence_follows_4b_and_4c() {
    // Overlaps 1, 4, 9, 4, 1 um: sqrt(R* d) = 1, 2, 3, 2, 1 mm and S_t = 8 G* sqrt(R* d)
    // = 8, 16, 24, 16, 8 kN/m. Each step moves the contact by v_t dt = 1e-3 * 1e-4
    // = 1e-7 m along x. By hand (F_te in N):
    //   load   F1 = 8e3 * 1e-7                     = 0.8e-3
    //   load   F2 = 0.8e-3 + 16e3 * 1e-7           = 2.4e-3
    //   load   F3 = 2.4e-3 + 24e3 * 1e-7           = 4.8e-3
    //   unload F4 = 4.8e-3 * 16/24 + 16e3 * 1e-7   = 4.8e-3
    //   unload F5 = 4.8e-3 * 8/16 + 8e3 * 1e-7     = 3.2e-3
    let want = [0.8e-3, 2.4e-3, 4.8e-3, 4.8e-3, 3.2e-3];
    let (coef, at) = mindlin(10.0);
    let ctx = PartContext { dt: 1e-4 };
    let mut history = [0.0; sim::physics::contact::MAX_HISTORY];
    for (k, d) in [1e-6, 4e-6, 9e-6, 4e-6, 1e-6].into_iter().enumerate() {
        let mut c = [contact(d, Vec3::new(1e-3, 0.0, 0.0), 1.0, &coef)];
        c[0].history = history;
        MindlinNoSlip.apply(&ctx, &mut c, at);
        history = c[0].history;
        // force on i opposes the displacement; relative tolerance 1e-12
        assert!(
            (c[0].ft.x + want[k]).abs() < 1e-12 * want[k],
            "step {k}: {}",
            c[0].ft.x
        );
        assert!((history[0] - want[k]).abs() < 1e-12 * want[k]);
        assert_eq!(c[0].ft.y, 0.0);
        // torque on i: R_i n x F_t
        assert!((c[0].torque_i - Vec3::z().cross(&c[0].ft)).norm() < 1e-18);
    }
}

#[test]
fn sliding_caps_force_and_stored_force_at_coulomb() {
    // mu |F_n| = 0.5 * 4e-3 = 2e-3 N: the third step of the sequence above (4.8e-3)
    // slides; force and stored force are both held at 2e-3 N.
    let (coef, at) = mindlin(0.5);
    let ctx = PartContext { dt: 1e-4 };
    let mut history = [0.0; sim::physics::contact::MAX_HISTORY];
    let mut last = 0.0;
    for d in [1e-6, 4e-6, 9e-6] {
        let mut c = [contact(d, Vec3::new(1e-3, 0.0, 0.0), 4e-3, &coef)];
        c[0].history = history;
        MindlinNoSlip.apply(&ctx, &mut c, at);
        history = c[0].history;
        last = c[0].ft.x;
    }
    assert!((last + 2e-3).abs() < 1e-15, "{last}");
    assert!((history[0] - 2e-3).abs() < 1e-15);
}

#[test]
fn stored_force_follows_a_rigidly_rotating_contact() {
    // The normal turns 90 degrees about y in 1000 steps with no slip: the stored force
    // keeps its size, stays in the tangent plane and turns with the contact.
    let (coef, at) = mindlin(10.0);
    let ctx = PartContext { dt: 1e-4 };
    let f0 = 1e-3;
    let mut history = [0.0; sim::physics::contact::MAX_HISTORY];
    history[..4].copy_from_slice(&[f0, 0.0, 0.0, 8.0 * 1e6 * 1e-3]);
    let steps = 1000;
    for k in 1..=steps {
        let a = std::f64::consts::FRAC_PI_2 * k as f64 / steps as f64;
        let mut c = [contact(1e-6, Vec3::zeros(), 1.0, &coef)];
        c[0].geometry.n = Vec3::new(a.sin(), 0.0, a.cos());
        c[0].history = history;
        MindlinNoSlip.apply(&ctx, &mut c, at);
        history = c[0].history;
        let f = Vec3::new(history[0], history[1], history[2]);
        // size kept and in the tangent plane (relative tolerance 1e-12)
        assert!(
            (f.norm() - f0).abs() < 1e-12 * f0,
            "step {k}: |F| {}",
            f.norm()
        );
        assert!(f.dot(&c[0].geometry.n).abs() < 1e-12 * f0);
        // and equal to the initial force rotated with the contact
        let want = Vec3::new(a.cos(), 0.0, -a.sin()) * f0;
        assert!((f - want).norm() < 1e-3 * f0, "step {k}: {f:?} vs {want:?}");
    }
}
