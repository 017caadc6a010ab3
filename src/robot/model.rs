//! Layer 4 (robot) — may use: math, bounds, toml, serde.
//!
//! [`RobotModel`]: an immutable description of a legged robot, shared by threads, and its
//! sidecar file ([`Sidecar`]). Built once (by [`super::build`], from a description's [`super::tree::Tree`]) and validated at
//! construction: every name the sidecar uses exists, every limb is a serial chain of movable
//! joints from the trunk to its foot, and the joints listed are exactly that chain, in order.
//!
//! The tree is reduced to *bodies*: the trunk body (every link rigidly attached to the trunk
//! link, the URDF root included) and one body per movable joint (its child link and every
//! link fixed to it). Movable joints that belong to no limb are frozen at their sidecar angle
//! and merged into their parent body. Everything is expressed in the trunk link's frame.

use super::ModelError;
use nalgebra::{Isometry3, Vector3};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The sidecar file (`model.toml`), mirrored one to one (see `models/README.md`).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Sidecar {
    pub name: String,
    /// The description file (URDF or MJCF), relative to the sidecar: key `description`,
    /// or `urdf` as before.
    #[serde(rename = "description", alias = "urdf")]
    pub urdf: String,
    pub trunk: String,
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub frozen: BTreeMap<String, f64>,
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub joint_classes: BTreeMap<String, Vec<String>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub torque_limits: Option<TorqueLimitSpec>,
    #[serde(rename = "limb")]
    pub limbs: Vec<LimbSpec>,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LimbSpec {
    pub name: String,
    pub foot: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub foot_offset: Option<[f64; 3]>,
    /// A flat sole `{ length, width }` or `{ points }` (m): the limb touches at its corners.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sole: Option<Sole>,
    pub joints: Vec<String>,
    pub default: Vec<f64>,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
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

    /// Checks every number of the sidecar against its physical range, under its own key;
    /// `file` names it in errors.
    pub(crate) fn check_numbers(&self, file: &str) -> Result<(), ModelError> {
        let side = self;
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
            if let Some(s) = &l.sole {
                let at = format!("{key}.sole");
                match (&s.points, s.length, s.width) {
                    (Some(p), None, None) => {
                        if p.is_empty() || p.len() > bounds::MAX_SOLE_POINTS {
                            return Err(ModelError::new(
                                file,
                                &format!("{at}.points"),
                                format!(
                                    "{} points: give 1 to {}",
                                    p.len(),
                                    bounds::MAX_SOLE_POINTS
                                ),
                            ));
                        }
                        for (k, x) in p.iter().enumerate() {
                            check(&format!("{at}.points[{k}]"), x, &bounds::POSITION)?;
                        }
                    }
                    (None, Some(len), Some(wid)) => {
                        check(&format!("{at}.length"), &[len], &bounds::SOLE)?;
                        check(&format!("{at}.width"), &[wid], &bounds::SOLE)?;
                    }
                    _ => {
                        return Err(ModelError::new(
                            file,
                            &at,
                            "give either length and width (a rectangle) or points = [[x, y], …]",
                        ))
                    }
                }
            }
        }
        // Each sole point is a contact of the stance: the limbs' points together are bounded.
        let points: usize = side
            .limbs
            .iter()
            .map(|l| l.sole.as_ref().map_or(1, |s| s.points().len().max(1)))
            .sum();
        if points > bounds::MAX_CONTACTS {
            return Err(ModelError::new(
                file,
                "limb",
                format!(
                    "the limbs touch at {points} points with their soles; at most {} contacts in all",
                    bounds::MAX_CONTACTS
                ),
            ));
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
        Ok(())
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
    /// A flat sole: the limb touches at its corners instead of the foot point.
    pub sole: Option<Sole>,
}

/// A flat sole, in the contact plane around the foot point (x along the trunk's heading, y
/// to its left, m): a rectangle `{ length, width }` centred on the foot point, or explicit
/// `points = [[x, y], …]`. The limb touches at its corners (or points), each with its own
/// friction cone (the sole is taken flat on the ground; IK places the foot point).
#[derive(Clone, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Sole {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub length: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub width: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub points: Option<Vec<[f64; 2]>>,
}

impl Sole {
    /// The contact points (x along the heading, y to the left) relative to the foot point.
    pub fn points(&self) -> Vec<[f64; 2]> {
        match (&self.points, self.length, self.width) {
            (Some(p), _, _) => p.clone(),
            (None, Some(l), Some(w)) => [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)]
                .iter()
                .map(|(a, b)| [a * l / 2.0, b * w / 2.0])
                .collect(),
            _ => Vec::new(),
        }
    }
}

impl LimbModel {
    pub fn dof(&self) -> usize {
        self.joints.len()
    }
    /// How far the contact point can be from the first joint's origin: the links' offsets
    /// and the foot's (each joint turns what follows about its own origin), plus each
    /// prismatic joint's longest travel.
    pub fn reach(&self) -> f64 {
        let links: f64 = self
            .joints
            .iter()
            .skip(1)
            .map(|j| j.placement.translation.vector.norm())
            .sum();
        let travel: f64 = self
            .joints
            .iter()
            .filter(|j| j.kind == JointKind::Prismatic)
            .map(|j| j.lower.abs().max(j.upper.abs()) * j.axis.norm())
            .sum();
        links + self.foot.norm() + travel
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
    pub(crate) fn limb_index(&self, name: &str) -> Option<usize> {
        self.limbs.iter().position(|l| l.name == name)
    }
    /// Every limb joint name, limb by limb.
    pub fn joint_names(&self) -> Vec<String> {
        self.limbs.iter().flat_map(|l| l.joint_names()).collect()
    }
    /// Joint names for a joint or class name (a class expands to its joints).
    pub(crate) fn resolve_joints(&self, key: &str) -> Option<Vec<String>> {
        if let Some(c) = self.joint_classes.get(key) {
            return Some(c.clone());
        }
        self.joint_names()
            .iter()
            .any(|j| j == key)
            .then(|| vec![key.to_string()])
    }
    pub(crate) fn joint_mut(&mut self, name: &str) -> Option<&mut JointModel> {
        self.limbs
            .iter_mut()
            .flat_map(|l| l.joints.iter_mut())
            .find(|j| j.name == name)
    }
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
