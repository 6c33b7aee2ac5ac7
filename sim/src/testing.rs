//! Helpers for the engine's unit tests.

/// Uniform numbers in [0, 1) from a 64-bit linear congruential generator (Knuth's MMIX
/// constants, the top 53 bits): the same inputs on every run, without a dependency.
pub(crate) fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
    move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Random particles whose spins cover every way of the cap: no resistance, one that stops
/// the spin, one that slows it, a NaN one and a negative zero; reference positions
/// a little off the positions.
pub(crate) struct Particles {
    pub x: crate::speed::soa::Vec3s,
    pub v: crate::speed::soa::Vec3s,
    pub w: crate::speed::soa::Vec3s,
    pub f: crate::speed::soa::Vec3s,
    pub t: crate::speed::soa::Vec3s,
    pub refs: crate::speed::soa::Vec3s,
    pub spin: Vec<f64>,
    pub im: Vec<f64>,
    pub ii: Vec<f64>,
}

pub(crate) fn particles(n: usize, seed: u64) -> Particles {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let vec3 = |rng: &mut rand_pcg::Pcg64| -> crate::speed::soa::Vec3s {
        (0..n)
            .map(|_| {
                crate::Vec3::new(
                    rng.gen_range(-1.0..1.0),
                    rng.gen_range(-1.0..1.0),
                    rng.gen_range(-1.0..1.0),
                )
            })
            .collect()
    };
    let (x, v, w, f, t) = (
        vec3(&mut rng),
        vec3(&mut rng),
        vec3(&mut rng),
        vec3(&mut rng),
        vec3(&mut rng),
    );
    let refs = x.iter().zip(f.iter()).map(|(x, f)| x + f * 1e-3).collect();
    let spin = (0..n)
        .map(|k| match k % 5 {
            0 => 0.0,
            1 => 1e3,
            2 => rng.gen_range(0.0..0.1),
            3 => f64::NAN,
            _ => -0.0,
        })
        .collect();
    let im = (0..n).map(|_| rng.gen_range(0.5..2.0)).collect();
    let ii = (0..n).map(|_| rng.gen_range(0.5..2.0)).collect();
    Particles {
        x,
        v,
        w,
        f,
        t,
        refs,
        spin,
        im,
        ii,
    }
}

/// Every component's bits, vector by vector.
pub(crate) fn bits(v: &crate::speed::soa::Vec3s) -> Vec<u64> {
    v.iter()
        .flat_map(|x| [x.x.to_bits(), x.y.to_bits(), x.z.to_bits()])
        .collect()
}
