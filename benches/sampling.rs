//! Stance samplers (`[samples]`): how evenly they spread, and what a CVT costs to plan.
//!
//! `cargo bench --bench sampling` first prints the spread table of `benches/README.md` (256
//! points of the unit cube in 2, 4 and 8 dimensions: seeded uniform draws, the scrambled
//! Halton start, the CVT after 30 Lloyd iterations, and the midpoint grid), then times the
//! CVT of the example-sized problem (300 samples in 6 dimensions) on one thread.

use criterion::{criterion_group, criterion_main, Criterion};
use legfeas::geometry::cvt::{cvt, halton, spread, uniform, CvtConfig};
use std::time::Duration;

/// The midpoint grid of `k^d` points.
fn grid(k: usize, d: usize) -> Vec<f64> {
    let n = k.pow(d as u32);
    let mut out = Vec::with_capacity(n * d);
    for i in 0..n {
        let mut r = i;
        for _ in 0..d {
            out.push(((r % k) as f64 + 0.5) / k as f64);
            r /= k;
        }
    }
    out
}

fn table() {
    println!("| d | n | sampler | max/min nearest-neighbour distance | dispersion |");
    println!("|---|---|---|---|---|");
    for (d, k) in [(2usize, 16usize), (4, 4), (8, 2)] {
        let n: usize = k.pow(d as u32);
        let c = cvt(&vec![0.0; d], &vec![1.0; d], n, 1, &CvtConfig::default());
        for (name, pts) in [
            ("uniform", uniform(n, d, 1)),
            ("Halton (scrambled)", halton(n, d, 1)),
            ("CVT (30 Lloyd iterations)", c.points.clone()),
            ("grid", grid(k, d)),
        ] {
            let s = spread(&pts, d, 200_000, 2);
            println!(
                "| {d} | {n} | {name} | {:.2} | {:.3} |",
                s.nn_ratio(),
                s.dispersion
            );
        }
    }
}

fn benches(c: &mut Criterion) {
    table();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut g = c.benchmark_group("sampling");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    g.bench_function("cvt_300_in_6d", |b| {
        b.iter(|| pool.install(|| cvt(&[0.0; 6], &[1.0; 6], 300, 4, &CvtConfig::default())))
    });
    g.finish();
}

criterion_group!(group, benches);
criterion_main!(group);
