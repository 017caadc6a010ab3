//! Layer 4 (robot). Design overrides (SPEC §2.4): what a design study varies on a model.
//!
//! * `torque_scale` — joint or class name → factor on both torque limits;
//! * `torque_max`, `torque_min` — joint or class name → limit (N·m), set;
//! * `link_scale` — joint or class name → factor on that joint's origin offset (the link
//!   leading to the joint gets longer or shorter; a fixed foot joint scales the shank);
//! * `mass_scale` — link name → factor on its mass.
//!
//! Set limits apply before scales. Every name is checked against the model; an unknown one is
//! an error naming the closest match. A payload is not an override of the model but part of
//! the stance ([`super::stance`]).

use super::model::{did_you_mean, RobotModel};
use super::tree::Tree;
use super::ModelError;
use serde::Deserialize;
use std::collections::BTreeMap;

#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Overrides {
    #[serde(default)]
    pub torque_scale: BTreeMap<String, f64>,
    #[serde(default)]
    pub torque_max: BTreeMap<String, f64>,
    #[serde(default)]
    pub torque_min: BTreeMap<String, f64>,
    #[serde(default)]
    pub link_scale: BTreeMap<String, f64>,
    #[serde(default)]
    pub mass_scale: BTreeMap<String, f64>,
}

fn check_factor(file: &str, key: &str, v: f64) -> Result<(), ModelError> {
    crate::bounds::FACTOR
        .check(v)
        .map_err(|m| ModelError::new(file, key, format!("factor {m}")))
}

fn check_torque(file: &str, key: &str, v: f64) -> Result<(), ModelError> {
    crate::bounds::TORQUE
        .check(v)
        .map_err(|m| ModelError::new(file, key, format!("torque {m}")))
}

impl Overrides {
    pub fn is_empty(&self) -> bool {
        *self == Overrides::default()
    }

    /// Geometry and mass overrides, on the description's tree before the model is built;
    /// `classes` are the sidecar's joint classes.
    pub(crate) fn apply_to_tree(
        &self,
        tree: &mut Tree,
        classes: &BTreeMap<String, Vec<String>>,
        file: &str,
    ) -> Result<(), ModelError> {
        let joints = tree.joint_names();
        let links = tree.link_names();
        for (k, v) in &self.link_scale {
            let key = format!("overrides.link_scale.{k}");
            check_factor(file, &key, *v)?;
            let names = match classes.get(k) {
                Some(c) => c.clone(),
                None if joints.contains(k) => vec![k.clone()],
                None => {
                    let mut all = joints.clone();
                    all.extend(classes.keys().cloned());
                    return Err(ModelError::new(
                        file,
                        &key,
                        format!(
                            "no joint or joint class \"{}\"{}",
                            crate::bounds::echo(k),
                            did_you_mean(k, &all)
                        ),
                    ));
                }
            };
            for j in tree.joints.iter_mut().filter(|j| names.contains(&j.name)) {
                j.origin.translation.vector *= *v;
            }
        }
        for (k, v) in &self.mass_scale {
            let key = format!("overrides.mass_scale.{k}");
            check_factor(file, &key, *v)?;
            match tree.links.iter_mut().find(|l| &l.name == k) {
                Some(l) => l.mass *= v,
                None => {
                    return Err(ModelError::new(
                        file,
                        &key,
                        format!(
                            "no link \"{}\" in the URDF{}",
                            crate::bounds::echo(k),
                            did_you_mean(k, &links)
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Torque overrides, on the built model (joint or class names).
    pub(crate) fn apply_to_model(
        &self,
        model: &mut RobotModel,
        file: &str,
    ) -> Result<(), ModelError> {
        let resolve = |model: &RobotModel, table: &str, k: &str| {
            model.resolve_joints(k).ok_or_else(|| {
                let mut names = model.joint_names();
                names.extend(model.joint_classes.keys().cloned());
                ModelError::new(
                    file,
                    &format!("overrides.{table}.{k}"),
                    format!(
                        "no limb joint or joint class \"{}\"{}",
                        crate::bounds::echo(k),
                        did_you_mean(k, &names)
                    ),
                )
            })
        };
        for (k, v) in &self.torque_max {
            check_torque(file, &format!("overrides.torque_max.{k}"), *v)?;
            for jn in resolve(model, "torque_max", k)? {
                model.joint_mut(&jn).unwrap().torque_max = *v;
            }
        }
        for (k, v) in &self.torque_min {
            check_torque(file, &format!("overrides.torque_min.{k}"), *v)?;
            for jn in resolve(model, "torque_min", k)? {
                model.joint_mut(&jn).unwrap().torque_min = *v;
            }
        }
        for (k, v) in &self.torque_scale {
            check_factor(file, &format!("overrides.torque_scale.{k}"), *v)?;
            for jn in resolve(model, "torque_scale", k)? {
                let j = model.joint_mut(&jn).unwrap();
                j.torque_max *= v;
                j.torque_min *= v;
            }
        }
        Ok(())
    }
}
