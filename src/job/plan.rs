//! Layer 7 (job) — [`resolve`]: a parsed job → a validated [`Plan`] (the only place job
//! defaults are applied), and the pure task arithmetic of a plan: the task grid, its
//! mixed-radix decoding into [`TaskParams`], chunks, shards and fingerprints.
//!
//! Tasks are the product `points × axes × samples` (region jobs) or `points × axes × stance
//! times` (limit-cycle jobs) in that order, the axes sorted by key; task ids are the
//! row-major index of that product, so they are stable for a given job. Adaptive samples
//! are round-major instead ([`Plan::round_start`]): round `r`'s ids start on a chunk
//! boundary, `sample × grid` within it, so that each round can be planned from the rows of
//! the rounds before it ([`Plan::plan_round`]).
//! Chunks are contiguous id ranges of `chunk_size` tasks; shard `i` of `n` runs the
//! contiguous block of chunks `[i·C/n, (i+1)·C/n)` (of each round's chunks for adaptive
//! samples).

use super::spec::{AnalysisSpec, JobSpec, JOB_SCHEMA_VERSION};
use super::JobError;
pub use crate::analysis::Analysis;
use crate::analysis::{InputError, ModelSource};
use crate::bounds::{self, echo};
use crate::cycle::{self, BoundingParams, PARAMETER_UNITS, SCALAR_PARAMETERS};
use crate::feasibility::{ContactKind, FrictionModel};
use crate::math::*;
use crate::robot::model::did_you_mean;
use crate::robot::stance::{LimbContact, ModelStanceSpec, Payload, TrunkPose};
use crate::robot::{ModelDescription, Overrides, RobotModel};
use nalgebra::Rotation3;

/// Version of the output schema (columns, types, units). 2: the global, volume and
/// wrench-polytope analyses with the `volume_m3`, `feasibility_factor`, `cwc_factor` and
/// `wrench_vertices` columns. 3: the job-wide `[model] overrides` are columns too. 4: the
/// `sample_round` and `cell_volume` columns of `[samples]`. 5: global and volume rows hold
/// the region itself (non-convex) with `hull_area_m2`, the bounds (`area_inner_m2`,
/// `area_outer_m2`, `inner_vertices`, `outer_vertices`) and the volume's
/// (`volume_inner_m3`, `volume_outer_m3`, `hull_volume_m3`).
pub const OUTPUT_SCHEMA_VERSION: u32 = 5;
/// Default upper bound on the number of tasks of a job (a grid larger than this is almost
/// certainly a mistake).
pub const DEFAULT_MAX_TASKS: u64 = 100_000_000;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OverrideKind {
    TorqueScale,
    TorqueMax,
    TorqueMin,
    LinkScale,
    MassScale,
}

/// What an axis (or a point) sets.
#[derive(Clone, Debug, PartialEq)]
pub enum Param {
    PayloadKg,
    /// The payload's position x, y, z (m, trunk frame): absolute values.
    PayloadPosition(usize),
    Mu,
    /// Trunk x, y, z (m), roll, pitch, yaw (rad): absolute values.
    Trunk(usize),
    /// Terrain roll, pitch (rad): tilts every contact normal.
    Terrain(usize),
    /// dx, dy, dz (m) of every stance foot.
    FeetOffset(usize),
    /// dx, dy, dz (m) of one limb's foot.
    FootOffset(usize, usize),
    Override(OverrideKind, String),
    Friction,
    Legs,
    /// A scalar bounding-model parameter ([`crate::cycle::SCALAR_PARAMETERS`]).
    Cycle(usize),
}

#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Num(f64),
    Friction(FrictionModel),
    Legs(Vec<usize>),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// The key as written in the job.
    pub key: String,
    pub param: Param,
    pub values: Vec<Value>,
}

/// The nominal stance that axes and points modify.
#[derive(Clone, Debug, PartialEq)]
pub struct BaseStance {
    pub trunk: [f64; 6],
    pub legs: Vec<usize>,
    /// Foothold of each model limb (world), where the job gives one.
    pub feet: Vec<Option<Vec3>>,
    pub mu: f64,
    pub friction: FrictionModel,
    pub payload_kg: f64,
    pub payload_position: Vec3,
    pub terrain: [f64; 2],
}

/// How `[samples]` places its samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SampleMethod {
    /// Seeded uniform draws: sample `i` is a pure function of the seed and `i`, never
    /// materialised, so their number costs no memory.
    Uniform,
    /// A centroidal Voronoi tessellation of the box ([`crate::geometry::cvt`]), computed when
    /// the job is planned (the same on every shard), with each sample's cell volume.
    Cvt,
    /// A CVT first (round 0), then rounds of Voronoi refinement toward where the answer
    /// changes, each planned from the results of the rounds before ([`Adaptive`]).
    Adaptive,
}

impl SampleMethod {
    pub fn name(self) -> &'static str {
        match self {
            SampleMethod::Uniform => "uniform",
            SampleMethod::Cvt => "cvt",
            SampleMethod::Adaptive => "adaptive",
        }
    }
}

/// One sampled stance dimension: a parameter (as the axes name it) and its range, or the
/// legacy trunk offsets `x`, `y` (`param` `None`, `offset` the trunk coordinate).
#[derive(Clone, Debug, PartialEq)]
pub struct SampleDim {
    /// The key as written in the job (`trunk.x`, `feet.lf.dz`, … or `x`, `y`).
    pub key: String,
    pub param: Option<Param>,
    /// For the legacy keys: the trunk coordinate offset (0: x, 1: y).
    pub offset: Option<usize>,
    pub range: [f64; 2],
}

/// What makes two samples disagree in an adaptive job: the answer of the deciding
/// analysis's row at each grid point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Criterion {
    /// The CoM is feasible: status `ok` and `margin_m ≥ 0`.
    Feasible,
    /// The region exists: status `ok`.
    Status,
    /// The margin changes across the cell: two samples disagree where their `margin_m`
    /// differ by more than `tolerance` (m), or only one has a region.
    Margin { tolerance: f64 },
}

impl Criterion {
    pub fn name(self) -> &'static str {
        match self {
            Criterion::Feasible => "feasible",
            Criterion::Status => "status",
            Criterion::Margin { .. } => "margin",
        }
    }
    /// The answer of one row: 1 or 0 (feasible, status), or the margin (`None` without a
    /// region).
    pub fn value(self, status: &str, margin: Option<f64>) -> Option<f64> {
        let b = |x: bool| Some(if x { 1.0 } else { 0.0 });
        match self {
            Criterion::Feasible => b(status == "ok" && margin.is_some_and(|m| m >= 0.0)),
            Criterion::Status => b(status == "ok"),
            Criterion::Margin { .. } => margin.filter(|m| status == "ok" && m.is_finite()),
        }
    }
    /// Whether two samples' answers (one per grid task) disagree at some grid task.
    pub fn disagree(self, a: &[Option<f64>], b: &[Option<f64>]) -> bool {
        a.iter().zip(b).any(|(x, y)| match (self, x, y) {
            (Criterion::Margin { tolerance }, Some(x), Some(y)) => (x - y).abs() > tolerance,
            _ => x != y,
        })
    }
}

/// The refinement rounds of [`SampleMethod::Adaptive`].
#[derive(Clone, Debug, PartialEq)]
pub struct Adaptive {
    pub rounds: usize,
    pub per_round: usize,
    pub criterion: Criterion,
    /// The analysis whose rows decide (the job's first local region analysis).
    pub analysis: &'static str,
    /// Rounds 1, 2, … once planned from the results before them.
    pub planned: Vec<RoundSamples>,
}

/// The samples of one refinement round.
#[derive(Clone, Debug, PartialEq)]
pub struct RoundSamples {
    /// In the dimensions' units, row-major.
    pub points: Vec<f64>,
    /// Each sample's cell volume in the tessellation of the samples up to this round.
    pub cell_volume: Vec<f64>,
    /// The sample whose uncertain cell each sample refines.
    pub refines: Vec<u32>,
}

/// The samples of `[samples]`: `n` points of the box spanned by the dimensions' ranges.
#[derive(Clone, Debug, PartialEq)]
pub struct Samples {
    pub n: usize,
    pub method: SampleMethod,
    pub dims: Vec<SampleDim>,
    pub seed: u64,
    /// The tessellation of [`SampleMethod::Cvt`] and of round 0 of
    /// [`SampleMethod::Adaptive`] (points and cell volumes).
    pub cvt: Option<std::sync::Arc<crate::geometry::cvt::Cvt>>,
    pub adaptive: Option<Adaptive>,
}

impl Samples {
    /// Sample `i`, one value per dimension. Uniform: the draws `d·i … d·i + d − 1` of
    /// SplitMix64 from the seed, in the dimensions' order (for the legacy `x`, `y` alone,
    /// the draws `2i`, `2i + 1` as before).
    pub fn get(&self, i: usize) -> Vec<f64> {
        if let Some((r, j)) = self.refinement_index(i) {
            let d = self.dims.len();
            return self
                .adaptive
                .as_ref()
                .expect("refinement samples are adaptive")
                .planned[r - 1]
                .points[j * d..(j + 1) * d]
                .to_vec();
        }
        match &self.cvt {
            Some(c) => c.point(i).to_vec(),
            None => {
                let d = self.dims.len();
                let mut rng = SplitMix64::skipped(self.seed, (d * i) as u64);
                self.dims
                    .iter()
                    .map(|k| rng.uniform(k.range[0], k.range[1]))
                    .collect()
            }
        }
    }
    /// The volume of sample `i`'s Voronoi cell (the units of the dimensions' product), for
    /// [`SampleMethod::Cvt`].
    pub fn cell_volume(&self, i: usize) -> Option<f64> {
        match self.refinement_index(i) {
            Some((r, j)) => self
                .adaptive
                .as_ref()
                .map(|a| a.planned[r - 1].cell_volume[j]),
            None => self.cvt.as_ref().map(|c| c.cell_volume[i]),
        }
    }
    /// The round of sample `i` (0 but for the refinement rounds of adaptive samples).
    pub fn round(&self, i: usize) -> u32 {
        self.refinement_index(i).map_or(0, |(r, _)| r as u32)
    }
    /// The sample whose uncertain cell sample `i` refines (refinement samples).
    pub fn refines(&self, i: usize) -> Option<u32> {
        let (r, j) = self.refinement_index(i)?;
        self.adaptive.as_ref().map(|a| a.planned[r - 1].refines[j])
    }
    /// Round (≥ 1) and index within it of a refinement sample.
    fn refinement_index(&self, i: usize) -> Option<(usize, usize)> {
        let a = self.adaptive.as_ref()?;
        (i >= self.n).then(|| (1 + (i - self.n) / a.per_round, (i - self.n) % a.per_round))
    }
    /// The samples a round can hold (round 0: `n`; a refinement round: `per_round`).
    pub fn round_capacity(&self, r: usize) -> usize {
        match (&self.adaptive, r) {
            (_, 0) | (None, _) => self.n,
            (Some(a), _) => a.per_round,
        }
    }
    /// The samples round `r` holds once planned (`None`: not planned yet).
    pub fn round_len(&self, r: usize) -> Option<usize> {
        match (&self.adaptive, r) {
            (_, 0) | (None, _) => Some(self.n),
            (Some(a), _) => a
                .planned
                .get(r - 1)
                .map(|p| p.points.len() / self.dims.len()),
        }
    }
    /// The volume of the box of the sampled dimensions.
    pub fn box_volume(&self) -> f64 {
        self.dims.iter().map(|k| k.range[1] - k.range[0]).product()
    }
    /// Samples `ids` in the box scaled to the unit cube, row-major.
    pub fn unit_points(&self, ids: &[usize]) -> Vec<f64> {
        ids.iter()
            .flat_map(|&i| {
                self.get(i)
                    .into_iter()
                    .zip(&self.dims)
                    .map(|(x, k)| (x - k.range[0]) / (k.range[1] - k.range[0]))
            })
            .collect()
    }
    /// Points of the unit cube (row-major) in the box's units.
    pub fn box_points(&self, unit: &[f64]) -> Vec<f64> {
        unit.chunks(self.dims.len())
            .flat_map(|p| {
                p.iter()
                    .zip(&self.dims)
                    .map(|(u, k)| k.range[0] + u * (k.range[1] - k.range[0]))
            })
            .collect()
    }
    /// The ids of the samples of rounds `0..rounds` that exist (a round may hold fewer
    /// than its capacity; an unplanned one holds none).
    pub fn ids(&self, rounds: usize) -> Vec<usize> {
        (0..rounds)
            .flat_map(|q| {
                let base = self.round_base(q);
                base..base + self.round_len(q).unwrap_or(0)
            })
            .collect()
    }
    /// The id of round `r`'s first sample.
    pub fn round_base(&self, r: usize) -> usize {
        match (&self.adaptive, r) {
            (_, 0) | (None, _) => 0,
            (Some(a), _) => self.n + (r - 1) * a.per_round,
        }
    }
}

/// A set of chunk ids: one range per round.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChunkSet(pub Vec<std::ops::Range<u64>>);

impl ChunkSet {
    pub fn contains(&self, c: &u64) -> bool {
        self.0.iter().any(|r| r.contains(c))
    }
    pub fn len(&self) -> u64 {
        self.0.iter().map(|r| r.end - r.start).sum()
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    pub fn iter(&self) -> impl Iterator<Item = u64> + '_ {
        self.0.iter().flat_map(|r| r.clone())
    }
}

/// A validated job, ready to run: everything the engine needs and nothing it must default.
#[derive(Clone, Debug)]
pub struct Plan {
    pub name: String,
    pub output: String,
    pub seed: u64,
    pub job_text: String,
    /// The job in canonical JSON (sorted keys, no `output`): compared on resume.
    pub canonical: serde_json::Value,
    /// SHA-256 of the canonical job, the model hash, the engine and schema versions.
    pub fingerprint: String,
    /// The model's name and SHA-256: the robot (sidecar and URDF) or the bounding parameters.
    pub model_name: String,
    pub model_hash: String,
    pub points: Vec<Vec<(Param, Value)>>,
    pub axes: Vec<Axis>,
    /// The samples of `[samples]` (uniform, CVT or adaptive), `None` without it.
    pub samples: Option<Samples>,
    pub work: Work,
    pub chunk_size: usize,
    pub n_tasks: u64,
    pub max_failed_fraction: f64,
    /// Names of the job-specific parameter columns (override and foot-offset parameters).
    pub extra_columns: Vec<String>,
    /// Adaptive samples: the first task id of each round (the last entry the task count);
    /// empty otherwise.
    pub round_start: Vec<u64>,
    /// The parameters behind [`Plan::extra_columns`], in the same order.
    pub extra_params: Vec<Param>,
    /// What the user should know but that is not an error (a former analysis name), with
    /// the file and the key.
    pub notes: Vec<String>,
}

/// What the tasks compute.
#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)] // one per plan: boxing buys nothing
pub enum Work {
    /// Local regions of a robot model (table `regions`).
    Regions(RegionWork),
    /// Limit cycles of the bounding model (table `limit_cycles`).
    Cycles(CycleWork),
}

#[derive(Clone, Debug)]
pub struct RegionWork {
    pub model: ModelDescription,
    pub base_overrides: Overrides,
    /// The model with the base overrides (limb names, validation).
    pub base_model: RobotModel,
    pub base: BaseStance,
    pub analyses: Vec<Analysis>,
}

#[derive(Clone, Debug)]
pub struct CycleWork {
    /// The parameters before axes and points (the shipped set with `[cycle] parameters`).
    pub params: BoundingParams,
    pub stance_times: Vec<f64>,
}

/// A limit-cycle task's inputs.
#[derive(Clone, Debug, PartialEq)]
pub struct CycleTask {
    pub task_id: u64,
    pub params: BoundingParams,
    pub stance_time: f64,
}

/// A task's resolved inputs.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TaskParams {
    pub task_id: u64,
    pub trunk: [f64; 6],
    pub legs: Vec<usize>,
    pub mu: f64,
    pub friction: FrictionModel,
    pub payload_kg: f64,
    /// The payload position (trunk frame).
    pub payload_position: Vec3,
    pub terrain: [f64; 2],
    pub feet_offset: Vec<Vec3>,
    pub overrides: Overrides,
    /// Values of [`Plan::extra_columns`].
    pub extra: Vec<f64>,
    pub sample_id: Option<u32>,
    /// The sampling round (0 but for adaptive refinement samples).
    pub sample_round: Option<u32>,
    /// Adaptive refinement samples: the sample whose uncertain cell this one refines.
    pub refines: Option<u32>,
    /// The volume of the sample's Voronoi cell (`[samples]` methods `"cvt"` and `"adaptive"`).
    pub cell_volume: Option<f64>,
}

fn err(file: &str, key: &str, msg: impl Into<String>) -> JobError {
    JobError {
        file: file.to_string(),
        key: key.to_string(),
        message: msg.into(),
    }
}

fn num(file: &str, key: &str, v: &toml::Value) -> Result<f64, JobError> {
    let x = match v {
        toml::Value::Float(f) => *f,
        toml::Value::Integer(i) => *i as f64,
        other => {
            return Err(err(
                file,
                key,
                format!("expected a number, found {}", other.type_str()),
            ))
        }
    };
    if !x.is_finite() {
        return Err(err(
            file,
            key,
            format!("{x} is not finite; give a finite number"),
        ));
    }
    Ok(x)
}

/// Checks values against their physical range under `key` (`key[i]` for a list).
fn check(file: &str, key: &str, xs: &[f64], r: &bounds::Range) -> Result<(), JobError> {
    r.check_all(xs).map_err(|(i, m)| {
        let at = if xs.len() > 1 {
            format!("{key}[{i}]")
        } else {
            key.to_string()
        };
        err(file, &at, m)
    })
}

/// A friction model under the job's keys: `key` for the model, `edges_key` for the edges.
fn friction_of(
    file: &str,
    key: &str,
    edges_key: &str,
    name: &str,
    edges: Option<usize>,
) -> Result<FrictionModel, JobError> {
    crate::analysis::friction(Some(name), edges).map_err(|e: InputError| {
        err(
            file,
            if e.path == "edges" { edges_key } else { key },
            e.message,
        )
    })
}

/// Columns of the trunk pose and the terrain tilt (shared with the output schema).
pub const TRUNK_COLUMNS: [&str; 6] = [
    "trunk_x_m",
    "trunk_y_m",
    "trunk_z_m",
    "trunk_roll_rad",
    "trunk_pitch_rad",
    "trunk_yaw_rad",
];
/// The dataset table (folder) of a region job's rows, and of a limit-cycle job's.
pub const REGIONS_TABLE: &str = "regions";
pub const CYCLES_TABLE: &str = "limit_cycles";

pub const TERRAIN_COLUMNS: [&str; 2] = ["terrain_roll_rad", "terrain_pitch_rad"];

/// The column name of a parameter (units in the name).
pub fn column_of(param: &Param, model: &RobotModel) -> String {
    let xyz = ["x", "y", "z"];
    match param {
        Param::PayloadKg => "payload_kg".into(),
        Param::PayloadPosition(i) => format!("payload_{}_m", xyz[*i]),
        Param::Mu => "mu".into(),
        Param::Trunk(i) => TRUNK_COLUMNS[*i].into(),
        Param::Terrain(i) => TERRAIN_COLUMNS[*i].into(),
        Param::FeetOffset(i) => format!("feet_d{}_m", xyz[*i]),
        Param::FootOffset(l, i) => format!("foot_{}_d{}_m", model.limbs[*l].name, xyz[*i]),
        Param::Override(k, n) => match k {
            OverrideKind::TorqueScale => format!("torque_scale_{n}"),
            OverrideKind::TorqueMax => format!("torque_max_{n}_nm"),
            OverrideKind::TorqueMin => format!("torque_min_{n}_nm"),
            OverrideKind::LinkScale => format!("link_scale_{n}"),
            OverrideKind::MassScale => format!("mass_scale_{n}"),
        },
        Param::Friction => "friction_model".into(),
        Param::Legs => "stance_legs".into(),
        Param::Cycle(i) => CYCLE_COLUMNS[*i].into(),
    }
}

/// Whether a parameter has its own job-specific column (the fixed columns cover the rest).
fn is_extra(p: &Param) -> bool {
    matches!(
        p,
        Param::FeetOffset(_)
            | Param::FootOffset(..)
            | Param::Override(..)
            | Param::PayloadPosition(_)
    )
}

fn param_of(file: &str, at: &str, key: &str, model: &RobotModel) -> Result<Param, JobError> {
    let trunk = [
        "trunk.x",
        "trunk.y",
        "trunk.z",
        "trunk.roll",
        "trunk.pitch",
        "trunk.yaw",
    ];
    if let Some(i) = trunk.iter().position(|t| *t == key) {
        return Ok(Param::Trunk(i));
    }
    match key {
        "payload_kg" => return Ok(Param::PayloadKg),
        "payload.x" => return Ok(Param::PayloadPosition(0)),
        "payload.y" => return Ok(Param::PayloadPosition(1)),
        "payload.z" => return Ok(Param::PayloadPosition(2)),
        "mu" => return Ok(Param::Mu),
        "friction" => return Ok(Param::Friction),
        "legs" => return Ok(Param::Legs),
        "terrain.roll" => return Ok(Param::Terrain(0)),
        "terrain.pitch" => return Ok(Param::Terrain(1)),
        "feet.dx" => return Ok(Param::FeetOffset(0)),
        "feet.dy" => return Ok(Param::FeetOffset(1)),
        "feet.dz" => return Ok(Param::FeetOffset(2)),
        _ => {}
    }
    let parts: Vec<&str> = key.splitn(2, '.').collect();
    if parts.len() == 2 {
        let kind = match parts[0] {
            "torque_scale" => Some(OverrideKind::TorqueScale),
            "torque_max" => Some(OverrideKind::TorqueMax),
            "torque_min" => Some(OverrideKind::TorqueMin),
            "link_scale" => Some(OverrideKind::LinkScale),
            "mass_scale" => Some(OverrideKind::MassScale),
            _ => None,
        };
        if let Some(k) = kind {
            return Ok(Param::Override(k, parts[1].to_string()));
        }
        if parts[0] == "feet" {
            let sub: Vec<&str> = parts[1].split('.').collect();
            if sub.len() == 2 {
                let names: Vec<String> = model.limbs.iter().map(|l| l.name.clone()).collect();
                let Some(l) = model.limb_index(sub[0]) else {
                    return Err(err(
                        file,
                        at,
                        format!("no limb \"{}\"{}", sub[0], did_you_mean(sub[0], &names)),
                    ));
                };
                if let Some(i) = ["dx", "dy", "dz"].iter().position(|d| *d == sub[1]) {
                    return Ok(Param::FootOffset(l, i));
                }
            }
        }
    }
    let known = [
        "payload_kg",
        "mu",
        "friction",
        "legs",
        "trunk.x",
        "trunk.y",
        "trunk.z",
        "trunk.roll",
        "trunk.pitch",
        "trunk.yaw",
        "terrain.roll",
        "terrain.pitch",
        "feet.dx",
        "feet.dy",
        "feet.dz",
        "feet.<limb>.dx|dy|dz",
        "torque_scale.<joint or class>",
        "torque_max.<joint or class>",
        "torque_min.<joint or class>",
        "link_scale.<joint or class>",
        "mass_scale.<link>",
    ];
    Err(err(
        file,
        at,
        format!(
            "unknown parameter \"{}\"; use one of {}",
            echo(key),
            known.join(", ")
        ),
    ))
}

fn legs_of(
    file: &str,
    key: &str,
    names: &[String],
    model: &RobotModel,
    base_feet: &[Option<Vec3>],
) -> Result<Vec<usize>, JobError> {
    if names.is_empty() {
        return Err(err(file, key, "no stance legs; give at least one"));
    }
    let limb_names: Vec<String> = model.limbs.iter().map(|l| l.name.clone()).collect();
    let mut out = Vec::new();
    for n in names {
        let Some(l) = model.limb_index(n) else {
            return Err(err(
                file,
                key,
                format!(
                    "no limb \"{n}\" in model \"{}\"{}; its limbs are {:?}",
                    model.name,
                    did_you_mean(n, &limb_names),
                    limb_names
                ),
            ));
        };
        if out.contains(&l) {
            return Err(err(file, key, format!("limb \"{n}\" listed twice")));
        }
        if base_feet[l].is_none() {
            return Err(err(
                file,
                key,
                format!("limb \"{n}\" has no foothold; add it to [stance.feet]"),
            ));
        }
        out.push(l);
    }
    Ok(out)
}

fn value_of(
    file: &str,
    key: &str,
    p: &Param,
    v: &toml::Value,
    model: &RobotModel,
    base: &BaseStance,
    edges: Option<usize>,
) -> Result<Value, JobError> {
    match p {
        Param::Friction => match v {
            toml::Value::String(s) => Ok(Value::Friction(friction_of(
                file,
                key,
                "stance.friction_edges",
                s,
                edges,
            )?)),
            other => Err(err(
                file,
                key,
                format!("expected a friction model name, found {}", other.type_str()),
            )),
        },
        Param::Legs => match v {
            toml::Value::Array(a) => {
                let names: Result<Vec<String>, JobError> = a
                    .iter()
                    .map(|x| {
                        x.as_str()
                            .map(str::to_string)
                            .ok_or_else(|| err(file, key, "each value is a list of limb names"))
                    })
                    .collect();
                Ok(Value::Legs(legs_of(file, key, &names?, model, &base.feet)?))
            }
            other => Err(err(
                file,
                key,
                format!("expected a list of limb names, found {}", other.type_str()),
            )),
        },
        _ => {
            let x = num(file, key, v)?;
            let range = match p {
                Param::Mu => &bounds::MU,
                Param::PayloadKg => &bounds::PAYLOAD,
                Param::Trunk(i) if *i < 3 => &bounds::POSITION,
                Param::Trunk(_) => &bounds::ANGLE,
                Param::Terrain(_) => &bounds::TILT,
                Param::FeetOffset(_) | Param::FootOffset(..) | Param::PayloadPosition(_) => {
                    &bounds::POSITION
                }
                Param::Override(OverrideKind::TorqueMax | OverrideKind::TorqueMin, _) => {
                    &bounds::TORQUE
                }
                Param::Override(..) => &bounds::FACTOR,
                Param::Cycle(i) => &cycle::PARAMETER_RANGES[*i],
                Param::Friction | Param::Legs => unreachable!("handled above"),
            };
            check(file, key, &[x], range)?;
            Ok(Value::Num(x))
        }
    }
}

/// The overrides of a set as parameters, in a fixed order (table, then name).
fn override_params(o: &Overrides) -> Vec<Param> {
    let tables = [
        (OverrideKind::TorqueScale, &o.torque_scale),
        (OverrideKind::TorqueMax, &o.torque_max),
        (OverrideKind::TorqueMin, &o.torque_min),
        (OverrideKind::LinkScale, &o.link_scale),
        (OverrideKind::MassScale, &o.mass_scale),
    ];
    tables
        .into_iter()
        .flat_map(|(k, t)| t.keys().map(move |n| Param::Override(k, n.clone())))
        .collect()
}

/// The value of one override in a set, if it is set.
fn override_value(o: &Overrides, k: OverrideKind, name: &str) -> Option<f64> {
    let t = match k {
        OverrideKind::TorqueScale => &o.torque_scale,
        OverrideKind::TorqueMax => &o.torque_max,
        OverrideKind::TorqueMin => &o.torque_min,
        OverrideKind::LinkScale => &o.link_scale,
        OverrideKind::MassScale => &o.mass_scale,
    };
    t.get(name).copied()
}

fn set_override(o: &mut Overrides, k: OverrideKind, name: &str, x: f64) {
    let t = match k {
        OverrideKind::TorqueScale => &mut o.torque_scale,
        OverrideKind::TorqueMax => &mut o.torque_max,
        OverrideKind::TorqueMin => &mut o.torque_min,
        OverrideKind::LinkScale => &mut o.link_scale,
        OverrideKind::MassScale => &mut o.mass_scale,
    };
    t.insert(name.to_string(), x);
}

fn analysis_of(file: &str, i: usize, a: &AnalysisSpec) -> Result<Analysis, JobError> {
    a.resolve()
        .map_err(|e| err(file, &format!("analysis[{i}].{}", e.path), e.message))
}

fn toml_to_json(v: &toml::Value) -> serde_json::Value {
    match v {
        toml::Value::String(s) => serde_json::json!(s),
        toml::Value::Integer(i) => serde_json::json!(i),
        toml::Value::Float(f) => serde_json::json!(f),
        toml::Value::Boolean(b) => serde_json::json!(b),
        toml::Value::Datetime(d) => serde_json::json!(d.to_string()),
        toml::Value::Array(a) => serde_json::Value::Array(a.iter().map(toml_to_json).collect()),
        toml::Value::Table(t) => serde_json::Value::Object(
            t.iter()
                .map(|(k, v)| (k.clone(), toml_to_json(v)))
                .collect(),
        ),
    }
}

/// The nominal stance of `[stance]`, checked against the model; also the pyramid edges
/// given (the axes' friction models use them).
fn base_stance(
    file: &str,
    st: &super::spec::StanceSpec,
    base_model: &RobotModel,
) -> Result<(BaseStance, Option<usize>), JobError> {
    let at = |k: &str| format!("stance.{k}");
    let mut trunk = [0.0; 6];
    check(
        file,
        &at("trunk_position"),
        &st.trunk_position,
        &bounds::POSITION,
    )?;
    trunk[..3].copy_from_slice(&st.trunk_position);
    let rpy = st.trunk_rpy.unwrap_or([0.0; 3]);
    check(file, &at("trunk_rpy"), &rpy, &bounds::ANGLE)?;
    trunk[3..].copy_from_slice(&rpy);
    let limb_names: Vec<String> = base_model.limbs.iter().map(|l| l.name.clone()).collect();
    let mut feet = vec![None; base_model.limbs.len()];
    for (l, p) in &st.feet {
        let Some(i) = base_model.limb_index(l) else {
            return Err(err(
                file,
                &format!("stance.feet.{l}"),
                format!(
                    "no limb \"{}\" in model \"{}\"{}",
                    echo(l),
                    base_model.name,
                    did_you_mean(l, &limb_names)
                ),
            ));
        };
        check(file, &format!("stance.feet.{l}"), p, &bounds::POSITION)?;
        feet[i] = Some(*p);
    }
    check(file, &at("mu"), &[st.mu], &bounds::MU)?;
    let edges = st.friction_edges;
    let friction = friction_of(
        file,
        &at("friction"),
        &at("friction_edges"),
        st.friction.as_deref().unwrap_or("pyramid_outer"),
        edges,
    )?;
    let payload_kg = st.payload_kg.unwrap_or(0.0);
    check(file, &at("payload_kg"), &[payload_kg], &bounds::PAYLOAD)?;
    let payload_position = st.payload_position.unwrap_or([0.0; 3]);
    check(
        file,
        &at("payload_position"),
        &payload_position,
        &bounds::POSITION,
    )?;
    let terrain = [
        st.terrain_roll.unwrap_or(0.0),
        st.terrain_pitch.unwrap_or(0.0),
    ];
    check(file, &at("terrain_roll"), &terrain[..1], &bounds::TILT)?;
    check(file, &at("terrain_pitch"), &terrain[1..], &bounds::TILT)?;
    let mut base = BaseStance {
        trunk,
        legs: Vec::new(),
        feet,
        mu: st.mu,
        friction,
        payload_kg,
        payload_position,
        terrain,
    };
    base.legs = legs_of(file, &at("legs"), &st.legs, base_model, &base.feet)?;
    Ok((base, edges))
}

/// The samples of `[samples]`, checked: the method, the count within the method's bound,
/// each dimension a numeric stance parameter (as the axes name them; not also an axis or
/// point parameter) with a finite range of positive width inside the parameter's bounds.
/// A CVT is computed here (at plan time, the same on every shard); uniform samples are
/// computed when a task needs one.
fn samples_of(
    file: &str,
    samples: Option<&super::spec::SamplesSpec>,
    seed: u64,
    grid_params: &[Param],
    param: &dyn Fn(&str, &str) -> Result<Param, JobError>,
    value: &dyn Fn(&str, &Param, &toml::Value) -> Result<Value, JobError>,
) -> Result<Option<Samples>, JobError> {
    let Some(s) = samples else {
        return Ok(None);
    };
    let method = match s.method.as_deref() {
        None | Some("uniform") => SampleMethod::Uniform,
        Some("cvt") => SampleMethod::Cvt,
        Some("adaptive") => SampleMethod::Adaptive,
        Some(other) => {
            let other: String = other.chars().take(40).collect();
            return Err(err(
                file,
                "samples.method",
                format!("unknown method \"{other}\": use \"uniform\", \"cvt\" or \"adaptive\""),
            ));
        }
    };
    let max = match method {
        SampleMethod::Uniform => bounds::MAX_JOB_SAMPLES,
        SampleMethod::Cvt | SampleMethod::Adaptive => bounds::MAX_CVT_SAMPLES,
    };
    if !(1..=max).contains(&s.n) {
        return Err(err(
            file,
            "samples.n",
            format!(
                "{}: give 1 to {max} samples (method \"{}\")",
                s.n,
                method.name()
            ),
        ));
    }
    let mut dims = Vec::new();
    for (k, r, i) in [("x", s.x, 0), ("y", s.y, 1)] {
        if let Some(r) = r {
            check(file, &format!("samples.{k}"), &r, &bounds::POSITION)?;
            if r[0] > r[1] {
                return Err(err(
                    file,
                    &format!("samples.{k}"),
                    "a [low, high] range of trunk offsets (m) with low ≤ high",
                ));
            }
            dims.push(SampleDim {
                key: k.into(),
                param: None,
                offset: Some(i),
                range: r,
            });
        }
    }
    let ranges = s.ranges.as_ref().map_or(&[][..], |r| r.as_slice());
    if ranges.len() + dims.len() > crate::geometry::cvt::MAX_DIMENSIONS {
        return Err(err(
            file,
            "samples.ranges",
            format!(
                "{} dimensions: give at most {}",
                ranges.len() + dims.len(),
                crate::geometry::cvt::MAX_DIMENSIONS
            ),
        ));
    }
    for (key, r) in ranges {
        let at = format!(
            "samples.ranges.{}",
            key.chars().take(60).collect::<String>()
        );
        let p = param(&at, key)?;
        let numeric = matches!(
            p,
            Param::Trunk(_)
                | Param::Terrain(_)
                | Param::FeetOffset(_)
                | Param::FootOffset(..)
                | Param::Mu
                | Param::PayloadKg
                | Param::PayloadPosition(_)
        );
        if !numeric {
            return Err(err(file, &at, "not a stance dimension: sample trunk.x/y/z/roll/pitch/yaw, feet.dx/dy/dz, feet.<limb>.dx/dy/dz, terrain.roll/pitch, mu, payload_kg or payload.x/y/z"));
        }
        if grid_params.contains(&p) || dims.iter().any(|d| d.param.as_ref() == Some(&p)) {
            return Err(err(
                file,
                &at,
                "this parameter is also set by the axes, the points or another key: give it one home",
            ));
        }
        for x in r {
            value(&at, &p, &toml::Value::Float(*x))?;
        }
        // Both ends are finite (checked above).
        if r[0] >= r[1] {
            return Err(err(
                file,
                &at,
                format!("[{}, {}]: a [low, high] range with low < high", r[0], r[1]),
            ));
        }
        dims.push(SampleDim {
            key: key.clone(),
            param: Some(p),
            offset: None,
            range: *r,
        });
    }
    if dims.is_empty() {
        return Err(err(
            file,
            "samples.ranges",
            "no dimension to sample: give ranges, e.g. \"trunk.x\" = [-0.1, 0.1]",
        ));
    }
    let iterations = s
        .iterations
        .unwrap_or(crate::geometry::cvt::CvtConfig::default().iterations);
    if iterations > bounds::MAX_CVT_ITERATIONS {
        return Err(err(
            file,
            "samples.iterations",
            format!(
                "{iterations}: give at most {} Lloyd iterations",
                bounds::MAX_CVT_ITERATIONS
            ),
        ));
    }
    if s.iterations.is_some() && method == SampleMethod::Uniform {
        return Err(err(
            file,
            "samples.iterations",
            "Lloyd iterations are a setting of method = \"cvt\" or \"adaptive\": remove it or set the method",
        ));
    }
    let adaptive = adaptive_of(file, s, method)?;
    if method != SampleMethod::Uniform {
        // The tessellation's cost, planned again by every shard: (samples) × (probe rounds)
        // × (a nearest-neighbour query's cost, which a k-d tree keeps near 2^d until that
        // exceeds the samples), in units of `bounds::CVT_SECONDS_PER_WORK`.
        let (rounds, per_round) = adaptive
            .as_ref()
            .map_or((0, 0), |a| (a.rounds, a.per_round));
        let total = (s.n + rounds * per_round) as f64;
        let work =
            total * (iterations + 5 + 6 * rounds) as f64 * total.min(2f64.powi(dims.len() as i32));
        if work > bounds::MAX_CVT_WORK {
            return Err(err(
                file,
                "samples.n",
                format!(
                    "{} samples in {} dimensions with {iterations} Lloyd iterations{}: about {:.0} s of planning on one core, more than the bound of {:.0} s; lower n, iterations or the number of dimensions",
                    total,
                    dims.len(),
                    if rounds > 0 { format!(" and {rounds} rounds") } else { String::new() },
                    work * bounds::CVT_SECONDS_PER_WORK,
                    bounds::MAX_CVT_WORK * bounds::CVT_SECONDS_PER_WORK
                ),
            ));
        }
    }
    let seed = s.seed.unwrap_or(seed);
    let cvt = match method {
        SampleMethod::Uniform => None,
        SampleMethod::Cvt | SampleMethod::Adaptive => {
            let lo: Vec<f64> = dims.iter().map(|d| d.range[0]).collect();
            let hi: Vec<f64> = dims.iter().map(|d| d.range[1]).collect();
            if let Some(d) = dims.iter().find(|d| d.range[0] >= d.range[1]) {
                return Err(err(
                    file,
                    &format!("samples.{}", d.key),
                    "a CVT needs a range of positive width: low < high",
                ));
            }
            let cfg = crate::geometry::cvt::CvtConfig {
                iterations,
                ..Default::default()
            };
            Some(std::sync::Arc::new(crate::geometry::cvt::cvt(
                &lo, &hi, s.n, seed, &cfg,
            )))
        }
    };
    Ok(Some(Samples {
        n: s.n,
        method,
        dims,
        seed,
        cvt,
        adaptive,
    }))
}

/// The rounds of `method = "adaptive"` (the deciding analysis is set once the analyses are
/// known); their keys under another method are an error.
fn adaptive_of(
    file: &str,
    s: &super::spec::SamplesSpec,
    method: SampleMethod,
) -> Result<Option<Adaptive>, JobError> {
    if method != SampleMethod::Adaptive {
        for (k, set) in [
            ("rounds", s.rounds.is_some()),
            ("per_round", s.per_round.is_some()),
            ("criterion", s.criterion.is_some()),
            ("tolerance", s.tolerance.is_some()),
        ] {
            if set {
                return Err(err(
                    file,
                    &format!("samples.{k}"),
                    "a setting of method = \"adaptive\": remove it or set the method",
                ));
            }
        }
        return Ok(None);
    }
    let rounds = s.rounds.ok_or_else(|| {
        err(
            file,
            "samples.rounds",
            "missing: give the refinement rounds after the first CVT, e.g. rounds = 4",
        )
    })?;
    if !(1..=bounds::MAX_SAMPLE_ROUNDS).contains(&rounds) {
        return Err(err(
            file,
            "samples.rounds",
            format!("{rounds}: give 1 to {} rounds", bounds::MAX_SAMPLE_ROUNDS),
        ));
    }
    let per_round = s.per_round.ok_or_else(|| {
        err(
            file,
            "samples.per_round",
            "missing: give the most samples a round adds, e.g. per_round = 32",
        )
    })?;
    if !(1..=bounds::MAX_CVT_SAMPLES).contains(&per_round)
        || s.n + rounds * per_round > bounds::MAX_CVT_SAMPLES
    {
        return Err(err(
            file,
            "samples.per_round",
            format!(
                "{per_round}: n + rounds × per_round must be 1 to {} samples",
                bounds::MAX_CVT_SAMPLES
            ),
        ));
    }
    let criterion = match s.criterion.as_deref() {
        None | Some("feasible") => Criterion::Feasible,
        Some("status") => Criterion::Status,
        Some("margin") => {
            let tolerance = s.tolerance.unwrap_or(0.01);
            check(
                file,
                "samples.tolerance",
                &[tolerance],
                &bounds::MARGIN_TOLERANCE,
            )?;
            Criterion::Margin { tolerance }
        }
        Some(other) => {
            let other: String = other.chars().take(40).collect();
            return Err(err(
                file,
                "samples.criterion",
                format!("unknown criterion \"{other}\": use \"feasible\" (status ok and the CoM inside, margin ≥ 0), \"status\" (status ok) or \"margin\" (margins differing by more than tolerance)"),
            ));
        }
    };
    if s.tolerance.is_some() && !matches!(criterion, Criterion::Margin { .. }) {
        return Err(err(
            file,
            "samples.tolerance",
            "a setting of criterion = \"margin\": remove it or set the criterion",
        ));
    }
    Ok(Some(Adaptive {
        rounds,
        per_round,
        criterion,
        analysis: "",
        planned: Vec::new(),
    }))
}

/// The analyses of a region job: at least one, each validated, no two of one name.
fn analyses_of(file: &str, specs: &[AnalysisSpec]) -> Result<Vec<Analysis>, JobError> {
    if specs.is_empty() {
        return Err(err(file, "analysis", "no analysis: add at least one [[analysis]] with kind = \"feasible\" (or friction, actuation)"));
    }
    let analyses = specs
        .iter()
        .enumerate()
        .map(|(i, a)| analysis_of(file, i, a))
        .collect::<Result<Vec<_>, _>>()?;
    for (i, a) in analyses.iter().enumerate() {
        if let Some(j) = analyses[..i].iter().position(|b| b.name() == a.name()) {
            return Err(err(
                file,
                &format!("analysis[{i}]"),
                format!(
                    "a second \"{}\" analysis (the first is analysis[{j}]): the rows would share a name; split the job",
                    a.name()
                ),
            ));
        }
    }
    Ok(analyses)
}

/// The job-specific parameter columns, in order: the override and foot-offset parameters of
/// the axes, then of the points, then the job-wide overrides (which shaped every row too;
/// one column with the axes' or points' value where they set the same parameter).
fn extra_params_of(
    axes: &[Axis],
    points: &[Vec<(Param, Value)>],
    base_overrides: &Overrides,
) -> Vec<Param> {
    let mut extra_params: Vec<Param> = Vec::new();
    for a in axes {
        if is_extra(&a.param) && !extra_params.contains(&a.param) {
            extra_params.push(a.param.clone());
        }
    }
    for p in points.iter().flatten() {
        if is_extra(&p.0) && !extra_params.contains(&p.0) {
            extra_params.push(p.0.clone());
        }
    }
    for k in override_params(base_overrides) {
        if !extra_params.contains(&k) {
            extra_params.push(k);
        }
    }
    extra_params
}

/// Every override value of the axes and points must build on top of the job-wide overrides.
fn check_override_values(
    file: &str,
    model: &ModelDescription,
    base_overrides: &Overrides,
    axes: &[Axis],
    points: &[Vec<(Param, Value)>],
) -> Result<(), JobError> {
    let check_override = |key: &str, p: &Param, v: &Value| -> Result<(), JobError> {
        if let (Param::Override(k, n), Value::Num(x)) = (p, v) {
            let mut o = base_overrides.clone();
            set_override(&mut o, *k, n, *x);
            model.build(&o).map_err(|e| err(file, key, e.message))?;
        }
        Ok(())
    };
    // A value can fail only by its range (checked) or by crossing the other torque limit,
    // which is monotone in the value: the smallest and the largest value of each parameter
    // stand for all of them (one model build each, however long the axis).
    // Per parameter: the smallest and the largest value, each with the key it came from.
    type Extreme = (f64, String);
    let mut extremes: Vec<(&Param, Extreme, Extreme)> = Vec::new();
    let sets =
        axes.iter()
            .flat_map(|a| {
                a.values
                    .iter()
                    .enumerate()
                    .map(move |(i, v)| (format!("axes.\"{}\"[{i}]", a.key), &a.param, v))
            })
            .chain(
                points.iter().enumerate().flat_map(|(i, pt)| {
                    pt.iter().map(move |(p, v)| (format!("points[{i}]"), p, v))
                }),
            );
    for (key, p, v) in sets {
        let (Param::Override(..), Value::Num(x)) = (p, v) else {
            continue;
        };
        match extremes.iter_mut().find(|e| e.0 == p) {
            None => extremes.push((p, (*x, key.clone()), (*x, key))),
            Some(e) => {
                if *x < e.1 .0 {
                    e.1 = (*x, key);
                } else if *x > e.2 .0 {
                    e.2 = (*x, key);
                }
            }
        }
    }
    for (p, lo, hi) in &extremes {
        for (x, key) in [lo, hi] {
            check_override(key, p, &Value::Num(*x))?;
        }
    }
    Ok(())
}

/// Parses and validates a job. `file` names it in errors; `models` resolves the model.
pub fn resolve(
    text: &str,
    file: &str,
    default_name: &str,
    models: &dyn ModelSource,
) -> Result<Plan, JobError> {
    if text.trim_start().starts_with('{') {
        return Err(err(
            file,
            "",
            "this is a JSON problem, not a TOML job: solve it with `legfeas eval FILE` (a job is a .toml file with [model], [stance] and [[analysis]])",
        ));
    }
    let raw: toml::Table = toml::from_str(text).map_err(|e| {
        let line = e
            .span()
            .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
        err(
            &format!("{file}{}", line.map_or(String::new(), |l| format!(":{l}"))),
            "",
            format!("{}; fix the TOML syntax", e.message().trim()),
        )
    })?;
    let spec: JobSpec =
        serde_path_to_error::deserialize(toml::Value::Table(raw.clone())).map_err(|e| {
            let path = e.path().to_string();
            let inner = e.into_inner().to_string();
            let hint = if inner.contains("unknown field") {
                "; remove it or fix its spelling"
            } else {
                ""
            };
            err(
                file,
                if path == "." { "" } else { &path },
                format!("{}{hint}", inner.trim()),
            )
        })?;
    if spec.schema_version != JOB_SCHEMA_VERSION {
        return Err(err(
            file,
            "schema_version",
            format!(
                "this engine reads schema_version = {JOB_SCHEMA_VERSION}, the job says {}",
                spec.schema_version
            ),
        ));
    }
    let name = spec
        .name
        .clone()
        .unwrap_or_else(|| default_name.to_string());
    if name.is_empty()
        || name.len() > 200
        || name.contains('/')
        || name.chars().any(char::is_control)
        || name == "."
        || name == ".."
    {
        return Err(err(
            file,
            "name",
            format!(
                "\"{}\": give a name of 1 to 200 characters without '/' or control characters",
                echo(&name)
            ),
        ));
    }
    if spec.cycle.is_some() || spec.analyses.iter().any(|a| a.kind == "limit_cycle") {
        return resolve_cycles(text, file, name, raw, spec);
    }
    let Some(model_spec) = &spec.model else {
        return Err(err(
            file,
            "model",
            "missing: name the robot, e.g. [model] name = \"hyq\"",
        ));
    };
    let Some(st) = &spec.stance else {
        return Err(err(
            file,
            "stance",
            "missing: give the nominal [stance] (trunk_position, legs, feet, mu)",
        ));
    };
    let model = models
        .describe(&model_spec.name)
        .map_err(|e| err(file, &format!("model.name ({})", e.path), e.message))?;
    let base_overrides = model_spec.overrides.clone().unwrap_or_default();
    let base_model = model
        .build(&base_overrides)
        .map_err(|e| err(file, "model.overrides", e.to_string()))?;
    let (base, edges) = base_stance(file, st, &base_model)?;
    // Axes, points, samples.
    let (axes, points) = parse_grid(
        file,
        &spec,
        &|at, k| param_of(file, at, k, &base_model),
        &|at, p, v| value_of(file, at, p, v, &base_model, &base, edges),
    )?;
    let seed = spec.seed.unwrap_or(0);
    let grid_params: Vec<Param> = axes
        .iter()
        .map(|a| a.param.clone())
        .chain(points.iter().flatten().map(|(p, _)| p.clone()))
        .collect();
    let samples = samples_of(
        file,
        spec.samples.as_ref(),
        seed,
        &grid_params,
        &|at, k| param_of(file, at, k, &base_model),
        &|at, p, v| value_of(file, at, p, v, &base_model, &base, edges),
    )?;
    let analyses = analyses_of(file, &spec.analyses)?;
    let mut samples = samples;
    if let Some(a) = samples.as_mut().and_then(|s| s.adaptive.as_mut()) {
        a.analysis = analyses
            .iter()
            .map(|x| x.name())
            .find(|n| ["friction", "actuation", "feasible"].contains(n))
            .ok_or_else(|| err(file, "samples.method", "adaptive samples are decided by a local region analysis: add an [[analysis]] of kind \"feasible\", \"actuation\" or \"friction\""))?;
    }
    let mut extra_params = extra_params_of(&axes, &points, &base_overrides);
    // Sampled foot offsets get their columns like the axes' (the trunk, terrain, μ and
    // payload have columns of their own).
    for d in samples.iter().flat_map(|s| &s.dims) {
        if let Some(p) = d.param.as_ref().filter(|p| is_extra(p)) {
            if !extra_params.contains(p) {
                extra_params.push(p.clone());
            }
        }
    }
    check_override_values(file, &model, &base_overrides, &axes, &points)?;
    let extra_columns = extra_params
        .iter()
        .map(|p| column_of(p, &base_model))
        .collect();
    let work = Work::Regions(RegionWork {
        model,
        base_overrides,
        base_model,
        base,
        analyses,
    });
    let mut plan = finish(
        text,
        file,
        name,
        raw,
        &spec,
        seed,
        points,
        axes,
        samples,
        work,
        extra_columns,
        extra_params,
    )?;
    plan.notes = spec
        .analyses
        .iter()
        .enumerate()
        .filter_map(|(i, a)| {
            crate::analysis::canonical_kind(&a.kind)
                .1
                .map(|n| format!("{file}: analysis[{i}].kind: {n}"))
        })
        .collect();
    Ok(plan)
}

/// The model name and hash of a work.
fn model_identity(work: &Work) -> (String, String) {
    match work {
        Work::Regions(r) => (r.base_model.name.clone(), r.model.hash.clone()),
        Work::Cycles(c) => {
            use sha2::{Digest, Sha256};
            let mut h = Sha256::new();
            h.update(format!("{:?}", c.params).as_bytes());
            (
                "hyq_bounding".into(),
                h.finalize().iter().map(|b| format!("{b:02x}")).collect(),
            )
        }
    }
}

/// First task id of each round of an adaptive job (`rounds + 2` entries, the last the task
/// count): round `r` holds `capacity(r) × grid` task ids and starts on a chunk boundary, so
/// that no chunk mixes rounds (a round is planned from the results of those before it).
fn round_starts(s: &Samples, grid: u64, chunk_size: u64) -> Vec<u64> {
    let rounds = s.adaptive.as_ref().map_or(0, |a| a.rounds);
    let mut out = vec![0u64];
    for r in 0..=rounds {
        let end = out[r].saturating_add((s.round_capacity(r) as u64).saturating_mul(grid));
        out.push(end.div_ceil(chunk_size).saturating_mul(chunk_size));
    }
    out
}

/// The part of resolution shared by every job: the grid size guard, run settings, canonical
/// form and fingerprint.
#[allow(clippy::too_many_arguments)]
fn finish(
    text: &str,
    file: &str,
    name: String,
    raw: toml::Table,
    spec: &JobSpec,
    seed: u64,
    points: Vec<Vec<(Param, Value)>>,
    axes: Vec<Axis>,
    samples: Option<Samples>,
    work: Work,
    extra_columns: Vec<String>,
    extra_params: Vec<Param>,
) -> Result<Plan, JobError> {
    let run = spec.run.clone();
    let max_tasks = run
        .as_ref()
        .and_then(|r| r.max_tasks)
        .unwrap_or(DEFAULT_MAX_TASKS);
    let mut n_tasks: u64 = points.len() as u64;
    let mut sizes = vec![format!("{} point(s)", points.len())];
    for a in &axes {
        n_tasks = n_tasks.saturating_mul(a.values.len() as u64);
        sizes.push(format!("{} × {}", a.key, a.values.len()));
    }
    if let Some(s) = &samples {
        n_tasks = n_tasks.saturating_mul(s.n as u64);
        sizes.push(format!("samples × {}", s.n));
    }
    if let Work::Cycles(c) = &work {
        n_tasks = n_tasks.saturating_mul(c.stance_times.len() as u64);
        sizes.push(format!("stance times × {}", c.stance_times.len()));
    }
    if n_tasks > max_tasks {
        return Err(err(file, "axes", format!("the grid has {n_tasks} tasks ({}), more than run.max_tasks = {max_tasks}; shrink the axes or raise run.max_tasks", sizes.join(", "))));
    }
    if max_tasks > bounds::MAX_TASKS {
        return Err(err(
            file,
            "run.max_tasks",
            format!("{max_tasks}: at most {}", bounds::MAX_TASKS),
        ));
    }
    let chunk_size = run.as_ref().and_then(|r| r.chunk_size).unwrap_or(64);
    if !(1..=bounds::MAX_CHUNK_SIZE).contains(&chunk_size) {
        return Err(err(
            file,
            "run.chunk_size",
            format!("{chunk_size}: give 1 to {} tasks", bounds::MAX_CHUNK_SIZE),
        ));
    }
    let mut round_start = Vec::new();
    if let Some(s) = samples.as_ref().filter(|s| s.adaptive.is_some()) {
        let grid = n_tasks / s.n as u64;
        round_start = round_starts(s, grid, chunk_size as u64);
        n_tasks = *round_start.last().expect("two entries at least");
        if n_tasks > max_tasks {
            return Err(err(file, "samples", format!("the adaptive rounds make {n_tasks} tasks (task ids), more than run.max_tasks = {max_tasks}; lower rounds or per_round, or raise run.max_tasks")));
        }
    }
    let n_chunks = n_tasks.div_ceil(chunk_size as u64);
    if n_chunks > bounds::MAX_CHUNKS {
        return Err(err(
            file,
            "run.chunk_size",
            format!(
                "{n_tasks} tasks in chunks of {chunk_size} make {n_chunks} chunks (part files), more than {}; raise run.chunk_size",
                bounds::MAX_CHUNKS
            ),
        ));
    }
    let max_failed_fraction = run
        .as_ref()
        .and_then(|r| r.max_failed_fraction)
        .unwrap_or(0.01);
    if !(0.0..=1.0).contains(&max_failed_fraction) {
        return Err(err(
            file,
            "run.max_failed_fraction",
            "must be between 0 and 1",
        ));
    }
    let output = spec.output.clone().unwrap_or_else(|| format!("out/{name}"));
    if output.trim().is_empty() || output.len() > 4096 || output.contains('\0') {
        return Err(err(
            file,
            "output",
            format!(
                "\"{}\" is not an output directory; give a path, e.g. output = \"out/{name}\" (or leave it out)",
                echo(&output)
            ),
        ));
    }
    // Canonical form and fingerprint.
    let mut canonical = toml_to_json(&toml::Value::Table(raw));
    if let Some(o) = canonical.as_object_mut() {
        o.remove("output");
        if let Some(r) = o.get_mut("run").and_then(|r| r.as_object_mut()) {
            r.remove("max_failed_fraction");
        }
    }
    let (model_name, model_hash) = model_identity(&work);
    let fingerprint = {
        use sha2::{Digest, Sha256};
        let mut h = Sha256::new();
        h.update(serde_json::to_string(&canonical).unwrap().as_bytes());
        h.update(model_hash.as_bytes());
        h.update(env!("CARGO_PKG_VERSION").as_bytes());
        h.update(OUTPUT_SCHEMA_VERSION.to_le_bytes());
        h.finalize()
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect::<String>()
    };
    Ok(Plan {
        name,
        output,
        seed,
        job_text: text.to_string(),
        canonical,
        fingerprint,
        model_name,
        model_hash,
        points,
        axes,
        samples,
        work,
        chunk_size,
        n_tasks,
        max_failed_fraction,
        extra_columns,
        extra_params,
        round_start,
        notes: Vec::new(),
    })
}

/// The axes (`[axes]`, sorted by key) and points (`[[points]]`, at least one, possibly empty)
/// of a job, with the parameter and value parsers of its kind; a parameter set in both is an
/// error.
type ParamFn<'a> = dyn Fn(&str, &str) -> Result<Param, JobError> + 'a;
type ValueFn<'a> = dyn Fn(&str, &Param, &toml::Value) -> Result<Value, JobError> + 'a;

#[allow(clippy::type_complexity)]
fn parse_grid(
    file: &str,
    spec: &JobSpec,
    param: &ParamFn,
    value: &ValueFn,
) -> Result<(Vec<Axis>, Vec<Vec<(Param, Value)>>), JobError> {
    let mut axes = Vec::new();
    for (k, v) in &spec.axes {
        let key = format!("axes.\"{k}\"");
        let p = param(&key, k)?;
        let values = axis_list(file, &key, v)?
            .iter()
            .enumerate()
            .map(|(i, x)| value(&format!("{key}[{i}]"), &p, x))
            .collect::<Result<Vec<_>, _>>()?;
        axes.push(Axis {
            key: k.clone(),
            param: p,
            values,
        });
    }
    let mut points = Vec::new();
    for (i, pt) in spec.points.iter().enumerate() {
        let mut set = Vec::new();
        for (k, v) in pt {
            let key = format!("points[{i}].\"{k}\"");
            let p = param(&key, k)?;
            if axes.iter().any(|a: &Axis| a.param == p) {
                return Err(err(
                    file,
                    &key,
                    format!("\"{k}\" is also an axis; set it in one place"),
                ));
            }
            let x = value(&key, &p, v)?;
            set.push((p, x));
        }
        points.push(set);
    }
    if points.is_empty() {
        points.push(Vec::new());
    }
    Ok((axes, points))
}

/// The values of an axis: a non-empty list.
fn axis_list<'a>(
    file: &str,
    key: &str,
    v: &'a toml::Value,
) -> Result<&'a Vec<toml::Value>, JobError> {
    match v {
        toml::Value::Array(vals) if !vals.is_empty() => Ok(vals),
        toml::Value::Array(_) => Err(err(file, key, "empty axis: give at least one value")),
        other => Err(err(
            file,
            key,
            format!("an axis is a list of values, found {}", other.type_str()),
        )),
    }
}

/// A limit-cycle job: `[cycle]` (stance times, parameters), axes and points over the scalar
/// bounding parameters (`cycle.<name>`), `[[analysis]] kind = "limit_cycle"`.
fn resolve_cycles(
    text: &str,
    file: &str,
    name: String,
    raw: toml::Table,
    spec: JobSpec,
) -> Result<Plan, JobError> {
    if spec.model.is_some() || spec.stance.is_some() || spec.samples.is_some() {
        return Err(err(file, "cycle", "a limit-cycle job has no [model], [stance] or [samples]: the bounding model is planar; remove them or split the job"));
    }
    if spec.analyses.iter().any(|a| a.kind != "limit_cycle") || spec.analyses.is_empty() {
        return Err(err(file, "analysis", "a limit-cycle job has exactly the analysis kind = \"limit_cycle\"; put region analyses in another job"));
    }
    if spec.analyses.len() > 1
        || spec.analyses[0].tolerance.is_some()
        || spec.analyses[0].solver.is_some()
        || spec.analyses[0].has_global_settings()
    {
        return Err(err(
            file,
            "analysis[0]",
            "give one [[analysis]] kind = \"limit_cycle\" without settings (tolerance, solver, method, …)",
        ));
    }
    let Some(c) = &spec.cycle else {
        return Err(err(
            file,
            "cycle",
            "missing: give [cycle] stance_times = [0.05, 0.1, …] (s)",
        ));
    };
    let params = c
        .parameters
        .clone()
        .unwrap_or_default()
        .resolve()
        .map_err(|e| {
            let e = e.under("cycle.parameters");
            err(file, &e.path, e.message)
        })?;
    let cycle_param = |at: &str, key: &str| -> Result<Param, JobError> {
        key.strip_prefix("cycle.")
            .and_then(|n| SCALAR_PARAMETERS.iter().position(|p| *p == n))
            .map(Param::Cycle)
            .ok_or_else(|| {
                err(
                    file,
                    at,
                    format!(
                        "unknown parameter \"{}\" for a limit-cycle job; use cycle.<{}>",
                        echo(key),
                        SCALAR_PARAMETERS.join("|")
                    ),
                )
            })
    };
    let (axes, points) = parse_grid(file, &spec, &cycle_param, &|at, _, v| {
        num(file, at, v).map(Value::Num)
    })?;
    // Every value must give valid parameters, and the slowest combination of them (the
    // most steps per cycle: the highest apex, the lowest gravity, the smallest dt, the
    // longest stance) a bounded cycle.
    let values =
        axes.iter()
            .flat_map(|a| {
                a.values
                    .iter()
                    .map(move |v| (format!("axes.\"{}\"", a.key), &a.param, v))
            })
            .chain(
                points.iter().enumerate().flat_map(|(i, pt)| {
                    pt.iter().map(move |(p, v)| (format!("points[{i}]"), p, v))
                }),
            );
    let mut worst = params;
    for (key, p, v) in values {
        if let (Param::Cycle(i), Value::Num(x)) = (p, v) {
            let mut q = params;
            q.set(*i, *x);
            q.validate().map_err(|(_, m)| err(file, &key, m))?;
            match SCALAR_PARAMETERS[*i] {
                "gravity" => worst.gravity = worst.gravity.min(*x),
                "apex_height" => worst.apex_height = worst.apex_height.max(*x),
                "dt" => worst.dt = worst.dt.min(*x),
                _ => {}
            }
        }
    }
    let key = |k: String| format!("cycle.{k}");
    cycle::check_stance_times(&params, &c.stance_times, f64::INFINITY)
        .map_err(|(k, m)| err(file, &key(k), m))?;
    let longest = c.stance_times.iter().fold(0.0, |a: f64, t| a.max(*t));
    cycle::check_stance_times(&worst, &[longest], f64::INFINITY).map_err(|(k, m)| {
        err(
            file,
            &key(k),
            format!("{m} (with the axes' and points' most demanding values)"),
        )
    })?;
    let seed = spec.seed.unwrap_or(0);
    let work = Work::Cycles(CycleWork {
        params,
        stance_times: c.stance_times.clone(),
    });
    finish(
        text,
        file,
        name,
        raw,
        &spec,
        seed,
        points,
        axes,
        None,
        work,
        Vec::new(),
        Vec::new(),
    )
}

impl Plan {
    /// The region work of a region job.
    ///
    /// # Panics
    /// On a limit-cycle job: callers match on [`Plan::work`] first.
    pub fn regions(&self) -> &RegionWork {
        match &self.work {
            Work::Regions(r) => r,
            Work::Cycles(_) => panic!("not a region job"),
        }
    }

    /// The output table of the job ([`REGIONS_TABLE`] or [`CYCLES_TABLE`]).
    pub fn table(&self) -> &'static str {
        match self.work {
            Work::Regions(_) => REGIONS_TABLE,
            Work::Cycles(_) => CYCLES_TABLE,
        }
    }

    /// Point, axis and innermost indices of task `t`, the innermost radix being `inner`.
    fn decode(&self, t: u64, inner: u64) -> (usize, Vec<usize>, u64) {
        let mut idx = vec![0usize; self.axes.len()];
        let (p, i) = self.decode_into(t, inner, &mut idx);
        (p, idx, i)
    }

    /// [`Plan::decode`] with the axes' indices into `idx` (one per axis).
    fn decode_into(&self, t: u64, inner: u64, idx: &mut [usize]) -> (usize, u64) {
        let mut rem = t;
        let i_idx = rem % inner;
        rem /= inner;
        for (k, a) in self.axes.iter().enumerate().rev() {
            let n = a.values.len() as u64;
            idx[k] = (rem % n) as usize;
            rem /= n;
        }
        (rem as usize, i_idx)
    }

    /// Whether a task's model overrides can differ from the job's: an axis, a point or a
    /// sampled dimension sets one. If not, every task has the job's model.
    pub fn overrides_vary(&self) -> bool {
        let is = |p: &Param| matches!(p, Param::Override(..));
        self.axes.iter().any(|a| is(&a.param))
            || self.points.iter().flatten().any(|(p, _)| is(p))
            || self
                .samples
                .iter()
                .flat_map(|s| &s.dims)
                .any(|d| d.param.as_ref().is_some_and(is))
    }

    /// The inputs of task `t` of a limit-cycle job (stance times innermost).
    pub fn cycle_task(&self, t: u64) -> CycleTask {
        let Work::Cycles(c) = &self.work else {
            panic!("not a limit-cycle job")
        };
        let (p_idx, idx, st) = self.decode(t, c.stance_times.len() as u64);
        let mut params = c.params;
        let sets = self.points[p_idx].iter().cloned().chain(
            self.axes
                .iter()
                .zip(&idx)
                .map(|(a, &i)| (a.param.clone(), a.values[i].clone())),
        );
        for (p, v) in sets {
            if let (Param::Cycle(i), Value::Num(x)) = (p, v) {
                params.set(i, x);
            }
        }
        CycleTask {
            task_id: t,
            params,
            stance_time: c.stance_times[st as usize],
        }
    }

    pub fn n_chunks(&self) -> u64 {
        self.n_tasks.div_ceil(self.chunk_size as u64)
    }
    /// Task ids of chunk `c`.
    pub fn chunk_range(&self, c: u64) -> std::ops::Range<u64> {
        let lo = c * self.chunk_size as u64;
        lo..(lo + self.chunk_size as u64).min(self.n_tasks)
    }
    /// The chunks of shard `i` of `n`: a block of the job's chunks, or of each round's for
    /// adaptive samples (so that every shard has work in every round).
    pub fn shard_chunks(&self, i: u64, n: u64) -> ChunkSet {
        let block = |r: std::ops::Range<u64>| {
            let c = r.end - r.start;
            (r.start + i * c / n)..(r.start + (i + 1) * c / n)
        };
        if self.round_start.is_empty() {
            ChunkSet(vec![block(0..self.n_chunks())])
        } else {
            ChunkSet(
                (0..self.round_start.len() - 1)
                    .map(|r| block(self.round_chunks(r)))
                    .collect(),
            )
        }
    }
    /// Tasks per sample (grid points × axes).
    pub fn grid_tasks(&self) -> u64 {
        self.axes
            .iter()
            .fold(self.points.len() as u64, |n, a| n * a.values.len() as u64)
    }
    /// Adaptive samples: the chunks of round `r`.
    pub fn round_chunks(&self, r: usize) -> std::ops::Range<u64> {
        let cs = self.chunk_size as u64;
        (self.round_start[r] / cs)..(self.round_start[r + 1] / cs)
    }
    /// The number of rounds (1 but for adaptive samples).
    pub fn n_rounds(&self) -> usize {
        self.round_start.len().saturating_sub(1).max(1)
    }
    /// Adaptive samples: the round of task `t` and its index within the round.
    pub fn round_of(&self, t: u64) -> Option<(usize, u64)> {
        if self.round_start.is_empty() {
            return None;
        }
        let r = self
            .round_start
            .partition_point(|&s| s <= t)
            .saturating_sub(1);
        Some((r, t - self.round_start[r]))
    }
    /// Whether task id `t` is a task: adaptive rounds hold up to their capacity (a round that
    /// found fewer uncertain cells, or one not planned yet, leaves ids unused, as does the
    /// padding to a chunk boundary).
    pub fn has_task(&self, t: u64) -> bool {
        match (self.round_of(t), &self.samples) {
            (Some((r, local)), Some(s)) => s
                .round_len(r)
                .is_some_and(|len| local < len as u64 * self.grid_tasks()),
            _ => t < self.n_tasks,
        }
    }
    /// Adaptive samples: plans round `r ≥ 1` from the answers of the rounds before it.
    /// `answers[i]` holds sample `i`'s answer at each grid task ([`Criterion::value`]),
    /// for every sample id below [`Samples::round_base`]`(r)`. The new samples refine the
    /// uncertain cells ([`crate::geometry::cvt::refine`]) of the samples so far, in the
    /// box normalised to the unit cube; a pure function of the plan and the answers, so every
    /// shard plans the same round.
    pub fn plan_round(&self, r: usize, answers: &[Vec<Option<f64>>]) -> RoundSamples {
        use crate::geometry::cvt::{cell_volumes, refine_by, KdTree};
        let s = self.samples.as_ref().expect("adaptive samples");
        let a = s.adaptive.as_ref().expect("adaptive samples");
        let d = s.dims.len();
        let ids = s.ids(r);
        let unit = s.unit_points(&ids);
        let seed = s.seed ^ (r as u64).wrapping_mul(0xA24B_AED4_963E_E407);
        let disagree =
            |i: usize, j: usize| a.criterion.disagree(&answers[ids[i]], &answers[ids[j]]);
        let refinement = refine_by(&unit, d, &disagree, a.per_round, 40, seed);
        let tree = KdTree::new(&unit, d);
        let refines = refinement
            .points
            .chunks(d)
            .map(|p| ids[tree.nearest(p, None).expect("samples exist").0] as u32)
            .collect();
        let mut all = unit;
        all.extend(&refinement.points);
        let volume = s.box_volume();
        let vols = cell_volumes(&all, d, 200, seed ^ 0x0C0F_FEE0);
        RoundSamples {
            points: s.box_points(&refinement.points),
            cell_volume: vols[ids.len()..].iter().map(|v| v * volume).collect(),
            refines,
        }
    }

    /// The tasks of chunk `c` ([`Plan::has_task`]).
    pub fn tasks_in(&self, c: u64) -> u64 {
        if self.round_start.is_empty() {
            return self.chunk_range(c).count() as u64;
        }
        self.chunk_range(c).filter(|&t| self.has_task(t)).count() as u64
    }
    /// The fingerprint of a chunk: the job's and the chunk's task range.
    pub fn chunk_fingerprint(&self, c: u64) -> String {
        chunk_fingerprint(&self.fingerprint, c, self.chunk_range(c))
    }

    /// The inputs of task `t` (for an id that holds no task, [`Plan::has_task`], those of
    /// its grid task without a sample).
    pub fn task(&self, t: u64) -> TaskParams {
        let mut tp = TaskParams::default();
        self.task_into(t, &mut tp);
        tp
    }

    /// [`Plan::task`] into `tp`, reusing its buffers (a thread decodes every task of its
    /// chunks into one).
    pub fn task_into(&self, t: u64, tp: &mut TaskParams) {
        let r = self.regions();
        // The axes' indices, on the stack for up to 16 axes.
        let (mut on_stack, mut on_heap) = ([0usize; 16], Vec::new());
        let idx: &mut [usize] = match self.axes.len() {
            n if n <= on_stack.len() => &mut on_stack[..n],
            n => {
                on_heap.resize(n, 0);
                &mut on_heap
            }
        };
        let (p_idx, s_idx) = match self.round_of(t) {
            // Adaptive: round-major, the grid innermost within a sample.
            Some((round, local)) => {
                let grid = self.grid_tasks();
                let (p, _) = self.decode_into(local % grid, 1, idx);
                let base = self.samples.as_ref().map_or(0, |s| s.round_base(round));
                (p, base as u64 + local / grid)
            }
            None => {
                let n_s = self.samples.as_ref().map_or(1, |s| s.n as u64);
                self.decode_into(t, n_s, idx)
            }
        };
        let idx = &*idx;
        let b = &r.base;
        tp.task_id = t;
        tp.trunk = b.trunk;
        tp.legs.clone_from(&b.legs);
        tp.mu = b.mu;
        tp.friction = b.friction;
        tp.payload_kg = b.payload_kg;
        tp.payload_position = b.payload_position;
        tp.terrain = b.terrain;
        tp.feet_offset.clear();
        tp.feet_offset.resize(r.base_model.limbs.len(), [0.0; 3]);
        // (Compared before cloned: most jobs have no override axis, and the maps hold
        // strings.)
        if tp.overrides != r.base_overrides {
            tp.overrides.clone_from(&r.base_overrides);
        }
        tp.sample_id = None;
        tp.sample_round = None;
        tp.refines = None;
        tp.cell_volume = None;
        let mut extra = std::mem::take(&mut tp.extra);
        extra.clear();
        extra.extend(
            self.extra_params
                .iter()
                .map(|p| match p {
                    Param::Override(k, n) => override_value(&r.base_overrides, *k, n),
                    _ => None,
                })
                .map(|v| v.unwrap_or(f64::NAN)),
        );
        let sets = self.points[p_idx].iter().map(|(p, v)| (p, v)).chain(
            self.axes
                .iter()
                .zip(idx)
                .map(|(a, &i)| (&a.param, &a.values[i])),
        );
        let mut feet_all = [0.0; 3];
        for (p, v) in sets {
            let x = if let Value::Num(x) = v { *x } else { f64::NAN };
            match (p, v) {
                (Param::PayloadKg, _) => tp.payload_kg = x,
                (Param::PayloadPosition(i), _) => tp.payload_position[*i] = x,
                (Param::Mu, _) => tp.mu = x,
                (Param::Trunk(i), _) => tp.trunk[*i] = x,
                (Param::Terrain(i), _) => tp.terrain[*i] = x,
                (Param::FeetOffset(i), _) => feet_all[*i] = x,
                (Param::FootOffset(l, i), _) => tp.feet_offset[*l][*i] += x,
                (Param::Override(k, n), _) => set_override(&mut tp.overrides, *k, n, x),
                (Param::Friction, Value::Friction(f)) => tp.friction = *f,
                (Param::Legs, Value::Legs(l)) => tp.legs.clone_from(l),
                _ => {}
            }
            if is_extra(p) {
                if let Some(k) = self.extra_params.iter().position(|e| e == p) {
                    extra[k] = x;
                }
            }
        }
        for off in &mut tp.feet_offset {
            for i in 0..3 {
                off[i] += feet_all[i];
            }
        }
        // An id that holds no task (adaptive padding, a round not planned yet) is the grid
        // task without a sample.
        if let Some(s) = self.samples.as_ref().filter(|_| self.has_task(t)) {
            let i = s_idx as usize;
            for (dim, x) in s.dims.iter().zip(s.get(i)) {
                match (&dim.param, dim.offset) {
                    (None, Some(k)) => tp.trunk[k] += x,
                    (Some(p), _) => {
                        match p {
                            Param::PayloadKg => tp.payload_kg = x,
                            Param::PayloadPosition(k) => tp.payload_position[*k] = x,
                            Param::Mu => tp.mu = x,
                            Param::Trunk(k) => tp.trunk[*k] = x,
                            Param::Terrain(k) => tp.terrain[*k] = x,
                            Param::FeetOffset(k) => {
                                for off in &mut tp.feet_offset {
                                    off[*k] += x;
                                }
                            }
                            Param::FootOffset(l, k) => tp.feet_offset[*l][*k] += x,
                            _ => {}
                        }
                        if let Some(k) = self.extra_params.iter().position(|e| e == p) {
                            extra[k] = x;
                        }
                    }
                    _ => {}
                }
            }
            tp.sample_id = Some(s_idx as u32);
            tp.sample_round = Some(s.round(i));
            tp.refines = s.refines(i);
            tp.cell_volume = s.cell_volume(i);
        }
        tp.extra = extra;
    }

    /// The model-based stance of a task (footholds offset, normals tilted by the terrain).
    pub fn stance_spec(&self, tp: &TaskParams) -> ModelStanceSpec {
        let mut spec = ModelStanceSpec::flat([0.0; 3], [], 0.0);
        self.stance_spec_into(tp, &mut spec);
        spec
    }

    /// [`Plan::stance_spec`] into `spec`, reusing its contact list.
    pub fn stance_spec_into(&self, tp: &TaskParams, spec: &mut ModelStanceSpec) {
        let r = self.regions();
        let tilt = Rotation3::from_euler_angles(tp.terrain[0], tp.terrain[1], 0.0);
        let n = tilt * nalgebra::Vector3::z();
        spec.trunk = TrunkPose {
            position: [tp.trunk[0], tp.trunk[1], tp.trunk[2]],
            rpy: [tp.trunk[3], tp.trunk[4], tp.trunk[5]],
        };
        spec.contacts.clear();
        spec.contacts.extend(tp.legs.iter().map(|&l| {
            let f = r.base.feet[l].expect("validated: stance legs have footholds");
            let o = tp.feet_offset[l];
            LimbContact {
                limb: l,
                position: [f[0] + o[0], f[1] + o[1], f[2] + o[2]],
                normal: [n.x, n.y, n.z],
                mu: tp.mu,
                kind: ContactKind::Unilateral,
                max_normal_force: None,
            }
        }));
        spec.payload = (tp.payload_kg > 0.0).then_some(Payload {
            mass: tp.payload_kg,
            position: tp.payload_position,
        });
        spec.gravity = [0.0, 0.0, -STANDARD_GRAVITY];
        spec.external_force = [0.0; 3];
        spec.external_torque = [0.0; 3];
        spec.friction = tp.friction;
    }

    /// Stance legs as text, e.g. `"lf,rf,lh"`.
    pub fn legs_text(&self, legs: &[usize]) -> String {
        legs.iter()
            .map(|&l| self.regions().base_model.limbs[l].name.as_str())
            .collect::<Vec<_>>()
            .join(",")
    }

    /// The human-readable plan (`legfeas plan`).
    pub fn describe(&self) -> String {
        let mut s = String::new();
        s.push_str(&format!("job        {}\n", self.name));
        match &self.work {
            Work::Regions(r) => {
                s.push_str(&format!(
                    "model      {} ({}, sha256 {})\n",
                    self.model_name,
                    r.model.file,
                    &self.model_hash[..16]
                ));
                let t = r.base.trunk;
                s.push_str(&format!(
                    "stance     legs {}, μ {}, friction {}, trunk at ({}, {}, {}) m, roll/pitch/yaw ({}, {}, {}) rad\n",
                    self.legs_text(&r.base.legs),
                    r.base.mu,
                    r.base.friction.name(),
                    t[0], t[1], t[2], t[3], t[4], t[5]
                ));
            }
            Work::Cycles(c) => {
                let p = &c.params;
                let units = PARAMETER_UNITS;
                let scalars: Vec<String> = (0..SCALAR_PARAMETERS.len())
                    .map(|i| format!("{} {}{}", SCALAR_PARAMETERS[i], p.get(i), units[i]))
                    .collect();
                s.push_str(&format!(
                    "model      bounding: {}, bezier {:?}\n",
                    scalars.join(", "),
                    p.bezier
                ));
                let times: Vec<String> = c.stance_times.iter().map(|t| t.to_string()).collect();
                s.push_str(&format!("stance     times {} s\n", times.join(", ")));
            }
        }
        s.push_str(&format!("points     {}\n", self.points.len()));
        for a in &self.axes {
            let col = match &self.work {
                Work::Regions(r) => column_of(&a.param, &r.base_model),
                Work::Cycles(_) => column_of_cycle(&a.param),
            };
            s.push_str(&format!(
                "axis       {} × {}  (column {col})\n",
                a.key,
                a.values.len()
            ));
        }
        if let Some(smp) = &self.samples {
            let dims: Vec<String> = smp
                .dims
                .iter()
                .map(|d| format!("{} [{}, {}]", d.key, d.range[0], d.range[1]))
                .collect();
            s.push_str(&format!(
                "samples    {} by {} (seed {}) over {}\n",
                smp.n,
                smp.method.name(),
                smp.seed,
                dims.join(", ")
            ));
            if let Some(c) = &smp.cvt {
                s.push_str(&format!(
                    "           CVT: last Lloyd step moved the samples {:.2e} of the box on average\n",
                    c.last_move
                ));
            }
        }
        let rows = match &self.work {
            Work::Regions(r) => {
                for a in &r.analyses {
                    s.push_str(&format!("analysis   {} ({})\n", a.name(), a.describe()));
                }
                r.analyses.iter().map(|a| a.rows()).sum()
            }
            Work::Cycles(_) => {
                s.push_str(
                    "analysis   limit_cycle (periodic orbit, exact Poincaré Jacobian, spectrum)\n",
                );
                1
            }
        };
        match self.samples.as_ref().and_then(|x| x.adaptive.as_ref().map(|a| (x.n, a))) {
            Some((n, a)) => s.push_str(&format!(
                "tasks      up to {} ({rows} row{} per task): {} grid task(s) × (a CVT of {n}, then {} round(s) of up to {} samples in the cells where the answer ({} of the {} rows) changes); task ids {} with padding, each round from a chunk boundary\n",
                self.grid_tasks() * (n + a.rounds * a.per_round) as u64,
                if rows == 1 { "" } else { "s" },
                self.grid_tasks(),
                a.rounds,
                a.per_round,
                a.criterion.name(),
                a.analysis,
                self.n_tasks,
            )),
            None => s.push_str(&format!(
                "tasks      {} ({rows} row{} per task)\n",
                self.n_tasks,
                if rows == 1 { "" } else { "s" }
            )),
        }
        s.push_str(&format!(
            "chunks     {} (up to {} tasks each; the unit of resume; each thread writes one Parquet part, synced and with one manifest line, per 0.5 s of measured work and one at the end)\n",
            self.n_chunks(),
            self.chunk_size
        ));
        s.push_str(&format!("output     {}/{}/\n", self.output, self.table()));
        s.push_str(&format!(
            "job id     {} (fingerprint)\n",
            &self.fingerprint[..16]
        ));
        s
    }
}

/// The fingerprint of chunk `c` covering the tasks `r` of the job of fingerprint `job`.
pub fn chunk_fingerprint(job: &str, c: u64, r: std::ops::Range<u64>) -> String {
    ChunkFingerprints::new(job).of(c, r)
}

/// The fingerprints of a job's chunks ([`chunk_fingerprint`]): the SHA-256 of the job's
/// fingerprint, the chunk's index and its task range, the first 16 bytes in hex. The hash
/// of the job's part is taken once and continued for each chunk (a job's 64-character
/// fingerprint is one block of the hash's two).
#[derive(Clone)]
pub struct ChunkFingerprints {
    job: sha2::Sha256,
}

impl ChunkFingerprints {
    pub fn new(job: &str) -> ChunkFingerprints {
        use sha2::Digest;
        let mut h = sha2::Sha256::new();
        h.update(job.as_bytes());
        ChunkFingerprints { job: h }
    }

    /// The fingerprint of chunk `c` covering the tasks `r`.
    pub fn of(&self, c: u64, r: std::ops::Range<u64>) -> String {
        use sha2::Digest;
        let mut h = self.job.clone();
        h.update(c.to_le_bytes());
        h.update(r.start.to_le_bytes());
        h.update(r.end.to_le_bytes());
        const HEX: &[u8; 16] = b"0123456789abcdef";
        let mut out = String::with_capacity(32);
        for b in &h.finalize()[..16] {
            out.push(HEX[usize::from(b >> 4)] as char);
            out.push(HEX[usize::from(b & 15)] as char);
        }
        out
    }
}

/// The column of a limit-cycle parameter (units in the name).
pub fn column_of_cycle(p: &Param) -> String {
    match p {
        Param::Cycle(i) => CYCLE_COLUMNS[*i].to_string(),
        _ => String::new(),
    }
}

/// Columns of [`SCALAR_PARAMETERS`], units in the names.
pub const CYCLE_COLUMNS: [&str; 8] = [
    "mass_kg",
    "gravity_mps2",
    "radius_of_gyration_m",
    "hip_spacing_m",
    "com_offset_m",
    "foot_depth_m",
    "apex_height_m",
    "dt_s",
];

/// Paths where two canonical jobs differ, with both values shortened (for "the job changed"
/// errors).
pub fn differences(old: &serde_json::Value, new: &serde_json::Value) -> Vec<String> {
    fn walk(path: &str, a: &serde_json::Value, b: &serde_json::Value, out: &mut Vec<String>) {
        let e = |v: &serde_json::Value| echo(&v.to_string());
        match (a, b) {
            (serde_json::Value::Object(x), serde_json::Value::Object(y)) => {
                let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
                for k in keys {
                    let p = if path.is_empty() {
                        k.clone()
                    } else {
                        format!("{path}.{k}")
                    };
                    match (x.get(k), y.get(k)) {
                        (Some(u), Some(v)) => walk(&p, u, v, out),
                        (Some(u), None) => out.push(format!("{p} removed (was {})", e(u))),
                        (None, Some(v)) => out.push(format!("{p} added ({})", e(v))),
                        (None, None) => {}
                    }
                }
            }
            _ if a != b => out.push(format!("{path} changed from {} to {}", e(a), e(b))),
            _ => {}
        }
    }
    let mut out = Vec::new();
    walk("", old, new, &mut out);
    out
}
