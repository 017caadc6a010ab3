//! Layer 9 (io, edge) — may use: everything below, `std::fs`.
//!
//! Files in: [`FileModels`] resolves a problem's `"model"` to a shipped model by name, or reads
//! a model sidecar from a path (its URDF relative to it).

use crate::eval::{model_error, InputError, ModelSource, ShippedModels};
use crate::robot::{shipped, ModelDescription, Sidecar};
use std::path::{Path, PathBuf};

/// Shipped models by name; anything else is a path to a `model.toml`, relative to `base`.
pub struct FileModels {
    pub base: PathBuf,
}

impl ModelSource for FileModels {
    fn describe(&self, name: &str) -> Result<ModelDescription, InputError> {
        if shipped::names().contains(&name) {
            return ShippedModels.describe(name);
        }
        let path = self.base.join(name);
        if !(name.ends_with(".toml") || path.is_file()) {
            return ShippedModels.describe(name);
        }
        let shown = path.display().to_string();
        let side_text = std::fs::read_to_string(&path).map_err(|e| {
            InputError::new(
                "model",
                format!("cannot read the model sidecar {shown}: {e}"),
            )
        })?;
        let side = Sidecar::parse(&side_text, &shown).map_err(model_error)?;
        let urdf_path = path.parent().unwrap_or(Path::new(".")).join(&side.urdf);
        let urdf = std::fs::read_to_string(&urdf_path).map_err(|e| {
            InputError::new(
                "model",
                format!(
                    "{shown}: urdf: cannot read {}: {e}; the path is relative to the sidecar",
                    urdf_path.display()
                ),
            )
        })?;
        ModelDescription::parse(&side_text, &urdf, &shown).map_err(model_error)
    }
}
