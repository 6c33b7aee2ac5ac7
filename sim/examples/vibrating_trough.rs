//! The seed paper's conveyor in small: particles poured into a finned trough inclined
//! 10 degrees, which then vibrates along its axis (0.3 mm at 50 Hz), so that the
//! particles climb the teeth and leave over the open uphill end. Prints, every 0.1 s of
//! the drive, how many have left and the contacts of the last step. The host's
//! `vibrotwin sim` runs this case from a config; this is the engine alone.
//!
//!     cargo run --release -p sim --example vibrating_trough [particles]

use sim::insertion::InsertionSpec;
use sim::physics::material::{Material, PairCoefficients};
use sim::physics::motion::Harmonic;
use sim::physics::wall::Trough;
use sim::world::Sink;
use sim::{SimulationBuilder, Vec3};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let count: usize = match std::env::args().nth(1) {
        Some(a) => a.parse()?,
        None => 150,
    };
    let mm = 1e-3;
    let mut b = SimulationBuilder::new();
    let glass = b.material(Material::from_shear_modulus(2468.0, 5e7, 0.23));
    let resin = b.material(Material::from_shear_modulus(1070.0, 8.63e8, 0.39));
    let pair = |restitution| PairCoefficients {
        restitution,
        friction: 0.8,
        rolling_friction: 0.03,
    };
    b.pair(glass, glass, pair(0.9))
        .pair(glass, resin, pair(0.3))
        .pair(resin, resin, pair(0.3));
    let incline = 10f64.to_radians();
    b.gravity(Vec3::new(-9.81 * incline.sin(), 0.0, -9.81 * incline.cos()));
    // the fill pours for count / 1000 s, then settles; the drive starts after it
    let fill = count as f64 / 1000.0 + 0.15;
    let drive = Harmonic::sine(fill, Vec3::x(), 0.3 * mm, 50.0)?;
    let body = b.body("trough", Box::new(drive));
    let trough = Trough {
        length: 20.0 * mm,
        width: 4.0 * mm,
        asperity_height: 0.3 * mm,
        tan_alpha: 6.0 / 17.0,
        tan_beta: 2.0,
        cover_height: 5.0 * mm,
    };
    b.walls(trough.walls(resin, body)?);
    b.sink(Sink {
        name: "open end".into(),
        body,
        axis: Vec3::x(),
        beyond: trough.length,
    });
    b.insertion(InsertionSpec {
        region_lo: Vec3::new(5.0, 0.3, 0.6) * mm,
        region_hi: Vec3::new(12.0, 3.7, 4.5) * mm,
        count,
        rate: 1000.0,
        start: 0.0,
        interval: 0.005,
        radius: 0.25 * mm,
        radius_spread: 0.0,
        material: glass,
        velocity: Vec3::new(0.0, 0.0, -0.05),
        seed: 7,
        attempts: 10_000,
    });
    let mut sim = b.build()?;
    sim.run_until(fill)?;
    println!(
        "{} particles poured in {fill:.2} s",
        sim.world().particles.len()
    );
    for k in 1..=10 {
        sim.run_until(fill + 0.1 * k as f64)?;
        let (pp, pw) = sim.contact_counts();
        println!(
            "drive {:.1} s: {:4} left over the open end, {pp} particle and {pw} wall contacts",
            0.1 * k as f64,
            sim.world().removed_by(0)
        );
    }
    Ok(())
}
