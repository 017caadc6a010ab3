//! Layer 4 (robot) — may use: math, bounds.
//!
//! Model import: a description's [`Tree`] (and optionally its SRDF) into a sidecar
//! ([`Sidecar`]) that builds, with every decision said ([`Imported::decisions`]) and every
//! assumption noted ([`Imported::notes`]). Nothing here reads or writes files.
//!
//! * With an SRDF: one limb per `<end_effector>`; its foot is the end effector's
//!   `parent_link`; its joints are the movable joints of the chain from the trunk to that
//!   foot, checked against the joints its `<group>` resolves to (joints, links, chains,
//!   subgroups). Where the two disagree the chain to the foot is taken (the group's joints
//!   that are not in the URDF are dropped; a group whose chain ends at another foot is
//!   reported) and said in a note, never silently. The default pose is the `group_state`
//!   named `standing`, else `half_sitting`, else the first.
//! * Without one: limbs are the serial chains from the trunk to leaf links with at least two
//!   movable joints; of the leaves that end the same chain, the one whose name says
//!   foot/toe/sole/ankle, then the lowest at the neutral pose, is the foot. Joints shared by
//!   two chains (a waist) belong to no limb and are frozen.
//!
//! Both: the trunk is the SRDF's floating-base link, else the root or the link its single
//! fixed joints lead to before the tree branches; four limbs whose hips sit in the four quadrants of the trunk are named `lf`, `rf`,
//! `lh`, `rh`; joints are grouped into classes by their position along the chain, named by
//! the name tokens the joints of a position share; the URDF efforts are the torque limits,
//! and placeholder limits (effort 0 or ≥ 1000, a range of ±10 rad or more) are flagged.

use super::model::{LimbSpec, Sidecar};
use super::srdf::{GroupItem, Srdf};
use super::tree::{Topology, Tree, TreeJointKind};
use super::ModelError;
use nalgebra::Isometry3;
use std::collections::{BTreeMap, BTreeSet};

/// One imported limb, as the import table shows it.
#[derive(Clone, Debug, PartialEq)]
pub struct LimbDecision {
    pub name: String,
    pub foot: String,
    pub joints: Vec<String>,
    pub default: Vec<f64>,
    /// Where the limb came from: `end_effector "lf_foot"` or `detected`.
    pub source: String,
}

/// What an import decided.
#[derive(Clone, Debug)]
pub struct Imported {
    pub sidecar: Sidecar,
    pub decisions: Vec<LimbDecision>,
    /// Assumptions made where the description was incomplete or wrong.
    pub notes: Vec<String>,
    /// Joints whose limits look like placeholders: `(joint, what)`.
    pub flags: Vec<(String, String)>,
}

/// Import options.
#[derive(Clone, Debug)]
pub struct ImportOptions<'a> {
    /// The model name.
    pub name: &'a str,
    /// The description's file name, relative to the sidecar.
    pub urdf: &'a str,
    /// The SRDF's file name, for notes.
    pub srdf_file: Option<&'a str>,
    /// An MJCF keyframe (name, joint positions): the default pose when no SRDF gives one.
    pub keyframe: Option<&'a super::mjcf::Keyframe>,
}

const FOOT_WORDS: [&str; 5] = ["foot", "toe", "sole", "ankle", "feet"];

fn tokens(name: &str) -> Vec<String> {
    name.split(|c: char| !c.is_ascii_alphanumeric())
        .filter(|t| !t.is_empty())
        .map(|t| t.to_ascii_lowercase())
        .collect()
}

fn says_foot(name: &str) -> bool {
    tokens(name)
        .iter()
        .any(|t| FOOT_WORDS.iter().any(|w| t.contains(w)))
}

/// The tree with its topology and every link's pose in the root frame at q = 0.
struct Shape<'a> {
    tree: &'a Tree,
    topo: Topology,
    pose: Vec<Isometry3<f64>>,
    trunk: usize,
}

impl<'a> Shape<'a> {
    fn new(tree: &'a Tree, trunk: usize, topo: Topology) -> Self {
        let mut pose = vec![Isometry3::identity(); tree.links.len()];
        for &l in &topo.order[1..] {
            let j = &tree.joints[topo.parent_joint[l].expect("non-root")];
            pose[l] = pose[j.parent] * j.origin;
        }
        Shape {
            tree,
            topo,
            pose,
            trunk,
        }
    }

    /// The joints from `from` down to `to` (root-most first); `None` when `from` is not an
    /// ancestor of `to` (or `to` itself).
    fn path(&self, from: usize, to: usize) -> Option<Vec<usize>> {
        let mut out = Vec::new();
        let mut l = to;
        while l != from {
            let j = self.topo.parent_joint[l]?;
            out.push(j);
            l = self.tree.joints[j].parent;
        }
        out.reverse();
        Some(out)
    }

    /// The movable joints from the trunk's body to `link`: the path from the root, less the
    /// fixed joints (the trunk hangs from the root by fixed joints only).
    fn chain(&self, link: usize) -> Vec<usize> {
        self.path(self.topo.root, link)
            .unwrap_or_default()
            .into_iter()
            .filter(|&j| self.tree.joints[j].is_movable())
            .collect()
    }

    /// A link's position in the trunk frame at q = 0.
    fn position(&self, link: usize) -> [f64; 3] {
        let p = (self.pose[self.trunk].inverse() * self.pose[link])
            .translation
            .vector;
        [p.x, p.y, p.z]
    }

    fn is_leaf(&self, link: usize) -> bool {
        !self.tree.joints.iter().any(|j| j.parent == link)
    }
}

/// Imports a tree: see the module doc. `file` names the description in errors.
pub fn import(
    tree: &Tree,
    srdf: Option<&Srdf>,
    opt: &ImportOptions,
    file: &str,
) -> Result<Imported, ModelError> {
    let err = |key: &str, msg: String| ModelError::new(file, key, msg);
    let topo = tree.topology(file)?;
    let mut notes = Vec::new();
    // The trunk: the SRDF's floating-base link, else the root.
    let trunk = match srdf.and_then(|s| s.virtual_child.as_deref()) {
        Some(n) => match tree.link(n) {
            Some(l) => l,
            None => {
                notes.push(format!("the SRDF's virtual joint names the link \"{n}\", which is not in the URDF: took the URDF root \"{}\" as the trunk", tree.links[topo.root].name));
                topo.root
            }
        },
        None => trunk_below_root(tree, topo.root),
    };
    let shape = Shape::new(tree, trunk, topo);
    let mut limbs = match srdf {
        Some(s) => limbs_from_srdf(&shape, s, &mut notes, opt.srdf_file.unwrap_or("the SRDF"))?,
        None => detect_limbs(&shape, &mut notes),
    };
    if limbs.is_empty() {
        return Err(err(
            "",
            "no limb found: no chain from the trunk to a leaf link has two movable joints; write the model.toml by hand (see models/README.md)".into(),
        ));
    }
    if limbs.len() > crate::bounds::MAX_LIMBS {
        return Err(err(
            "",
            format!(
                "{} limbs found, more than {}: give an SRDF that names the end effectors",
                limbs.len(),
                crate::bounds::MAX_LIMBS
            ),
        ));
    }
    drop_shared_joints(&shape, &mut limbs, &mut notes);
    limbs.retain(|l| !l.joints.is_empty());
    name_quadruped(&shape, &mut limbs);
    // Unique names.
    let mut seen = BTreeSet::new();
    for l in &mut limbs {
        let mut n = l.name.clone();
        let mut k = 2;
        while !seen.insert(n.clone()) {
            n = format!("{}_{k}", l.name);
            k += 1;
        }
        l.name = n;
    }
    // The default pose and the frozen joints.
    let srdf_state = srdf.and_then(|s| s.default_state());
    let state: Option<(&str, BTreeMap<String, f64>)> = match (srdf_state, opt.keyframe) {
        (Some(s), _) => Some((
            s.name.as_str(),
            s.joints
                .iter()
                .filter(|(_, v)| v.len() == 1)
                .map(|(k, v)| (k.clone(), v[0]))
                .collect(),
        )),
        (None, Some((name, q))) => Some((name.as_str(), q.clone())),
        (None, None) => None,
    };
    let what = if srdf_state.is_some() {
        "the SRDF group state"
    } else {
        "the MJCF keyframe"
    };
    let value = |j: usize| -> (f64, bool) {
        let joint = &tree.joints[j];
        let v = state.as_ref().and_then(|s| s.1.get(&joint.name)).copied();
        match v {
            Some(v) => (v, true),
            None => (
                0.0f64.clamp(joint.lower, joint.upper.max(joint.lower)),
                false,
            ),
        }
    };
    let in_limb: BTreeSet<usize> = limbs.iter().flat_map(|l| l.joints.clone()).collect();
    let mut missing = Vec::new();
    let decisions: Vec<LimbDecision> = limbs
        .iter()
        .map(|l| {
            let default = l
                .joints
                .iter()
                .map(|&j| {
                    let (v, given) = value(j);
                    if !given {
                        missing.push(tree.joints[j].name.clone());
                    }
                    v
                })
                .collect();
            LimbDecision {
                name: l.name.clone(),
                foot: tree.links[l.foot].name.clone(),
                joints: l
                    .joints
                    .iter()
                    .map(|&j| tree.joints[j].name.clone())
                    .collect(),
                default,
                source: l.source.clone(),
            }
        })
        .collect();
    match &state {
        Some(s) if !missing.is_empty() => notes.push(format!(
            "{what} \"{}\" gives no value to {}: took 0 (within the limits)",
            s.0,
            list(&missing)
        )),
        Some(_) => {}
        None => notes.push("no SRDF group state or MJCF keyframe: the default pose is q = 0 (within the limits); edit limb.*.default to a standing pose (it is the IK start)".into()),
    }
    if let Some(s) = &state {
        notes.push(format!("default pose: {what} \"{}\"", s.0));
    }
    let frozen: BTreeMap<String, f64> = tree
        .joints
        .iter()
        .enumerate()
        .filter(|(j, joint)| joint.is_movable() && !in_limb.contains(j))
        .map(|(j, joint)| (joint.name.clone(), value(j).0))
        .collect();
    if !frozen.is_empty() {
        notes.push(format!(
            "{} movable joints belong to no limb and are frozen at their default: {}",
            frozen.len(),
            list(&frozen.keys().cloned().collect::<Vec<_>>())
        ));
    }
    let flags = placeholder_limits(tree, &in_limb);
    let sidecar = Sidecar {
        name: opt.name.to_string(),
        urdf: opt.urdf.to_string(),
        trunk: tree.links[trunk].name.clone(),
        frozen,
        joint_classes: joint_classes(&decisions),
        torque_limits: None,
        limbs: decisions
            .iter()
            .map(|d| LimbSpec {
                name: d.name.clone(),
                foot: d.foot.clone(),
                foot_offset: None,
                sole: None,
                joints: d.joints.clone(),
                default: d.default.clone(),
            })
            .collect(),
    };
    Ok(Imported {
        sidecar,
        decisions,
        notes,
        flags,
    })
}

/// Without an SRDF, the trunk: from the root down the single fixed joints (a `base_link`
/// with a fixed `trunk` under it) to the first link where the tree branches or moves.
fn trunk_below_root(tree: &Tree, root: usize) -> usize {
    let mut l = root;
    for _ in 0..tree.links.len() {
        let mut out = tree.joints.iter().filter(|j| j.parent == l);
        match (out.next(), out.next()) {
            (Some(j), None) if !j.is_movable() => l = j.child,
            _ => break,
        }
    }
    l
}

fn list(names: &[String]) -> String {
    const SHOWN: usize = 8;
    let mut s = names
        .iter()
        .take(SHOWN)
        .map(|n| format!("\"{}\"", crate::bounds::echo(n)))
        .collect::<Vec<_>>()
        .join(", ");
    if names.len() > SHOWN {
        s.push_str(&format!(" and {} more", names.len() - SHOWN));
    }
    s
}

/// A limb being imported: joint and link indices.
struct Limb {
    name: String,
    foot: usize,
    joints: Vec<usize>,
    source: String,
}

/// The joints of an SRDF group, resolved against the tree into `joints`; names that are not
/// in the URDF go to `unknown`. Subgroups are followed by a work list, each group at most once
/// (a cycle, or a group named many times, costs nothing more).
fn resolve_group(
    shape: &Shape,
    srdf: &Srdf,
    group: &str,
    joints: &mut BTreeSet<usize>,
    unknown: &mut Vec<String>,
) {
    let tree = shape.tree;
    let mut seen: BTreeSet<&str> = BTreeSet::new();
    let mut todo: Vec<&str> = vec![group];
    while let Some(group) = todo.pop() {
        if !seen.insert(group) {
            continue;
        }
        let Some(items) = srdf.groups.get(group) else {
            unknown.push(format!("group {group}"));
            continue;
        };
        for it in items {
            match it {
                GroupItem::Joint(n) => match tree.joint(n) {
                    Some(j) if tree.joints[j].is_movable() => {
                        joints.insert(j);
                    }
                    Some(_) => {}
                    None if srdf.virtual_joints.contains(n) => {}
                    None => unknown.push(n.clone()),
                },
                GroupItem::Link(n) => match tree.link(n) {
                    Some(l) => {
                        if let Some(j) = shape.topo.parent_joint[l] {
                            if tree.joints[j].is_movable() {
                                joints.insert(j);
                            }
                        }
                    }
                    None => unknown.push(format!("link {n}")),
                },
                GroupItem::Chain { base, tip } => match (tree.link(base), tree.link(tip)) {
                    (Some(b), Some(t)) => match shape.path(b, t) {
                        Some(p) => {
                            joints.extend(p.into_iter().filter(|&j| tree.joints[j].is_movable()))
                        }
                        None => unknown.push(format!("chain {base} → {tip}")),
                    },
                    _ => unknown.push(format!("chain {base} → {tip}")),
                },
                GroupItem::Group(g) => todo.push(g),
            }
        }
    }
}

fn limbs_from_srdf(
    shape: &Shape,
    srdf: &Srdf,
    notes: &mut Vec<String>,
    file: &str,
) -> Result<Vec<Limb>, ModelError> {
    let tree = shape.tree;
    if srdf.end_effectors.is_empty() {
        return Err(ModelError::new(
            file,
            "end_effector",
            "the SRDF names no <end_effector>: import without --srdf to detect the limbs, or add one <end_effector parent_link=\"FOOT\" group=\"LEG\"/> per limb",
        ));
    }
    let mut limbs = Vec::new();
    for ee in &srdf.end_effectors {
        let key = format!("end_effector.{}", crate::bounds::echo(&ee.name));
        let foot = match tree.link(&ee.parent_link) {
            Some(l) => l,
            None => {
                let guess = extended_name(tree, &ee.parent_link)
                    .map(|l| (l, "the one link whose name extends it"))
                    .or_else(|| {
                        closest_foot(shape, &ee.parent_link)
                            .map(|l| (l, "the foot-like leaf whose name is closest"))
                    });
                match guess {
                    Some((l, why)) => {
                        notes.push(format!("end effector \"{}\": its parent_link \"{}\" is not in the URDF; took \"{}\", {why}", ee.name, ee.parent_link, tree.links[l].name));
                        l
                    }
                    None => {
                        return Err(ModelError::new(
                            file,
                            &key,
                            format!("parent_link \"{}\" is not in the URDF{}; fix the SRDF or import without it", ee.parent_link, super::model::did_you_mean(&ee.parent_link, &tree.link_names())),
                        ))
                    }
                }
            }
        };
        let chain = shape.chain(foot);
        let (mut group, mut unknown) = (BTreeSet::new(), Vec::new());
        resolve_group(shape, srdf, &ee.group, &mut group, &mut unknown);
        if !unknown.is_empty() {
            notes.push(format!(
                "group \"{}\" lists {} not in the URDF: ignored",
                ee.group,
                list(&unknown)
            ));
        }
        let chain_set: BTreeSet<usize> = chain.iter().copied().collect();
        // Joints the URDF lacks are a shared SRDF's (Solo-8's), harmless when the rest of the
        // group is the chain; otherwise the SRDF is for another robot, or wrong.
        let unknown_joints: Vec<String> = unknown
            .iter()
            .filter(|u| !u.contains(' '))
            .cloned()
            .collect();
        if !unknown_joints.is_empty() && group != chain_set {
            return Err(ModelError::new(
                file,
                &format!("group.{}", crate::bounds::echo(&ee.group)),
                format!(
                    "lists {} that the URDF does not have, and its other joints are not the chain to \"{}\": is the SRDF for this URDF? Fix the group's joint names",
                    list(&unknown_joints),
                    tree.links[foot].name
                ),
            ));
        }
        let names = |js: &mut dyn Iterator<Item = usize>| -> Vec<String> {
            js.map(|j| tree.joints[j].name.clone()).collect()
        };
        let joints: Vec<usize> = if group == chain_set {
            chain.clone()
        } else if !group.is_empty() && group.is_subset(&chain_set) {
            let rest: Vec<usize> = chain
                .iter()
                .copied()
                .filter(|j| !group.contains(j))
                .collect();
            notes.push(format!("end effector \"{}\": the chain from the trunk to \"{}\" also passes {}, which group \"{}\" leaves out: they belong to no limb", ee.name, tree.links[foot].name, list(&names(&mut rest.into_iter())), ee.group));
            chain
                .iter()
                .copied()
                .filter(|j| group.contains(j))
                .collect()
        } else {
            let other = if group.is_empty() {
                "no joint of the URDF".to_string()
            } else {
                list(&names(&mut group.iter().copied()))
            };
            notes.push(format!("end effector \"{}\": group \"{}\" gives {other}, but the chain from the trunk to its parent link \"{}\" is {}: took the chain (the parent link decides)", ee.name, ee.group, tree.links[foot].name, list(&names(&mut chain.iter().copied()))));
            chain.clone()
        };
        if joints.is_empty() {
            return Err(ModelError::new(
                file,
                &key,
                format!(
                    "\"{}\" is not moved by any joint from the trunk: not a limb",
                    tree.links[foot].name
                ),
            ));
        }
        if let Some(other) = limbs.iter().find(|l: &&Limb| l.foot == foot) {
            return Err(ModelError::new(
                file,
                &key,
                format!(
                    "the foot \"{}\" is also end effector \"{}\"'s; give each limb its own foot",
                    tree.links[foot].name, other.source
                ),
            ));
        }
        limbs.push(Limb {
            name: ee.name.clone(),
            foot,
            joints,
            source: format!("end effector \"{}\"", ee.name),
        });
    }
    Ok(limbs)
}

/// Without an SRDF: one limb per chain from the trunk to a leaf with two or more movable
/// joints (see the module doc).
fn detect_limbs(shape: &Shape, notes: &mut Vec<String>) -> Vec<Limb> {
    let tree = shape.tree;
    // Leaves grouped by the last movable joint of their chain.
    let mut by_end: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
    let mut chains: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
    for l in 0..tree.links.len() {
        if !shape.is_leaf(l) || l == shape.trunk {
            continue;
        }
        let c = shape.chain(l);
        if c.len() >= 2 {
            let end = *c.last().expect("two joints");
            by_end.entry(end).or_default().push(l);
            chains.insert(end, c);
        }
    }
    // A chain that is part of a longer one ends at a side branch (a sensor), not a foot.
    let ends: Vec<usize> = by_end.keys().copied().collect();
    let mut limbs = Vec::new();
    for end in ends {
        let c = &chains[&end];
        let inside_longer = chains
            .values()
            .any(|o| o.len() > c.len() && o[..c.len()] == c[..]);
        if inside_longer {
            continue;
        }
        let leaves = &by_end[&end];
        let foot = *leaves
            .iter()
            .min_by(|&&a, &&b| {
                let key = |l: usize| (!says_foot(&tree.links[l].name), shape.position(l)[2]);
                let (ka, kb) = (key(a), key(b));
                ka.0.cmp(&kb.0)
                    .then(ka.1.total_cmp(&kb.1))
                    .then(tree.links[a].name.cmp(&tree.links[b].name))
            })
            .expect("a leaf");
        if leaves.len() > 1 {
            let others: Vec<String> = leaves
                .iter()
                .filter(|&&l| l != foot)
                .map(|&l| tree.links[l].name.clone())
                .collect();
            notes.push(format!(
                "the chain to \"{}\" also ends at {}: took \"{}\" as the foot (its name, then the lowest)",
                tree.links[foot].name,
                list(&others),
                tree.links[foot].name
            ));
        }
        limbs.push(Limb {
            name: tree.links[foot].name.clone(),
            foot,
            joints: c.clone(),
            source: "detected".into(),
        });
    }
    // Feet first in the table, from the front left.
    limbs.sort_by(|a, b| {
        let (pa, pb) = (shape.position(a.foot), shape.position(b.foot));
        pb[0].total_cmp(&pa[0]).then(pb[1].total_cmp(&pa[1]))
    });
    limbs
}

/// The one link whose name is `name` with a suffix (`LeftGripperYaw` → `LeftGripperYawLink`).
fn extended_name(tree: &Tree, name: &str) -> Option<usize> {
    let mut it = (0..tree.links.len()).filter(|&l| tree.links[l].name.starts_with(name));
    match (it.next(), it.next()) {
        (Some(l), None) => Some(l),
        _ => None,
    }
}

/// The foot-like leaf whose name shares the most tokens with `name` (at least one besides
/// the foot word), if there is exactly one best.
fn closest_foot(shape: &Shape, name: &str) -> Option<usize> {
    let want: BTreeSet<String> = tokens(name).into_iter().collect();
    let mut scored: Vec<(usize, usize)> = (0..shape.tree.links.len())
        .filter(|&l| shape.is_leaf(l) && says_foot(&shape.tree.links[l].name))
        .map(|l| {
            let have: BTreeSet<String> = tokens(&shape.tree.links[l].name).into_iter().collect();
            (want.intersection(&have).count(), l)
        })
        .filter(|(s, _)| *s >= 1)
        .collect();
    scored.sort_by_key(|s| std::cmp::Reverse(s.0));
    match scored.as_slice() {
        [(_, l)] => Some(*l),
        [(s0, l), (s1, _), ..] if s0 > s1 => Some(*l),
        _ => None,
    }
}

/// Joints that two limbs share (a waist under both arms) belong to neither: frozen.
fn drop_shared_joints(shape: &Shape, limbs: &mut [Limb], notes: &mut Vec<String>) {
    let mut count: BTreeMap<usize, usize> = BTreeMap::new();
    for l in limbs.iter() {
        for &j in &l.joints {
            *count.entry(j).or_default() += 1;
        }
    }
    let shared: Vec<usize> = count
        .iter()
        .filter(|(_, &c)| c > 1)
        .map(|(&j, _)| j)
        .collect();
    if shared.is_empty() {
        return;
    }
    for l in limbs.iter_mut() {
        l.joints.retain(|j| !shared.contains(j));
    }
    let names: Vec<String> = shared
        .iter()
        .map(|&j| shape.tree.joints[j].name.clone())
        .collect();
    notes.push(format!(
        "{} are on the chains of several limbs: they belong to no limb and are frozen",
        list(&names)
    ));
}

/// Four limbs whose first joints sit in the four quadrants of the trunk frame are named
/// `lf`, `rf`, `lh`, `rh` and put in that order.
fn name_quadruped(shape: &Shape, limbs: &mut [Limb]) {
    if limbs.len() != 4 {
        return;
    }
    let quadrant = |l: &Limb| {
        let hip = shape.tree.joints[l.joints[0]].child;
        let p = shape.position(hip);
        let name = match (p[0] > 0.0, p[1] > 0.0) {
            (true, true) => "lf",
            (true, false) => "rf",
            (false, true) => "lh",
            (false, false) => "rh",
        };
        (p[0] != 0.0 && p[1] != 0.0).then_some(name)
    };
    let names: Vec<Option<&str>> = limbs.iter().map(quadrant).collect();
    let distinct: BTreeSet<&str> = names.iter().flatten().copied().collect();
    if distinct.len() != 4 {
        return;
    }
    for (l, n) in limbs.iter_mut().zip(&names) {
        l.name = n.expect("four quadrants").to_string();
    }
    let rank = |n: &str| ["lf", "rf", "lh", "rh"].iter().position(|x| *x == n);
    limbs.sort_by_key(|l| rank(&l.name));
}

/// Classes by position along the chain, among limbs with the same number of joints, named
/// by the tokens the joints of a position share that not all positions share.
fn joint_classes(limbs: &[LimbDecision]) -> BTreeMap<String, Vec<String>> {
    let mut out: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let mut by_len: BTreeMap<usize, Vec<&LimbDecision>> = BTreeMap::new();
    for l in limbs {
        by_len.entry(l.joints.len()).or_default().push(l);
    }
    let joint_names: BTreeSet<&str> = limbs
        .iter()
        .flat_map(|l| l.joints.iter().map(String::as_str))
        .collect();
    for group in by_len.values().filter(|g| g.len() >= 2) {
        let n = group[0].joints.len();
        let common = |k: usize| -> BTreeSet<String> {
            let mut it = group
                .iter()
                .map(|l| tokens(&l.joints[k]).into_iter().collect::<BTreeSet<_>>());
            let first = it.next().unwrap_or_default();
            it.fold(first, |a, b| a.intersection(&b).cloned().collect())
        };
        let per: Vec<BTreeSet<String>> = (0..n).map(common).collect();
        let everywhere: BTreeSet<String> = per
            .iter()
            .skip(1)
            .fold(per[0].clone(), |a, b| a.intersection(b).cloned().collect());
        for (k, toks) in per.iter().enumerate() {
            // In the order the first limb's joint name has them (`shoulder_pitch`).
            let mut own: Vec<String> = tokens(&group[0].joints[k])
                .into_iter()
                .filter(|t| toks.contains(t) && !everywhere.contains(t))
                .collect();
            own.dedup();
            if own.is_empty() {
                continue;
            }
            let mut name = own.join("_");
            if name.chars().all(|c| c.is_ascii_digit() || c == '_') {
                let prefix: Vec<&str> = everywhere
                    .iter()
                    .map(String::as_str)
                    .filter(|t| *t != "joint")
                    .collect();
                name = format!(
                    "{}_{name}",
                    if prefix.is_empty() {
                        "j".to_string()
                    } else {
                        prefix.join("_")
                    }
                );
            }
            if joint_names.contains(name.as_str()) || out.contains_key(&name) {
                name = format!("{name}_{k}");
            }
            out.insert(name, group.iter().map(|l| l.joints[k].clone()).collect());
        }
    }
    out
}

/// Limits that look like placeholders, for the limb joints.
fn placeholder_limits(tree: &Tree, in_limb: &BTreeSet<usize>) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for &j in in_limb {
        let joint = &tree.joints[j];
        if joint.effort <= 0.0 {
            out.push((
                joint.name.clone(),
                "effort 0: no torque limit (unlimited)".into(),
            ));
        } else if joint.effort >= 1000.0 {
            out.push((
                joint.name.clone(),
                format!("effort {} ≥ 1000: a placeholder?", joint.effort),
            ));
        }
        if joint.kind != TreeJointKind::Continuous && (joint.lower <= -10.0 || joint.upper >= 10.0)
        {
            out.push((
                joint.name.clone(),
                format!("range [{}, {}]: a placeholder?", joint.lower, joint.upper),
            ));
        } else if joint.kind != TreeJointKind::Continuous && joint.lower >= joint.upper {
            out.push((
                joint.name.clone(),
                format!("range [{}, {}] is empty", joint.lower, joint.upper),
            ));
        }
    }
    out
}
