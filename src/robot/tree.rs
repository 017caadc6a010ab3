//! Layer 4 (robot) — may use: math, bounds, nalgebra.
//!
//! A robot's kinematic tree as its description gives it, independent of the format (URDF or
//! MJCF): links with their mass and centre of mass, joints with their parent and child link,
//! origin, axis and limits. A [`Tree`] is made by a format's reader ([`super::urdf::parse`],
//! [`super::mjcf::parse`]) with every name resolved to an index and every number checked
//! finite; [`Tree::topology`] checks that it is one tree; [`super::build`] turns it and a
//! sidecar into the [`super::RobotModel`] the analyses use.

use super::ModelError;
use nalgebra::{Isometry3, Vector3};

/// How a joint moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TreeJointKind {
    Fixed,
    /// A hinge with position limits.
    Revolute,
    /// A hinge without position limits.
    Continuous,
    Prismatic,
}

#[derive(Clone, Debug, PartialEq)]
pub struct TreeLink {
    pub name: String,
    /// kg (≥ 0, finite).
    pub mass: f64,
    /// The centre of mass in the link's frame (m).
    pub com: Vector3<f64>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct TreeJoint {
    pub name: String,
    pub kind: TreeJointKind,
    /// Link indices.
    pub parent: usize,
    pub child: usize,
    /// The child link's frame in the parent link's frame at position 0.
    pub origin: Isometry3<f64>,
    /// The axis in the joint (child) frame, as written (not normalised).
    pub axis: Vector3<f64>,
    /// Position limits (rad or m); infinite for a continuous joint.
    pub lower: f64,
    pub upper: f64,
    /// The effort limit (N·m or N); `0` when the description gives none.
    pub effort: f64,
}

impl TreeJoint {
    pub(crate) fn is_movable(&self) -> bool {
        self.kind != TreeJointKind::Fixed
    }

    /// The motion of the joint at position `q` (in the child frame).
    pub(crate) fn motion(&self, q: f64) -> Isometry3<f64> {
        let a = self.axis.normalize();
        if self.kind == TreeJointKind::Prismatic {
            Isometry3::translation(a.x * q, a.y * q, a.z * q)
        } else {
            Isometry3::rotation(a * q)
        }
    }
}

/// A kinematic tree: `joints[j]` connects `links[joints[j].parent]` to
/// `links[joints[j].child]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Tree {
    pub links: Vec<TreeLink>,
    pub joints: Vec<TreeJoint>,
    /// Where the joints' efforts come from (`URDF effort`, `MJCF actuators`).
    pub effort_source: &'static str,
}

/// The shape of a [`Tree`]: its root, each link's parent joint, and the links parents first.
#[derive(Clone, Debug, PartialEq)]
pub struct Topology {
    pub root: usize,
    pub parent_joint: Vec<Option<usize>>,
    pub order: Vec<usize>,
}

impl Tree {
    pub fn link(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }
    pub fn joint(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }
    pub(crate) fn link_names(&self) -> Vec<String> {
        self.links.iter().map(|l| l.name.clone()).collect()
    }
    pub fn joint_names(&self) -> Vec<String> {
        self.joints.iter().map(|j| j.name.clone()).collect()
    }

    /// Checks that the links form one tree (each link at most one parent joint, one root,
    /// every link reached from it); `file` names the description in errors.
    pub fn topology(&self, file: &str) -> Result<Topology, ModelError> {
        let err = |msg: String| ModelError::new(file, "urdf", msg);
        let mut parent_joint: Vec<Option<usize>> = vec![None; self.links.len()];
        for (ji, j) in self.joints.iter().enumerate() {
            if parent_joint[j.child].is_some() {
                let name = &self.links[j.child].name;
                return Err(err(format!("link \"{name}\" has two parent joints")));
            }
            parent_joint[j.child] = Some(ji);
        }
        let roots: Vec<usize> = (0..self.links.len())
            .filter(|&i| parent_joint[i].is_none())
            .collect();
        if roots.len() != 1 {
            return Err(err(format!(
                "the URDF must be one tree; it has {} root links",
                roots.len()
            )));
        }
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); self.links.len()];
        for j in &self.joints {
            children[j.parent].push(j.child);
        }
        // Each link is some joint's child at most once, so this visits each at most once.
        let mut order = vec![roots[0]];
        let mut k = 0;
        while k < order.len() {
            order.extend_from_slice(&children[order[k]]);
            k += 1;
        }
        if order.len() != self.links.len() {
            return Err(err("the URDF links do not form one tree (a cycle?)".into()));
        }
        Ok(Topology {
            root: roots[0],
            parent_joint,
            order,
        })
    }
}
