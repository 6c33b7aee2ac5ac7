//! How much a hand-off between two threads costs on this machine: two equal tasks run one
//! after the other, through `rayon::join`, through `rayon::join` with the other worker
//! kept spinning on `rayon::yield_now` (what the engine did before its pool), through a
//! plain thread spinning on an atomic, and through the engine's `sim::speed::pool::Pool`.
//! Then the cost of two threads sharing a cache line at their bound: a kick-like pass
//! over 13 arrays of 1500 values, cut in two for a pool of two, with the arrays on cache
//! lines (as `sim::speed::alloc::LineAligned`, set here, gives) and 16 bytes off them
//! (what the system allocator gives). Numbers in docs/performance-log/threads.md.
//!
//!     cargo bench -p sim --bench handoff -- 2000 20000

use sim::speed::pool::Pool;
use std::hint::black_box;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

#[global_allocator]
static ALLOC: sim::speed::alloc::LineAligned = sim::speed::alloc::LineAligned;

/// A task of `n` rounds of eight independent multiply-adds (about 3 ns a round).
fn work(n: u64) -> f64 {
    let mut a = [1.0f64; 8];
    for i in 0..n {
        for x in a.iter_mut() {
            *x = *x * 1.000_000_1 + (i as f64) * 1e-12;
        }
    }
    black_box(a.iter().sum())
}

fn per_pair(iters: u32, f: impl FnOnce()) -> f64 {
    let t = Instant::now();
    f();
    t.elapsed().as_secs_f64() * 1e6 / f64::from(iters)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let sizes: Vec<u64> = std::env::args()
        .skip(1)
        .map(|a| a.parse())
        .collect::<Result<_, _>>()?;
    let sizes = if sizes.is_empty() {
        vec![200, 2000, 20000]
    } else {
        sizes
    };
    let iters = 20_000u32;
    let rayon_pool = rayon::ThreadPoolBuilder::new().num_threads(2).build()?;
    let pool = Pool::new(2)?;
    println!("| rounds per task | one thread | rayon::join | join, other worker spinning | spinning thread | sim::speed::pool::Pool |");
    println!("|---:|---:|---:|---:|---:|---:|");
    for n in sizes {
        let serial = per_pair(iters, || {
            for _ in 0..iters {
                black_box(work(n));
                black_box(work(n));
            }
        });
        let join = per_pair(iters, || {
            rayon_pool.install(|| {
                for _ in 0..iters {
                    rayon::join(|| black_box(work(n)), || black_box(work(n)));
                }
            })
        });
        let spinning = per_pair(iters, || {
            rayon_pool.install(|| {
                let done = AtomicBool::new(false);
                rayon::scope(|s| {
                    s.spawn(|_| {
                        while !done.load(Ordering::Acquire) {
                            if rayon::yield_now() != Some(rayon::Yield::Executed) {
                                std::hint::spin_loop();
                            }
                        }
                    });
                    for _ in 0..iters {
                        rayon::join(|| black_box(work(n)), || black_box(work(n)));
                    }
                    done.store(true, Ordering::Release);
                });
            })
        });
        let (go, done, stop) = (AtomicU64::new(0), AtomicU64::new(0), AtomicBool::new(false));
        let thread = per_pair(iters, || {
            std::thread::scope(|s| {
                s.spawn(|| {
                    let mut seen = 0;
                    loop {
                        let g = go.load(Ordering::Acquire);
                        if stop.load(Ordering::Acquire) {
                            break;
                        }
                        if g == seen {
                            std::hint::spin_loop();
                            continue;
                        }
                        seen = g;
                        black_box(work(n));
                        done.store(g, Ordering::Release);
                    }
                });
                for k in 1..=u64::from(iters) {
                    go.store(k, Ordering::Release);
                    black_box(work(n));
                    while done.load(Ordering::Acquire) != k {
                        std::hint::spin_loop();
                    }
                }
                stop.store(true, Ordering::Release);
            })
        });
        let pooled = per_pair(iters, || {
            let _hot = pool.stretch();
            for _ in 0..iters {
                pool.map(0, vec![n, n], &|_, n| black_box(work(n)));
            }
        });
        println!("| {n} | {serial:.2} | {join:.2} | {spinning:.2} | {thread:.2} | {pooled:.2} |");
    }
    println!();
    println!("| pass over 13 arrays of 1500, µs | one thread | pool of two, cut at 752 |");
    println!("|---|---:|---:|");
    let mut arrays: Vec<Vec<f64>> = (0..13).map(|k| vec![1.0 + f64::from(k); 1502]).collect();
    for (name, off) in [
        ("arrays on cache lines", 0),
        ("arrays 16 bytes off them", 2),
    ] {
        let one = per_pair(iters, || {
            for _ in 0..iters {
                let mut all: Vec<&mut [f64]> =
                    arrays.iter_mut().map(|a| &mut a[off..off + 1500]).collect();
                pass(&mut all);
            }
        });
        let two = per_pair(iters, || {
            let _hot = pool.stretch();
            for _ in 0..iters {
                let (mut a, mut b) = (Vec::new(), Vec::new());
                for v in arrays.iter_mut() {
                    let (x, y) = v[off..off + 1500].split_at_mut(752);
                    a.push(x);
                    b.push(y);
                }
                pool.map(0, vec![a, b], &|_, mut p: Vec<&mut [f64]>| pass(&mut p));
            }
        });
        println!("| {name} | {one:.2} | {two:.2} |");
    }
    Ok(())
}

/// Six arrays kicked by six others times a seventh, the six then zeroed: the shape of
/// the engine's first half kick.
fn pass(a: &mut [&mut [f64]]) {
    let n = a.iter().map(|v| v.len()).min().unwrap_or(0);
    let (head, tail) = a.split_at_mut(6);
    for i in 0..n {
        for k in 0..6 {
            head[k][i] += tail[k][i] * 1e-6 * tail[6][i];
            tail[k][i] = 0.0;
        }
    }
    black_box(&head[0][..]);
}
