//! Region benchmarks (criterion, single thread): HyQ at its nominal stance with four and
//! three stance legs, outer 4-edge pyramids, 3×3 leg Jacobians (the shared reference case),
//! each region kind on the default backend (warm-started simplex) and on Clarabel for
//! comparison, plus the projection loop alone over an analytic polygon.
//!
//! `cargo bench --bench region`; the solves per region are printed before the timings.
//! Figures are logged in `benches/README.md`.

use criterion::{criterion_group, criterion_main, Criterion};
use legfeas::eval::{parse, Problem};
use legfeas::feasibility::*;
use legfeas::geometry::projection::oracles::PolygonOracle;
use legfeas::geometry::{project, ProjectionConfig};
use std::hint::black_box;
use std::time::Duration;

fn hyq(legs: usize) -> Stance {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/reference/shared/hyq_flat4_mu08_feasible.problem.json"
    );
    let Problem::Region(p) = parse(&std::fs::read_to_string(path).unwrap()).unwrap() else {
        unreachable!("a raw region problem")
    };
    let mut s = p.stance;
    s.contacts.truncate(legs);
    s
}

fn regions(c: &mut Criterion) {
    let kinds = [
        RegionKind::Friction,
        RegionKind::Actuation,
        RegionKind::Feasible,
    ];
    for legs in [4, 3] {
        let s = hyq(legs);
        for kind in kinds {
            for (label, backend) in [("simplex", Backend::Auto), ("clarabel", Backend::Clarabel)] {
                let cfg = RegionConfig {
                    backend,
                    ..RegionConfig::default()
                };
                let mut ws = RegionWorkspace::new();
                let r = compute_region(&s, kind, &cfg, &mut ws);
                eprintln!(
                    "hyq{legs} {} [{label}]: {} solves, {} vertices, status {}",
                    kind.name(),
                    r.solves,
                    r.polygon.len(),
                    r.status.name()
                );
                c.bench_function(&format!("hyq{legs}_{}_{label}", kind.name()), |b| {
                    b.iter(|| compute_region(black_box(&s), kind, &cfg, &mut ws))
                });
            }
        }
    }
}

fn projection_only(c: &mut Criterion) {
    // A 16-gon: the cost of the projection bookkeeping without any LP.
    let poly: Vec<[f64; 2]> = (0..16)
        .map(|k| legfeas::math::unit_at(std::f64::consts::TAU * k as f64 / 16.0))
        .collect();
    let cfg = ProjectionConfig::default();
    c.bench_function("projection_16gon_analytic", |b| {
        b.iter(|| project(&mut PolygonOracle(black_box(poly.clone())), &cfg))
    });
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(40)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
}

criterion_group! { name = benches; config = config(); targets = regions, projection_only }
criterion_main!(benches);
