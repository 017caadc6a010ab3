//! Limit-cycle benchmarks (criterion): one stance time solved with its spectrum (one
//! thread), and the 11-point sweep T_st = 50 … 300 ms on 2 threads.
//!
//! `cargo bench --bench cycle`; figures in `benches/README.md`.

use criterion::{criterion_group, criterion_main, Criterion};
use legfeas::cycle::{solve, sweep, BoundingParams};
use std::hint::black_box;
use std::time::Duration;

fn benches(c: &mut Criterion) {
    let p = BoundingParams::default();
    for t in [0.1, 0.3] {
        c.bench_function(
            &format!("limit_cycle_solve_{}ms", (t * 1000.0) as u32),
            |b| b.iter(|| solve(&p, black_box(t))),
        );
    }
    let ts: Vec<f64> = (0..11).map(|k| 0.05 + 0.025 * k as f64).collect();
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        c.bench_function(&format!("limit_cycle_sweep_11_{threads}_threads"), |b| {
            b.iter(|| pool.install(|| sweep(&p, black_box(&ts))))
        });
    }
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
}

criterion_group! { name = cyc; config = config(); targets = benches }
criterion_main!(cyc);
