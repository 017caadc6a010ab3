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
//!
//! This file holds the plan's types and its chunk and shard arithmetic; the parts:
//!
//! * `resolve` — [`resolve`]: the job file validated into a plan (`cycles`: a limit-cycle
//!   job's);
//! * `samples` — `[samples]`: methods, their resolution, and adaptive rounds;
//! * `tasks` — a task id decoded into its [`TaskParams`] and its stance;
//! * `fingerprint` — chunk fingerprints and the differences between two canonical jobs;
//! * `describe` — `legfeas plan`'s text.

use super::spec::{JobSpec, JOB_SCHEMA_VERSION};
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

mod cycles;
mod describe;
mod fingerprint;
mod resolve;
mod samples;
mod tasks;

use cycles::*;
pub use fingerprint::{chunk_fingerprint, differences, ChunkFingerprints};
pub use resolve::resolve;
use resolve::*;
use samples::*;
pub use samples::{Adaptive, Criterion, RoundSamples, SampleDim, SampleMethod, Samples};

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
pub(crate) const DEFAULT_MAX_TASKS: u64 = 100_000_000;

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

/// Columns of the trunk pose and the terrain tilt (shared with the output schema).
pub(crate) const TRUNK_COLUMNS: [&str; 6] = [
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

pub(crate) const TERRAIN_COLUMNS: [&str; 2] = ["terrain_roll_rad", "terrain_pitch_rad"];

/// The column name of a parameter (units in the name).
pub(crate) fn column_of(param: &Param, model: &RobotModel) -> String {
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

/// The column of a limit-cycle parameter (units in the name).
pub(crate) fn column_of_cycle(p: &Param) -> String {
    match p {
        Param::Cycle(i) => CYCLE_COLUMNS[*i].to_string(),
        _ => String::new(),
    }
}

/// Columns of [`SCALAR_PARAMETERS`], units in the names.
pub(crate) const CYCLE_COLUMNS: [&str; 8] = [
    "mass_kg",
    "gravity_mps2",
    "radius_of_gyration_m",
    "hip_spacing_m",
    "com_offset_m",
    "foot_depth_m",
    "apex_height_m",
    "dt_s",
];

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

    /// Whether a task's model overrides can differ from the job's: an axis, a point or a
    /// sampled dimension sets one. If not, every task has the job's model.
    pub(crate) fn overrides_vary(&self) -> bool {
        let is = |p: &Param| matches!(p, Param::Override(..));
        self.axes.iter().any(|a| is(&a.param))
            || self.points.iter().flatten().any(|(p, _)| is(p))
            || self
                .samples
                .iter()
                .flat_map(|s| &s.dims)
                .any(|d| d.param.as_ref().is_some_and(is))
    }

    pub fn n_chunks(&self) -> u64 {
        self.n_tasks.div_ceil(self.chunk_size as u64)
    }
    /// Task ids of chunk `c`.
    pub(crate) fn chunk_range(&self, c: u64) -> std::ops::Range<u64> {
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
    /// The tasks of chunk `c` ([`Plan::has_task`]).
    pub(crate) fn tasks_in(&self, c: u64) -> u64 {
        if self.round_start.is_empty() {
            return self.chunk_range(c).count() as u64;
        }
        self.chunk_range(c).filter(|&t| self.has_task(t)).count() as u64
    }
    /// The fingerprint of a chunk: the job's and the chunk's task range.
    pub fn chunk_fingerprint(&self, c: u64) -> String {
        chunk_fingerprint(&self.fingerprint, c, self.chunk_range(c))
    }
}
