//! Robot-model benchmarks (criterion, single thread, HyQ): forward kinematics + contact
//! Jacobian + gravity torques of all four legs, IK of one leg, and a model-based four-leg
//! feasible region (IK included) against the raw-Jacobian region of the same stance.
//!
//! `cargo bench --bench kinematics`; figures in `benches/README.md`.

use criterion::{criterion_group, criterion_main, Criterion};
use legfeas::feasibility::*;
use legfeas::robot::kinematics::{limb_forward, limb_ik, LimbState};
use legfeas::robot::shipped::shipped;
use legfeas::robot::stance::*;
use legfeas::robot::Overrides;
use nalgebra::Vector3;
use std::hint::black_box;
use std::time::Duration;

fn benches(c: &mut Criterion) {
    let model = shipped("hyq", &Overrides::default()).unwrap().unwrap();
    let g = Vector3::new(0.0, 0.0, -9.81);
    let qs: Vec<Vec<f64>> = model
        .limbs
        .iter()
        .map(|l| l.default.iter().map(|q| q + 0.05).collect())
        .collect();
    c.bench_function("hyq_fk_jacobian_gravity_4_legs", |b| {
        let mut st = LimbState::default();
        let mut gt = [0.0; 3];
        let mut cols = [Vector3::zeros(); 3];
        b.iter(|| {
            for (l, q) in model.limbs.iter().zip(&qs) {
                limb_forward(l, black_box(q), &mut st);
                for (k, col) in cols.iter_mut().enumerate() {
                    *col = st.column(k);
                }
                st.gravity_torques(l, &g, &mut gt);
                black_box((&cols, &gt));
            }
        })
    });
    let lf = &model.limbs[0];
    let mut st = LimbState::default();
    limb_forward(lf, &[-0.1, 0.9, -1.7], &mut st);
    let target = st.foot;
    c.bench_function("hyq_ik_one_leg", |b| {
        b.iter(|| limb_ik(lf, black_box(&target)))
    });

    let feet = [[0.37, 0.33], [0.37, -0.33], [-0.37, 0.33], [-0.37, -0.33]];
    let mut spec = ModelStanceSpec::flat(
        [0.02, 0.01, 0.58],
        feet.iter().enumerate().map(|(i, p)| (i, [p[0], p[1], 0.0])),
        0.8,
    );
    spec.trunk.rpy = [0.0, 0.05, 0.0];
    let cfg = RegionConfig::default();
    let mut ws = RegionWorkspace::new();
    let StanceOutcome::Ready(raw) = build_stance(&model, &spec) else {
        panic!("IK failed")
    };
    let r = compute_region(&raw.stance, RegionKind::Feasible, &cfg, &mut ws);
    eprintln!(
        "hyq4 model-based feasible: {} solves, {} vertices",
        r.solves,
        r.polygon.len()
    );
    c.bench_function("hyq4_feasible_model_based_with_ik", |b| {
        b.iter(|| match build_stance(&model, black_box(&spec)) {
            StanceOutcome::Ready(s) => {
                compute_region(&s.stance, RegionKind::Feasible, &cfg, &mut ws)
            }
            _ => unreachable!(),
        })
    });
    c.bench_function("hyq4_build_stance_ik_only", |b| {
        b.iter(|| build_stance(&model, black_box(&spec)))
    });
    c.bench_function("hyq4_feasible_same_stance_raw", |b| {
        b.iter(|| compute_region(black_box(&raw.stance), RegionKind::Feasible, &cfg, &mut ws))
    });
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(40)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
}

criterion_group! { name = kin; config = config(); targets = benches }
criterion_main!(kin);
