//! Global-region benchmarks (criterion, single thread, HyQ 4-stance with weak knees and a
//! 30 kg payload — the case of `jobs/hyq_global_sip.json`): adaptive SIP to `area_rel` 0.005
//! (the default) and the thesis's 32 fixed directions, Voronoi with 100 (refine 0.7) and 200 samples (the default),
//! the trace at 5 mm, grid at 1 cm, and a 10-height volume by SIP.
//!
//! `cargo bench --bench global`; figures in `benches/README.md`.

use criterion::{criterion_group, criterion_main, Criterion};
use legfeas::eval::{parse, solve, Problem, Workspace};
use legfeas::global::*;
use std::time::Duration;

fn problem(text: &str) -> Problem {
    parse(text).unwrap()
}

fn benches(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let sip_text = include_str!("../jobs/hyq_global_sip.json");
    let Problem::GlobalRegion(p) = problem(sip_text) else {
        unreachable!()
    };
    let run = |m: GlobalMethod| {
        let mut ws = legfeas::feasibility::RegionWorkspace::new();
        global_region(
            &p.base.model,
            &p.base.spec,
            p.base.kind,
            &p.base.config,
            &m,
            &mut ws,
        )
    };
    let mut g = c.benchmark_group("global");
    g.sample_size(20).measurement_time(Duration::from_secs(8));
    // Every iteration runs inside a one-thread pool (the sampled methods use rayon).
    g.bench_function("hyq_sip_adaptive_0.5pct", |b| {
        b.iter(|| pool.install(|| run(GlobalMethod::Sip(SipConfig::default()))))
    });
    g.bench_function("hyq_sip_32_fixed_directions", |b| {
        let fixed = SipConfig {
            directions: 32,
            max_directions: 32,
            ..Default::default()
        };
        b.iter(|| pool.install(|| run(GlobalMethod::Sip(fixed))))
    });
    for (samples, refine) in [(100, 0.7), (200, 0.5)] {
        g.bench_function(format!("hyq_voronoi_{samples}_samples"), |b| {
            b.iter(|| {
                pool.install(|| {
                    run(GlobalMethod::Voronoi {
                        samples,
                        seed: 1,
                        refine,
                    })
                })
            })
        });
    }
    g.bench_function("hyq_trace_5mm", |b| {
        b.iter(|| {
            run(GlobalMethod::Trace {
                resolution: 0.005,
                epsilon: 1e-4,
            })
        })
    });
    let vol = problem(include_str!("../jobs/hyq_volume.json"));
    g.bench_function("hyq_volume_10_heights_sip", |b| {
        let mut ws = Workspace::default();
        b.iter(|| pool.install(|| solve(&vol, &mut ws)))
    });
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    g.bench_function("hyq_grid_1cm", |b| {
        b.iter(|| pool.install(|| run(GlobalMethod::Grid { resolution: 0.01 })))
    });
    g.finish();
}

criterion_group!(global, benches);
criterion_main!(global);
