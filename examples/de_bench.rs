//! Timing of the DE loop on the paper's budget (Np = 100, 200 generations,
//! 20,100 evaluations, D = 10): the loop's own overhead (sphere, a few ns
//! per evaluation) and a run with ~3 µs evaluations, on 1 and 2 threads.
//!
//! Run with `cargo run --release --example de_bench`. Prints the fastest
//! and the median of a few runs; the goal is ≤ 0.1 s single-threaded with 3 µs evaluations.

use heli::optim::{DifferentialEvolution, Evaluation, Problem};
use std::hint::black_box;
use std::time::Instant;

const BOUNDS: [(f64, f64); 10] = [(-10.0, 10.0); 10];
const RUNS: usize = 5;

/// The sphere plus `spin` rounds of dependent floating-point work, to stand
/// in for an evaluation of a chosen cost.
struct Spin {
    spin: u32,
}

impl Problem for Spin {
    fn dim(&self) -> usize {
        BOUNDS.len()
    }
    fn bounds(&self) -> &[(f64, f64)] {
        &BOUNDS
    }
    fn evaluate(&self, x: &[f64]) -> Evaluation {
        let mut acc = x.iter().map(|v| v * v).sum::<f64>();
        let mut y = black_box(1.0f64);
        for _ in 0..self.spin {
            y = (y * 1.000_000_1).sqrt() + 1e-9;
        }
        acc += black_box(y) * 0.0;
        Evaluation::feasible(acc)
    }
}

/// (fastest, median) of the samples.
fn min_and_median(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(f64::total_cmp);
    (v[0], v[v.len() / 2])
}

/// Seconds per evaluation of `p`: the fastest of 50 short windows of `n`
/// calls (the machine is shared; short windows are often not preempted, and
/// the fastest is the least disturbed).
fn eval_time_s(p: &Spin, n: usize) -> f64 {
    let x = [0.5; 10];
    let windows = (0..50).map(|_| {
        let t = Instant::now();
        for _ in 0..n {
            black_box(p.evaluate(black_box(&x)));
        }
        t.elapsed().as_secs_f64() / n as f64
    });
    windows.fold(f64::INFINITY, f64::min)
}

/// Spin rounds that make one evaluation last about `target_s` (two rescaling
/// passes, since the first guess is measured at a different size), and the
/// evaluation time measured at that size.
fn calibrate(target_s: f64) -> (u32, f64) {
    let mut spin = 1_000u32;
    for _ in 0..2 {
        let per_eval = eval_time_s(&Spin { spin }, 200);
        spin = (spin as f64 * target_s / per_eval).round().max(1.0) as u32;
    }
    (spin, eval_time_s(&Spin { spin }, 200))
}

fn time_run(problem: &Spin, threads: usize) -> (f64, f64) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool");
    let de = DifferentialEvolution::default();
    let runs = (0..RUNS)
        .map(|_| {
            let s = pool
                .install(|| de.minimize(problem))
                .expect("valid settings");
            assert_eq!(s.evaluations, 20_100);
            s.elapsed_s
        })
        .collect();
    min_and_median(runs)
}

fn main() {
    let (spin, eval_s) = calibrate(3e-6);
    let trivial = Spin { spin: 0 };
    let heavy = Spin { spin };
    println!("paper budget: 20,100 evaluations, D = 10; min / median of {RUNS} runs");
    println!(
        "evaluation: {:.2} us, 20,100 of them {:.4} s",
        eval_s * 1e6,
        eval_s * 20_100.0
    );
    for threads in [1, 2] {
        let (sphere_min, sphere_med) = time_run(&trivial, threads);
        let (heavy_min, heavy_med) = time_run(&heavy, threads);
        println!(
            "{threads} thread(s): sphere {sphere_min:.4} / {sphere_med:.4} s; \
             {:.2} us evaluations {heavy_min:.4} / {heavy_med:.4} s",
            eval_s * 1e6
        );
    }
}
