//! Layer 7 (eval) — may use: everything below (the analyses' settings and models from
//! [`crate::analysis`]), serde, serde_json; not `job`, its sibling front end.
//!
//! The `legfeas eval` contract (SPEC §4): a JSON problem in, a JSON result out. This module
//! takes text and returns values; reading files, timing and printing are the binary's.
//!
//! * [`parse`] — JSON text → [`Problem`]: the spec structs mirror the JSON with unknown keys
//!   rejected, then resolve-style validation applies every default and checks every value
//!   before any work, with errors that name the field path and the fix.
//! * [`solve`] — [`Problem`] → [`Solution`].
//! * [`to_json`] — [`Solution`] → the result JSON of SPEC §4.1.

mod spec;

use crate::analysis::wrench::{self, RateSettings, Rated};
use crate::cycle::{self, BoundingParams, CycleSolution};
use crate::feasibility::{
    compute_region, Backend, Contact, FrictionModel, RegionConfig, RegionKind, RegionOutcome,
    RegionStatus, RegionWorkspace, Stance,
};
use crate::global::{self, GlobalMethod, GlobalRegion, Volume};
use crate::math::Vec2;
use crate::robot::kinematics::{limb_kinematics, whole_body_com, IkOutcome, IkStatus};
use crate::robot::stance::{build_stance, ModelStance, ModelStanceSpec, StanceOutcome};
use crate::robot::RobotModel;
use crate::wrench::{Centre, FaceForm, Wrench};
use nalgebra::Vector3;
use serde_json::{json, Value};
use std::sync::Arc;

pub use crate::analysis::registry::{typed, NON_FINITE};
pub use crate::analysis::{model_error, InputError, ModelSource, ShippedModels};
pub use spec::{parse, parse_value_with, parse_with};

/// A resolved, validated problem.
#[derive(Clone, Debug, PartialEq)]
pub enum Problem {
    Region(RegionProblem),
    ModelRegion(ModelRegionProblem),
    Kinematics(KinematicsProblem),
    LimitCycle(LimitCycleProblem),
    GlobalRegion(GlobalRegionProblem),
    Volume(GlobalRegionProblem),
    Fwp(FwpProblem),
    Reachable(ReachableProblem),
}

/// A reachable region: the model-based problem whose trunk pose is the default
/// configuration (its height and orientation stay fixed) and the rays' settings.
#[derive(Clone, Debug, PartialEq)]
pub struct ReachableProblem {
    pub base: ModelRegionProblem,
    pub settings: crate::analysis::reachable::ReachSettings,
}

/// A wrench-polytope problem (SPEC §4.4): raw contacts (with actuation, or a normal-force
/// cap), gravito-inertial wrenches to rate, and the centre of the feasibility factor.
#[derive(Clone, Debug, PartialEq)]
pub struct FwpProblem {
    pub contacts: Vec<Contact>,
    pub friction: FrictionModel,
    pub wrenches: Vec<Wrench>,
    /// The centre, the face forms and the solver.
    pub settings: RateSettings,
    pub with_vertices: bool,
    /// Said in the result when the problem used a former kind name (`"fwp"`).
    pub note: Option<String>,
}

/// A global region or a volume (SPEC §4.6): the model-based problem whose trunk pose is the
/// default configuration (its height and orientation stay fixed), the method, and for a
/// volume the trunk heights.
#[derive(Clone, Debug, PartialEq)]
pub struct GlobalRegionProblem {
    pub base: ModelRegionProblem,
    pub method: GlobalMethod,
    pub heights: Vec<f64>,
    /// Report every grid/Voronoi sample with its outcome.
    pub with_samples: bool,
}

/// Limit cycles of the bounding model for a list of stance times (SPEC §4.5).
#[derive(Clone, Debug, PartialEq)]
pub struct LimitCycleProblem {
    pub parameters: BoundingParams,
    pub stance_times: Vec<f64>,
    pub fd_epsilon: Option<f64>,
}

/// A region problem on a robot model (SPEC §4.2).
#[derive(Clone, Debug, PartialEq)]
pub struct ModelRegionProblem {
    pub kind: RegionKind,
    pub model: Arc<RobotModel>,
    pub spec: ModelStanceSpec,
    pub config: RegionConfig,
}

/// The kinematics of a model at joint positions (SPEC §4.3), trunk at the identity.
#[derive(Clone, Debug, PartialEq)]
pub struct KinematicsProblem {
    pub model: Arc<RobotModel>,
    /// Per limb, chain order (defaults where the problem gave none).
    pub joint_positions: Vec<Vec<f64>>,
}

/// A region problem from raw limb data (SPEC §4.1).
#[derive(Clone, Debug, PartialEq)]
pub struct RegionProblem {
    pub kind: RegionKind,
    pub stance: Stance,
    pub config: RegionConfig,
    /// The CoM whose margin is reported.
    pub com: Option<Vec2>,
}

/// The answer to a [`Problem`].
#[derive(Clone, Debug, PartialEq)]
#[allow(clippy::large_enum_variant)] // one per solve: boxing buys nothing
pub enum Solution {
    Region {
        kind: RegionKind,
        outcome: RegionOutcome,
        com: Option<Vec2>,
        /// The solver of the problem (the Chebyshev disc's LP).
        backend: Backend,
    },
    ModelRegion {
        kind: RegionKind,
        model: Arc<RobotModel>,
        /// `Err` when IK failed for a stance limb (no region is computed then).
        stance: Result<(ModelStance, RegionOutcome), IkFailure>,
        spec: ModelStanceSpec,
        backend: Backend,
    },
    Kinematics(KinematicsProblem),
    LimitCycle {
        problem: LimitCycleProblem,
        cycles: Vec<CycleSolution>,
    },
    GlobalRegion {
        kind: RegionKind,
        region: GlobalRegion,
        with_samples: bool,
    },
    Volume {
        kind: RegionKind,
        volume: Volume,
    },
    Reachable(crate::analysis::reachable::Reachable),
    Fwp {
        problem: FwpProblem,
        rated: Rated,
    },
}

/// The IK outcomes of the stance limbs and the joint positions where IK stopped.
pub type IkFailure = (Vec<IkOutcome>, Vec<Vec<f64>>);

/// Per-thread scratch for [`solve`].
#[derive(Default)]
pub struct Workspace {
    region: RegionWorkspace,
}

/// Solves a problem. Numerical outcomes are in the solution's status.
pub fn solve(problem: &Problem, ws: &mut Workspace) -> Solution {
    match problem {
        Problem::Region(p) => Solution::Region {
            kind: p.kind,
            outcome: compute_region(&p.stance, p.kind, &p.config, &mut ws.region),
            com: p.com,
            backend: p.config.backend,
        },
        Problem::ModelRegion(p) => {
            let stance = match build_stance(&p.model, &p.spec) {
                StanceOutcome::Ready(ms) => {
                    let r = compute_region(&ms.stance, p.kind, &p.config, &mut ws.region);
                    Ok((ms, r))
                }
                StanceOutcome::IkFailed {
                    ik,
                    joint_positions,
                } => Err((ik, joint_positions)),
            };
            Solution::ModelRegion {
                kind: p.kind,
                model: p.model.clone(),
                stance,
                spec: p.spec.clone(),
                backend: p.config.backend,
            }
        }
        Problem::Kinematics(p) => Solution::Kinematics(p.clone()),
        Problem::GlobalRegion(p) => Solution::GlobalRegion {
            kind: p.base.kind,
            region: global::global_region(
                &p.base.model,
                &p.base.spec,
                p.base.kind,
                &p.base.config,
                &p.method,
                &mut ws.region,
            ),
            with_samples: p.with_samples,
        },
        Problem::Volume(p) => Solution::Volume {
            kind: p.base.kind,
            volume: global::volume(
                &p.base.model,
                &p.base.spec,
                p.base.kind,
                &p.base.config,
                &p.method,
                &p.heights,
                &mut ws.region,
            ),
        },
        Problem::Fwp(p) => Solution::Fwp {
            rated: wrench::rate(&p.contacts, p.friction, &p.wrenches, &p.settings),
            problem: p.clone(),
        },
        Problem::Reachable(p) => Solution::Reachable(crate::analysis::reachable::reachable_region(
            &p.base.model,
            &p.base.spec,
            &p.settings,
        )),
        Problem::LimitCycle(p) => Solution::LimitCycle {
            problem: p.clone(),
            cycles: cycle::sweep(&p.parameters, &p.stance_times),
        },
    }
}

fn eig_json(ev: &[nalgebra::Complex<f64>]) -> Value {
    json!(ev.iter().map(|e| [e.re, e.im]).collect::<Vec<_>>())
}

/// One limit-cycle result (SPEC §4.5).
pub(crate) fn cycle_json(p: &BoundingParams, c: &CycleSolution, fd_epsilon: Option<f64>) -> Value {
    let a = c.amplitudes;
    let mut v = json!({
        "stance_time": c.stance_time,
        "status": c.status.name(),
        "theta0": c.theta0,
        "theta_dot0": c.theta_dot0,
        "amplitudes": {"front_x": a.fx, "front_z": a.fz, "hind_x": a.hx, "hind_z": a.hz},
        "residual": c.residual,
        "cost": c.cost,
        "iterations": {"outer": c.iterations.0, "inner": c.iterations.1},
        "eigenvalues": eig_json(&c.eigenvalues),
        "max_abs_eigenvalue": c.max_abs_eigenvalue,
        "pitch_determinant": c.pitch_determinant,
        "conservation": {
            "vertical": c.conservation_vertical,
            "vertical_relative": c.conservation_vertical_relative,
            "vertical_applied": c.conservation_vertical_applied,
            "horizontal": c.conservation_horizontal,
        },
        "stable": c.stable,
    });
    if let Some(eps) = fd_epsilon {
        let fd = cycle::section_jacobian_fd(p, c, eps);
        let (ev, max) = cycle::spectrum(&fd);
        v["eigenvalues_fd"] = eig_json(&ev);
        v["max_abs_eigenvalue_fd"] = json!(max);
        v["jacobian_fd_max_difference"] = json!((c.dp4 - fd).amax());
    }
    v
}

fn ik_json(model: &RobotModel, spec: &ModelStanceSpec, ik: &[IkOutcome]) -> Value {
    let mut m = serde_json::Map::new();
    for (c, k) in spec.contacts.iter().zip(ik) {
        let mut e =
            json!({"status": k.status.name(), "iterations": k.iterations, "residual": k.residual});
        if let IkStatus::JointLimit {
            joint,
            position,
            lower,
            upper,
        } = &k.status
        {
            e["joint"] = json!(joint);
            e["position"] = json!(position);
            e["limits"] = json!([lower, upper]);
        }
        m.insert(model.limbs[c.limb].name.clone(), e);
    }
    Value::Object(m)
}

fn joints_json(model: &RobotModel, q: &[Vec<f64>]) -> Value {
    let mut m = serde_json::Map::new();
    for (l, q) in model.limbs.iter().zip(q) {
        m.insert(l.name.clone(), json!(q));
    }
    Value::Object(m)
}

fn finite_or_null(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::Null
    }
}

/// The result JSON (SPEC §4.1).
pub fn to_json(solution: &Solution) -> Value {
    match solution {
        Solution::Region {
            kind,
            outcome,
            com,
            backend,
        } => {
            let poly = &outcome.polygon;
            let empty = outcome.status == RegionStatus::Empty;
            let mut m = serde_json::Map::new();
            m.insert("kind".into(), json!(kind.name()));
            m.insert("status".into(), json!(outcome.status.name()));
            m.insert("vertices".into(), json!(poly.vertices()));
            m.insert("area".into(), json!(outcome.area));
            m.insert("outer_vertices".into(), json!(outcome.outer.vertices()));
            m.insert("outer_area".into(), finite_or_null(outcome.outer_area));
            m.insert("solves".into(), json!(outcome.solves));
            m.insert(
                "centroid".into(),
                poly.centroid()
                    .filter(|_| !empty)
                    .map_or(Value::Null, |c| json!(c)),
            );
            m.insert(
                "chebyshev".into(),
                poly.chebyshev(*backend).filter(|_| !empty).map_or(
                    Value::Null,
                    |c| json!({"center": c.center, "radius": c.radius}),
                ),
            );
            if let Some(c) = com {
                m.insert(
                    "margin".into(),
                    poly.signed_distance(*c).map_or(Value::Null, |d| json!(d)),
                );
            }
            if outcome.status == RegionStatus::Unbounded {
                m.insert("rays".into(), json!(outcome.rays));
            }
            Value::Object(m)
        }
        Solution::ModelRegion {
            kind,
            model,
            stance,
            spec,
            backend,
        } => match stance {
            Ok((ms, outcome)) => {
                let com = [ms.com[0], ms.com[1]];
                let mut v = to_json(&Solution::Region {
                    kind: *kind,
                    outcome: outcome.clone(),
                    com: Some(com),
                    backend: *backend,
                });
                v["model"] = json!(model.name);
                v["mass"] = json!(ms.stance.mass);
                v["com"] = json!(ms.com);
                v["joint_positions"] = joints_json(model, &ms.joint_positions);
                let mut lim = serde_json::Map::new();
                for (c, a) in spec.contacts.iter().zip(&ms.limbs) {
                    let l = &model.limbs[c.limb];
                    lim.insert(l.name.clone(), json!({"joints": l.joint_names(), "torque_max": a.torque_max, "torque_min": a.torque_min, "gravity_torque": a.gravity_torque}));
                }
                v["torque_limits"] = Value::Object(lim);
                v["torque_limits_source"] = json!(model.torque_source);
                v["ik"] = ik_json(model, spec, &ms.ik);
                v
            }
            Err((ik, q)) => {
                let unreachable = ik
                    .iter()
                    .any(|k| matches!(k.status, IkStatus::Unreachable { .. }));
                json!({
                    "kind": kind.name(),
                    "model": model.name,
                    "status": if unreachable { "ik_unreachable" } else { "ik_joint_limit" },
                    "ik": ik_json(model, spec, ik),
                    "joint_positions": joints_json(model, q),
                })
            }
        },
        Solution::Kinematics(p) => {
            let g = Vector3::new(0.0, 0.0, -crate::math::STANDARD_GRAVITY);
            let (mass, com) = whole_body_com(&p.model, &p.joint_positions, &[]);
            let mut limbs = serde_json::Map::new();
            for (l, q) in p.model.limbs.iter().zip(&p.joint_positions) {
                let k = limb_kinematics(l, q, &g);
                let rows: Vec<Vec<f64>> = (0..3)
                    .map(|r| k.columns.iter().map(|c| c[r]).collect())
                    .collect();
                limbs.insert(l.name.clone(), json!({
                    "joints": l.joint_names(),
                    "foot_frame": l.foot_link,
                    "joint_positions": q,
                    "foot_position": k.foot,
                    "jacobian": rows,
                    "gravity_torque": k.gravity_torque,
                    "torque_max": l.joints.iter().map(|j| j.torque_max).collect::<Vec<_>>(),
                    "torque_min": l.joints.iter().map(|j| j.torque_min).collect::<Vec<_>>(),
                    "position_limits": l.joints.iter().map(|j| [finite_or_null(j.lower), finite_or_null(j.upper)]).collect::<Vec<_>>(),
                }));
            }
            json!({"kind": "kinematics", "model": p.model.name, "mass": mass, "com": [com.x, com.y, com.z], "limbs": limbs, "torque_limits_source": p.model.torque_source})
        }
        Solution::GlobalRegion {
            kind,
            region,
            with_samples,
        } => {
            let mut v = global_json(region);
            v["kind"] = json!("global_region");
            v["region"] = json!(kind.name());
            if *with_samples {
                v["samples"] = region
                    .samples
                    .iter()
                    .map(|(c, o)| json!({"point": c, "outcome": o.name()}))
                    .collect();
            }
            v
        }
        Solution::Volume { kind, volume } => json!({
            "kind": "volume",
            "region": kind.name(),
            "method": volume.slices.first().map(|s| s.region.method.name()),
            "volume": volume.volume,
            "volume_inner": volume.volume_inner,
            "volume_outer": volume.volume_outer,
            "hull_volume": volume.hull_volume,
            "slices": volume.slices.iter().map(|s| {
                let mut v = global_json(&s.region);
                v["height"] = json!(s.height);
                v["region_status"] = v["status"].clone();
                v["status"] = json!(s.status.name());
                v["singular_ratio"] = json!(s.singular_ratio);
                v
            }).collect::<Vec<_>>(),
            "hull": {"vertices": volume.hull.vertices, "faces": volume.hull.faces},
        }),
        Solution::Fwp { problem, rated } => {
            let Rated {
                fwp,
                cwc,
                awp,
                factors,
                cwc_factors,
                awp_factors,
                centres,
                face_forms,
            } = rated;
            let mut v = json!({
                "kind": "wrench_polytope",
                "status": fwp.status.name(),
                "n_vertices": fwp.vertices.len(),
                "cwc_n_vertices": cwc.vertices.len(),
                "contact_vertices": fwp.cones.iter().map(|c| c.vertices.len()).collect::<Vec<_>>(),
                "centre": match problem.settings.centre { Centre::VertexMean => "vertex_mean", Centre::Chebyshev => "chebyshev" },
                "centre_wrench": centres[0],
                "cwc_centre_wrench": centres[1],
                "factors": factors,
                "cwc_factors": cwc_factors,
                "awp_status": awp.status.name(),
                "awp_n_vertices": awp.vertices.len(),
                "awp_factors": awp_factors,
            });
            if problem.with_vertices {
                v["vertices"] = json!(fwp.vertices);
            }
            if let Some(n) = &problem.note {
                v["note"] = json!(n);
            }
            if problem.settings.with_face_form {
                let ff = |h: &Option<FaceForm>| {
                    h.as_ref().map(|h| {
                        json!({
                            "inequalities": h.inequalities.iter().map(|(a, b)| json!({"a": a, "b": b})).collect::<Vec<_>>(),
                            "equalities": h.equalities.iter().map(|(a, b)| json!({"a": a, "b": b})).collect::<Vec<_>>(),
                        })
                    })
                };
                v["face_form"] = json!(ff(&face_forms[0]));
                v["cwc_face_form"] = json!(ff(&face_forms[1]));
            }
            v
        }
        Solution::Reachable(r) => json!({
            "kind": "reachable_region",
            "status": r.status,
            "vertices": r.polygon.vertices(),
            "area": r.polygon.area(),
            "evaluations": r.evaluations,
            "rays": r.rays.iter().map(|x| json!({
                "direction": x.direction, "point": x.point,
                "iterations": x.iterations, "status": x.status.name(),
            })).collect::<Vec<_>>(),
        }),
        Solution::LimitCycle { problem, cycles } => json!({
            "kind": "limit_cycle",
            "cycles": cycles.iter().map(|c| cycle_json(&problem.parameters, c, problem.fd_epsilon)).collect::<Vec<_>>(),
        }),
    }
}

/// The keys every global region reports (SPEC §4.6), per method.
fn global_json(r: &GlobalRegion) -> Value {
    let mut v = json!({
        "method": r.method.name(),
        "status": r.status.name(),
        "vertices": r.region.vertices(),
        "area": r.area,
        "hull": r.hull.vertices(),
        "hull_area": r.hull_area,
        "area_inner": r.bounds.area_inner,
        "area_outer": r.bounds.area_outer,
        "inner": r.bounds.inner.vertices(),
        "outer": r.bounds.outer.vertices(),
        "center": r.center,
        "local_regions": r.local_regions,
        "solves": r.solves,
    });
    match r.method {
        GlobalMethod::Sip(_) => {
            v["directions"] = r
                .directions
                .iter()
                .map(|d| {
                    json!({
                        "direction": d.direction, "status": d.status.name(),
                        "iterations": d.iterations, "point": d.point,
                        "lo": d.lo, "hi": d.hi,
                    })
                })
                .collect();
        }
        GlobalMethod::Grid { .. } | GlobalMethod::Voronoi { .. } | GlobalMethod::Trace { .. } => {
            let c = &r.counts;
            v["samples_count"] = json!({
                "total": c.total, "feasible": c.feasible, "outside": c.outside,
                "unreachable": c.unreachable, "empty": c.empty, "failed": c.failed,
            });
            v["domain"] = json!(r.domain.vertices());
        }
    }
    v
}
