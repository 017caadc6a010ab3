//! Layer 6 (analysis) — may use: math, bounds, lp, geometry, feasibility, cycle, robot,
//! wrench, global, serde.
//!
//! One home per analysis: the settings each kind of analysis takes, as written in an `eval`
//! problem or a job's `[[analysis]]` (the same keys in both), validated once into one
//! resolved type, and what the analysis computes on a task's stance. `eval` and `job` are two
//! front ends over it, side by side (neither uses the other); `exec` schedules it.
//!
//! * [`registry`] — the one list of analysis kinds: each kind's name, settings keys and
//!   validation (declared in the kind's own module), looked up by name for `eval` problems
//!   and job `[[analysis]]` tables alike;
//! * [`Analysis`] — an analysis as resolved: an enum whose variants carry exactly their
//!   settings;
//! * the shared settings: [`ToleranceSpec`] → a projection config, the solver name, the
//!   friction model ([`projection`], [`backend`], [`friction`]);
//! * [`Analysis::run`] — what an analysis computes on one task's stance: its [`Row`]s (one,
//!   or one per height of a volume), whatever the stance's outcome (an IK failure is a row
//!   with its status);
//! * [`local`] — local regions; [`global`] — global regions and volumes: region, method and
//!   its settings, heights, work bounds; [`wrench`] — the wrench-polytope analysis;
//!   [`reachable`] — the reachable region (kinematics only);
//! * [`ModelSource`] — where model names are looked up ([`ShippedModels`]: the compiled-in
//!   models; `io::FileModels` adds paths).

pub mod cycle;
pub mod global;
pub mod local;
pub mod reachable;
pub mod registry;
pub mod wrench;

pub use global::{
    check_global_work, global_kind, heights_of, resolve_global_settings, resolve_method,
    HeightsSpec, DEFAULT_REFINE,
};

use crate::bounds::{self, echo, Range};
use crate::feasibility::contact::FRICTION_MODELS;
use crate::feasibility::{Backend, FrictionModel, RegionConfig, RegionKind, RegionWorkspace};
use crate::geometry::{ConvexPolygon, ProjectionConfig, ProjectionMethod};
use crate::global::GlobalMethod;
use crate::robot::model::did_you_mean;
use crate::robot::stance::{ModelStanceSpec, StanceOutcome};
use crate::robot::{
    shipped, IkOutcome, IkStatus, ModelDescription, ModelError, Overrides, RobotModel,
};
use serde::Deserialize;

/// Bad input: the key (a path such as `contacts[2].normal` or `tolerance.area`, relative to
/// what was given) and what to do about it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}: {message}", crate::bounds::echo(path))]
pub struct InputError {
    pub path: String,
    pub message: String,
}

impl InputError {
    pub fn new(path: impl Into<String>, message: impl Into<String>) -> Self {
        InputError {
            path: path.into(),
            message: message.into(),
        }
    }
    /// The error with its key placed under `prefix` (`prefix.key`).
    pub fn under(self, prefix: &str) -> Self {
        let path = if self.path.is_empty() {
            prefix.to_string()
        } else {
            format!("{prefix}.{}", self.path)
        };
        InputError { path, ..self }
    }
}

/// Checks values against their physical range, under their own key (`path[i]` for a list).
pub fn check(path: &str, xs: &[f64], r: &Range) -> Result<(), InputError> {
    r.check_all(xs).map_err(|(i, m)| {
        let at = if xs.len() > 1 {
            format!("{path}[{i}]")
        } else {
            path.to_string()
        };
        InputError::new(at, m)
    })
}

/// The projection tolerances of a region (`tolerance`).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ToleranceSpec {
    pub area: Option<f64>,
    pub area_rel: Option<f64>,
    pub distance: Option<f64>,
    pub max_solves: Option<usize>,
    /// `"parametric"` (default) or `"iterative"`: [`ProjectionMethod`].
    pub method: Option<String>,
}

/// The projection config of `tolerance` (the defaults where it is absent).
pub fn projection(t: Option<&ToleranceSpec>) -> Result<ProjectionConfig, InputError> {
    let Some(t) = t else {
        return Ok(ProjectionConfig::default());
    };
    let mut cfg = ProjectionConfig::with_tolerances(t.area, t.area_rel, t.distance, t.max_solves)
        .map_err(|(k, m)| InputError::new(format!("tolerance.{k}"), m))?;
    if let Some(m) = &t.method {
        cfg.method = ProjectionMethod::parse(m).ok_or_else(|| {
            InputError::new(
                "tolerance.method",
                format!(
                    "unknown projection method \"{}\"; use {}",
                    echo(m),
                    ProjectionMethod::NAMES
                ),
            )
        })?;
    }
    Ok(cfg)
}

/// The solver of `solver`: `"auto"` (default) or `"clarabel"`.
pub fn backend(name: Option<&str>) -> Result<Backend, InputError> {
    match name {
        None => Ok(Backend::default()),
        Some(n) => Backend::parse(n).ok_or_else(|| {
            InputError::new(
                "solver",
                format!(
                    "unknown solver \"{}\"; use \"auto\" or \"clarabel\"",
                    echo(n)
                ),
            )
        }),
    }
}

/// The friction model of a name and a pyramid's edge count (keys `model` and `edges`; each
/// front end names them its own way).
pub fn friction(name: Option<&str>, edges: Option<usize>) -> Result<FrictionModel, InputError> {
    let edges = edges.unwrap_or(4);
    let name = name.unwrap_or("pyramid_outer");
    let model = FrictionModel::parse(name, edges).ok_or_else(|| {
        InputError::new(
            "model",
            format!(
                "unknown friction model \"{}\"; use {FRICTION_MODELS}",
                echo(name)
            ),
        )
    })?;
    if !(3..=bounds::MAX_FRICTION_EDGES).contains(&edges) {
        return Err(InputError::new(
            "edges",
            format!(
                "{edges}: a pyramid has 3 to {} edges",
                bounds::MAX_FRICTION_EDGES
            ),
        ));
    }
    Ok(model)
}

/// What one analysis says of one task: the results of a row of the `regions` table (the task's
/// inputs are the engine's to add). `None` and empty where the analysis has no such value.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Row {
    /// `ok`, `degenerate`, `empty`, `unbounded`, `max_solves`, `solver_error`, the stance
    /// failures `ik_unreachable`, `ik_joint_limit`, `model_error`, or a global, volume or
    /// wrench status.
    pub status: String,
    /// What failed (IK: `limb: status (joint)`), or what a global region says of itself.
    pub detail: Option<String>,
    /// Volume rows: the height that replaces the task's trunk z.
    pub height: Option<f64>,
    pub area: Option<f64>,
    pub margin: Option<f64>,
    /// Volume rows: the task's volume (m³, the slices' areas over the heights), its bounds
    /// and the volume of the hull of its slices (the thesis's), on every slice row.
    pub volume: Option<f64>,
    pub volume_inner: Option<f64>,
    pub volume_outer: Option<f64>,
    pub hull_volume: Option<f64>,
    /// Global and volume rows: the area of the convex hull (the thesis's `G`) and the
    /// bounds `area_inner ≤ area ≤ area_outer` with their polygons.
    pub hull_area: Option<f64>,
    pub area_inner: Option<f64>,
    pub area_outer: Option<f64>,
    pub inner_vertices: Vec<[f64; 2]>,
    pub outer_vertices: Vec<[f64; 2]>,
    /// Wrench-polytope rows: the factors of the static gravito-inertial wrench and the FWP's
    /// vertex count.
    pub feasibility_factor: Option<f64>,
    pub cwc_factor: Option<f64>,
    pub wrench_vertices: Option<u32>,
    pub com: Option<[f64; 3]>,
    pub mass: Option<f64>,
    pub centroid: Option<[f64; 2]>,
    pub chebyshev: Option<([f64; 2], f64)>,
    pub vertices: Vec<[f64; 2]>,
    pub solves: u32,
}

impl Row {
    /// The row of a region polygon (global, volume slice, reachable): area, centroid,
    /// Chebyshev disc (an LP on `backend`) and vertices, and the CoM's margin in it when the
    /// CoM and mass are known.
    pub(crate) fn of_polygon(
        status: &str,
        detail: String,
        polygon: ConvexPolygon,
        solves: usize,
        com: Option<([f64; 3], f64)>,
        backend: Backend,
    ) -> Row {
        let mut row = Row {
            status: status.into(),
            detail: Some(detail),
            solves: solves as u32,
            ..Row::default()
        };
        if let Some((c, m)) = com {
            row.com = Some(c);
            row.mass = Some(m);
            row.margin = polygon.signed_distance([c[0], c[1]]);
        }
        if !polygon.is_empty() {
            let a = polygon.area();
            row.area = a.is_finite().then_some(a);
            row.centroid = polygon.centroid();
            row.chebyshev = polygon.chebyshev(backend).map(|c| (c.center, c.radius));
        }
        row.vertices = polygon.into_vertices();
        row
    }

    /// A row that only says why there is no result.
    pub fn failed(status: &str, detail: String) -> Row {
        Row {
            status: status.into(),
            detail: Some(detail),
            ..Row::default()
        }
    }
}

/// The row of a stance whose IK failed: `ik_unreachable` when a foothold is out of reach,
/// else `ik_joint_limit`, with the failing limbs (and joints) in the detail.
pub fn ik_failure(model: &RobotModel, spec: &ModelStanceSpec, ik: &[IkOutcome]) -> Row {
    let unreachable = ik
        .iter()
        .any(|k| matches!(k.status, IkStatus::Unreachable { .. }));
    let detail = spec
        .contacts
        .iter()
        .zip(ik)
        .filter(|(_, k)| k.status != IkStatus::Converged)
        .map(|(c, k)| match &k.status {
            IkStatus::JointLimit { joint, .. } => {
                format!("{}: joint_limit ({joint})", model.limbs[c.limb].name)
            }
            s => format!("{}: {}", model.limbs[c.limb].name, s.name()),
        })
        .collect::<Vec<_>>()
        .join("; ");
    let status = if unreachable {
        "ik_unreachable"
    } else {
        "ik_joint_limit"
    };
    Row::failed(status, detail)
}

/// One analysis of a job, with exactly its settings.
#[derive(Clone, Debug, PartialEq)]
pub enum Analysis {
    /// A local region (`friction`, `actuation`, `feasible`) of the task's stance.
    Local {
        kind: RegionKind,
        config: RegionConfig,
    },
    /// The global region of `kind` (feasible or actuation) with the task's stance as the
    /// default configuration: one row.
    Global {
        kind: RegionKind,
        config: RegionConfig,
        method: GlobalMethod,
    },
    /// The volume over trunk heights (which replace the task's trunk z): one row per height.
    Volume {
        kind: RegionKind,
        config: RegionConfig,
        method: GlobalMethod,
        heights: Vec<f64>,
    },
    /// The FWP of the task's stance and the feasibility factor of its static
    /// gravito-inertial wrench ([`wrench`]), its LPs on `backend`.
    WrenchPolytope { backend: Backend },
    /// The reachable region with the task's stance as the default configuration
    /// ([`reachable`]): one row.
    Reachable(reachable::ReachSettings),
}

impl Analysis {
    /// The `analysis` column: `friction`, `actuation`, `feasible`, `global_feasible`,
    /// `global_actuation`, `volume_feasible`, `volume_actuation` or `wrench_polytope`.
    pub fn name(&self) -> &'static str {
        match self {
            Analysis::Local { kind, .. } => kind.name(),
            Analysis::Global { kind, .. } if *kind == RegionKind::Actuation => "global_actuation",
            Analysis::Global { .. } => "global_feasible",
            Analysis::Volume { kind, .. } if *kind == RegionKind::Actuation => "volume_actuation",
            Analysis::Volume { .. } => "volume_feasible",
            Analysis::WrenchPolytope { .. } => "wrench_polytope",
            Analysis::Reachable(_) => "reachable_region",
        }
    }

    /// Rows per task: one, or one per height of a volume.
    pub fn rows(&self) -> usize {
        match self {
            Analysis::Volume { heights, .. } => heights.len(),
            _ => 1,
        }
    }

    /// The rows of this analysis for one task: `spec` is the task's stance and `built` its
    /// outcome (built once per task, shared by the task's analyses). Global analyses move
    /// the trunk, so the task's own pose failing is one outcome among others for them.
    pub fn run(
        &self,
        model: &RobotModel,
        spec: &ModelStanceSpec,
        built: &StanceOutcome,
        ws: &mut RegionWorkspace,
    ) -> Vec<Row> {
        let ready = match built {
            StanceOutcome::Ready(ms) => Some(ms),
            StanceOutcome::IkFailed { .. } => None,
        };
        match (self, built) {
            (
                Analysis::Global {
                    kind,
                    config,
                    method,
                },
                _,
            ) => {
                let com = ready.map(|ms| (ms.com, ms.stance.mass));
                vec![global::region_row(
                    model,
                    spec,
                    (*kind, config, method),
                    com,
                    ws,
                )]
            }
            (
                Analysis::Volume {
                    kind,
                    config,
                    method,
                    heights,
                },
                _,
            ) => global::volume_rows(model, spec, (*kind, config, method), heights, ws),
            (Analysis::Reachable(s), _) => {
                let com = ready.map(|ms| (ms.com, ms.stance.mass));
                vec![reachable::row(model, spec, s, com)]
            }
            (_, StanceOutcome::IkFailed { ik, .. }) => vec![ik_failure(model, spec, ik)],
            (Analysis::Local { kind, config }, StanceOutcome::Ready(ms)) => {
                vec![local::row(ms, *kind, config, ws)]
            }
            (Analysis::WrenchPolytope { backend }, StanceOutcome::Ready(ms)) => {
                vec![wrench::row(ms, *backend)]
            }
        }
    }

    /// A one-line summary of the settings, with units (`legfeas plan`).
    pub fn describe(&self) -> String {
        let proj = |c: &RegionConfig| {
            let p = &c.projection;
            format!(
                "tolerance: area {} m², area_rel {}, distance {} m, max_solves {}; solver {}",
                bounds::show(p.area_abs),
                bounds::show(p.area_rel),
                bounds::show(p.distance),
                p.max_solves,
                c.backend.name()
            )
        };
        match self {
            Analysis::Local { config, .. } => proj(config),
            Analysis::Global { config, method, .. } => {
                format!("{}; {}", global::describe_method(method), proj(config))
            }
            Analysis::Volume {
                config,
                method,
                heights,
                ..
            } => format!(
                "{}; {} heights {} … {} m; {}",
                global::describe_method(method),
                heights.len(),
                heights[0],
                heights[heights.len() - 1],
                proj(config)
            ),
            Analysis::WrenchPolytope { backend } => format!(
                "FWP vertices; factor of the static wrench about the vertex mean; solver {}",
                backend.name()
            ),
            Analysis::Reachable(s) => s.describe(),
        }
    }
}

/// Where model names in problems are looked up.
pub trait ModelSource {
    /// The parsed sidecar and URDF of a model (no overrides applied yet).
    fn describe(&self, name: &str) -> Result<ModelDescription, InputError>;
    /// The model with design overrides.
    fn load(&self, name: &str, overrides: &Overrides) -> Result<RobotModel, InputError> {
        self.describe(name)?.build(overrides).map_err(model_error)
    }
}

/// The models compiled into the library (`models/`).
pub struct ShippedModels;

impl ModelSource for ShippedModels {
    fn describe(&self, name: &str) -> Result<ModelDescription, InputError> {
        match shipped::SHIPPED.iter().find(|s| s.0 == name) {
            Some(s) => ModelDescription::parse(s.1, s.2, &format!("models/{}/model.toml", s.0))
                .map_err(model_error),
            None => Err(InputError::new(
                "model",
                format!(
                    "no shipped model \"{}\"{}; use one of {:?} or the path of a model.toml",
                    echo(name),
                    did_you_mean(
                        name,
                        &shipped::names()
                            .iter()
                            .map(|s| s.to_string())
                            .collect::<Vec<_>>()
                    ),
                    shipped::names()
                ),
            )),
        }
    }
}

/// A model error inside a problem: reported under `model` (or `overrides.…`).
pub fn model_error(e: ModelError) -> InputError {
    let path = if e.key.starts_with("overrides") {
        e.key.clone()
    } else {
        "model".to_string()
    };
    InputError::new(path, e.to_string())
}
