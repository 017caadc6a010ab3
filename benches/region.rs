//! Region benchmarks (criterion, single thread): HyQ at its nominal stance with four and
//! three stance legs, outer 4-edge pyramids, 3×3 leg Jacobians (the shared reference case),
//! each region kind on the default backend (warm-started simplex) and on Clarabel for
//! comparison, plus the projection loop alone over an analytic polygon.
//!
//! The stance set (`hyq_set/…`): HyQ's model (example torque limits: hfe × 0.6, kfe × 0.35)
//! at seven stances — nominal, CoM offset, displaced feet, 30 kg payload, one foot raised
//! 0.2 m, tilted normals, and the nominal stance with 8-edge pyramids — each with four and
//! three stance legs; the Jacobians, gravity
//! torques and limits come from the model (IK at set-up), and the timed work is the region
//! from those raw data, feasible on four and three legs and friction on four
//! (`hyq_set_iterative/…`: the nominal stances by the iterative projection instead of the
//! parametric sweep).
//!
//! `cargo bench --bench region`; the solves per region are printed before the timings.
//! Figures are logged in `benches/README.md`.

use criterion::{criterion_group, criterion_main, Criterion};
use legfeas::eval::{parse, Problem};
use legfeas::feasibility::*;
use legfeas::geometry::projection::oracles::PolygonOracle;
use legfeas::geometry::{project, ProjectionConfig, ProjectionMethod};
use legfeas::math::{norm3, scale3};
use legfeas::robot::shipped::shipped;
use legfeas::robot::stance::*;
use legfeas::robot::Overrides;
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

/// The stance set: (name, stance) for each variant, four and three legs (the right hind
/// lifted).
fn stance_set() -> Vec<(String, Stance)> {
    let overrides = Overrides {
        torque_scale: [("hfe".to_string(), 0.6), ("kfe".to_string(), 0.35)].into(),
        ..Overrides::default()
    };
    let model = shipped("hyq", &overrides).unwrap().unwrap();
    let feet = [[0.37, 0.33], [0.37, -0.33], [-0.37, 0.33], [-0.37, -0.33]];
    let nominal = ModelStanceSpec::flat(
        [0.0, 0.0, 0.58],
        feet.iter().enumerate().map(|(i, p)| (i, [p[0], p[1], 0.0])),
        0.7,
    );
    let variant = |f: &dyn Fn(&mut ModelStanceSpec)| {
        let mut s = nominal.clone();
        f(&mut s);
        s
    };
    let variants = [
        ("nominal", nominal.clone()),
        (
            "com_offset",
            variant(&|s| s.trunk.position = [0.06, 0.04, 0.58]),
        ),
        (
            "displaced",
            variant(&|s| {
                for (c, d) in s.contacts.iter_mut().zip([
                    [0.08, 0.02],
                    [-0.04, -0.05],
                    [0.03, 0.06],
                    [-0.07, 0.0],
                ]) {
                    c.position[0] += d[0];
                    c.position[1] += d[1];
                }
            }),
        ),
        (
            "payload_30kg",
            variant(&|s| {
                s.payload = Some(Payload {
                    mass: 30.0,
                    position: [0.1, 0.0, 0.1],
                })
            }),
        ),
        ("raised_0.2m", variant(&|s| s.contacts[0].position[2] = 0.2)),
        (
            "tilted",
            variant(&|s| {
                for (c, n) in s.contacts.iter_mut().zip([
                    [0.2, 0.1, 1.0],
                    [0.1, -0.25, 1.0],
                    [-0.15, 0.2, 1.0],
                    [-0.2, -0.1, 1.0],
                ]) {
                    c.normal = scale3(n, 1.0 / norm3(n));
                }
            }),
        ),
        (
            "pyramid8",
            variant(&|s| s.friction = FrictionModel::PyramidOuter { edges: 8 }),
        ),
    ];
    let mut out = Vec::new();
    for legs in [4, 3] {
        for (name, spec) in &variants {
            let mut spec = spec.clone();
            spec.contacts.truncate(legs);
            let StanceOutcome::Ready(ms) = build_stance(&model, &spec) else {
                panic!("{name}: IK failed")
            };
            out.push((format!("{name}_{legs}"), ms.stance));
        }
    }
    out
}

fn stance_set_regions(c: &mut Criterion) {
    let cfg = RegionConfig::default();
    let mut ws = RegionWorkspace::new();
    for (name, s) in stance_set() {
        let kinds: &[RegionKind] = if s.contacts.len() == 4 {
            &[RegionKind::Feasible, RegionKind::Friction]
        } else {
            &[RegionKind::Feasible]
        };
        for &kind in kinds {
            let r = compute_region(&s, kind, &cfg, &mut ws);
            eprintln!(
                "hyq_set {name} {}: {} solves, {} vertices, status {}, {:?}",
                kind.name(),
                r.solves,
                r.polygon.len(),
                r.status.name(),
                r.method
            );
            c.bench_function(&format!("hyq_set/{}/{name}", kind.name()), |b| {
                b.iter(|| compute_region(black_box(&s), kind, &cfg, &mut ws))
            });
        }
        // The thesis's iterative projection on the same programs, for comparison.
        if name == "nominal_4" || name == "nominal_3" {
            let mut it = cfg;
            it.projection.method = ProjectionMethod::Iterative;
            let r = compute_region(&s, RegionKind::Feasible, &it, &mut ws);
            eprintln!("hyq_set {name} feasible, iterative: {} solves", r.solves);
            c.bench_function(&format!("hyq_set_iterative/feasible/{name}"), |b| {
                b.iter(|| compute_region(black_box(&s), RegionKind::Feasible, &it, &mut ws))
            });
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

criterion_group! { name = benches; config = config(); targets = regions, stance_set_regions, projection_only }
criterion_main!(benches);
