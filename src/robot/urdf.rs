//! Layer 4 (robot) — may use: math, bounds, urdf-rs, nalgebra.
//!
//! URDF import: a parsed URDF and its sidecar ([`Sidecar`]) into the immutable
//! [`RobotModel`], with design overrides ([`Overrides`]) applied — geometry and mass ones on
//! a copy of the URDF first, torque ones on the built model. The numbers a model uses are
//! checked ([`check_numbers`]) before it is built. Split from `model.rs` (the types) so that
//! `model ← overrides ← urdf` has no cycle.

use super::model::MAX_LIMB_JOINTS;
use super::model::{did_you_mean, JointKind, JointModel, LimbModel, RobotModel, Sidecar};
use super::overrides::Overrides;
use super::ModelError;
use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use std::collections::BTreeMap;

fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [r, pi, y] = p.rpy.0;
    Isometry3::from_parts(
        Translation3::new(p.xyz.0[0], p.xyz.0[1], p.xyz.0[2]),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_euler_angles(r, pi, y)),
    )
}

/// Checks every number of a sidecar against its physical range, under its own key, and that
/// the URDF's numbers the model uses are finite (a NaN effort would read as "unlimited").
pub(crate) fn check_numbers(
    side: &Sidecar,
    robot: &urdf_rs::Robot,
    file: &str,
) -> Result<(), ModelError> {
    use crate::bounds::{self, Range};
    let check = |key: &str, xs: &[f64], r: &Range| {
        r.check_all(xs).map_err(|(i, m)| {
            let at = if xs.len() > 1 {
                format!("{key}[{i}]")
            } else {
                key.to_string()
            };
            ModelError::new(file, &at, m)
        })
    };
    if side.limbs.is_empty() || side.limbs.len() > crate::bounds::MAX_LIMBS {
        return Err(ModelError::new(
            file,
            "limb",
            format!(
                "{} limbs: give 1 to {} [[limb]] tables",
                side.limbs.len(),
                crate::bounds::MAX_LIMBS
            ),
        ));
    }
    for l in &side.limbs {
        let key = format!("limb.{}", bounds::echo(&l.name));
        check(
            &format!("{key}.default"),
            &l.default,
            &bounds::JOINT_POSITION,
        )?;
        if let Some(o) = l.foot_offset {
            check(&format!("{key}.foot_offset"), &o, &bounds::POSITION)?;
        }
    }
    for (j, q) in &side.frozen {
        check(&format!("frozen.{j}"), &[*q], &bounds::JOINT_POSITION)?;
    }
    if let Some(t) = &side.torque_limits {
        for (what, table) in [("max", &t.max), ("min", &t.min)] {
            for (k, v) in table {
                check(&format!("torque_limits.{what}.{k}"), &[*v], &bounds::TORQUE)?;
            }
        }
    }
    let urdf = |what: String, xs: &[f64]| {
        if xs.iter().all(|x| x.is_finite() && x.abs() <= 1e7) {
            Ok(())
        } else {
            Err(ModelError::new(
                &side.urdf,
                "",
                format!("{what} is {xs:?}: not finite (or beyond 1e7); fix the URDF"),
            ))
        }
    };
    for j in &robot.joints {
        let n = bounds::echo(&j.name);
        urdf(format!("joint \"{n}\" origin xyz"), &j.origin.xyz.0)?;
        urdf(format!("joint \"{n}\" origin rpy"), &j.origin.rpy.0)?;
        urdf(format!("joint \"{n}\" axis"), &j.axis.xyz.0)?;
        if j.joint_type != urdf_rs::JointType::Continuous
            && j.joint_type != urdf_rs::JointType::Fixed
        {
            urdf(
                format!("joint \"{n}\" limit lower/upper"),
                &[j.limit.lower, j.limit.upper],
            )?;
        }
        if j.limit.effort.is_nan() {
            urdf(format!("joint \"{n}\" limit effort"), &[j.limit.effort])?;
        }
    }
    for l in &robot.links {
        let n = bounds::echo(&l.name);
        urdf(
            format!("link \"{n}\" inertial origin xyz"),
            &l.inertial.origin.xyz.0,
        )?;
        urdf(
            format!("link \"{n}\" inertial origin rpy"),
            &l.inertial.origin.rpy.0,
        )?;
    }
    Ok(())
}

/// Builds the model from a parsed URDF, its sidecar and design overrides. `file` names the
/// sidecar in errors. Overrides that change geometry or masses are applied to the URDF
/// structs first; torque overrides after the sidecar's limits.
pub fn build(
    robot: &urdf_rs::Robot,
    side: &Sidecar,
    overrides: &Overrides,
    file: &str,
) -> Result<RobotModel, ModelError> {
    let err = |key: &str, msg: String| ModelError::new(file, key, msg);
    // Geometry and mass overrides edit a copy of the URDF; torque overrides need none.
    let edited;
    let robot = if overrides.link_scale.is_empty() && overrides.mass_scale.is_empty() {
        robot
    } else {
        let mut r = robot.clone();
        overrides.apply_to_urdf(&mut r, &side.joint_classes, file)?;
        edited = r;
        &edited
    };
    let link_names: Vec<String> = robot.links.iter().map(|l| l.name.clone()).collect();
    let joint_names: Vec<String> = robot.joints.iter().map(|j| j.name.clone()).collect();
    let link_idx = |n: &str| link_names.iter().position(|l| l == n);
    // Parent joint of each link.
    let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
    for (ji, j) in robot.joints.iter().enumerate() {
        let c = link_idx(&j.child.link).ok_or_else(|| {
            err(
                "urdf",
                format!(
                    "joint \"{}\" names a child link \"{}\" that does not exist",
                    j.name, j.child.link
                ),
            )
        })?;
        link_idx(&j.parent.link).ok_or_else(|| {
            err(
                "urdf",
                format!(
                    "joint \"{}\" names a parent link \"{}\" that does not exist",
                    j.name, j.parent.link
                ),
            )
        })?;
        if parent_joint[c].is_some() {
            return Err(err(
                "urdf",
                format!("link \"{}\" has two parent joints", j.child.link),
            ));
        }
        parent_joint[c] = Some(ji);
    }
    let roots: Vec<usize> = (0..robot.links.len())
        .filter(|&i| parent_joint[i].is_none())
        .collect();
    if roots.len() != 1 {
        return Err(err(
            "urdf",
            format!(
                "the URDF must be one tree; it has {} root links",
                roots.len()
            ),
        ));
    }
    let movable = |j: &urdf_rs::Joint| {
        matches!(
            j.joint_type,
            urdf_rs::JointType::Revolute
                | urdf_rs::JointType::Continuous
                | urdf_rs::JointType::Prismatic
        )
    };
    for j in &robot.joints {
        if matches!(
            j.joint_type,
            urdf_rs::JointType::Floating
                | urdf_rs::JointType::Planar
                | urdf_rs::JointType::Spherical
        ) {
            return Err(err("urdf", format!("joint \"{}\" is {:?}: only fixed, revolute, continuous and prismatic joints are supported", j.name, j.joint_type)));
        }
    }
    // Which limb each movable joint belongs to, from the sidecar.
    let mut limb_of: BTreeMap<&str, usize> = BTreeMap::new();
    for (li, l) in side.limbs.iter().enumerate() {
        for jn in &l.joints {
            let Some(j) = robot.joints.iter().find(|j| &j.name == jn) else {
                return Err(err(
                    &format!("limb.{}.joints", l.name),
                    format!(
                        "joint \"{jn}\" is not in the URDF{}",
                        did_you_mean(jn, &joint_names)
                    ),
                ));
            };
            if !movable(j) {
                return Err(err(
                    &format!("limb.{}.joints", l.name),
                    format!("joint \"{jn}\" is fixed; list only movable joints"),
                ));
            }
            if limb_of.insert(jn.as_str(), li).is_some() {
                return Err(err(
                    &format!("limb.{}.joints", l.name),
                    format!("joint \"{jn}\" belongs to two limbs"),
                ));
            }
        }
    }
    for jn in side.frozen.keys() {
        if !joint_names.contains(jn) {
            return Err(err(
                "frozen",
                format!(
                    "joint \"{jn}\" is not in the URDF{}",
                    did_you_mean(jn, &joint_names)
                ),
            ));
        }
    }
    // Bodies: body 0 is the root's; each limb joint opens a body. For each link: its body and
    // its pose in that body's frame. Links are visited parents first.
    let mut order = vec![roots[0]];
    let mut k = 0;
    while k < order.len() {
        let l = order[k];
        for (ji, j) in robot.joints.iter().enumerate() {
            if j.parent.link == link_names[l] {
                order.push(link_idx(&j.child.link).unwrap());
                let _ = ji;
            }
        }
        k += 1;
    }
    if order.len() != robot.links.len() {
        return Err(err(
            "urdf",
            "the URDF links do not form one tree (a cycle?)".into(),
        ));
    }
    let mut body_of = vec![usize::MAX; robot.links.len()];
    let mut pose_in_body = vec![Isometry3::identity(); robot.links.len()];
    // body → (joint index opening it, parent body, placement in parent body)
    let mut bodies: Vec<(Option<usize>, usize, Isometry3<f64>)> =
        vec![(None, 0, Isometry3::identity())];
    body_of[roots[0]] = 0;
    for &l in &order[1..] {
        let ji = parent_joint[l].unwrap();
        let j = &robot.joints[ji];
        let p = link_idx(&j.parent.link).unwrap();
        let at = pose_in_body[p] * pose(&j.origin);
        if movable(j) && limb_of.contains_key(j.name.as_str()) {
            bodies.push((Some(ji), body_of[p], at));
            body_of[l] = bodies.len() - 1;
            pose_in_body[l] = Isometry3::identity();
        } else {
            // Fixed, or a movable joint of no limb frozen at its angle.
            let mut m = at;
            if movable(j) {
                let q = side.frozen.get(&j.name).copied().unwrap_or(0.0);
                m *= joint_motion(j, q);
            }
            body_of[l] = body_of[p];
            pose_in_body[l] = m;
        }
    }
    let trunk = link_idx(&side.trunk).ok_or_else(|| {
        err(
            "trunk",
            format!(
                "link \"{}\" is not in the URDF{}",
                side.trunk,
                did_you_mean(&side.trunk, &link_names)
            ),
        )
    })?;
    if body_of[trunk] != 0 {
        return Err(err(
            "trunk",
            format!(
                "link \"{}\" must be attached to the URDF root \"{}\" by fixed joints only",
                side.trunk, link_names[roots[0]]
            ),
        ));
    }
    let trunk_from_root = pose_in_body[trunk].inverse();
    // Mass and CoM of each body in its own frame.
    let mut mass = vec![0.0; bodies.len()];
    let mut msum = vec![Vector3::zeros(); bodies.len()];
    for (i, link) in robot.links.iter().enumerate() {
        let m = link.inertial.mass.value;
        if !(m.is_finite() && m >= 0.0) {
            return Err(err("urdf", format!("link \"{}\" has mass {m}", link.name)));
        }
        let c = pose_in_body[i] * Point3::from(Vector3::from(link.inertial.origin.xyz.0));
        mass[body_of[i]] += m;
        msum[body_of[i]] += m * c.coords;
    }
    let com = |b: usize| {
        if mass[b] > 0.0 {
            msum[b] / mass[b]
        } else {
            Vector3::zeros()
        }
    };
    // Limbs.
    let mut limbs = Vec::with_capacity(side.limbs.len());
    let mut limits_used: BTreeMap<String, (f64, f64)> = BTreeMap::new();
    for l in &side.limbs {
        let key = format!("limb.{}", l.name);
        let foot = link_idx(&l.foot).ok_or_else(|| {
            err(
                &format!("{key}.foot"),
                format!(
                    "link \"{}\" is not in the URDF{}",
                    l.foot,
                    did_you_mean(&l.foot, &link_names)
                ),
            )
        })?;
        // The chain of bodies from the foot up to the trunk body.
        let mut chain = Vec::new();
        let mut b = body_of[foot];
        while b != 0 {
            chain.push(b);
            b = bodies[b].1;
        }
        chain.reverse();
        let chain_names: Vec<String> = chain
            .iter()
            .map(|&b| robot.joints[bodies[b].0.unwrap()].name.clone())
            .collect();
        if chain_names != l.joints {
            return Err(err(
                &format!("{key}.joints"),
                format!("the movable joints from the trunk to \"{}\" are {:?}; list exactly those, in that order (got {:?})", l.foot, chain_names, l.joints),
            ));
        }
        if chain.is_empty() {
            return Err(err(
                &format!("{key}.joints"),
                format!("\"{}\" is not moved by any joint: not a limb", l.foot),
            ));
        }
        if l.default.len() != l.joints.len() {
            return Err(err(
                &format!("{key}.default"),
                format!(
                    "has {} angles for {} joints",
                    l.default.len(),
                    l.joints.len()
                ),
            ));
        }
        if l.joints.len() > MAX_LIMB_JOINTS {
            return Err(err(
                &format!("{key}.joints"),
                format!("at most {MAX_LIMB_JOINTS} joints per limb"),
            ));
        }
        let mut joints = Vec::new();
        for (k, &b) in chain.iter().enumerate() {
            let j = &robot.joints[bodies[b].0.unwrap()];
            let mut placement = bodies[b].2;
            if k == 0 {
                placement = trunk_from_root * placement;
            }
            let axis = Vector3::from(j.axis.xyz.0);
            let n = axis.norm();
            if n < 1e-12 {
                return Err(err("urdf", format!("joint \"{}\" has a zero axis", j.name)));
            }
            let (lower, upper) = if j.joint_type == urdf_rs::JointType::Continuous {
                (f64::NEG_INFINITY, f64::INFINITY)
            } else {
                (j.limit.lower, j.limit.upper)
            };
            let effort = if j.limit.effort > 0.0 {
                j.limit.effort
            } else {
                f64::INFINITY
            };
            limits_used.insert(j.name.clone(), (effort, -effort));
            joints.push(JointModel {
                name: j.name.clone(),
                kind: if j.joint_type == urdf_rs::JointType::Prismatic {
                    JointKind::Prismatic
                } else {
                    JointKind::Revolute
                },
                placement,
                axis: axis / n,
                lower,
                upper,
                torque_max: effort,
                torque_min: -effort,
                mass: mass[b],
                com: com(b),
            });
        }
        let mut foot_pt = pose_in_body[foot] * Point3::origin();
        if let Some(o) = l.foot_offset {
            foot_pt = pose_in_body[foot] * Point3::from(Vector3::from(o));
        }
        limbs.push(LimbModel {
            name: l.name.clone(),
            foot_link: l.foot.clone(),
            joints,
            foot: foot_pt.coords,
            default: l.default.clone(),
        });
    }
    let trunk_com = if mass[0] > 0.0 {
        (trunk_from_root * Point3::from(com(0))).coords
    } else {
        Vector3::zeros()
    };
    let mut model = RobotModel {
        name: side.name.clone(),
        trunk_link: side.trunk.clone(),
        trunk_mass: mass[0],
        trunk_com,
        limbs,
        joint_classes: side.joint_classes.clone(),
        torque_source: "URDF effort".into(),
    };
    for (class, js) in &side.joint_classes {
        for jn in js {
            if model.joint_mut(jn).is_none() {
                return Err(err(
                    &format!("joint_classes.{class}"),
                    format!(
                        "\"{jn}\" is not a limb joint{}",
                        did_you_mean(jn, &model.joint_names())
                    ),
                ));
            }
        }
    }
    if let Some(t) = &side.torque_limits {
        for (table, is_max) in [(&t.max, true), (&t.min, false)] {
            for (k, v) in table {
                let what = if is_max { "max" } else { "min" };
                let joints = model.resolve_joints(k).ok_or_else(|| {
                    let mut names = model.joint_names();
                    names.extend(model.joint_classes.keys().cloned());
                    err(
                        &format!("torque_limits.{what}.{k}"),
                        format!("no joint or class \"{k}\"{}", did_you_mean(k, &names)),
                    )
                })?;
                for jn in joints {
                    let j = model.joint_mut(&jn).unwrap();
                    if is_max {
                        j.torque_max = *v;
                        if t.min.is_empty() {
                            j.torque_min = -*v;
                        }
                    } else {
                        j.torque_min = *v;
                    }
                }
            }
        }
        if let Some(s) = &t.source {
            model.torque_source = s.clone();
        }
    }
    overrides.apply_to_model(&mut model, file)?;
    for j in model.limbs.iter().flat_map(|l| &l.joints) {
        if j.torque_min > j.torque_max {
            return Err(err(
                "torque_limits",
                format!(
                    "joint \"{}\": torque_min {} exceeds torque_max {}",
                    j.name, j.torque_min, j.torque_max
                ),
            ));
        }
    }
    Ok(model)
}

/// The motion of a joint at position `q`.
pub(crate) fn joint_motion(j: &urdf_rs::Joint, q: f64) -> Isometry3<f64> {
    let a = Vector3::from(j.axis.xyz.0).normalize();
    if j.joint_type == urdf_rs::JointType::Prismatic {
        Isometry3::translation(a.x * q, a.y * q, a.z * q)
    } else {
        Isometry3::rotation(a * q)
    }
}
