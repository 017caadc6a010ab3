//! Layer 4 (robot) — may use: math, bounds, lp, geometry, feasibility, roxmltree, toml, serde.
//!
//! Robot models: a description read into a format-neutral kinematic tree ([`tree`]; URDF by
//! [`urdf`], MJCF by [`mjcf`], both behind the guards of [`xml`]; [`read_description`] tells
//! them apart), built with its sidecar ([`model`]) into the immutable [`RobotModel`] in named
//! steps ([`build`]); the import that writes a sidecar ([`import`], with [`srdf`]); design
//! overrides ([`overrides`]); kinematics per limb — forward kinematics, contact Jacobians,
//! gravity torques, whole-body CoM, inverse kinematics ([`kinematics`]) — and model-based
//! stances: trunk pose and footholds → IK → Jacobians, gravity torques and limits (a sole's
//! corners sharing their limb's torques) → a [`crate::feasibility::Stance`] ([`stance`]).
//! The shipped models are compiled in ([`shipped`]); this module reads no files.

pub mod build;
pub mod import;
pub mod kinematics;
pub mod mjcf;
pub mod model;
pub mod overrides;
pub mod shipped;
pub mod srdf;
pub mod stance;
pub mod tree;
pub mod urdf;
pub mod xml;

pub use kinematics::{IkOutcome, IkStatus, LimbKinematics};
pub use model::{JointModel, LimbModel, RobotModel, Sidecar};
pub use overrides::Overrides;

/// Bad model input: the file, the key (a TOML or override path, or `urdf`), what is wrong
/// and how to fix it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}{}{}: {message}", line.map_or(String::new(), |l| format!(":{l}")), if key.is_empty() { String::new() } else { format!(": {}", crate::bounds::echo(key)) })]
pub struct ModelError {
    pub file: String,
    pub key: String,
    pub message: String,
    pub line: Option<usize>,
}

impl ModelError {
    pub fn new(file: &str, key: &str, message: impl Into<String>) -> Self {
        ModelError {
            file: file.to_string(),
            key: key.to_string(),
            message: message.into(),
            line: None,
        }
    }
    pub(crate) fn with_span(mut self, line: Option<usize>) -> Self {
        self.line = line;
        self
    }
}

/// A parsed model description: the sidecar and the URDF, from which model variants (design
/// overrides) are built without parsing again.
#[derive(Clone, Debug)]
pub struct ModelDescription {
    pub sidecar: Sidecar,
    /// The description's kinematic tree.
    pub tree: tree::Tree,
    /// The sidecar's file name, for errors.
    pub file: String,
    /// SHA-256 (hex) of the sidecar and URDF texts: identifies the model in outputs.
    pub hash: String,
}

/// Resolves an MJCF `<include file>`: its shown name and text. The file-reading edge keeps
/// the path inside the model's folder.
pub type Include<'a> = &'a dyn Fn(&str) -> Result<(String, String), ModelError>;

/// For descriptions that cannot include files (the compiled-in models).
pub fn no_includes(path: &str) -> Result<(String, String), ModelError> {
    Err(ModelError::new(
        path,
        "include",
        "includes are read only from a model folder on disk",
    ))
}

/// A description read into its tree, with what the format adds.
#[derive(Clone, Debug)]
pub struct Described {
    /// The robot's name in the description.
    pub name: String,
    pub tree: tree::Tree,
    /// MJCF: the joint positions of its keyframe (`home`, else the first), by joint name.
    pub keyframe: Option<mjcf::Keyframe>,
    /// What the parser assumed (MJCF bodies without an inertial, …).
    pub notes: Vec<String>,
}

/// Reads a robot description, URDF or MJCF (told apart by the root element, `<robot>` or
/// `<mujoco>`). `desc_file` names it in errors about its text, `file` the sidecar in errors
/// about the structure a model needs.
pub fn read_description(
    text: &str,
    desc_file: &str,
    file: &str,
    include: Include,
) -> Result<Described, ModelError> {
    if root_name(text) == "mujoco" {
        let m = mjcf::parse(text, desc_file, include)?;
        Ok(Described {
            keyframe: m.keyframe(desc_file)?,
            name: m.name,
            tree: m.tree,
            notes: m.notes,
        })
    } else {
        let u = urdf::parse(text, desc_file, file)?;
        Ok(Described {
            name: u.name,
            tree: u.tree,
            keyframe: None,
            notes: Vec::new(),
        })
    }
}

/// The local name of the document's root element, read without parsing the document (the
/// parser it selects parses it in full and reports its errors): the first tag that is not a
/// declaration, a processing instruction, a document type or a comment.
fn root_name(text: &str) -> &str {
    let mut rest = text;
    while let Some(i) = rest.find('<') {
        rest = &rest[i + 1..];
        if let Some(comment) = rest.strip_prefix("!--") {
            let Some(end) = comment.find("-->") else {
                return "";
            };
            rest = &comment[end + 3..];
            continue;
        }
        if rest.starts_with(['?', '!']) {
            continue;
        }
        let end = rest
            .find(|c: char| c.is_whitespace() || c == '>' || c == '/')
            .unwrap_or(rest.len());
        let name = &rest[..end];
        return name.rsplit(':').next().unwrap_or(name);
    }
    ""
}

impl ModelDescription {
    /// Parses the sidecar text and its description's text (URDF or MJCF, without includes).
    /// `file` names the sidecar in errors.
    pub fn parse(sidecar: &str, description: &str, file: &str) -> Result<Self, ModelError> {
        Self::parse_with(sidecar, description, file, &no_includes)
    }

    /// [`ModelDescription::parse`] with an MJCF's includes read by `include`; the hash
    /// covers every file read.
    pub fn parse_with(
        sidecar: &str,
        description: &str,
        file: &str,
        include: Include,
    ) -> Result<Self, ModelError> {
        use sha2::{Digest, Sha256};
        let side = Sidecar::parse(sidecar, file)?;
        side.check_numbers(file)?;
        let read = std::cell::RefCell::new(Vec::new());
        let recording = |p: &str| {
            let r = include(p)?;
            read.borrow_mut().push(r.1.clone());
            Ok(r)
        };
        let tree = read_description(description, &side.urdf, file, &recording)?.tree;
        let mut h = Sha256::new();
        h.update(sidecar.as_bytes());
        h.update([0u8]);
        h.update(description.as_bytes());
        for t in read.borrow().iter() {
            h.update([0u8]);
            h.update(t.as_bytes());
        }
        let hash = h.finalize().iter().map(|b| format!("{b:02x}")).collect();
        Ok(ModelDescription {
            sidecar: side,
            tree,
            file: file.to_string(),
            hash,
        })
    }

    /// Builds the model with design overrides.
    pub fn build(&self, overrides: &Overrides) -> Result<RobotModel, ModelError> {
        build::build(&self.tree, &self.sidecar, overrides, &self.file)
    }
}

/// Builds a model from the sidecar text and the URDF text. `file` names the sidecar in
/// errors.
pub fn load_model(
    sidecar: &str,
    urdf: &str,
    overrides: &Overrides,
    file: &str,
) -> Result<RobotModel, ModelError> {
    ModelDescription::parse(sidecar, urdf, file)?.build(overrides)
}

#[cfg(test)]
mod tests {
    use super::root_name;

    #[test]
    fn the_root_element_is_found_past_declarations_and_comments() {
        assert_eq!(root_name("<robot name=\"a\"/>"), "robot");
        assert_eq!(
            root_name("\u{feff}<?xml version=\"1.0\"?>\n<!-- <robot> --><!DOCTYPE m>\n<mujoco model=\"x\">"),
            "mujoco"
        );
        assert_eq!(root_name("<x:mujoco xmlns:x=\"u\">"), "mujoco");
        assert_eq!(root_name("<mujoco>"), "mujoco");
        assert_eq!(root_name("<!-- unterminated <mujoco>"), "");
        assert_eq!(root_name("no tags"), "");
    }
}
