//! Layer 4 (robot) — may use: math, lp, geometry, feasibility, urdf-rs, toml, serde.
//!
//! Robot models from URDF (SPEC §2.4): the immutable [`RobotModel`] built from a parsed URDF
//! and its sidecar ([`model`]), design overrides ([`overrides`]), kinematics per limb —
//! forward kinematics, contact Jacobians, gravity torques, whole-body CoM, inverse
//! kinematics ([`kinematics`]) — and model-based stances: trunk pose and footholds → IK →
//! Jacobians, gravity torques and limits → a [`crate::feasibility::Stance`] ([`stance`]).
//! The shipped models are compiled in ([`shipped`]); this module reads no files.

pub mod kinematics;
pub mod model;
pub mod overrides;
pub mod shipped;
pub mod stance;

pub use kinematics::{IkOutcome, IkStatus, LimbKinematics};
pub use model::{JointModel, LimbModel, RobotModel, Sidecar};
pub use overrides::Overrides;

/// Bad model input: the file, the key (a TOML or override path, or `urdf`), what is wrong
/// and how to fix it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}{}{}: {message}", line.map_or(String::new(), |l| format!(":{l}")), if key.is_empty() { String::new() } else { format!(": {key}") })]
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
    pub fn with_span(mut self, line: Option<usize>) -> Self {
        self.line = line;
        self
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
    let side = Sidecar::parse(sidecar, file)?;
    let robot = urdf_rs::read_from_string(urdf).map_err(|e| {
        ModelError::new(
            &side.urdf,
            "",
            format!("the URDF does not parse: {e}; check that it is a valid URDF file"),
        )
    })?;
    model::build(&robot, &side, overrides, file)
}
