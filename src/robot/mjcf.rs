//! Layer 4 (robot) — may use: math, bounds, roxmltree (through [`super::xml`]), nalgebra.
//!
//! MJCF (MuJoCo's format) into the format-neutral [`Tree`], behind the same guards as URDF:
//!
//! * `<include file>` spliced in place, through the caller's resolver (which keeps paths
//!   inside the model's folder); a cycle, or more than 16 levels, is an error;
//! * `<default>` classes, nested: an element's class is its own `class`, else the `childclass`
//!   of the nearest enclosing body, else `main`; each attribute comes from the element, else
//!   from the first class up the nesting that sets it (an explicit attribute replaces the
//!   default whole);
//! * `<compiler angle>` (degree by default, as in MuJoCo), `autolimits` (default true),
//!   `eulerseq`; orientations by `quat` (w x y z, normalised), `axisangle`, `euler`,
//!   `xyaxes`, `zaxis`;
//! * bodies with `<inertial pos mass>` (the rotation and the inertia tensor are not used),
//!   hinge and slide joints (several per body: about their anchors `pos`, in order), the root's
//!   `<freejoint>` (its placement is the identity: the root body's pose is only MuJoCo's qpos0);
//! * torque limits from actuators: a `motor`'s `ctrlrange` × `gear`, any actuator's
//!   `forcerange` × `gear`, the tighter of the two;
//! * `<keyframe>` keys (the qpos layout `[x y z, qw qx qy qz, joints…]`);
//! * foot points: each body's foot geoms (class or name says foot) and foot sites, their
//!   centre (`pos`, or the middle of a `fromto`) or the mean of several, as a fixed child
//!   link `<body>_foot`. Meshes are never read: a missing mesh file is not an error.

use super::tree::{Tree, TreeJoint, TreeJointKind, TreeLink};
use super::xml::{parse_numbers, parse_xml};
use super::{Include, ModelError};
use crate::bounds;
use nalgebra::{Isometry3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3};
use std::collections::BTreeMap;

/// A keyframe's name and joint positions by joint name.
pub type Keyframe = (String, BTreeMap<String, f64>);

/// A parsed MJCF: the tree, the joints in qpos order, the keyframes, and what the parser
/// assumed.
#[derive(Clone, Debug, PartialEq)]
pub struct Mjcf {
    pub name: String,
    pub tree: Tree,
    /// Hinge and slide joints in document order: the keyframes' qpos after the free joint.
    pub qpos_joints: Vec<String>,
    /// Whether the root has a free joint (7 qpos first).
    pub floating: bool,
    /// `(name, qpos)` of each `<key>`.
    pub keyframes: Vec<(String, Vec<f64>)>,
    pub notes: Vec<String>,
}

impl Mjcf {
    /// The joint positions of a keyframe (`name`, else `home`, else the first), checked
    /// against the qpos layout.
    pub fn keyframe(&self, file: &str) -> Result<Option<Keyframe>, ModelError> {
        let Some((name, qpos)) = self
            .keyframes
            .iter()
            .find(|k| k.0 == "home")
            .or(self.keyframes.first())
        else {
            return Ok(None);
        };
        let free = if self.floating { 7 } else { 0 };
        if qpos.len() != free + self.qpos_joints.len() {
            return Err(ModelError::new(
                file,
                &format!("keyframe.key.{}", bounds::echo(name)),
                format!(
                    "qpos has {} values; this model's layout has {} ({}{} joints): fix the keyframe",
                    qpos.len(),
                    free + self.qpos_joints.len(),
                    if self.floating { "7 for the free joint, " } else { "" },
                    self.qpos_joints.len()
                ),
            ));
        }
        Ok(Some((
            name.clone(),
            self.qpos_joints
                .iter()
                .cloned()
                .zip(qpos[free..].iter().copied())
                .collect(),
        )))
    }
}

/// An element of the document with its includes spliced in.
#[derive(Clone, Debug)]
struct El {
    tag: String,
    attrs: Vec<(String, String)>,
    children: Vec<El>,
    /// `file:line`, for errors.
    at: String,
}

impl El {
    fn attr(&self, a: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == a)
            .map(|(_, v)| v.as_str())
    }
    fn elements<'a>(&'a self, tag: &'a str) -> impl Iterator<Item = &'a El> + 'a {
        self.children.iter().filter(move |c| c.tag == tag)
    }
}

/// The most levels of `<include>`, and the most included files read for one model.
const MAX_INCLUDE_DEPTH: usize = 16;
const MAX_INCLUDES: usize = 256;

/// Reads one document into [`El`]s, splicing includes (`stack`: the files being read).
fn read_doc(
    text: &str,
    file: &str,
    resolve: Include,
    stack: &mut Vec<String>,
    budget: &mut usize,
) -> Result<El, ModelError> {
    let doc = parse_xml(text, file)?;
    // Iterative conversion: (roxmltree node, index of the El being filled).
    fn convert(
        n: roxmltree::Node,
        doc: &roxmltree::Document,
        file: &str,
        resolve: Include,
        stack: &mut Vec<String>,
        budget: &mut usize,
    ) -> Result<Vec<El>, ModelError> {
        let at = format!("{file}:{}", doc.text_pos_at(n.range().start).row);
        if *budget == 0 {
            return Err(ModelError::new(
                file,
                "",
                "too many elements (with the includes): not a robot description",
            ));
        }
        *budget -= 1;
        if n.has_tag_name("include") {
            let f = n.attribute("file").ok_or_else(|| {
                ModelError::new(
                    file,
                    "include",
                    format!("<include> without a file attribute ({at}); add it"),
                )
            })?;
            if stack.iter().any(|s| s == f) {
                return Err(ModelError::new(
                    file,
                    "include",
                    format!(
                        "\"{}\" includes itself (through {}): remove the cycle",
                        bounds::echo(f),
                        stack.join(" → ")
                    ),
                ));
            }
            // Each file read costs a share of the node budget: at most MAX_INCLUDES reads in
            // all, however the includes fan out.
            let cost = bounds::MAX_XML_NODES as usize / MAX_INCLUDES;
            if stack.len() >= MAX_INCLUDE_DEPTH || *budget < cost {
                return Err(ModelError::new(
                    file,
                    "include",
                    format!(
                        "\"{}\": more than {MAX_INCLUDE_DEPTH} levels or {MAX_INCLUDES} files of includes; flatten them",
                        bounds::echo(f)
                    ),
                ));
            }
            *budget -= cost;
            let (shown, text) = resolve(f)?;
            stack.push(f.to_string());
            let inner = read_doc(&text, &shown, resolve, stack, budget)?;
            stack.pop();
            // The included file's root (`<mujoco>`) is dropped; its children take its place.
            return Ok(inner.children);
        }
        let mut children = Vec::new();
        for c in n.children().filter(|c| c.is_element()) {
            children.extend(convert(c, doc, file, resolve, stack, budget)?);
        }
        Ok(vec![El {
            tag: n.tag_name().name().to_string(),
            attrs: n
                .attributes()
                .map(|a| (a.name().to_string(), a.value().to_string()))
                .collect(),
            children,
            at,
        }])
    }
    let mut v = convert(doc.root_element(), &doc, file, resolve, stack, budget)?;
    match v.len() {
        1 => Ok(v.remove(0)),
        _ => Err(ModelError::new(
            file,
            "",
            "the root element may not be an <include>",
        )),
    }
}

/// The defaults: class → (parent class, its `<default>` element).
struct Defaults<'a> {
    classes: BTreeMap<String, (Option<String>, &'a El)>,
}

/// Actuator element names: their defaults are shared (MuJoCo keeps one actuator default per
/// class, which every shortcut writes).
const ACTUATORS: [&str; 9] = [
    "general",
    "motor",
    "position",
    "velocity",
    "intvelocity",
    "damper",
    "cylinder",
    "muscle",
    "adhesion",
];

impl<'a> Defaults<'a> {
    fn new(root: &'a El) -> Defaults<'a> {
        let mut classes = BTreeMap::new();
        let mut stack: Vec<(&El, Option<String>)> =
            root.elements("default").map(|d| (d, None)).collect();
        while let Some((d, parent)) = stack.pop() {
            let name = d.attr("class").unwrap_or("main").to_string();
            for c in d.elements("default") {
                stack.push((c, Some(name.clone())));
            }
            classes.insert(name, (parent, d));
        }
        Defaults { classes }
    }

    /// The class chain from `class` up to the top.
    fn chain(&self, class: &str) -> Vec<&'a El> {
        let mut out = Vec::new();
        let mut c = Some(class.to_string());
        while let Some(name) = c {
            match self.classes.get(&name) {
                Some((parent, el)) if out.len() < 256 => {
                    out.push(*el);
                    c = parent.clone();
                }
                _ => break,
            }
        }
        out
    }

    /// Attribute `a` of element `e` (tag `tag`) in class `class`.
    fn get<'e>(&'e self, e: &'e El, class: &str, a: &str) -> Option<&'e str> {
        if let Some(v) = e.attr(a) {
            return Some(v);
        }
        let actuator = ACTUATORS.contains(&e.tag.as_str());
        let same = |t: &str| {
            if actuator {
                ACTUATORS.contains(&t)
            } else {
                t == e.tag
            }
        };
        self.chain(class).into_iter().find_map(|d| {
            d.children
                .iter()
                .filter(|c| same(&c.tag))
                .find_map(|c| c.attr(a))
        })
    }

    /// Whether `class` or a class above it is named like a foot.
    fn foot_class(&self, class: &str) -> bool {
        let mut c = Some(class.to_string());
        let mut n = 0;
        while let Some(name) = c {
            if name.to_ascii_lowercase().contains("foot") {
                return true;
            }
            n += 1;
            c = self
                .classes
                .get(&name)
                .and_then(|p| p.0.clone())
                .filter(|_| n < 256);
        }
        false
    }
}

struct Compiler {
    degree: bool,
    autolimits: bool,
    eulerseq: String,
}

/// Parses an MJCF. `resolve(path)` returns an included file's shown name and text (or an
/// error: the caller keeps paths inside the model's folder); `file` names the document.
pub fn parse(text: &str, file: &str, resolve: Include) -> Result<Mjcf, ModelError> {
    let mut budget = bounds::MAX_XML_NODES as usize;
    let root = read_doc(
        text,
        file,
        resolve,
        &mut vec![file.to_string()],
        &mut budget,
    )?;
    if root.tag != "mujoco" {
        return Err(ModelError::new(
            file,
            "",
            format!(
                "the root element is <{}>, not <mujoco>: is this an MJCF file?",
                bounds::echo(&root.tag)
            ),
        ));
    }
    // The sections may repeat (includes add to them): merge them.
    let section = |tag: &'static str| -> Vec<&El> {
        root.elements(tag).flat_map(|s| s.children.iter()).collect()
    };
    let mut comp = Compiler {
        degree: true,
        autolimits: true,
        eulerseq: "xyz".into(),
    };
    for c in root.elements("compiler") {
        if let Some(a) = c.attr("angle") {
            comp.degree = match a {
                "degree" => true,
                "radian" => false,
                o => {
                    return Err(err_at(
                        file,
                        c,
                        "compiler.angle",
                        format!("\"{}\": use \"radian\" or \"degree\"", bounds::echo(o)),
                    ))
                }
            };
        }
        if let Some(a) = c.attr("autolimits") {
            comp.autolimits = a == "true";
        }
        if let Some(a) = c.attr("eulerseq") {
            comp.eulerseq = a.to_string();
        }
    }
    let defaults_root = El {
        tag: "root".into(),
        attrs: Vec::new(),
        children: root.elements("default").cloned().collect(),
        at: file.into(),
    };
    let defaults = Defaults::new(&defaults_root);
    let world: Vec<&El> = section("worldbody");
    let bodies: Vec<&El> = world.iter().copied().filter(|e| e.tag == "body").collect();
    let robot = match bodies.as_slice() {
        [b] => *b,
        [] => {
            return Err(ModelError::new(
                file,
                "worldbody",
                "no <body> in the worldbody: nothing to model",
            ))
        }
        many => {
            let free: Vec<&El> = many
                .iter()
                .copied()
                .filter(|b| {
                    b.elements("freejoint").next().is_some()
                        || b.elements("joint").any(|j| j.attr("type") == Some("free"))
                })
                .collect();
            match free.as_slice() {
                [b] => *b,
                _ => return Err(ModelError::new(file, "worldbody", format!("{} top-level bodies and not one with a free joint: which is the robot? Put the others in another file", many.len()))),
            }
        }
    };
    let mut b = Builder {
        file,
        defaults: &defaults,
        comp: &comp,
        links: Vec::new(),
        joints: Vec::new(),
        qpos_joints: Vec::new(),
        floating: false,
        notes: Vec::new(),
        unnamed: 0,
    };
    // A root with hinge or slide joints hangs from the world.
    let fixed_base = robot.elements("joint").any(|j| {
        j.attr("type")
            .or_else(|| defaults.get(j, j.attr("class").unwrap_or("main"), "type"))
            != Some("free")
    });
    let world = fixed_base.then(|| b.link("world".into(), 0.0, Vector3::zeros()));
    b.body(robot, world, robot.attr("childclass").unwrap_or("main"))?;
    // Actuators: torque limits.
    let mut torque_limits = BTreeMap::new();
    for a in section("actuator") {
        if !ACTUATORS.contains(&a.tag.as_str()) {
            continue;
        }
        let class = a.attr("class").unwrap_or("main");
        let Some(joint) = a.attr("joint") else {
            continue;
        };
        let gear = match defaults.get(a, class, "gear") {
            Some(g) => numbers(file, a, "gear", g, 1, 6)?[0],
            None => 1.0,
        }
        .abs();
        let limited = |range: &str, flag: &str| -> Result<Option<f64>, ModelError> {
            let Some(r) = defaults.get(a, class, range) else {
                return Ok(None);
            };
            let on = match defaults.get(a, class, flag) {
                Some("true") => true,
                Some("false") => false,
                _ => comp.autolimits,
            };
            if !on {
                return Ok(None);
            }
            let v = numbers(file, a, range, r, 2, 2)?;
            Ok(Some(v[0].abs().min(v[1].abs()) * gear))
        };
        let ctrl = if a.tag == "motor" {
            limited("ctrlrange", "ctrllimited")?
        } else {
            None
        };
        let force = limited("forcerange", "forcelimited")?;
        let limit = match (ctrl, force) {
            (Some(c), Some(f)) => Some(c.min(f)),
            (c, f) => c.or(f),
        };
        if let Some(l) = limit {
            torque_limits.insert(joint.to_string(), l);
        }
    }
    for j in &mut b.joints {
        if let Some(l) = torque_limits.get(&j.name) {
            j.effort = *l;
        }
    }
    let mut keyframes = Vec::new();
    for k in section("keyframe").into_iter().filter(|k| k.tag == "key") {
        let name = k.attr("name").unwrap_or("").to_string();
        let qpos = match k.attr("qpos") {
            Some(q) => q
                .split_whitespace()
                .map(|s| s.parse::<f64>().ok().filter(|x| x.is_finite()))
                .collect::<Option<Vec<f64>>>()
                .ok_or_else(|| {
                    err_at(
                        file,
                        k,
                        "keyframe.key.qpos",
                        "not a list of finite numbers; fix it".into(),
                    )
                })?,
            None => Vec::new(),
        };
        keyframes.push((name, qpos));
    }
    Ok(Mjcf {
        name: root.attr("model").unwrap_or("").to_string(),
        tree: Tree {
            links: b.links,
            joints: b.joints,
            effort_source: "MJCF actuators",
        },
        qpos_joints: b.qpos_joints,
        floating: b.floating,
        keyframes,
        notes: b.notes,
    })
}

fn err_at(file: &str, e: &El, key: &str, msg: String) -> ModelError {
    ModelError::new(file, key, format!("{msg} (at {})", e.at))
}

/// `len` (to `max`) finite numbers within 1e7 from an attribute.
fn numbers(
    file: &str,
    e: &El,
    key: &str,
    v: &str,
    len: usize,
    max: usize,
) -> Result<Vec<f64>, ModelError> {
    parse_numbers(v, len, max).map_err(|m| {
        err_at(
            file,
            e,
            &format!("{}.{key}", e.tag),
            format!("{m}; fix the MJCF"),
        )
    })
}

struct Builder<'a> {
    file: &'a str,
    defaults: &'a Defaults<'a>,
    comp: &'a Compiler,
    links: Vec<TreeLink>,
    joints: Vec<TreeJoint>,
    qpos_joints: Vec<String>,
    floating: bool,
    notes: Vec<String>,
    unnamed: usize,
}

impl Builder<'_> {
    fn get<'e>(&'e self, e: &'e El, class: &str, a: &str) -> Option<&'e str> {
        self.defaults.get(e, class, a)
    }

    fn vec3(
        &self,
        e: &El,
        class: &str,
        a: &str,
        default: [f64; 3],
    ) -> Result<Vector3<f64>, ModelError> {
        Ok(match self.get(e, class, a) {
            Some(v) => {
                let x = numbers(self.file, e, a, v, 3, 3)?;
                Vector3::new(x[0], x[1], x[2])
            }
            None => Vector3::from(default),
        })
    }

    fn angle(&self, x: f64) -> f64 {
        if self.comp.degree {
            x.to_radians()
        } else {
            x
        }
    }

    /// The orientation of an element (body, geom, site, inertial): quat, axisangle, euler,
    /// xyaxes or zaxis; the identity when none is given.
    fn orientation(&self, e: &El, class: &str) -> Result<UnitQuaternion<f64>, ModelError> {
        let f = self.file;
        if let Some(v) = self.get(e, class, "quat") {
            let q = numbers(f, e, "quat", v, 4, 4)?;
            let n = (q.iter().map(|x| x * x).sum::<f64>()).sqrt();
            if n < 1e-12 {
                return Err(err_at(
                    f,
                    e,
                    &format!("{}.quat", e.tag),
                    "is zero: give a rotation".into(),
                ));
            }
            return Ok(UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                q[0], q[1], q[2], q[3],
            )));
        }
        if let Some(v) = self.get(e, class, "axisangle") {
            let a = numbers(f, e, "axisangle", v, 4, 4)?;
            let axis = Vector3::new(a[0], a[1], a[2]);
            if axis.norm() < 1e-12 {
                return Err(err_at(
                    f,
                    e,
                    &format!("{}.axisangle", e.tag),
                    "has a zero axis".into(),
                ));
            }
            return Ok(UnitQuaternion::from_axis_angle(
                &Unit::new_normalize(axis),
                self.angle(a[3]),
            ));
        }
        if let Some(v) = self.get(e, class, "euler") {
            let a = numbers(f, e, "euler", v, 3, 3)?;
            let seq: Vec<char> = self.comp.eulerseq.chars().collect();
            if seq.len() != 3 || !seq.iter().all(|c| "xyzXYZ".contains(*c)) {
                return Err(ModelError::new(
                    f,
                    "compiler.eulerseq",
                    "give three of x, y, z (lower case: rotating axes; upper: fixed)",
                ));
            }
            let mut q = UnitQuaternion::identity();
            for (c, x) in seq.iter().zip(&a) {
                let axis = match c.to_ascii_lowercase() {
                    'x' => Vector3::x_axis(),
                    'y' => Vector3::y_axis(),
                    _ => Vector3::z_axis(),
                };
                let r = UnitQuaternion::from_axis_angle(&axis, self.angle(*x));
                // Lower case: about the rotated axes (post-multiply); upper: about the fixed ones.
                q = if c.is_ascii_lowercase() { q * r } else { r * q };
            }
            return Ok(q);
        }
        if let Some(v) = self.get(e, class, "xyaxes") {
            let a = numbers(f, e, "xyaxes", v, 6, 6)?;
            let x = Vector3::new(a[0], a[1], a[2]);
            let y0 = Vector3::new(a[3], a[4], a[5]);
            let (Some(x), Some(z)) = (x.try_normalize(1e-12), x.cross(&y0).try_normalize(1e-12))
            else {
                return Err(err_at(
                    f,
                    e,
                    &format!("{}.xyaxes", e.tag),
                    "the axes are zero or parallel".into(),
                ));
            };
            let y = z.cross(&x);
            let m = nalgebra::Matrix3::from_columns(&[x, y, z]);
            return Ok(UnitQuaternion::from_rotation_matrix(
                &Rotation3::from_matrix_unchecked(m),
            ));
        }
        if let Some(v) = self.get(e, class, "zaxis") {
            let a = numbers(f, e, "zaxis", v, 3, 3)?;
            let z = Vector3::new(a[0], a[1], a[2]);
            if z.norm() < 1e-12 {
                return Err(err_at(f, e, &format!("{}.zaxis", e.tag), "is zero".into()));
            }
            return Ok(
                UnitQuaternion::rotation_between(&Vector3::z(), &z).unwrap_or_else(|| {
                    UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
                }),
            );
        }
        Ok(UnitQuaternion::identity())
    }

    fn pose(&self, e: &El, class: &str) -> Result<Isometry3<f64>, ModelError> {
        let p = self.vec3(e, class, "pos", [0.0; 3])?;
        Ok(Isometry3::from_parts(
            Translation3::from(p),
            self.orientation(e, class)?,
        ))
    }

    fn link(&mut self, name: String, mass: f64, com: Vector3<f64>) -> usize {
        self.links.push(TreeLink { name, mass, com });
        self.links.len() - 1
    }

    fn fixed(&mut self, name: String, parent: usize, child: usize, origin: Isometry3<f64>) {
        self.joints.push(TreeJoint {
            name,
            kind: TreeJointKind::Fixed,
            parent,
            child,
            origin,
            axis: Vector3::x(),
            lower: 0.0,
            upper: 0.0,
            effort: 0.0,
        });
    }

    /// A body and, below it, its children (iteratively: the nesting is bounded by the XML
    /// guard, but no recursion is needed).
    fn body(&mut self, root: &El, parent: Option<usize>, class: &str) -> Result<(), ModelError> {
        // (element, parent link, inherited childclass)
        let mut stack: Vec<(&El, Option<usize>, String)> = vec![(root, parent, class.to_string())];
        while let Some((e, parent, inherited)) = stack.pop() {
            let childclass = e
                .attr("childclass")
                .map(str::to_string)
                .unwrap_or(inherited.clone());
            for el in std::iter::once(e).chain(e.children.iter()) {
                for c in [el.attr("class"), el.attr("childclass")]
                    .into_iter()
                    .flatten()
                {
                    if !self.defaults.classes.contains_key(c) {
                        return Err(err_at(
                            self.file,
                            el,
                            &format!("{}.class", el.tag),
                            format!(
                                "names the class \"{}\", which no <default> defines",
                                bounds::echo(c)
                            ),
                        ));
                    }
                }
            }
            let own = |el: &El| {
                el.attr("class")
                    .map(str::to_string)
                    .unwrap_or(childclass.clone())
            };
            let name = match e.attr("name") {
                Some(n) => n.to_string(),
                None => {
                    self.unnamed += 1;
                    format!("body{}", self.unnamed)
                }
            };
            let (mass, com) = match e.elements("inertial").next() {
                Some(i) => {
                    let c = own(i);
                    let mass = match self.get(i, &c, "mass") {
                        Some(m) => numbers(self.file, i, "mass", m, 1, 1)?[0],
                        None => 0.0,
                    };
                    if mass < 0.0 {
                        return Err(err_at(
                            self.file,
                            i,
                            "inertial.mass",
                            format!("is {mass}: give a mass ≥ 0"),
                        ));
                    }
                    (mass, self.vec3(i, &c, "pos", [0.0; 3])?)
                }
                None => {
                    self.notes.push(format!("body \"{name}\" has no <inertial>: taken as massless (MuJoCo would infer its inertia from its geoms)"));
                    (0.0, Vector3::zeros())
                }
            };
            let body = self.link(name.clone(), mass, com);
            let free = e.elements("freejoint").next().is_some()
                || e.elements("joint").any(|j| {
                    j.attr("type").or_else(|| self.get(j, &own(j), "type")) == Some("free")
                });
            match parent {
                None => {
                    // The robot's floating root: its pose is MuJoCo's qpos0 only.
                    self.floating = free;
                }
                Some(p) => {
                    if free {
                        return Err(err_at(self.file, e, "joint", format!("body \"{name}\" has a free joint below the root: only the root may float")));
                    }
                    // Bodies take no defaults: their own pos and orientation.
                    let x = self.pose(e, "")?;
                    let joints: Vec<&El> = e.elements("joint").collect();
                    let mut from = p;
                    let mut pending = x;
                    for (k, j) in joints.iter().enumerate() {
                        let c = own(j);
                        let jname = match j.attr("name") {
                            Some(n) => n.to_string(),
                            None => format!("{name}_joint{k}"),
                        };
                        let kind_name = self.get(j, &c, "type").unwrap_or("hinge");
                        let axis = self.vec3(j, &c, "axis", [0.0, 0.0, 1.0])?;
                        if axis.norm() < 1e-12 {
                            return Err(err_at(
                                self.file,
                                j,
                                "joint.axis",
                                format!("joint \"{jname}\" has a zero axis"),
                            ));
                        }
                        let anchor = self.vec3(j, &c, "pos", [0.0; 3])?;
                        let range = match self.get(j, &c, "range") {
                            Some(r) => Some(numbers(self.file, j, "range", r, 2, 2)?),
                            None => None,
                        };
                        let limited = match self.get(j, &c, "limited") {
                            Some("true") => true,
                            Some("false") => false,
                            _ => self.comp.autolimits && range.is_some(),
                        };
                        let (kind, scale) = match kind_name {
                            "hinge" => (TreeJointKind::Revolute, true),
                            "slide" => (TreeJointKind::Prismatic, false),
                            t => return Err(err_at(self.file, j, "joint.type", format!("joint \"{jname}\" is {}: only hinge and slide joints (and the root's free joint) are supported", bounds::echo(t)))),
                        };
                        let (lower, upper) = match (limited, &range) {
                            (true, Some(r)) => {
                                let f = |x: f64| if scale { self.angle(x) } else { x };
                                (f(r[0]), f(r[1]))
                            }
                            (true, None) => return Err(err_at(self.file, j, "joint.range", format!("joint \"{jname}\" is limited without a range: give range=\"lo hi\""))),
                            _ => (f64::NEG_INFINITY, f64::INFINITY),
                        };
                        let kind = if kind == TreeJointKind::Revolute && !limited {
                            TreeJointKind::Continuous
                        } else {
                            kind
                        };
                        let last = k + 1 == joints.len() && anchor.norm() == 0.0;
                        let child = if last {
                            body
                        } else {
                            self.link(format!("{name}__{jname}"), 0.0, Vector3::zeros())
                        };
                        self.joints.push(TreeJoint {
                            name: jname.clone(),
                            kind,
                            parent: from,
                            child,
                            origin: pending * Translation3::from(anchor),
                            axis,
                            lower,
                            upper,
                            effort: 0.0,
                        });
                        self.qpos_joints.push(jname);
                        from = child;
                        pending = Isometry3::from_parts(
                            Translation3::from(-anchor),
                            UnitQuaternion::identity(),
                        );
                    }
                    if from != body {
                        self.fixed(format!("{name}__fixed"), from, body, pending);
                    }
                }
            }
            // Foot points: this body's foot geoms and sites.
            let mut points = Vec::new();
            for g in e.elements("geom") {
                let c = own(g);
                let named_foot = g
                    .attr("name")
                    .is_some_and(|n| n.to_ascii_lowercase().contains("foot"));
                if !(self.defaults.foot_class(&c) || named_foot) {
                    continue;
                }
                if let Some(ft) = self.get(g, &c, "fromto") {
                    let v = numbers(self.file, g, "fromto", ft, 6, 6)?;
                    points.push(Vector3::new(v[0] + v[3], v[1] + v[4], v[2] + v[5]) / 2.0);
                } else {
                    points.push(self.vec3(g, &c, "pos", [0.0; 3])?);
                }
            }
            for s in e.elements("site") {
                if s.attr("name")
                    .is_some_and(|n| n.to_ascii_lowercase().contains("foot"))
                {
                    points.push(self.vec3(s, &own(s), "pos", [0.0; 3])?);
                }
            }
            if !points.is_empty() {
                let c = points.iter().sum::<Vector3<f64>>() / points.len() as f64;
                let foot = self.link(format!("{name}_foot"), 0.0, Vector3::zeros());
                self.fixed(
                    format!("{name}_foot_fixed"),
                    body,
                    foot,
                    Isometry3::from_parts(Translation3::from(c), UnitQuaternion::identity()),
                );
            }
            // Children, in document order (the stack is last in, first out).
            let kids: Vec<&El> = e.elements("body").collect();
            for k in kids.into_iter().rev() {
                stack.push((k, Some(body), childclass.clone()));
            }
        }
        Ok(())
    }
}
