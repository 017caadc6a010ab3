//! Layer 7 (job) — may use: everything below, serde, toml.
//!
//! Job files (TOML, `schema_version = 1`) and their plans: [`spec`] mirrors the file,
//! [`plan::resolve`] validates it against the model and applies every default, giving a
//! [`plan::Plan`]: the task grid (design axes × stance variations × samples for region jobs,
//! parameter axes × stance times for limit-cycle jobs), its chunks and shards, the analyses
//! with their settings, and the fingerprints that resume uses. Pure: it takes text and a
//! [`crate::analysis::ModelSource`], reads no files. It does not use `eval`: both are front
//! ends over [`crate::analysis`].

pub mod plan;
pub mod spec;

pub use plan::{resolve, Plan, TaskParams};

/// Bad job input: the file, the key (a TOML path) and what to do about it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}{}: {message}", if key.is_empty() { String::new() } else { format!(": {}", crate::bounds::echo(key)) })]
pub struct JobError {
    pub file: String,
    pub key: String,
    pub message: String,
}
