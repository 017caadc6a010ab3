//! Layer 4 (robot) — may use: math, bounds, lp, geometry, feasibility, urdf-rs, toml, serde.
//!
//! [`RobotModel`]: an immutable description of a legged robot, built from a parsed URDF and
//! its sidecar ([`Sidecar`]), shared by threads. Built once and validated at construction:
//! every name the sidecar uses exists, every limb is a serial chain of movable joints from
//! the trunk to its foot, and the joints listed are exactly that chain, in order.
//!
//! The tree is reduced to *bodies*: the trunk body (every link rigidly attached to the trunk
//! link, the URDF root included) and one body per movable joint (its child link and every
//! link fixed to it). Movable joints that belong to no limb are frozen at their sidecar angle
//! and merged into their parent body. Everything is expressed in the trunk link's frame.

use super::overrides::Overrides;
use super::ModelError;
use crate::math::Vec3;
use nalgebra::{Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::Deserialize;
use std::collections::BTreeMap;

/// The sidecar file (`model.toml`), mirrored one to one (see `models/README.md`).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sidecar {
    pub name: String,
    pub urdf: String,
    pub trunk: String,
    #[serde(rename = "limb")]
    pub limbs: Vec<LimbSpec>,
    #[serde(default)]
    pub joint_classes: BTreeMap<String, Vec<String>>,
    pub torque_limits: Option<TorqueLimitSpec>,
    #[serde(default)]
    pub frozen: BTreeMap<String, f64>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimbSpec {
    pub name: String,
    pub foot: String,
    pub foot_offset: Option<[f64; 3]>,
    pub joints: Vec<String>,
    pub default: Vec<f64>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TorqueLimitSpec {
    pub source: Option<String>,
    #[serde(default)]
    pub max: BTreeMap<String, f64>,
    #[serde(default)]
    pub min: BTreeMap<String, f64>,
}

impl Sidecar {
    /// Parses a sidecar; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<Self, ModelError> {
        // Syntax first (with the line), then the keys and types (with the key's path).
        let table: toml::Table = toml::from_str(text).map_err(|e| {
            ModelError::new(
                file,
                "",
                format!("{}; fix the TOML syntax", e.message().trim()),
            )
            .with_span(e.span().map(|s| line_of(text, s.start)))
        })?;
        serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
            let path = e.path().to_string();
            let inner = e.into_inner().to_string();
            let hint = if inner.contains("unknown field") {
                "; remove it or fix its spelling"
            } else {
                ""
            };
            ModelError::new(
                file,
                if path == "." { "" } else { &path },
                format!("{}{hint}", inner.trim()),
            )
        })
    }
}

fn line_of(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    Revolute,
    Prismatic,
}

/// One movable joint of a limb, with the body it moves.
#[derive(Clone, Debug, PartialEq)]
pub struct JointModel {
    pub name: String,
    pub kind: JointKind,
    /// The joint frame in the parent body's frame (the trunk frame for a limb's first joint).
    pub placement: Isometry3<f64>,
    /// Unit axis in the joint frame.
    pub axis: Vector3<f64>,
    pub lower: f64,
    pub upper: f64,
    pub torque_max: f64,
    pub torque_min: f64,
    /// Mass (kg) and centre of mass (joint frame) of the body this joint moves.
    pub mass: f64,
    pub com: Vector3<f64>,
}

/// A limb: a serial chain of movable joints from the trunk to a contact point.
#[derive(Clone, Debug, PartialEq)]
pub struct LimbModel {
    pub name: String,
    pub foot_link: String,
    pub joints: Vec<JointModel>,
    /// The contact point in the last joint's frame.
    pub foot: Vector3<f64>,
    pub default: Vec<f64>,
}

impl LimbModel {
    pub fn dof(&self) -> usize {
        self.joints.len()
    }
    pub fn joint_names(&self) -> Vec<String> {
        self.joints.iter().map(|j| j.name.clone()).collect()
    }
}

pub use crate::bounds::MAX_LIMB_JOINTS;

#[derive(Clone, Debug, PartialEq)]
pub struct RobotModel {
    pub name: String,
    pub trunk_link: String,
    /// Mass (kg) and CoM (trunk frame) of the trunk body.
    pub trunk_mass: f64,
    pub trunk_com: Vector3<f64>,
    pub limbs: Vec<LimbModel>,
    pub joint_classes: BTreeMap<String, Vec<String>>,
    /// Where the torque limits come from.
    pub torque_source: String,
}

impl RobotModel {
    /// Total mass (kg), trunk and limbs.
    pub fn mass(&self) -> f64 {
        self.trunk_mass
            + self
                .limbs
                .iter()
                .flat_map(|l| &l.joints)
                .map(|j| j.mass)
                .sum::<f64>()
    }
    pub fn limb_index(&self, name: &str) -> Option<usize> {
        self.limbs.iter().position(|l| l.name == name)
    }
    /// Every limb joint name, limb by limb.
    pub fn joint_names(&self) -> Vec<String> {
        self.limbs.iter().flat_map(|l| l.joint_names()).collect()
    }
    /// Joint names for a joint or class name (a class expands to its joints).
    pub fn resolve_joints(&self, key: &str) -> Option<Vec<String>> {
        if let Some(c) = self.joint_classes.get(key) {
            return Some(c.clone());
        }
        self.joint_names()
            .iter()
            .any(|j| j == key)
            .then(|| vec![key.to_string()])
    }
    pub fn joint_mut(&mut self, name: &str) -> Option<&mut JointModel> {
        self.limbs
            .iter_mut()
            .flat_map(|l| l.joints.iter_mut())
            .find(|j| j.name == name)
    }
}

fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [r, pi, y] = p.rpy.0;
    Isometry3::from_parts(
        Translation3::new(p.xyz.0[0], p.xyz.0[1], p.xyz.0[2]),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_euler_angles(r, pi, y)),
    )
}

/// The closest of `candidates` to `name` by edit distance, for "did you mean" hints.
pub fn closest<'a>(
    name: &str,
    candidates: impl IntoIterator<Item = &'a String>,
) -> Option<&'a String> {
    candidates
        .into_iter()
        .min_by_key(|c| edit_distance(name, c))
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != *cb))
                .min(prev[j + 1] + 1)
                .min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

pub(crate) fn did_you_mean<'a>(
    name: &str,
    candidates: impl IntoIterator<Item = &'a String>,
) -> String {
    if name.len() > crate::bounds::ECHO_CHARS {
        return String::new();
    }
    closest(name, candidates).map_or(String::new(), |c| format!(" (did you mean \"{c}\"?)"))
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

/// Plain arrays for output.
pub fn v3(v: &Vector3<f64>) -> Vec3 {
    [v.x, v.y, v.z]
}
