//! Layer 4 (robot) — may use: math, bounds, urdf-rs, nalgebra.
//!
//! URDF import: a parsed URDF into the format-neutral [`Tree`] ([`tree`]), every name
//! resolved and every number the model uses checked finite (a NaN effort would read as
//! "unlimited"). [`super::build`] makes the model from the tree.

use super::tree::{Tree, TreeJoint, TreeJointKind, TreeLink};
use super::ModelError;
use crate::bounds;
use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};

fn pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [r, pi, y] = p.rpy.0;
    Isometry3::from_parts(
        Translation3::new(p.xyz.0[0], p.xyz.0[1], p.xyz.0[2]),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_euler_angles(r, pi, y)),
    )
}

/// The tree of a parsed URDF. `urdf_file` names the URDF in errors about its numbers,
/// `file` the sidecar in errors about its structure (key `urdf`), as before any import.
pub fn tree(robot: &urdf_rs::Robot, urdf_file: &str, file: &str) -> Result<Tree, ModelError> {
    check_numbers(robot, urdf_file)?;
    let err = |msg: String| ModelError::new(file, "urdf", msg);
    let links: Vec<TreeLink> = robot
        .links
        .iter()
        .map(|l| TreeLink {
            name: l.name.clone(),
            mass: l.inertial.mass.value,
            com: Vector3::from(l.inertial.origin.xyz.0),
        })
        .collect();
    for l in &links {
        if !(l.mass.is_finite() && l.mass >= 0.0) {
            return Err(err(format!("link \"{}\" has mass {}", l.name, l.mass)));
        }
    }
    let link = |n: &str| links.iter().position(|l| l.name == n);
    let mut joints = Vec::with_capacity(robot.joints.len());
    for j in &robot.joints {
        use urdf_rs::JointType as T;
        let child = link(&j.child.link).ok_or_else(|| {
            err(format!(
                "joint \"{}\" names a child link \"{}\" that does not exist",
                j.name, j.child.link
            ))
        })?;
        let parent = link(&j.parent.link).ok_or_else(|| {
            err(format!(
                "joint \"{}\" names a parent link \"{}\" that does not exist",
                j.name, j.parent.link
            ))
        })?;
        let kind = match j.joint_type {
            T::Fixed => TreeJointKind::Fixed,
            T::Revolute => TreeJointKind::Revolute,
            T::Continuous => TreeJointKind::Continuous,
            T::Prismatic => TreeJointKind::Prismatic,
            T::Floating | T::Planar | T::Spherical => {
                return Err(err(format!("joint \"{}\" is {:?}: only fixed, revolute, continuous and prismatic joints are supported", j.name, j.joint_type)))
            }
        };
        let (lower, upper) = if kind == TreeJointKind::Continuous {
            (f64::NEG_INFINITY, f64::INFINITY)
        } else {
            (j.limit.lower, j.limit.upper)
        };
        joints.push(TreeJoint {
            name: j.name.clone(),
            kind,
            parent,
            child,
            origin: pose(&j.origin),
            axis: Vector3::from(j.axis.xyz.0),
            lower,
            upper,
            effort: j.limit.effort,
        });
    }
    Ok(Tree { links, joints })
}

/// The URDF's numbers that the model uses are finite and within 1e7.
fn check_numbers(robot: &urdf_rs::Robot, urdf_file: &str) -> Result<(), ModelError> {
    let urdf = |what: String, xs: &[f64]| {
        if xs.iter().all(|x| x.is_finite() && x.abs() <= 1e7) {
            Ok(())
        } else {
            Err(ModelError::new(
                urdf_file,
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
