//! The seed paper's contact model fused into one kernel: [`hertz`], [`mindlin_no_slip`]
//! and [`rolling_type_a`], the same arithmetic in the same order, computed in registers
//! for one contact at a time. The engine chooses it whenever a model is made of exactly
//! these three parts ([`KERNEL`]); the tests below hold it to the parts bit for bit, so
//! the physics stays defined by the three part files.
//!
//! [`hertz`]: crate::physics::contact::hertz
//! [`mindlin_no_slip`]: crate::physics::contact::mindlin_no_slip
//! [`rolling_type_a`]: crate::physics::contact::rolling_type_a

use super::FusedKernel;
use crate::physics::contact::kernel::{Block, BLOCK};
use crate::physics::contact::{hertz, mindlin_no_slip, rolling_type_a, PartContext, Registered};
use crate::speed::isa::Isa;
use crate::Vec3;

/// The parts it stands for, and its loop.
pub const KERNEL: FusedKernel = FusedKernel {
    name: "hertz_mindlin_type_a",
    parts: &["hertz", "mindlin_no_slip", "type_a"],
    run,
};

/// Where each part's coefficients lie in the block: the parts' own slots, laid out in
/// the order they act.
const E_STAR: usize = hertz::E_STAR;
const DAMP_N: usize = hertz::DAMP_N;
const MINDLIN: usize = <hertz::Hertz as Registered>::INFO.coefficients;
const G_STAR: usize = MINDLIN + mindlin_no_slip::G_STAR;
const DAMP_T: usize = MINDLIN + mindlin_no_slip::DAMP_T;
const FRICTION: usize = MINDLIN + mindlin_no_slip::FRICTION;
const TYPE_A: usize = MINDLIN + <mindlin_no_slip::MindlinNoSlip as Registered>::INFO.coefficients;
const ROLLING_FRICTION: usize = TYPE_A + rolling_type_a::ROLLING_FRICTION;

/// Runs the block on the widest instruction set this CPU has.
pub fn run(ctx: &PartContext, b: &mut Block) {
    run_on(Isa::detected(), ctx, b);
}

/// Below this sliding speed (m/s) the sliding direction is taken from the trial force
/// (as in the tangential part).
const SLIP_SPEED_EPS: f64 = 1e-12;

/// Runs the block on `isa`, or on the baseline where this CPU lacks it.
pub fn run_on(isa: Isa, ctx: &PartContext, b: &mut Block) {
    #[cfg(target_arch = "x86_64")]
    match isa {
        Isa::Avx512 if isa.supported() => {
            // SAFETY: the CPU has AVX-512F, checked by `supported` just above.
            #[allow(unsafe_code)]
            unsafe {
                run_avx512(ctx, b)
            };
            return;
        }
        Isa::Avx2 if isa.supported() => {
            // SAFETY: the CPU has AVX2, checked by `supported` just above.
            #[allow(unsafe_code)]
            unsafe {
                run_avx2(ctx, b)
            };
            return;
        }
        _ => {}
    }
    let _ = isa;
    run_block(ctx, b);
}

/// The kernel loop compiled for AVX2. Unsafe only because it must not run on a CPU
/// without AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(unsafe_code)]
unsafe fn run_avx2(ctx: &PartContext, b: &mut Block) {
    run_block(ctx, b);
}

/// The kernel loop compiled for AVX-512F. Unsafe only because it must not run on a CPU
/// without AVX-512F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[allow(unsafe_code)]
unsafe fn run_avx512(ctx: &PartContext, b: &mut Block) {
    run_block(ctx, b);
}

#[inline(always)]
fn run_block(ctx: &PartContext, b: &mut Block) {
    let dt = ctx.dt;
    // One straight-line body per contact: each branch of the parts is computed both
    // ways and the right value selected (the same values as the parts' branches),
    // so the loop has no mispredictions and the compiler can vectorise it.
    for q in 0..b.len.min(BLOCK) {
        let n = Vec3::new(b.n[0][q], b.n[1][q], b.n[2][q]);
        let vt = Vec3::new(b.vt[0][q], b.vt[1][q], b.vt[2][q]);
        let overlap = b.overlap[q];

        // normal: Hertz with restitution damping
        let sqrt_rd = (b.r_eff[q] * overlap).sqrt();
        let root = (sqrt_rd * b.m_eff[q]).sqrt();
        let elastic = (4.0 / 3.0) * b.coef[E_STAR][q] * sqrt_rd * overlap;
        let fn_total = elastic + b.coef[DAMP_N][q] * root * b.vn[q];

        // tangential: no-slip Mindlin, history F_te (3) and S_t (1) at offset 0
        let f0 = Vec3::new(b.hist[0][q], b.hist[1][q], b.hist[2][q]);
        let s_prev = b.hist[3][q];
        let s_t = 8.0 * b.coef[G_STAR][q] * sqrt_rd;
        let size2 = f0.norm_squared();
        let fr = f0 - n * f0.dot(&n);
        let in_plane2 = fr.norm_squared();
        let fs = fr * (size2 / in_plane2).sqrt();
        let f1 = pick(size2 > 0.0, pick(in_plane2 > 0.0, fs, fr), f0);
        let f2 = pick(s_prev > 0.0 && s_t < s_prev, f1 * (s_t / s_prev), f1);
        let f3 = f2 + vt * (s_t * dt);
        let ft_stick = -f3 - vt * (b.coef[DAMP_T][q] * root);
        let limit = b.coef[FRICTION][q] * fn_total.abs();
        let slide = ft_stick.norm_squared() > limit * limit;
        let speed2 = vt.norm_squared();
        let m2 = f3.norm_squared();
        // The sliding direction is vt / |vt|, or failing that f3 / |f3|: the vector
        // is picked before the root, so one root and one division serve both cases
        // (the same bits as normalising each and picking after).
        let moving = speed2 > SLIP_SPEED_EPS * SLIP_SPEED_EPS;
        let along = pick(moving, vt, f3);
        let along2 = if moving { speed2 } else { m2 };
        let dir = pick(
            moving || m2 > 0.0,
            along * (1.0 / along2.sqrt()),
            Vec3::zeros(),
        );
        let ft = pick(slide, -dir * limit, ft_stick);
        let f = pick(slide, dir * limit, f3);
        b.hist[0][q] = f.x;
        b.hist[1][q] = f.y;
        b.hist[2][q] = f.z;
        b.hist[3][q] = s_t;
        // The parts accumulate onto zeroed outputs; `0 + x` keeps the sign of a
        // zero exactly as they do.
        let ft_sum = Vec3::zeros() + ft;
        let arm = n.cross(&ft);
        let force = ft_sum - n * fn_total;
        let ti = Vec3::zeros() + arm * b.r_i[q];
        let tj = Vec3::zeros() + arm * b.r_j[q];

        // rolling: type A spin resistance on each particle
        let mr = b.coef[ROLLING_FRICTION][q] * fn_total.abs();
        b.force[0][q] = force.x;
        b.force[1][q] = force.y;
        b.force[2][q] = force.z;
        b.torque_i[0][q] = ti.x;
        b.torque_i[1][q] = ti.y;
        b.torque_i[2][q] = ti.z;
        b.torque_j[0][q] = tj.x;
        b.torque_j[1][q] = tj.y;
        b.torque_j[2][q] = tj.z;
        b.spin_i[q] = 0.0 + mr * b.r_i[q];
        b.spin_j[q] = 0.0 + mr * b.r_j[q];
    }
}

#[inline(always)]
fn pick(c: bool, a: Vec3, b: Vec3) -> Vec3 {
    Vec3::new(
        if c { a.x } else { b.x },
        if c { a.y } else { b.y },
        if c { a.z } else { b.z },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::contact::kernel::{Generic, Kernel};
    use crate::physics::contact::{ContactModel, Geometry, ModelSpec, MAX_HISTORY};
    use crate::physics::material::{Material, MaterialTable, PairCoefficients};

    /// Test inputs in [0, 1) and in [-1, 1) ([`crate::testing::uniform`]).
    struct Lcg<F: FnMut() -> f64>(F);
    impl<F: FnMut() -> f64> Lcg<F> {
        fn next(&mut self) -> f64 {
            (self.0)()
        }
        fn sym(&mut self) -> f64 {
            2.0 * self.next() - 1.0
        }
    }

    /// Two materials and their three pairs, with and without rolling friction.
    fn materials() -> MaterialTable {
        let mut t = MaterialTable::default();
        let a = t.add(Material::from_shear_modulus(2468.0, 2.7e7, 0.23));
        let b = t.add(Material::from_shear_modulus(1070.0, 4.4e7, 0.39));
        let c = |restitution, friction, rolling_friction| PairCoefficients {
            restitution,
            friction,
            rolling_friction,
        };
        t.set_pair(a, a, c(0.9, 0.8, 0.03));
        t.set_pair(a, b, c(0.3, 0.2, 0.0));
        t.set_pair(b, b, c(1.0, 0.5, 0.1));
        t
    }

    #[test]
    fn the_engine_chooses_it_for_the_papers_model_only() {
        let t = materials();
        let m = ContactModel::build(&ModelSpec::default(), &t).expect("builds");
        assert_eq!(m.fused().map(|f| f.name), Some("hertz_mindlin_type_a"));
        assert!(m.unfused().fused().is_none());
        let spec = ModelSpec {
            rolling: None,
            ..Default::default()
        };
        assert!(ContactModel::build(&spec, &t)
            .expect("builds")
            .fused()
            .is_none());
        // its coefficient slots are where the parts lay them out
        let m = ContactModel::build(&ModelSpec::default(), &t).expect("builds");
        let at: Vec<usize> = m.parts().map(|(_, s)| s.coefficients).collect();
        assert_eq!(at, [0, MINDLIN, TYPE_A]);
        assert_eq!(m.coefficients_len(), ROLLING_FRICTION + 1);
    }

    #[test]
    fn same_bits_as_the_parts() {
        let t = materials();
        let model = ContactModel::build(&ModelSpec::default(), &t).expect("builds");
        let generic = Generic(&model);
        let table = model.coefficients();
        let ctx = PartContext { dt: 1.5e-6 };
        let mut rng = Lcg(crate::testing::uniform(7));
        let (mut slid, mut stuck, mut unloaded) = (0, 0, 0);
        let mut fused = Block::new(model.history_len());
        let mut parts = Block::new(model.history_len());
        for case in 0..20_000 {
            let n = Vec3::new(rng.sym(), rng.sym(), rng.sym()).normalize();
            let r_i = 0.25e-3 * (0.5 + rng.next());
            let r_j = if case % 3 == 0 { 0.0 } else { 0.25e-3 };
            let vrel = Vec3::new(rng.sym(), rng.sym(), rng.sym()) * 10f64.powf(-4.0 * rng.next());
            // every tenth contact has no tangential motion at all
            let vrel = if case % 10 == 5 {
                n * vrel.dot(&n)
            } else {
                vrel
            };
            let pair = case % table.len();
            let g = Geometry::new(
                1,
                2,
                r_j == 0.0,
                pair as u32,
                n,
                1e-6 * rng.next(),
                if r_j == 0.0 {
                    r_i
                } else {
                    r_i * r_j / (r_i + r_j)
                },
                6e-8 * (0.5 + rng.next()),
                r_i,
                r_j,
                vrel,
            );
            let k = &table[pair];
            let mut hist = [0.0; MAX_HISTORY];
            if case % 4 != 0 {
                // a stored force in some direction and a previous stiffness either side
                // of the current one
                for h in hist.iter_mut().take(3) {
                    *h = rng.sym() * 1e-4 * 10f64.powf(-3.0 * rng.next());
                }
                hist[3] = 8.0 * k[G_STAR] * (g.r_eff * g.overlap).sqrt() * (0.9 + 0.2 * rng.next());
            }
            fused.push(case as u32, &g, k, &hist);
            parts.push(case as u32, &g, k, &hist);
            if fused.is_full() || case == 19_999 {
                let input = fused.clone();
                KERNEL.run(&ctx, &mut fused);
                generic.run(&ctx, &mut parts);
                // every instruction set this CPU has gives the same bits
                for isa in Isa::available() {
                    let mut b = input.clone();
                    run_on(isa, &ctx, &mut b);
                    for q in 0..b.len {
                        assert_eq!(
                            format!("{:?} {:?}", b.output(q), b.hist.map(|h| h[q])),
                            format!("{:?} {:?}", fused.output(q), fused.hist.map(|h| h[q])),
                            "{isa:?} case {case} q {q}"
                        );
                    }
                }
                for q in 0..fused.len {
                    let (a, b) = (fused.output(q), parts.output(q));
                    // Debug prints every bit that matters, the sign of a zero included
                    assert_eq!(format!("{a:?}"), format!("{b:?}"), "case {case} q {q}");
                    let (mut ha, mut hb) = ([0.0; MAX_HISTORY], [0.0; MAX_HISTORY]);
                    fused.history_into(q, &mut ha);
                    parts.history_into(q, &mut hb);
                    assert_eq!(format!("{ha:?}"), format!("{hb:?}"), "case {case} q {q}");
                    let nq = Vec3::new(fused.n[0][q], fused.n[1][q], fused.n[2][q]);
                    let fn_ = a.force.dot(&nq).abs();
                    let tangential = (a.force - nq * a.force.dot(&nq)).norm();
                    if tangential >= fused.coef[FRICTION][q] * fn_ * (1.0 - 1e-9) {
                        slid += 1;
                    } else {
                        stuck += 1;
                    }
                }
                fused.len = 0;
                parts.len = 0;
            }
            if hist[3] > 8.0 * k[G_STAR] * (g.r_eff * g.overlap).sqrt() {
                unloaded += 1;
            }
        }
        // the comparison covered sliding, sticking and unloading contacts
        assert!(
            slid > 1000 && stuck > 1000 && unloaded > 1000,
            "{slid} {stuck} {unloaded}"
        );
    }
}
