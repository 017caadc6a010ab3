//! Robot models: kinematics against Pinocchio, finite differences, IK, bad models,
//! overrides, and model-based regions.

use crate::common::*;
use legfeas::eval::{parse, solve, to_json, Problem, Workspace};
use legfeas::feasibility::*;
use legfeas::robot::kinematics::*;
use legfeas::robot::stance::*;
use legfeas::robot::{load_model, shipped::shipped, IkStatus, ModelError, Overrides, RobotModel};
use nalgebra::Vector3;
use proptest::prelude::*;

fn model(name: &str) -> RobotModel {
    shipped(name, &Overrides::default()).unwrap().unwrap()
}

fn model_with(name: &str, o: &Overrides) -> Result<RobotModel, ModelError> {
    shipped(name, o).unwrap()
}

const G: [f64; 3] = [0.0, 0.0, -9.81];

/// Foot positions, Jacobians, gravity torques, mass and CoM agree with Pinocchio to 1e-9 for
/// every shipped model (three quadrupeds, the G1 humanoid with 6- and 7-joint limbs, frozen
/// waist and offset contact points) at six configurations (tests/reference/pinocchio/).
#[test]
fn kinematics_match_pinocchio() {
    let data = read_json("tests/reference/pinocchio/kinematics.json");
    let g = Vector3::from(G);
    let mut checked = 0;
    for (name, configs) in data["models"].as_object().unwrap() {
        let m = model(name);
        for cfg in configs.as_array().unwrap() {
            let qs: Vec<Vec<f64>> = m
                .limbs
                .iter()
                .map(|l| {
                    serde_json::from_value(cfg["limbs"][&l.name]["joint_positions"].clone())
                        .unwrap()
                })
                .collect();
            let (mass, com) = whole_body_com(&m, &qs, &[]);
            assert!(
                (mass - cfg["mass"].as_f64().unwrap()).abs() < 1e-9,
                "{name} mass"
            );
            for r in 0..3 {
                assert!(
                    (com[r] - cfg["com"][r].as_f64().unwrap()).abs() < 1e-9,
                    "{name} com"
                );
            }
            for (l, q) in m.limbs.iter().zip(&qs) {
                let want = &cfg["limbs"][&l.name];
                let k = limb_kinematics(l, q, &g);
                for r in 0..3 {
                    assert!(
                        (k.foot[r] - want["foot_position"][r].as_f64().unwrap()).abs() < 1e-9,
                        "{name} {} foot",
                        l.name
                    );
                    for c in 0..l.dof() {
                        let w = want["jacobian"][r][c].as_f64().unwrap();
                        assert!(
                            (k.columns[c][r] - w).abs() < 1e-9,
                            "{name} {} J[{r}][{c}]",
                            l.name
                        );
                    }
                }
                for c in 0..l.dof() {
                    let w = want["gravity_torque"][c].as_f64().unwrap();
                    assert!(
                        (k.gravity_torque[c] - w).abs() < 1e-9,
                        "{name} {} g[{c}]: {} vs {w}",
                        l.name,
                        k.gravity_torque[c]
                    );
                }
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 4 * 6 * 4);
}

/// The shared reference case (SPEC §4.3) through `eval`.
#[test]
fn kinematics_problem_matches_the_shared_reference() {
    let text = std::fs::read_to_string(
        repo().join("tests/reference/shared/kinematics_hyq_standing.problem.json"),
    )
    .unwrap();
    let out = to_json(&solve(&parse(&text).unwrap(), &mut Workspace::default()));
    let exp = read_json("tests/reference/shared/kinematics_hyq_standing.expected.json");
    assert!((out["mass"].as_f64().unwrap() - exp["mass"].as_f64().unwrap()).abs() < 1e-9);
    for (limb, want) in exp["limbs"].as_object().unwrap() {
        let got = &out["limbs"][limb.to_lowercase()];
        assert_eq!(got["joints"], want["joints"]);
        assert_eq!(got["foot_frame"], want["foot_frame"]);
        assert_eq!(got["torque_max"], want["torque_max"]);
        for key in ["foot_position", "gravity_torque"] {
            for (a, b) in got[key]
                .as_array()
                .unwrap()
                .iter()
                .zip(want[key].as_array().unwrap())
            {
                assert!(
                    (a.as_f64().unwrap() - b.as_f64().unwrap()).abs() < 1e-9,
                    "{limb} {key}"
                );
            }
        }
        for r in 0..3 {
            for c in 0..3 {
                let (a, b) = (
                    got["jacobian"][r][c].as_f64().unwrap(),
                    want["jacobian"][r][c].as_f64().unwrap(),
                );
                assert!((a - b).abs() < 1e-9, "{limb} J");
            }
        }
    }
}

fn random_q(m: &RobotModel, seed: &[f64]) -> Vec<Vec<f64>> {
    let mut it = seed.iter().cycle();
    m.limbs
        .iter()
        .map(|l| {
            l.joints
                .iter()
                .zip(&l.default)
                .map(|(j, d)| {
                    (d + 0.4 * it.next().unwrap()).clamp(j.lower.max(-3.0), j.upper.min(3.0))
                })
                .collect()
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(60))]

    /// The Jacobian matches central finite differences of the contact point; the gravity
    /// torques match finite differences of the limb's potential energy.
    #[test]
    fn jacobian_and_gravity_by_finite_differences(seed in prop::collection::vec(-1.0..1.0f64, 12), which in 0usize..3) {
        let m = model(["hyq", "anymal_b", "solo12"][which]);
        let g = Vector3::from(G);
        for (l, q) in m.limbs.iter().zip(random_q(&m, &seed)) {
            let k = limb_kinematics(l, &q, &g);
            let fd = jacobian_fd(l, &q, 1e-6);
            for c in 0..l.dof() {
                for r in 0..3 {
                    prop_assert!((k.columns[c][r] - fd[(r, c)]).abs() < 1e-8);
                }
            }
            let energy = |q: &[f64]| {
                let mut st = LimbState::default();
                limb_forward(l, q, &mut st);
                (0..l.dof()).map(|b| -l.joints[b].mass * g.dot(&st.com[b])).sum::<f64>()
            };
            for c in 0..l.dof() {
                let h = 1e-6;
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[c] += h;
                qm[c] -= h;
                let d = (energy(&qp) - energy(&qm)) / (2.0 * h);
                prop_assert!((k.gravity_torque[c] - d).abs() < 1e-6, "{} vs {}", k.gravity_torque[c], d);
            }
        }
    }

    /// FK(IK(p)) = p within 1e-9 m for targets inside the workspace (made by FK of random
    /// joint positions within the limits).
    #[test]
    fn ik_inverts_fk(seed in prop::collection::vec(-1.0..1.0f64, 12), which in 0usize..3) {
        let m = model(["hyq", "anymal_b", "solo12"][which]);
        for (l, q) in m.limbs.iter().zip(random_q(&m, &seed)) {
            let mut st = LimbState::default();
            limb_forward(l, &q, &mut st);
            let target = st.foot;
            let ik = limb_ik(l, &target);
            prop_assert_eq!(&ik.status, &IkStatus::Converged);
            limb_forward(l, &ik.q, &mut st);
            prop_assert!((st.foot - target).norm() < 1e-9);
            for (j, v) in l.joints.iter().zip(&ik.q) {
                prop_assert!(*v >= j.lower - 1e-12 && *v <= j.upper + 1e-12);
            }
        }
    }

    /// Every pose's contact point (any joint positions, limits or not) lies within
    /// `LimbModel::reach` of the first joint; a target beyond it is refused without one
    /// Newton step.
    #[test]
    fn reach_bounds_the_workspace(
        seed in prop::collection::vec(-4.0..4.0f64, 12),
        which in 0usize..5,
    ) {
        let m = model(["hyq", "anymal_b", "solo12", "g1", "talos"][which]);
        for (li, l) in m.limbs.iter().enumerate() {
            let q: Vec<f64> = (0..l.dof()).map(|k| seed[(li * 3 + k) % 12]).collect();
            let mut st = LimbState::default();
            limb_forward(l, &q, &mut st);
            let root = l.joints[0].placement.translation.vector;
            let d = st.foot - root;
            prop_assert!(d.norm() <= l.reach() * (1.0 + 1e-12), "{} > {}", d.norm(), l.reach());
            let beyond = root + d.normalize() * (l.reach() * 1.001);
            let ik = limb_ik(l, &beyond);
            prop_assert!(matches!(ik.status, IkStatus::Unreachable { .. }), "{:?}", ik.status);
            prop_assert_eq!(ik.iterations, 0);
            let ik = limb_ik_from(l, &beyond, &q);
            prop_assert_eq!(ik.iterations, 0);
        }
    }
}

#[test]
fn ik_failures_are_statuses() {
    let m = model("hyq");
    let lf = &m.limbs[0];
    // Two metres below the hip: out of reach.
    let ik = limb_ik(lf, &Vector3::new(0.37, 0.3, -2.0));
    assert!(
        matches!(ik.status, IkStatus::Unreachable { residual } if residual > 1.0),
        "{:?}",
        ik.status
    );
    // A foot placed with the knee bent the wrong way (HyQ's lf_kfe_joint is limited to
    // [-2.44, -0.35] rad): reachable only beyond some joint's limits, and the status names a
    // joint whose solution position is outside its limits.
    let mut st = LimbState::default();
    limb_forward(lf, &[-0.2, 0.75, 1.2], &mut st);
    let ik = limb_ik(lf, &st.foot);
    match &ik.status {
        IkStatus::JointLimit {
            joint,
            position,
            lower,
            upper,
        } => {
            assert!(lf.joint_names().contains(joint));
            assert!(position < lower || position > upper);
            let k = lf.joints.iter().position(|j| &j.name == joint).unwrap();
            assert_eq!(ik.q[k], *position);
        }
        other => panic!("{other:?}"),
    }
}

const HYQ_SIDE: &str = include_str!("../../models/hyq/model.toml");
const HYQ_URDF: &str = include_str!("../../models/hyq/hyq_no_sensors.urdf");

/// Bad models are rejected before any work, with the file, the key and a fix.
#[test]
fn bad_models_are_named() {
    let none = Overrides::default();
    let e = load_model(HYQ_SIDE, "<robot name='x'><link name='a'/", &none, "m.toml").unwrap_err();
    assert!(e.to_string().contains("does not parse"), "{e}");
    let e = load_model(
        &HYQ_SIDE.replace("foot = \"lf_foot\"", "foot = \"lf_fot\""),
        HYQ_URDF,
        &none,
        "m.toml",
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("m.toml: limb.lf.foot")
            && e.to_string().contains("did you mean \"lf_foot\""),
        "{e}"
    );
    let e = load_model(
        &HYQ_SIDE.replace("\"lf_hfe_joint\", \"lf_kfe", "\"lf_hfe_jont\", \"lf_kfe"),
        HYQ_URDF,
        &none,
        "m.toml",
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("limb.lf.joints") && e.to_string().contains("lf_hfe_joint"),
        "{e}"
    );
    // Not the serial chain from the trunk to the foot: wrong order, or another leg's joint.
    let e = load_model(
        &HYQ_SIDE.replace(
            "[\"lf_haa_joint\", \"lf_hfe_joint\"",
            "[\"lf_hfe_joint\", \"lf_haa_joint\"",
        ),
        HYQ_URDF,
        &none,
        "m.toml",
    )
    .unwrap_err();
    assert!(e.to_string().contains("the movable joints from the trunk to \"lf_foot\" are [\"lf_haa_joint\", \"lf_hfe_joint\", \"lf_kfe_joint\"]"), "{e}");
    let e = load_model(
        &HYQ_SIDE.replace("joints = [\"lf_haa_joint\"", "joints = [\"lh_haa_joint\""),
        HYQ_URDF,
        &none,
        "m.toml",
    )
    .unwrap_err();
    assert!(e.to_string().contains("belongs to two limbs"), "{e}");
    let e = load_model(
        &HYQ_SIDE.replace("trunk = \"trunk\"", "trunk = \"lf_upperleg\""),
        HYQ_URDF,
        &none,
        "m.toml",
    )
    .unwrap_err();
    assert!(e.to_string().contains("trunk"), "{e}");
    let e = load_model(
        &HYQ_SIDE.replace("name = \"hyq\"", "name = \"hyq\"\ncolour = 1"),
        HYQ_URDF,
        &none,
        "m.toml",
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("m.toml:") && e.to_string().contains("colour"),
        "{e}"
    );
}

#[test]
fn overrides_are_validated_and_applied() {
    let base = model("hyq");
    let o = Overrides {
        torque_scale: [("kfe".to_string(), 0.8)].into(),
        ..Default::default()
    };
    let m = model_with("hyq", &o).unwrap();
    for (a, b) in base.limbs.iter().zip(&m.limbs) {
        assert_eq!(b.joints[2].torque_max, 0.8 * a.joints[2].torque_max);
        assert_eq!(b.joints[1].torque_max, a.joints[1].torque_max);
    }
    let o = Overrides {
        torque_max: [("lf_haa_joint".to_string(), 90.0)].into(),
        ..Default::default()
    };
    assert_eq!(
        model_with("hyq", &o).unwrap().limbs[0].joints[0].torque_max,
        90.0
    );
    // Longer shank: the foot moves, the Jacobian changes; heavier trunk: more mass.
    let o = Overrides {
        link_scale: [("lf_foot_joint".to_string(), 1.2)].into(),
        mass_scale: [("trunk".to_string(), 1.5)].into(),
        ..Default::default()
    };
    let m = model_with("hyq", &o).unwrap();
    assert!((m.mass() - base.mass() - 0.5 * 60.96).abs() < 1e-9);
    let g = Vector3::from(G);
    let (a, b) = (
        limb_kinematics(&base.limbs[0], &base.limbs[0].default, &g),
        limb_kinematics(&m.limbs[0], &m.limbs[0].default, &g),
    );
    assert!((a.foot[2] - b.foot[2]).abs() > 0.02);
    assert_eq!(
        limb_kinematics(&base.limbs[1], &base.limbs[1].default, &g),
        limb_kinematics(&m.limbs[1], &m.limbs[1].default, &g)
    );
    // Unknown names: the closest match is suggested.
    for (o, needle) in [
        (
            Overrides {
                torque_scale: [("kfee".to_string(), 0.8)].into(),
                ..Default::default()
            },
            "did you mean \"kfe\"",
        ),
        (
            Overrides {
                torque_max: [("lf_kfe_jiont".to_string(), 1.0)].into(),
                ..Default::default()
            },
            "did you mean \"lf_kfe_joint\"",
        ),
        (
            Overrides {
                link_scale: [("lf_kfe".to_string(), 1.1)].into(),
                ..Default::default()
            },
            "did you mean",
        ),
        (
            Overrides {
                mass_scale: [("trunkk".to_string(), 1.1)].into(),
                ..Default::default()
            },
            "did you mean \"trunk\"",
        ),
        (
            Overrides {
                torque_scale: [("kfe".to_string(), -1.0)].into(),
                ..Default::default()
            },
            "overrides.torque_scale.kfe",
        ),
    ] {
        let e = model_with("hyq", &o).unwrap_err().to_string();
        assert!(e.contains(needle), "{e}");
    }
}

fn hyq_spec(payload: f64, trunk: [f64; 3]) -> ModelStanceSpec {
    hyq_model_spec(payload, 4, trunk)
}

fn ready(m: &RobotModel, spec: &ModelStanceSpec) -> ModelStance {
    match build_stance(m, spec) {
        StanceOutcome::Ready(s) => s,
        other => panic!("{other:?}"),
    }
}

/// Thesis Fig. 5-6: the feasible region shrinks as the payload grows (HyQ with its knee
/// torque cut to 30 %, so that the torques bind).
#[test]
fn region_shrinks_with_payload() {
    let o = Overrides {
        torque_scale: [("kfe".to_string(), 0.3), ("hfe".to_string(), 0.5)].into(),
        ..Default::default()
    };
    let m = model_with("hyq", &o).unwrap();
    let mut prev: Option<legfeas::geometry::ConvexPolygon> = None;
    let mut areas = Vec::new();
    for payload in [0.0, 20.0, 40.0, 60.0] {
        let s = ready(&m, &hyq_spec(payload, [0.0, 0.0, 0.58]));
        let r = region(&s.stance, RegionKind::Feasible);
        assert_eq!(r.status, RegionStatus::Ok);
        if let Some(p) = &prev {
            for v in r.polygon.vertices() {
                assert!(p.contains(*v, 1e-9));
            }
        }
        areas.push(r.area);
        prev = Some(r.polygon);
    }
    assert!(areas.windows(2).all(|w| w[1] < w[0] - 1e-4), "{areas:?}");
}

/// Thesis §5-3-1: the region is local. Moving the trunk changes the Jacobians and so the
/// region; keeping the old Jacobians (frozen) gives a different one.
#[test]
fn regions_follow_the_trunk() {
    let o = Overrides {
        torque_scale: [("kfe".to_string(), 0.3), ("hfe".to_string(), 0.5)].into(),
        ..Default::default()
    };
    let m = model_with("hyq", &o).unwrap();
    let at0 = ready(&m, &hyq_spec(30.0, [0.0, 0.0, 0.58]));
    let moved = ready(&m, &hyq_spec(30.0, [0.08, 0.05, 0.55]));
    let mut frozen = moved.stance.clone();
    for (c, c0) in frozen.contacts.iter_mut().zip(&at0.stance.contacts) {
        c.actuation = c0.actuation.clone();
    }
    let a = region(&moved.stance, RegionKind::Feasible).polygon;
    let b = region(&frozen, RegionKind::Feasible).polygon;
    assert!(a.hausdorff(&b) > 1e-3, "{}", a.hausdorff(&b));
}

/// A model-based problem is the raw problem of its own Jacobians: same region through `eval`.
#[test]
fn model_problem_is_consistent_with_its_raw_problem() {
    let text = std::fs::read_to_string(repo().join("jobs/hyq_model_feasible.json")).unwrap();
    let Problem::ModelRegion(p) = parse(&text).unwrap() else {
        panic!()
    };
    let s = ready(&p.model, &p.spec);
    let out = to_json(&solve(
        &Problem::ModelRegion(p.clone()),
        &mut Workspace::default(),
    ));
    let direct = region_with(&s.stance, p.kind, &p.config);
    assert_eq!(out["status"], direct.status.name());
    assert_eq!(
        out["vertices"],
        serde_json::json!(direct.polygon.vertices())
    );
    assert!((out["mass"].as_f64().unwrap() - (p.model.mass() + 30.0)).abs() < 1e-9);
    let margin = direct
        .polygon
        .signed_distance([s.com[0], s.com[1]])
        .unwrap();
    assert_eq!(out["margin"].as_f64().unwrap(), margin);
}

#[test]
fn model_problem_ik_failure_is_a_status() {
    let text = std::fs::read_to_string(repo().join("jobs/hyq_model_feasible.json"))
        .unwrap()
        .replace("[0.37, 0.33, 0.0]", "[1.5, 0.33, 0.0]");
    let out = to_json(&solve(&parse(&text).unwrap(), &mut Workspace::default()));
    assert_eq!(out["status"], "ik_unreachable");
    assert_eq!(out["ik"]["lf"]["status"], "unreachable");
    assert_eq!(out["ik"]["rf"]["status"], "converged");
}
