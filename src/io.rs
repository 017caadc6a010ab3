//! Layer 9 (io, edge) — may use: everything below, `std::fs`.
//!
//! Files in: [`read_text`] reads a job, problem or model file (bounded, UTF-8, a byte-order
//! mark dropped); [`FileModels`] resolves a problem's `"model"` to a shipped model by name, or
//! reads a model sidecar from a path (a `model.toml` or the folder holding one; its URDF
//! relative to it); [`write_new_folder`] writes an imported model, all or nothing.

use crate::analysis::{model_error, InputError, ModelSource, ShippedModels};
use crate::robot::{shipped, ModelDescription, ModelError, Sidecar};
use std::path::{Path, PathBuf};

/// A file that cannot be read as the text it should be.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {message}", crate::bounds::echo(path))]
pub struct FileError {
    pub path: String,
    pub message: String,
}

/// Reads a text file the user gave (`what` says which, for messages): a regular file of at
/// most [`crate::bounds::MAX_FILE_BYTES`], UTF-8, a leading byte-order mark dropped.
pub fn read_text(path: &Path, what: &str) -> Result<String, FileError> {
    use crate::bounds::MAX_FILE_BYTES;
    let fail = |message: String| FileError {
        path: path.display().to_string(),
        message,
    };
    let meta = std::fs::metadata(path).map_err(|e| fail(format!("cannot read the {what}: {e}")))?;
    if !meta.is_file() {
        return Err(fail(format!("the {what} is not a regular file")));
    }
    if meta.len() > MAX_FILE_BYTES {
        return Err(fail(format!(
            "the {what} has {} bytes, more than {MAX_FILE_BYTES}; is it the right file?",
            meta.len()
        )));
    }
    let bytes = std::fs::read(path).map_err(|e| fail(format!("cannot read the {what}: {e}")))?;
    let text = String::from_utf8(bytes).map_err(|e| {
        fail(format!(
            "the {what} is not UTF-8 text (invalid byte at offset {})",
            e.utf8_error().valid_up_to()
        ))
    })?;
    Ok(match text.strip_prefix('\u{feff}') {
        Some(t) => t.to_string(),
        None => text,
    })
}

/// Shipped models by name; anything else is a path to a `model.toml` or to the folder that
/// holds one, relative to `base`.
pub struct FileModels {
    pub base: PathBuf,
}

impl ModelSource for FileModels {
    fn describe(&self, name: &str) -> Result<ModelDescription, InputError> {
        if shipped::names().contains(&name) {
            return ShippedModels.describe(name);
        }
        let mut path = self.base.join(name);
        if path.is_dir() {
            if !path.join("model.toml").is_file() {
                return Err(InputError::new(
                    "model",
                    format!(
                        "{}: the folder has no model.toml; import a description into it with `legfeas model import` or give the model folder itself",
                        path.display()
                    ),
                ));
            }
            path = path.join("model.toml");
        }
        let looks_like_path = name.contains('/') || name.contains('\\') || name.starts_with('.');
        if !path.exists() && (looks_like_path || name.ends_with(".toml")) {
            return Err(InputError::new(
                "model",
                format!(
                    "no model at {} (\"{}\" is resolved relative to {}); give the path of a model folder or its model.toml, or a shipped name: {:?}",
                    path.display(),
                    crate::bounds::echo(name),
                    if self.base.as_os_str().is_empty() {
                        "the working directory".to_string()
                    } else {
                        format!("{}, the folder of the file that names it", self.base.display())
                    },
                    shipped::names()
                ),
            ));
        }
        if !(name.ends_with(".toml") || path.is_file()) {
            return ShippedModels.describe(name);
        }
        let shown = path.display().to_string();
        let side_text = read_text(&path, "model sidecar")
            .map_err(|e| InputError::new("model", e.to_string()))?;
        let side = Sidecar::parse(&side_text, &shown).map_err(model_error)?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let desc_path = dir.join(&side.urdf);
        let desc = read_text(&desc_path, "robot description").map_err(|e| {
            InputError::new(
                "model",
                format!("{shown}: description: {e}; the path is relative to the sidecar"),
            )
        })?;
        let include = includes_in(desc_path.parent().unwrap_or(dir));
        ModelDescription::parse_with(&side_text, &desc, &shown, &include).map_err(model_error)
    }
}

/// Writes a new folder `parent/name` holding `files` (name, bytes), all or nothing: the
/// files go into a hidden sibling first, each synced, and the sibling is renamed into place
/// only if `parent/name` does not exist yet (an existing folder is never touched).
pub fn write_new_folder(
    parent: &Path,
    name: &str,
    files: &[(&str, &[u8])],
) -> Result<PathBuf, FileError> {
    use std::io::Write;
    let target = parent.join(name);
    let fail = |p: &Path, message: String| FileError {
        path: p.display().to_string(),
        message,
    };
    if target.exists() {
        return Err(fail(
            &target,
            "exists already: it is left as it is; remove it or give another --out or --name".into(),
        ));
    }
    std::fs::create_dir_all(parent)
        .map_err(|e| fail(parent, format!("cannot create the folder: {e}")))?;
    let tmp = parent.join(format!(".{name}.partial-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    std::fs::create_dir(&tmp).map_err(|e| fail(&tmp, format!("cannot create: {e}")))?;
    let written = (|| -> std::io::Result<()> {
        for (f, bytes) in files {
            // An MJCF's includes keep their relative paths (checked by `includes_in`).
            if let Some(dir) = Path::new(f).parent() {
                std::fs::create_dir_all(tmp.join(dir))?;
            }
            let mut out = std::fs::File::create(tmp.join(f))?;
            out.write_all(bytes)?;
            out.sync_all()?;
        }
        Ok(())
    })();
    if let Err(e) = written {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(fail(&tmp, format!("cannot write: {e}")));
    }
    // `rename` onto an existing non-empty folder fails, so a folder filled meanwhile is not
    // replaced either (an empty one, holding nothing, may be).
    if let Err(e) = std::fs::rename(&tmp, &target) {
        let _ = std::fs::remove_dir_all(&tmp);
        return Err(fail(&target, format!("cannot create: {e}")));
    }
    if let Ok(d) = std::fs::File::open(parent) {
        let _ = d.sync_all();
    }
    Ok(target)
}

/// The reader of an MJCF's `<include file>`s: relative paths inside `dir` only (no absolute
/// path, no `..`, no link that leads out), each file bounded like every input file.
pub fn includes_in(dir: &Path) -> impl Fn(&str) -> Result<(String, String), ModelError> + '_ {
    move |f: &str| {
        let p = Path::new(f);
        let refuse = |why: &str| {
            ModelError::new(
                &dir.join(f).display().to_string(),
                "include",
                format!("{why}: an include must be a relative path inside the model's folder"),
            )
        };
        if p.is_absolute()
            || p.components().any(|c| {
                !matches!(
                    c,
                    std::path::Component::Normal(_) | std::path::Component::CurDir
                )
            })
        {
            return Err(refuse("the path leaves the model's folder"));
        }
        let full = dir.join(p);
        let inside = match (full.canonicalize(), dir.canonicalize()) {
            (Ok(a), Ok(b)) => a.starts_with(b),
            _ => return Err(refuse("the file does not exist")),
        };
        if !inside {
            return Err(refuse("the path leads out of the model's folder"));
        }
        let shown = full.display().to_string();
        let text = read_text(&full, "included MJCF")
            .map_err(|e| ModelError::new(&shown, "include", e.message))?;
        Ok((shown, text))
    }
}
