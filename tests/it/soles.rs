//! Sole contacts: a limb that touches at the four corners of a flat sole, each corner a
//! contact with its own friction cone, the limb's torques `τ = g − Σ_k J_kᵀ f_k`. Checked
//! against the analytic friction region of one flat sole (its rectangle), against the corner
//! Jacobians of the same limb with its foot point moved to each corner (forward kinematics,
//! not the `ω × r` shift), and by containment of the point-foot regions.

use crate::common::repo;
use legfeas::feasibility::*;
use legfeas::robot::kinematics::{limb_forward, limb_kinematics, LimbState};
use legfeas::robot::stance::*;
use legfeas::robot::{load_model, Overrides, RobotModel};
use nalgebra::{Rotation3, Vector3};

const SOLE: (f64, f64) = (0.20, 0.08);

/// G1 with (or without) soles on both feet; `foot_offset` of the left foot replaced.
fn g1(sole: bool, left_offset: Option<[f64; 3]>) -> RobotModel {
    let dir = repo().join("models/g1");
    let mut side = std::fs::read_to_string(dir.join("model.toml")).unwrap();
    if sole {
        side = side.replace(
            "foot_offset = [0.035, 0.0, -0.035]",
            &format!(
                "foot_offset = [0.035, 0.0, -0.035]\nsole = {{ length = {}, width = {} }}",
                SOLE.0, SOLE.1
            ),
        );
    }
    if let Some(o) = left_offset {
        side = side.replacen(
            "foot_offset = [0.035, 0.0, -0.035]",
            &format!("foot_offset = [{}, {}, {}]", o[0], o[1], o[2]),
            1,
        );
    }
    let urdf = std::fs::read_to_string(dir.join("g1_29dof_rev_1_0.urdf")).unwrap();
    load_model(&side, &urdf, &Overrides::default(), "model.toml").unwrap()
}

fn contact(limb: usize, p: [f64; 3]) -> LimbContact {
    LimbContact {
        limb,
        position: p,
        normal: [0.0, 0.0, 1.0],
        mu: 0.7,
        kind: ContactKind::Unilateral,
        max_normal_force: None,
    }
}

fn spec(m: &RobotModel, legs: &[usize], yaw: f64) -> ModelStanceSpec {
    // Trunk at the default pose's height, feet under the default feet.
    let g = Vector3::new(0.0, 0.0, -9.81);
    let feet: Vec<[f64; 3]> = m
        .limbs
        .iter()
        .map(|l| limb_kinematics(l, &l.default, &g).foot)
        .collect();
    let h = -feet[0][2].min(feet[1][2]);
    let r = Rotation3::from_euler_angles(0.0, 0.0, yaw);
    ModelStanceSpec {
        trunk: TrunkPose {
            position: [0.02, -0.01, h],
            rpy: [0.0, 0.0, yaw],
        },
        contacts: legs
            .iter()
            .map(|&i| {
                let p = r * Vector3::new(feet[i][0], feet[i][1], 0.0);
                contact(i, [p.x + 0.02, p.y - 0.01, 0.0])
            })
            .collect(),
        payload: None,
        gravity: [0.0, 0.0, -9.81],
        external_force: [0.0; 3],
        external_torque: [0.0; 3],
        friction: FrictionModel::default(),
    }
}

fn ready(m: &RobotModel, s: &ModelStanceSpec) -> ModelStance {
    match build_stance(m, s) {
        StanceOutcome::Ready(ms) => ms,
        StanceOutcome::IkFailed { ik, .. } => panic!("{ik:?}"),
    }
}

/// The feasible region of double support at the default pose.
fn standing(m: &RobotModel) -> RegionOutcome {
    let ms = ready(m, &spec(m, &[0, 1], 0.0));
    compute_region(
        &ms.stance,
        RegionKind::Feasible,
        &RegionConfig::default(),
        &mut RegionWorkspace::new(),
    )
}

/// One flat sole on flat ground: the friction region is its rectangle (the hull of the
/// corners, along the trunk's heading), whatever the yaw.
#[test]
fn one_sole_friction_region_is_its_rectangle() {
    let m = g1(true, None);
    for yaw in [0.0, 0.4] {
        let s = spec(&m, &[0], yaw);
        let ms = ready(&m, &s);
        assert_eq!(ms.stance.contacts.len(), 4);
        let r = compute_region(
            &ms.stance,
            RegionKind::Friction,
            &RegionConfig::default(),
            &mut RegionWorkspace::new(),
        );
        assert!(
            (r.area - SOLE.0 * SOLE.1).abs() < 1e-9,
            "yaw {yaw}: area {}",
            r.area
        );
        let c = s.contacts[0].position;
        let (cy, sy) = (yaw.cos(), yaw.sin());
        for (a, b) in [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)] {
            let (dx, dy) = (a * SOLE.0 / 2.0, b * SOLE.1 / 2.0);
            let corner = [c[0] + cy * dx - sy * dy, c[1] + sy * dx + cy * dy];
            let near = r
                .polygon
                .vertices()
                .iter()
                .any(|v| (v[0] - corner[0]).hypot(v[1] - corner[1]) < 1e-9);
            assert!(
                near,
                "yaw {yaw}: corner {corner:?} not in {:?}",
                r.polygon.vertices()
            );
        }
    }
}

/// Each corner's Jacobian equals the Jacobian of the same limb whose foot point is moved to
/// that corner (`foot_offset`, in the foot link's frame), by forward kinematics.
#[test]
fn corner_jacobians_match_moved_foot_points() {
    let m = g1(true, None);
    let s = spec(&m, &[0, 1], 0.3);
    let ms = ready(&m, &s);
    let sole = &ms.stance.shared[0];
    let q = &ms.joint_positions[0];
    let r = s.trunk.rotation();
    // The foot link's orientation in the trunk frame, from three moved foot points.
    let base = [0.035, 0.0, -0.035];
    let at = |o: [f64; 3]| {
        let v = g1(false, Some(o));
        let mut st = LimbState::default();
        limb_forward(&v.limbs[0], q, &mut st);
        st.foot
    };
    let p0 = at(base);
    let axes: Vec<Vector3<f64>> = (0..3)
        .map(|k| {
            let mut o = base;
            o[k] += 1.0;
            at(o) - p0
        })
        .collect();
    let rot = nalgebra::Matrix3::from_columns(&axes);
    for (k, &ci) in sole.contacts.iter().enumerate() {
        let off_world =
            Vector3::from(ms.stance.contacts[ci].position) - Vector3::from(s.contacts[0].position);
        let off_foot = rot.transpose() * (r.inverse() * off_world);
        let o = [
            base[0] + off_foot.x,
            base[1] + off_foot.y,
            base[2] + off_foot.z,
        ];
        let moved = g1(false, Some(o));
        let kin = limb_kinematics(
            &moved.limbs[0],
            q,
            &(r.inverse() * Vector3::new(0.0, 0.0, -9.81)),
        );
        for (j, col) in kin.columns.iter().enumerate() {
            let world = r * Vector3::from(*col);
            let ours = Vector3::from(sole.columns[k][j]);
            assert!(
                (world - ours).norm() < 1e-9,
                "corner {k} joint {j}: {world:?} vs {ours:?}"
            );
        }
    }
}

/// Double support on G1: the feasible region with soles contains the point-foot one and is
/// larger (a point-foot biped's is a segment); the actuation rows see the corners.
#[test]
fn soles_contain_the_point_foot_region() {
    let cfg = RegionConfig::default();
    let point = g1(false, None);
    let soled = g1(true, None);
    let mut ws = RegionWorkspace::new();
    let rp = standing(&point);
    let ms = ready(&soled, &spec(&soled, &[0, 1], 0.0));
    assert_eq!((ms.stance.contacts.len(), ms.stance.shared.len()), (8, 2));
    let rs = compute_region(&ms.stance, RegionKind::Feasible, &cfg, &mut ws);
    assert_eq!(rs.status, RegionStatus::Ok);
    assert!(rs.area > 0.01, "{}", rs.area);
    assert!(rp.area < 1e-6, "point feet: {}", rp.area);
    for v in rp.polygon.vertices() {
        let d = rs.polygon.signed_distance(*v).unwrap();
        assert!(
            d > -1e-6,
            "point-foot vertex {v:?} outside the sole region by {d}"
        );
    }
    // Torque limits bind: with the ankles at 5 % the region shrinks.
    let mut weak = soled.clone();
    for l in &mut weak.limbs {
        for j in l.joints.iter_mut().filter(|j| j.name.contains("ankle")) {
            j.torque_max *= 0.05;
            j.torque_min *= 0.05;
        }
    }
    let rw = standing(&weak);
    assert!(rw.area < 0.9 * rs.area, "{} vs {}", rw.area, rs.area);
}

/// The shipped H1 stands on its soles (its point-foot region is a segment): the feasible
/// region at the default pose contains the point-foot one.
#[test]
fn h1_stands_on_its_soles() {
    let dir = repo().join("models/h1");
    let side = std::fs::read_to_string(dir.join("model.toml")).unwrap();
    let xml = std::fs::read_to_string(dir.join("h1.xml")).unwrap();
    let soled = load_model(&side, &xml, &Overrides::default(), "model.toml").unwrap();
    let point = load_model(
        &side.replace("sole = { length = 0.175, width = 0.06 }\n", ""),
        &xml,
        &Overrides::default(),
        "model.toml",
    )
    .unwrap();
    assert!(point.limbs.iter().all(|l| l.sole.is_none()));
    let rp = standing(&point);
    let rs = standing(&soled);
    assert_eq!(rs.status, RegionStatus::Ok);
    assert!(rs.area > 0.03 && rp.area < 1e-6, "{} {}", rs.area, rp.area);
    for v in rp.polygon.vertices() {
        assert!(rs.polygon.signed_distance(*v).unwrap() > -1e-6, "{v:?}");
    }
}

/// Raw soles in `eval`: a contact's `sole` points with the limb's foot-point `jacobian` and
/// `angular_jacobian`. Friction only: the region of one flat sole is the hull of its points.
/// With actuation: the raw problem made of a model stance's numbers gives the model-based
/// region.
#[test]
fn raw_soles_in_eval() {
    use legfeas::eval::{parse, solve, Problem, Solution, Workspace};
    let tri = r#"{"kind": "friction", "mass": 30, "contacts": [{"position": [0.1, 0.0, 0.0], "mu": 0.6,
        "sole": [[0.0, -0.05, 0.0], [0.25, 0.0, 0.0], [0.0, 0.07, 0.0], [0.1, 0.0, 0.0]]}]}"#;
    let Problem::Region(p) = parse(tri).unwrap() else {
        unreachable!()
    };
    let r = compute_region(
        &p.stance,
        RegionKind::Friction,
        &RegionConfig::default(),
        &mut RegionWorkspace::new(),
    );
    // The triangle (0, -0.05), (0.25, 0), (0, 0.07): area 0.25 × 0.12 / 2.
    assert!((r.area - 0.015).abs() < 1e-12, "{}", r.area);
    // The G1 double support with soles, as raw limb data.
    let m = g1(true, None);
    let s = spec(&m, &[0, 1], 0.2);
    let ms = ready(&m, &s);
    let rot = s.trunk.rotation();
    let mut contacts = Vec::new();
    for (c, sh) in s.contacts.iter().zip(&ms.stance.shared) {
        let limb = &m.limbs[c.limb];
        let mut st = LimbState::default();
        limb_forward(limb, &ms.joint_positions[c.limb], &mut st);
        let lin = &ms.limbs[contacts.len()];
        let w: Vec<Vector3<f64>> = (0..limb.dof())
            .map(|k| {
                if st.prismatic[k] {
                    Vector3::zeros()
                } else {
                    rot * st.axis[k]
                }
            })
            .collect();
        let rows = |f: &dyn Fn(usize, usize) -> f64| -> Vec<Vec<f64>> {
            (0..3)
                .map(|i| (0..limb.dof()).map(|j| f(i, j)).collect())
                .collect()
        };
        contacts.push(serde_json::json!({
            "position": c.position, "mu": c.mu,
            "sole": sh.contacts.iter().map(|&i| ms.stance.contacts[i].position).collect::<Vec<_>>(),
            "actuation": {
                "jacobian": rows(&|i, j| lin.columns[j][i]),
                "angular_jacobian": rows(&|i, j| w[j][i]),
                "gravity_torque": lin.gravity_torque, "torque_max": lin.torque_max, "torque_min": lin.torque_min,
            },
        }));
    }
    let problem = serde_json::json!({
        "kind": "feasible", "mass": ms.stance.mass, "com_height": ms.stance.com_height, "contacts": contacts,
    });
    let raw = parse(&problem.to_string()).unwrap();
    let Solution::Region { outcome, .. } = solve(&raw, &mut Workspace::default()) else {
        unreachable!()
    };
    let model = compute_region(
        &ms.stance,
        RegionKind::Feasible,
        &RegionConfig::default(),
        &mut RegionWorkspace::new(),
    );
    assert_eq!(outcome.status, RegionStatus::Ok);
    assert!(
        (outcome.area - model.area).abs() < 1e-9,
        "{} vs {}",
        outcome.area,
        model.area
    );
    for v in outcome.polygon.vertices() {
        assert!(
            model.polygon.signed_distance(*v).unwrap().abs() < 1e-9,
            "{v:?}"
        );
    }
    // A sole with actuation but no angular Jacobian says what is missing.
    let mut bad = problem.clone();
    bad["contacts"][0]["actuation"]
        .as_object_mut()
        .unwrap()
        .remove("angular_jacobian");
    let e = parse(&bad.to_string()).unwrap_err().to_string();
    assert!(
        e.contains("contacts[0].actuation.angular_jacobian") && e.contains("missing"),
        "{e}"
    );
}

/// A sole given by explicit points equals the rectangle with those corners; a half-given
/// sole is refused under its key.
#[test]
fn sole_points_equal_the_rectangle() {
    let dir = repo().join("models/h1");
    let side = std::fs::read_to_string(dir.join("model.toml")).unwrap();
    let xml = std::fs::read_to_string(dir.join("h1.xml")).unwrap();
    let rect = "sole = { length = 0.175, width = 0.06 }";
    let pts =
        "sole = { points = [[0.0875, 0.03], [-0.0875, 0.03], [-0.0875, -0.03], [0.0875, -0.03]] }";
    let a = load_model(&side, &xml, &Overrides::default(), "model.toml").unwrap();
    let b = load_model(
        &side.replace(rect, pts),
        &xml,
        &Overrides::default(),
        "model.toml",
    )
    .unwrap();
    let (ra, rb) = (standing(&a), standing(&b));
    assert!((ra.area - rb.area).abs() < 1e-12 && ra.area > 0.03);
    let e = load_model(
        &side.replace(rect, "sole = { length = 0.175 }"),
        &xml,
        &Overrides::default(),
        "model.toml",
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("limb.left_foot.sole") && e.contains("length and width"),
        "{e}"
    );
}
