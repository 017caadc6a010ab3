//! Layer 7 (job) — the job file (TOML) mirrored one to one: `deny_unknown_fields`,
//! `Option` for optional keys. Only [`super::plan::resolve`] applies defaults.

use crate::robot::Overrides;
use serde::Deserialize;
use std::collections::BTreeMap;

/// The schema version this engine reads.
pub(crate) const JOB_SCHEMA_VERSION: u32 = 1;

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JobSpec {
    pub schema_version: u32,
    pub name: Option<String>,
    pub output: Option<String>,
    pub seed: Option<u64>,
    pub model: Option<ModelSpec>,
    pub stance: Option<StanceSpec>,
    /// Limit-cycle jobs instead of `model` and `stance`.
    pub cycle: Option<CycleJobSpec>,
    #[serde(default)]
    pub axes: BTreeMap<String, toml::Value>,
    #[serde(default)]
    pub points: Vec<BTreeMap<String, toml::Value>>,
    pub samples: Option<SamplesSpec>,
    /// The `[[analysis]]` tables, each `kind` and the kind's settings: validated by the
    /// registry of kinds ([`crate::analysis::registry`]).
    #[serde(rename = "analysis", default)]
    pub analyses: Vec<toml::Value>,
    pub run: Option<RunSpec>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    pub name: String,
    pub overrides: Option<Overrides>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StanceSpec {
    pub trunk_position: [f64; 3],
    pub trunk_rpy: Option<[f64; 3]>,
    pub legs: Vec<String>,
    pub feet: BTreeMap<String, [f64; 3]>,
    pub mu: f64,
    pub friction: Option<String>,
    pub friction_edges: Option<usize>,
    pub payload_kg: Option<f64>,
    pub payload_position: Option<[f64; 3]>,
    pub terrain_roll: Option<f64>,
    pub terrain_pitch: Option<f64>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CycleJobSpec {
    pub stance_times: Vec<f64>,
    pub parameters: Option<crate::analysis::cycle::ParametersSpec>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SamplesSpec {
    pub n: usize,
    /// `"uniform"` (default) or `"cvt"`.
    pub method: Option<String>,
    /// Legacy: trunk offsets (m) added to the task's trunk x and y.
    pub x: Option<[f64; 2]>,
    pub y: Option<[f64; 2]>,
    /// Stance dimensions (named as the axes' parameters) and their `[low, high]` ranges,
    /// sorted by name (the order of a sample's coordinates).
    #[serde(default, deserialize_with = "ordered_ranges")]
    pub ranges: Option<Ranges>,
    /// Lloyd iterations of a CVT.
    pub iterations: Option<usize>,
    /// Adaptive: refinement rounds after the first, samples per round, and what decides
    /// (`"feasible"` or `"status"`).
    pub rounds: Option<usize>,
    pub per_round: Option<usize>,
    pub criterion: Option<String>,
    /// Adaptive, criterion `"margin"`: the margin difference (m) that makes two samples
    /// disagree.
    pub tolerance: Option<f64>,
    pub seed: Option<u64>,
}

/// Sampled dimensions and their `[low, high]` ranges.
pub type Ranges = Vec<(String, [f64; 2])>;

/// The `[samples.ranges]` table as a list sorted by key.
fn ordered_ranges<'de, D>(d: D) -> Result<Option<Ranges>, D::Error>
where
    D: serde::Deserializer<'de>,
{
    let m: std::collections::BTreeMap<String, [f64; 2]> = serde::Deserialize::deserialize(d)?;
    Ok(Some(m.into_iter().collect()))
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSpec {
    pub chunk_size: Option<usize>,
    pub max_tasks: Option<u64>,
    pub max_failed_fraction: Option<f64>,
}
