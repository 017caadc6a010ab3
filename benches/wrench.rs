//! Wrench-polytope benchmarks (criterion, single thread, HyQ with force-polytope legs: the
//! contacts of `jobs/hyq_feasible.json`): the FWP in V form (exact vertices) for 3 and 4
//! contacts, and the feasibility factor by the direct LP (no vertices) and from the vertices.
//!
//! `cargo bench --bench wrench`; figures in `benches/README.md`.

use criterion::{criterion_group, criterion_main, Criterion};
use legfeas::eval::{parse, Problem};
use legfeas::lp::Backend;
use legfeas::wrench::*;
use std::hint::black_box;
use std::time::Duration;

fn benches(c: &mut Criterion) {
    let Problem::Region(p) = parse(include_str!("../jobs/hyq_feasible.json")).unwrap() else {
        unreachable!()
    };
    let st = p.stance;
    let mut g = c.benchmark_group("wrench");
    g.sample_size(20).measurement_time(Duration::from_secs(6));
    for k in [3, 4] {
        g.bench_function(format!("hyq_fwp_vertices_{k}_contacts"), |b| {
            b.iter(|| {
                wrench_polytope(
                    black_box(&st.contacts[..k]),
                    st.friction,
                    WrenchSet::Feasible,
                    Backend::Auto,
                )
            })
        });
    }
    for k in [3, 4] {
        let poly = wrench_polytope(
            &st.contacts[..k],
            st.friction,
            WrenchSet::Feasible,
            Backend::Auto,
        );
        let centre = vertex_mean(&poly.vertices);
        let w = gravito_inertial(
            st.mass,
            [0.05, 0.02, 0.0],
            [0.5, 0.0, 0.0],
            [0.0; 3],
            st.gravity,
        );
        g.bench_function(format!("hyq_factor_direct_lp_{k}_contacts"), |b| {
            b.iter(|| factor_direct(black_box(&poly.cones), &centre, &w, Backend::Auto))
        });
        g.bench_function(format!("hyq_factor_from_vertices_{k}_contacts"), |b| {
            b.iter(|| factor_from_vertices(black_box(&poly.vertices), &centre, &w, Backend::Auto))
        });
    }
    g.finish();
}

criterion_group!(wrench, benches);
criterion_main!(wrench);
