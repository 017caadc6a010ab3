//! Layer 4 (robot) — may use: math, bounds, roxmltree (through [`super::xml`]), nalgebra.
//!
//! URDF import: the URDF text, parsed with the model-file guards of [`super::xml`], into the
//! format-neutral [`Tree`]: links (mass, the inertial origin as the centre of mass), joints
//! (type, parent and child link, origin, axis, limits). Every name is resolved and every
//! number the model uses checked finite and within 1e7 (a NaN effort would read as
//! "unlimited"). Elements a model does not use (visuals, collisions, inertia tensors,
//! transmissions, Gazebo tags) are not read, so a missing mesh is never an error.
//! URDF defaults apply: a missing origin is the identity, a missing axis `(1, 0, 0)`, a
//! missing limit (or bound) 0. [`super::build`] makes the model from the tree.

use super::tree::{Tree, TreeJoint, TreeJointKind, TreeLink};
use super::xml::{parse_numbers, parse_xml};
use super::ModelError;
use crate::bounds;
use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};
use roxmltree::Node;

fn child<'a, 'i>(n: Node<'a, 'i>, tag: &str) -> Option<Node<'a, 'i>> {
    n.children().find(|c| c.has_tag_name(tag))
}

/// A parsed URDF: its robot name and its tree.
#[derive(Clone, Debug, PartialEq)]
pub struct Urdf {
    pub name: String,
    pub tree: Tree,
}

/// Parses a URDF. `urdf_file` names it in errors about its text and numbers; `file` the
/// sidecar in errors about the structure a model needs (key `urdf`).
pub fn parse(text: &str, urdf_file: &str, file: &str) -> Result<Urdf, ModelError> {
    let doc = parse_xml(text, urdf_file)?;
    let line = |n: Node| doc.text_pos_at(n.range().start).row as usize;
    let at = |n: Node, msg: String| ModelError::new(urdf_file, "", msg).with_span(Some(line(n)));
    let root = doc.root_element();
    if root.tag_name().name() != "robot" {
        return Err(at(
            root,
            format!(
                "the root element is <{}>, not <robot>: the URDF does not parse; check that it is a valid URDF file",
                bounds::echo(root.tag_name().name())
            ),
        ));
    }
    let name_of = |n: Node| -> Result<String, ModelError> {
        n.attribute("name").map(str::to_string).ok_or_else(|| {
            at(
                n,
                format!(
                    "<{}> without a name: the URDF does not parse; name it",
                    n.tag_name().name()
                ),
            )
        })
    };
    // Numbers: "x y z" lists of finite values within 1e7.
    let numbers =
        |n: Node, what: &str, attr: &str, len: usize, default: &[f64]| match n.attribute(attr) {
            None => Ok(default.to_vec()),
            Some(v) => {
                parse_numbers(v, len, len).map_err(|m| at(n, format!("{what} {m}; fix the URDF")))
            }
        };
    let origin = |n: Node, what: &str| -> Result<(Vec<f64>, Vec<f64>), ModelError> {
        match child(n, "origin") {
            Some(o) => Ok((
                numbers(o, &format!("{what} origin xyz"), "xyz", 3, &[0.0; 3])?,
                numbers(o, &format!("{what} origin rpy"), "rpy", 3, &[0.0; 3])?,
            )),
            None => Ok((vec![0.0; 3], vec![0.0; 3])),
        }
    };
    let mut links = Vec::new();
    for l in root.children().filter(|c| c.has_tag_name("link")) {
        let name = name_of(l)?;
        let what = format!("link \"{}\" inertial", bounds::echo(&name));
        let (mass, com) = match child(l, "inertial") {
            Some(i) => {
                let (xyz, _rpy) = origin(i, &what)?;
                let mass = match child(i, "mass") {
                    Some(m) => numbers(m, &format!("{what} mass"), "value", 1, &[0.0])?[0],
                    None => 0.0,
                };
                (mass, Vector3::new(xyz[0], xyz[1], xyz[2]))
            }
            None => (0.0, Vector3::zeros()),
        };
        if mass < 0.0 {
            return Err(ModelError::new(
                file,
                "urdf",
                format!("link \"{name}\" has mass {mass}"),
            ));
        }
        links.push(TreeLink { name, mass, com });
    }
    let link_of = |links: &[TreeLink], n: &str| links.iter().position(|l| l.name == n);
    let err = |msg: String| ModelError::new(file, "urdf", msg);
    let mut joints = Vec::new();
    for j in root.children().filter(|c| c.has_tag_name("joint")) {
        let name = name_of(j)?;
        let shown = bounds::echo(&name);
        let kind = match j.attribute("type").unwrap_or("") {
            "fixed" => TreeJointKind::Fixed,
            "revolute" => TreeJointKind::Revolute,
            "continuous" => TreeJointKind::Continuous,
            "prismatic" => TreeJointKind::Prismatic,
            t @ ("floating" | "planar" | "spherical") => {
                return Err(err(format!("joint \"{shown}\" is {t}: only fixed, revolute, continuous and prismatic joints are supported")))
            }
            t => {
                return Err(at(
                    j,
                    format!("joint \"{shown}\" has type \"{}\": the URDF does not parse; use fixed, revolute, continuous or prismatic", bounds::echo(t)),
                ))
            }
        };
        let end = |tag: &str| -> Result<usize, ModelError> {
            let link = child(j, tag).and_then(|c| c.attribute("link")).ok_or_else(|| {
                at(
                    j,
                    format!("joint \"{shown}\" has no <{tag} link=\"…\"/>: the URDF does not parse; add it"),
                )
            })?;
            link_of(&links, link).ok_or_else(|| {
                err(format!(
                    "joint \"{shown}\" names a {tag} link \"{}\" that does not exist",
                    bounds::echo(link)
                ))
            })
        };
        let (child_link, parent_link) = (end("child")?, end("parent")?);
        let what = format!("joint \"{shown}\"");
        let (xyz, rpy) = origin(j, &what)?;
        let axis = match child(j, "axis") {
            Some(a) => numbers(a, &format!("{what} axis"), "xyz", 3, &[1.0, 0.0, 0.0])?,
            None => vec![1.0, 0.0, 0.0],
        };
        let (mut lower, mut upper, mut effort) = (0.0, 0.0, 0.0);
        if let Some(l) = child(j, "limit") {
            let lim = format!("{what} limit");
            if kind != TreeJointKind::Continuous && kind != TreeJointKind::Fixed {
                lower = numbers(l, &format!("{lim} lower"), "lower", 1, &[0.0])?[0];
                upper = numbers(l, &format!("{lim} upper"), "upper", 1, &[0.0])?[0];
            }
            effort = match l.attribute("effort") {
                Some(e) => {
                    let x = e.trim().parse::<f64>().unwrap_or(f64::NAN);
                    if x.is_nan() {
                        return Err(at(
                            l,
                            format!(
                                "{lim} effort is \"{}\": not a number; fix the URDF",
                                bounds::echo(e)
                            ),
                        ));
                    }
                    x
                }
                None => 0.0,
            };
        }
        if kind == TreeJointKind::Continuous {
            (lower, upper) = (f64::NEG_INFINITY, f64::INFINITY);
        }
        joints.push(TreeJoint {
            name,
            kind,
            parent: parent_link,
            child: child_link,
            origin: Isometry3::from_parts(
                Translation3::new(xyz[0], xyz[1], xyz[2]),
                UnitQuaternion::from_rotation_matrix(&Rotation3::from_euler_angles(
                    rpy[0], rpy[1], rpy[2],
                )),
            ),
            axis: Vector3::new(axis[0], axis[1], axis[2]),
            lower,
            upper,
            effort,
        });
    }
    Ok(Urdf {
        name: root.attribute("name").unwrap_or("").to_string(),
        tree: Tree {
            links,
            joints,
            effort_source: "URDF effort",
        },
    })
}
