//! What two threads can give on this machine, apart from the engine: a step-like loop (a
//! kick over ten bead arrays, then a force pass of each bead against its next eight by
//! index) on 1500 beads (or `beads`), on one thread over all of them and over half, and
//! on two threads over a half each, with and without a wait for each other after each
//! pass (the engine's hand-offs), over one set of arrays cut at a line-aligned bound (the
//! engine's layout) and over arrays of each thread's own, allocated apart (the halo
//! design of docs/performance-log/round-p.md). Also what each thread's half takes step by
//! step when the two wait for each other, which is what the engine's split stages pay
//! for. Numbers in docs/performance-log/round-p.md. `gap` leaves that many values unused
//! after each half of the one set of arrays, so that no line, page or prefetch stream of
//! one thread's runs into the other's; `tail` 1 has the lower half's passes end away from
//! the bound instead (its last 64 beads first). Each round runs every case once, so that
//! the machine's quick and slow spells fall on all of them.
//!
//!     cargo bench -p sim --bench two_cores -- [beads] [rounds] [steps] [gap] [tail]

use std::hint::black_box;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

#[global_allocator]
static ALLOC: sim::speed::alloc::LineAligned = sim::speed::alloc::LineAligned;

/// Ten arrays of a bead's state, the shape of the engine's first kick's operands.
struct Beads {
    x: [Vec<f64>; 3],
    v: [Vec<f64>; 3],
    f: [Vec<f64>; 3],
    m: Vec<f64>,
}

impl Beads {
    fn new(n: usize) -> Self {
        let g = |k: f64| (0..n).map(|i| k + i as f64 * 1e-3).collect::<Vec<_>>();
        Beads {
            x: [g(1.0), g(2.0), g(3.0)],
            v: [g(0.1), g(0.2), g(0.3)],
            f: [g(0.0), g(0.0), g(0.0)],
            m: g(1.0),
        }
    }

    fn view(&mut self) -> View<'_> {
        let [x0, x1, x2] = &mut self.x;
        let [v0, v1, v2] = &mut self.v;
        let [f0, f1, f2] = &mut self.f;
        View {
            x: [x0, x1, x2],
            v: [v0, v1, v2],
            f: [f0, f1, f2],
            m: &self.m,
            tail: false,
        }
    }
}

/// A thread's beads: all of a `Beads`, or its part below or from a bound.
struct View<'a> {
    x: [&'a mut [f64]; 3],
    v: [&'a mut [f64]; 3],
    f: [&'a mut [f64]; 3],
    m: &'a [f64],
    /// Its last [`TAIL`] beads first, from the top down, then the rest from the bottom
    /// up: the lower half's passes then end away from the bound.
    tail: bool,
}

const TAIL: usize = 64;

impl<'a> View<'a> {
    fn split(self, at: usize) -> (View<'a>, View<'a>) {
        let cut = |a: [&'a mut [f64]; 3]| {
            let [a0, a1, a2] = a.map(|s| s.split_at_mut(at));
            ([a0.0, a1.0, a2.0], [a0.1, a1.1, a2.1])
        };
        let (x, xb) = cut(self.x);
        let (v, vb) = cut(self.v);
        let (f, fb) = cut(self.f);
        let (m, mb) = self.m.split_at(at);
        (
            View {
                x,
                v,
                f,
                m,
                tail: false,
            },
            View {
                x: xb,
                v: vb,
                f: fb,
                m: mb,
                tail: false,
            },
        )
    }

    fn kick(&mut self) {
        let n = self.m.len();
        let t = if self.tail { n.saturating_sub(TAIL) } else { n };
        for k in 0..3 {
            let (x, v, f) = (&mut *self.x[k], &mut *self.v[k], &mut *self.f[k]);
            for i in (t..n).rev() {
                v[i] += f[i] * self.m[i] * 1e-6;
                x[i] += v[i] * 1e-6;
                f[i] = 0.0;
            }
            for (((x, v), f), m) in x[..t]
                .iter_mut()
                .zip(v[..t].iter_mut())
                .zip(f[..t].iter_mut())
                .zip(self.m)
            {
                *v += *f * *m * 1e-6;
                *x += *v * 1e-6;
                *f = 0.0;
            }
        }
    }

    fn forces(&mut self) {
        let n = self.m.len();
        let t = if self.tail { n.saturating_sub(TAIL) } else { n };
        for i in (t..n).rev().chain(0..t) {
            let mut s = [0.0f64; 3];
            for j in i + 1..(i + 9).min(n) {
                for (k, s) in s.iter_mut().enumerate() {
                    let d = self.x[k][i] - self.x[k][j];
                    *s += d * 1e-3 / (1.0 + d * d);
                }
            }
            for (k, s) in s.iter().enumerate() {
                self.f[k][i] += s;
            }
        }
    }
}

/// Two threads wait here for each other (spinning, as the engine's pool does).
#[derive(Default)]
struct Meet {
    arrived: AtomicU64,
    passed: AtomicU64,
}

impl Meet {
    fn wait(&self, round: &mut u64) {
        *round += 1;
        if self.arrived.fetch_add(1, Ordering::AcqRel) + 1 == 2 * *round {
            self.passed.store(*round, Ordering::Release);
        } else {
            while self.passed.load(Ordering::Acquire) < *round {
                std::hint::spin_loop();
            }
        }
    }
}

/// `steps` steps on each part, each part on a thread of its own; with `meet`, the
/// threads wait for each other after each pass. Returns µs a step and each thread's
/// work per step (µs, the waits left out).
fn two(parts: [View<'_>; 2], steps: usize, meet: bool) -> (f64, [Vec<f64>; 2]) {
    let m = Meet::default();
    let t = Instant::now();
    let work = std::thread::scope(|s| {
        let hs = parts.map(|mut p| {
            let m = &m;
            s.spawn(move || {
                let (mut round, mut w) = (0, Vec::with_capacity(steps));
                for _ in 0..steps {
                    let t = Instant::now();
                    p.kick();
                    let mut us = t.elapsed().as_secs_f64();
                    if meet {
                        m.wait(&mut round);
                    }
                    let t = Instant::now();
                    p.forces();
                    us += t.elapsed().as_secs_f64();
                    if meet {
                        m.wait(&mut round);
                    }
                    w.push(us * 1e6);
                }
                black_box(&p.x[0][..]);
                w
            })
        });
        // a thread that panicked has no times to give: raise its panic, not empty series
        hs.map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
    });
    (t.elapsed().as_secs_f64() * 1e6 / steps as f64, work)
}

fn one(p: &mut View<'_>, steps: usize) -> f64 {
    let t = Instant::now();
    for _ in 0..steps {
        p.kick();
        p.forces();
    }
    black_box(&p.x[0][..]);
    t.elapsed().as_secs_f64() * 1e6 / steps as f64
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse())
        .collect::<Result<_, _>>()?;
    let n = args.first().copied().unwrap_or(1500).max(16);
    let rounds = args.get(1).copied().unwrap_or(40).max(1);
    let steps = args.get(2).copied().unwrap_or(2000).max(1);
    let gap = args.get(3).copied().unwrap_or(0);
    let tail = args.get(4).is_some_and(|&t| t != 0);
    let h = (n / 2 + 7) & !7;

    let m = Meet::default();
    let t = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..2 {
            s.spawn(|| {
                let mut round = 0;
                for _ in 0..200_000 {
                    m.wait(&mut round);
                }
            });
        }
    });
    let bare = t.elapsed().as_secs_f64() * 1e6 / 200_000.0;
    println!(
        "{n} beads, cut at {h}; two threads meeting with nothing to do: {bare:.3} µs a meeting"
    );

    let names = [
        "one thread, all beads",
        "one thread, half of them",
        "two threads, one set of arrays, meeting",
        "two threads, own arrays, meeting",
        "two threads, one set of arrays, not meeting",
        "two threads, own arrays, not meeting",
    ];
    let mut rows: Vec<[f64; 6]> = Vec::new();
    let (mut work, mut worst) = ([Vec::new(), Vec::new()], Vec::new());
    for _ in 0..rounds {
        let mut r = [0.0; 6];
        r[0] = one(&mut Beads::new(n).view(), steps);
        r[1] = one(&mut Beads::new(h).view(), steps);
        for (k, meet) in [(2, true), (4, false)] {
            let (mut b0, mut b1) = (Beads::new(h), Beads::new(n - h));
            let (us, w) = two([b0.view(), b1.view()], steps, meet);
            r[k + 1] = us;
            let mut b = Beads::new(n + 2 * gap);
            let (mut lo, hi) = b.view().split(h);
            lo.tail = tail;
            let (_, hi) = hi.split(gap);
            let (hi, _) = hi.split(n - h);
            r[k] = two([lo, hi], steps, meet).0;
            if meet {
                worst.extend(w[0].iter().zip(&w[1]).map(|(a, b)| a.max(*b)));
                for (all, w) in work.iter_mut().zip(w) {
                    all.extend(w);
                }
            }
        }
        rows.push(r);
    }
    println!("\n| {rounds} rounds of {steps} steps, µs a step | median | median per round / one thread on half |");
    println!("|---|---:|---:|");
    for (k, name) in names.iter().enumerate() {
        let med = median(rows.iter().map(|r| r[k]).collect());
        let rel = median(rows.iter().map(|r| r[k] / r[1]).collect());
        println!("| {name} | {med:.2} | {rel:.3} |");
    }
    let own = median(rows.iter().map(|r| r[0] / r[3]).collect());
    let shared = median(rows.iter().map(|r| r[0] / r[2]).collect());
    let layout = median(rows.iter().map(|r| r[2] / r[3]).collect());
    println!("\none set of arrays against own arrays, meeting: {layout:.3} (median per round)");
    println!("\ntwo threads meeting against one: {shared:.3}x on one set of arrays, {own:.3}x on own arrays (medians per round)");

    let quick = median(work.iter().flatten().copied().collect());
    println!("\nown arrays, meeting: each thread's work a step (µs), the waits left out");
    println!("| thread | mean | median | steps above 1.5x the median |");
    println!("|---|---:|---:|---:|");
    for (c, w) in work.iter().enumerate() {
        let slow = w.iter().filter(|&&x| x > 1.5 * quick).count() as f64 / w.len().max(1) as f64;
        println!(
            "| {c} | {:.2} | {:.2} | {:.1} % |",
            mean(w),
            median(w.clone()),
            slow * 100.0
        );
    }
    println!(
        "the slower of the two, step by step: {:.2} µs a step on average",
        mean(&worst)
    );
    Ok(())
}
