//! Layer 4 (robot) — may use: bounds, roxmltree.
//!
//! The parts of an SRDF (Semantic Robot Description Format, the convention of MoveIt,
//! Pinocchio and example-robot-data) that a model import reads: groups, end effectors,
//! group states and the virtual joint ([`Srdf::parse`]).

use super::xml::parse_xml;
use super::ModelError;
use std::collections::BTreeMap;

/// One entry of an SRDF `<group>`.
#[derive(Clone, Debug, PartialEq)]
pub enum GroupItem {
    Joint(String),
    Link(String),
    Chain { base: String, tip: String },
    Group(String),
}

#[derive(Clone, Debug, PartialEq)]
pub struct EndEffector {
    pub name: String,
    pub parent_link: String,
    pub group: String,
}

#[derive(Clone, Debug, PartialEq)]
pub struct GroupState {
    pub name: String,
    pub group: String,
    /// Joint name → its values (one for a revolute or prismatic joint).
    pub joints: BTreeMap<String, Vec<f64>>,
}

/// What an import reads of an SRDF.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Srdf {
    pub groups: BTreeMap<String, Vec<GroupItem>>,
    /// In file order.
    pub end_effectors: Vec<EndEffector>,
    /// In file order.
    pub group_states: Vec<GroupState>,
    /// The `child_link` of the first `<virtual_joint>` (the floating base).
    pub virtual_child: Option<String>,
    /// The virtual joints' names (group states give them values; they are not URDF joints).
    pub virtual_joints: Vec<String>,
}

impl Srdf {
    /// Parses an SRDF; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<Srdf, ModelError> {
        let doc = parse_xml(text, file)?;
        let root = doc.root_element();
        if root.tag_name().name() != "robot" {
            return Err(ModelError::new(
                file,
                root.tag_name().name(),
                "the root element of an SRDF is <robot>; is this an SRDF file?",
            ));
        }
        let line = |n: roxmltree::Node| doc.text_pos_at(n.range().start).row as usize;
        let attr = |n: roxmltree::Node, a: &str| -> Result<String, ModelError> {
            n.attribute(a).map(str::to_string).ok_or_else(|| {
                ModelError::new(
                    file,
                    n.tag_name().name(),
                    format!(
                        "<{}> without its {a} attribute; add it",
                        n.tag_name().name()
                    ),
                )
                .with_span(Some(line(n)))
            })
        };
        let mut s = Srdf::default();
        for n in root.children().filter(|n| n.is_element()) {
            match n.tag_name().name() {
                "group" => {
                    let mut items = Vec::new();
                    for c in n.children().filter(|c| c.is_element()) {
                        items.push(match c.tag_name().name() {
                            "joint" => GroupItem::Joint(attr(c, "name")?),
                            "link" => GroupItem::Link(attr(c, "name")?),
                            "group" => GroupItem::Group(attr(c, "name")?),
                            "chain" => GroupItem::Chain {
                                base: attr(c, "base_link")?,
                                tip: attr(c, "tip_link")?,
                            },
                            _ => continue,
                        });
                    }
                    s.groups.insert(attr(n, "name")?, items);
                }
                "end_effector" => s.end_effectors.push(EndEffector {
                    name: attr(n, "name")?,
                    parent_link: attr(n, "parent_link")?,
                    group: attr(n, "group")?,
                }),
                "group_state" => {
                    let mut joints = BTreeMap::new();
                    for c in n
                        .children()
                        .filter(|c| c.is_element() && c.has_tag_name("joint"))
                    {
                        let name = attr(c, "name")?;
                        let values = attr(c, "value")?
                            .split_whitespace()
                            .map(|v| v.parse::<f64>().ok().filter(|x| x.is_finite()))
                            .collect::<Option<Vec<f64>>>()
                            .ok_or_else(|| {
                                ModelError::new(
                                    file,
                                    &format!("group_state.{}", crate::bounds::echo(&name)),
                                    "the value is not a list of finite numbers; fix it",
                                )
                                .with_span(Some(line(c)))
                            })?;
                        joints.insert(name, values);
                    }
                    s.group_states.push(GroupState {
                        name: attr(n, "name")?,
                        group: n.attribute("group").unwrap_or("").to_string(),
                        joints,
                    });
                }
                "virtual_joint" => {
                    s.virtual_joints.push(attr(n, "name")?);
                    if s.virtual_child.is_none() {
                        s.virtual_child = Some(attr(n, "child_link")?);
                    }
                }
                _ => {}
            }
        }
        Ok(s)
    }

    /// The group state an import takes the default pose from: `standing`, else
    /// `half_sitting`, else the first.
    pub(crate) fn default_state(&self) -> Option<&GroupState> {
        ["standing", "half_sitting"]
            .iter()
            .find_map(|n| self.group_states.iter().find(|g| g.name == *n))
            .or(self.group_states.first())
    }
}
