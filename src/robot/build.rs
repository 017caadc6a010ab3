//! Layer 4 (robot) — may use: math, bounds, nalgebra.
//!
//! A [`Tree`] and its sidecar ([`Sidecar`]) into the immutable [`RobotModel`], with design
//! overrides ([`Overrides`]) applied — geometry and mass ones on a copy of the tree first,
//! torque ones on the built model — in named steps:
//!
//! 1. [`limb_joints`]: which limb each listed joint belongs to (every name checked);
//! 2. [`Bodies::of`]: the tree reduced to bodies (see [`super::model`]), with their masses;
//! 3. [`trunk_frame`]: the trunk link, rigidly attached to the root;
//! 4. [`limb`]: each limb's chain of joints from the trunk to its foot;
//! 5. [`apply_torque_limits`]: the sidecar's limits, then the torque overrides.

use super::model::{did_you_mean, JointKind, JointModel, LimbModel, LimbSpec, RobotModel};
use super::model::{Sidecar, MAX_LIMB_JOINTS};
use super::overrides::Overrides;
use super::tree::{Topology, Tree, TreeJointKind};
use super::ModelError;
use nalgebra::{Isometry3, Point3, Vector3};
use std::borrow::Cow;
use std::collections::BTreeMap;

/// Builds the model from a tree, its sidecar and design overrides. `file` names the sidecar
/// in errors.
pub fn build(
    tree: &Tree,
    side: &Sidecar,
    overrides: &Overrides,
    file: &str,
) -> Result<RobotModel, ModelError> {
    let tree = if overrides.link_scale.is_empty() && overrides.mass_scale.is_empty() {
        Cow::Borrowed(tree)
    } else {
        let mut t = tree.clone();
        overrides.apply_to_tree(&mut t, &side.joint_classes, file)?;
        Cow::Owned(t)
    };
    let topology = tree.topology(file)?;
    let limb_of = limb_joints(&tree, side, file)?;
    let bodies = Bodies::of(&tree, &topology, &limb_of, &side.frozen);
    let trunk_from_root = trunk_frame(&tree, side, &topology, &bodies, file)?;
    let limbs = side
        .limbs
        .iter()
        .map(|l| limb(&tree, l, &bodies, &trunk_from_root, file))
        .collect::<Result<Vec<_>, _>>()?;
    let trunk_com = if bodies.mass[0] > 0.0 {
        (trunk_from_root * Point3::from(bodies.com(0))).coords
    } else {
        Vector3::zeros()
    };
    let mut model = RobotModel {
        name: side.name.clone(),
        trunk_link: side.trunk.clone(),
        trunk_mass: bodies.mass[0],
        trunk_com,
        limbs,
        joint_classes: side.joint_classes.clone(),
        torque_source: tree.effort_source.into(),
    };
    apply_torque_limits(&mut model, side, overrides, file)?;
    Ok(model)
}

/// Which limb each joint a limb lists belongs to; every listed joint exists, is movable and
/// in one limb, and every frozen joint exists.
pub fn limb_joints<'a>(
    tree: &Tree,
    side: &'a Sidecar,
    file: &str,
) -> Result<BTreeMap<&'a str, usize>, ModelError> {
    let err = |key: &str, msg: String| ModelError::new(file, key, msg);
    let joint_names = tree.joint_names();
    let mut limb_of = BTreeMap::new();
    for (li, l) in side.limbs.iter().enumerate() {
        let key = format!("limb.{}.joints", l.name);
        for jn in &l.joints {
            let Some(j) = tree.joint(jn).map(|j| &tree.joints[j]) else {
                return Err(err(
                    &key,
                    format!(
                        "joint \"{jn}\" is not in the URDF{}",
                        did_you_mean(jn, &joint_names)
                    ),
                ));
            };
            if !j.is_movable() {
                return Err(err(
                    &key,
                    format!("joint \"{jn}\" is fixed; list only movable joints"),
                ));
            }
            if limb_of.insert(jn.as_str(), li).is_some() {
                return Err(err(&key, format!("joint \"{jn}\" belongs to two limbs")));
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
    Ok(limb_of)
}

/// The tree reduced to bodies: body 0 is the root's; each limb joint opens a body. Movable
/// joints of no limb are frozen at their sidecar angle (default 0) into their parent body.
pub struct Bodies {
    /// Per link: its body, and its pose in that body's frame.
    pub body_of: Vec<usize>,
    pub pose_in_body: Vec<Isometry3<f64>>,
    /// Per body: the joint opening it (`None` for body 0), its parent body and the joint
    /// frame's placement in the parent body's frame.
    pub opened_by: Vec<(Option<usize>, usize, Isometry3<f64>)>,
    /// Per body: mass (kg) and mass-weighted sum of the links' CoMs in the body frame.
    pub mass: Vec<f64>,
    msum: Vec<Vector3<f64>>,
}

impl Bodies {
    pub fn of(
        tree: &Tree,
        topology: &Topology,
        limb_of: &BTreeMap<&str, usize>,
        frozen: &BTreeMap<String, f64>,
    ) -> Bodies {
        let n = tree.links.len();
        let mut body_of = vec![usize::MAX; n];
        let mut pose_in_body = vec![Isometry3::identity(); n];
        let mut opened_by = vec![(None, 0, Isometry3::identity())];
        body_of[topology.root] = 0;
        for &l in &topology.order[1..] {
            let ji = topology.parent_joint[l].expect("a non-root link has a parent joint");
            let j = &tree.joints[ji];
            let at = pose_in_body[j.parent] * j.origin;
            if j.is_movable() && limb_of.contains_key(j.name.as_str()) {
                opened_by.push((Some(ji), body_of[j.parent], at));
                body_of[l] = opened_by.len() - 1;
                pose_in_body[l] = Isometry3::identity();
            } else {
                // Fixed, or a movable joint of no limb frozen at its angle.
                let mut m = at;
                if j.is_movable() {
                    m *= j.motion(frozen.get(&j.name).copied().unwrap_or(0.0));
                }
                body_of[l] = body_of[j.parent];
                pose_in_body[l] = m;
            }
        }
        let mut mass = vec![0.0; opened_by.len()];
        let mut msum = vec![Vector3::zeros(); opened_by.len()];
        for (i, link) in tree.links.iter().enumerate() {
            let c = pose_in_body[i] * Point3::from(link.com);
            mass[body_of[i]] += link.mass;
            msum[body_of[i]] += link.mass * c.coords;
        }
        Bodies {
            body_of,
            pose_in_body,
            opened_by,
            mass,
            msum,
        }
    }

    /// The centre of mass of body `b` in its frame (the origin for a massless body).
    pub fn com(&self, b: usize) -> Vector3<f64> {
        if self.mass[b] > 0.0 {
            self.msum[b] / self.mass[b]
        } else {
            Vector3::zeros()
        }
    }
}

/// The trunk frame: the pose of the root body's frame in the trunk link's frame. The trunk
/// must be attached to the root by fixed joints only.
pub fn trunk_frame(
    tree: &Tree,
    side: &Sidecar,
    topology: &Topology,
    bodies: &Bodies,
    file: &str,
) -> Result<Isometry3<f64>, ModelError> {
    let trunk = tree.link(&side.trunk).ok_or_else(|| {
        ModelError::new(
            file,
            "trunk",
            format!(
                "link \"{}\" is not in the URDF{}",
                side.trunk,
                did_you_mean(&side.trunk, &tree.link_names())
            ),
        )
    })?;
    if bodies.body_of[trunk] != 0 {
        return Err(ModelError::new(
            file,
            "trunk",
            format!(
                "link \"{}\" must be attached to the URDF root \"{}\" by fixed joints only",
                side.trunk, tree.links[topology.root].name
            ),
        ));
    }
    Ok(bodies.pose_in_body[trunk].inverse())
}

/// One limb: the movable joints from the trunk to its foot, exactly those the sidecar lists,
/// in order, each with its body's mass and CoM; the foot point in the last body's frame.
pub fn limb(
    tree: &Tree,
    l: &LimbSpec,
    bodies: &Bodies,
    trunk_from_root: &Isometry3<f64>,
    file: &str,
) -> Result<LimbModel, ModelError> {
    let key = format!("limb.{}", l.name);
    let err = |k: &str, msg: String| ModelError::new(file, &format!("{key}.{k}"), msg);
    let foot = tree.link(&l.foot).ok_or_else(|| {
        err(
            "foot",
            format!(
                "link \"{}\" is not in the URDF{}",
                l.foot,
                did_you_mean(&l.foot, &tree.link_names())
            ),
        )
    })?;
    // The chain of bodies from the foot up to the trunk body.
    let mut chain = Vec::new();
    let mut b = bodies.body_of[foot];
    while b != 0 {
        chain.push(b);
        b = bodies.opened_by[b].1;
    }
    chain.reverse();
    let joint_of = |b: usize| &tree.joints[bodies.opened_by[b].0.expect("a limb body")];
    let chain_names: Vec<String> = chain.iter().map(|&b| joint_of(b).name.clone()).collect();
    if chain_names != l.joints {
        return Err(err(
            "joints",
            format!("the movable joints from the trunk to \"{}\" are {:?}; list exactly those, in that order (got {:?})", l.foot, chain_names, l.joints),
        ));
    }
    if chain.is_empty() {
        return Err(err(
            "joints",
            format!("\"{}\" is not moved by any joint: not a limb", l.foot),
        ));
    }
    if l.default.len() != l.joints.len() {
        return Err(err(
            "default",
            format!(
                "has {} angles for {} joints",
                l.default.len(),
                l.joints.len()
            ),
        ));
    }
    if l.joints.len() > MAX_LIMB_JOINTS {
        return Err(err(
            "joints",
            format!("at most {MAX_LIMB_JOINTS} joints per limb"),
        ));
    }
    let mut joints = Vec::with_capacity(chain.len());
    for (k, &b) in chain.iter().enumerate() {
        let j = joint_of(b);
        let mut placement = bodies.opened_by[b].2;
        if k == 0 {
            placement = trunk_from_root * placement;
        }
        let n = j.axis.norm();
        if n < 1e-12 {
            return Err(ModelError::new(
                file,
                "urdf",
                format!("joint \"{}\" has a zero axis", j.name),
            ));
        }
        let effort = if j.effort > 0.0 {
            j.effort
        } else {
            f64::INFINITY
        };
        joints.push(JointModel {
            name: j.name.clone(),
            kind: if j.kind == TreeJointKind::Prismatic {
                JointKind::Prismatic
            } else {
                JointKind::Revolute
            },
            placement,
            axis: j.axis / n,
            lower: j.lower,
            upper: j.upper,
            torque_max: effort,
            torque_min: -effort,
            mass: bodies.mass[b],
            com: bodies.com(b),
        });
    }
    let offset = l
        .foot_offset
        .map_or(Point3::origin(), |o| Point3::from(Vector3::from(o)));
    Ok(LimbModel {
        name: l.name.clone(),
        foot_link: l.foot.clone(),
        joints,
        foot: (bodies.pose_in_body[foot] * offset).coords,
        default: l.default.clone(),
        sole: l.sole.clone(),
    })
}

/// The joint classes name limb joints; the sidecar's torque limits (joint or class names)
/// replace the description's efforts, then the torque overrides apply; no joint ends with
/// `torque_min > torque_max`.
pub fn apply_torque_limits(
    model: &mut RobotModel,
    side: &Sidecar,
    overrides: &Overrides,
    file: &str,
) -> Result<(), ModelError> {
    let err = |key: &str, msg: String| ModelError::new(file, key, msg);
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
                    let j = model.joint_mut(&jn).expect("resolved joints exist");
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
    overrides.apply_to_model(model, file)?;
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
    Ok(())
}
