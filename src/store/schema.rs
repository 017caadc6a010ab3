//! Layer 9 (store). The one place where output columns, types and units are defined
//! (output schema version [`crate::job::plan::OUTPUT_SCHEMA_VERSION`]): one column table per
//! table — [`regions_columns`] and [`cycles_columns`] — each column with its name (units in
//! the name), type, nullability, meaning and the accessor that reads it from a record. The
//! Arrow schema and every part ([`super::part`]) are built from that table and nothing else,
//! so a column cannot be mislabelled by its position; the README's column lists are
//! [`markdown`] of these tables (a test keeps them equal).
//!
//! Nullable `f64` columns hold null for a missing or non-finite value; non-nullable ones hold
//! the value as computed (a failed limit cycle's NaN stays NaN).

use crate::exec::{CycleRecord, RegionRecord};
use crate::job::plan::{CYCLE_COLUMNS, TERRAIN_COLUMNS, TRUNK_COLUMNS};
use arrow_schema::{DataType, Field, Fields, Schema};
use std::borrow::Cow;
use std::sync::Arc;

/// The names of the columns that the figures read (`legfeas plot`); the column tables below
/// use these constants, so a rename reaches the readers.
pub mod names {
    pub(crate) const TASK_ID: &str = "task_id";
    pub(crate) const ANALYSIS: &str = "analysis";
    pub(crate) const MARGIN: &str = "margin_m";
    pub(crate) const COM_X: &str = "com_x_m";
    pub(crate) const COM_Y: &str = "com_y_m";
    pub(crate) const VERTICES: &str = "vertices";
    /// The fields of each vertex of [`VERTICES`].
    pub(crate) const VERTEX_FIELDS: [&str; 2] = ["x_m", "y_m"];
}

/// How a column reads its value from a record of type `R`.
pub enum Get<R> {
    U64(fn(&R) -> u64),
    U32(fn(&R) -> Option<u32>),
    Str(fn(&R) -> Option<&str>),
    F64(fn(&R) -> Option<f64>),
    Bool(fn(&R) -> bool),
    /// A list of `(a, b)` pairs stored as `list<struct<a: f64, b: f64>>` with these names
    /// (borrowed where the record holds them, so writing a chunk copies no vertex list).
    Pairs(fn(&R) -> Cow<'_, [[f64; 2]]>, [&'static str; 2]),
    /// The dataset's model name (the same on every row).
    Model,
    /// The `k`-th job-specific parameter column.
    Extra(usize),
}

/// One column of a table.
pub struct Column<R> {
    pub name: String,
    pub nullable: bool,
    /// What it holds, with its unit where the name does not say it (the README's words).
    pub doc: &'static str,
    pub get: Get<R>,
}

fn col<R>(name: &str, nullable: bool, doc: &'static str, get: Get<R>) -> Column<R> {
    Column {
        name: name.to_string(),
        nullable,
        doc,
        get,
    }
}

impl<R> Column<R> {
    /// The column's type as the README writes it.
    pub(crate) fn type_name(&self) -> String {
        let t = match &self.get {
            Get::U64(_) => "u64".to_string(),
            Get::U32(_) => "u32".into(),
            Get::Str(_) | Get::Model => "string".into(),
            Get::F64(_) | Get::Extra(_) => "f64".into(),
            Get::Bool(_) => "bool".into(),
            Get::Pairs(_, [a, b]) => format!("list<struct<{a}: f64, {b}: f64>>"),
        };
        if self.nullable {
            format!("{t}, null")
        } else {
            t
        }
    }

    fn field(&self) -> Field {
        let dt = match &self.get {
            Get::U64(_) => DataType::UInt64,
            Get::U32(_) => DataType::UInt32,
            Get::Str(_) | Get::Model => DataType::Utf8,
            Get::F64(_) | Get::Extra(_) => DataType::Float64,
            Get::Bool(_) => DataType::Boolean,
            Get::Pairs(_, names) => DataType::List(Arc::new(Field::new(
                "item",
                DataType::Struct(pair_fields(names)),
                false,
            ))),
        };
        Field::new(self.name.as_str(), dt, self.nullable)
    }
}

fn pair_fields(names: &[&'static str; 2]) -> Fields {
    Fields::from(vec![
        Field::new(names[0], DataType::Float64, false),
        Field::new(names[1], DataType::Float64, false),
    ])
}

const STATUS_DOC: &str = "`ok`, `degenerate`, `empty`, `unbounded`, `max_solves`, `solver_error`, `ik_unreachable`, `ik_joint_limit`, `model_error`; global rows `ok`, `not_converged`, `ik_failure`, `empty`, `too_many_samples`; volume rows also `singular`; wrench-polytope rows `ok`, `empty`, `unbounded`, `solver_error`, `too_many_vertices`, `unsupported` (limbs with soles)";

/// The columns of the `regions` table, in order, for a job whose job-specific parameter
/// columns are `extra`.
pub fn regions_columns(extra: &[String]) -> Vec<Column<RegionRecord>> {
    type R = RegionRecord;
    let mut c = vec![
        col(names::TASK_ID, false, "stable task id (row-major index of points × axes × samples)", Get::U64(|r: &R| r.task_id)),
        col("chunk_id", false, "the chunk of the task (the unit of resume; a part holds one or more)", Get::U32(|r: &R| Some(r.chunk_id))),
        col(names::ANALYSIS, false, "`friction`, `actuation`, `feasible`; `global_feasible`, `global_actuation` (one row per task); `volume_feasible`, `volume_actuation` (one row per height, `trunk_z_m` the height); `wrench_polytope`", Get::Str(|r: &R| Some(r.analysis))),
        col("model", false, "model name", Get::Model),
        col("stance_legs", false, "stance limbs, e.g. `lf,rf,lh`", Get::Str(|r: &R| Some(&r.stance_legs))),
        col("friction_model", false, "`pyramid_outer`, `pyramid_inner`, `cone`", Get::Str(|r: &R| Some(r.friction_model))),
        col("mu", false, "friction coefficient", Get::F64(|r: &R| Some(r.mu))),
        col("payload_kg", false, "payload mass", Get::F64(|r: &R| Some(r.payload_kg))),
    ];
    let trunk: [fn(&R) -> Option<f64>; 6] = [
        |r| Some(r.trunk[0]),
        |r| Some(r.trunk[1]),
        |r| Some(r.trunk[2]),
        |r| Some(r.trunk[3]),
        |r| Some(r.trunk[4]),
        |r| Some(r.trunk[5]),
    ];
    for (name, get) in TRUNK_COLUMNS.iter().zip(trunk) {
        c.push(col(
            name,
            false,
            "the task's trunk pose (samples included)",
            Get::F64(get),
        ));
    }
    let terrain: [fn(&R) -> Option<f64>; 2] = [|r| Some(r.terrain[0]), |r| Some(r.terrain[1])];
    for (name, get) in TERRAIN_COLUMNS.iter().zip(terrain) {
        c.push(col(
            name,
            false,
            "terrain tilt of every contact normal",
            Get::F64(get),
        ));
    }
    c.push(col(
        "sample_id",
        true,
        "the seeded sample, null without `[samples]`",
        Get::U32(|r: &R| r.sample_id),
    ));
    c.push(col(
        "sample_round",
        true,
        "the sampling round of the sample (0 for `uniform` and `cvt`; adaptive: 0 for the CVT, then the refinement round), null without `[samples]`",
        Get::U32(|r: &R| r.sample_round),
    ));
    c.push(col(
        "refines_sample",
        true,
        "`[samples]` method `adaptive`, rounds ≥ 1: the sample whose uncertain cell (a neighbour of it answers differently) this sample was placed in",
        Get::U32(|r: &R| r.refines_sample),
    ));
    c.push(col(
        "cell_volume",
        true,
        "`[samples]` methods `cvt` and `adaptive`: the volume of the sample's Voronoi cell in the box of the sampled dimensions (their units' product; the cells sum to the box): the sample's weight in area or probability estimates. Adaptive: the cell in the tessellation of the samples up to the sample's round (the final weights of every sample are in `samples.parquet`)",
        Get::F64(|r: &R| r.cell_volume),
    ));
    for (k, name) in extra.iter().enumerate() {
        c.push(col(name, true, "a job-specific parameter: one column per design override (of `[model] overrides`, the axes or the points) and per foot-offset parameter of the axes and points, e.g. `torque_scale_kfe`, `foot_lf_dz_m`; null where the task does not set it", Get::Extra(k)));
    }
    c.extend([
        col("status", false, STATUS_DOC, Get::Str(|r: &R| Some(r.row.status.as_str()))),
        col("detail", true, "what failed (IK: the limbs and joints); global and volume rows: directions converged or samples feasible, and the singular ratio", Get::Str(|r: &R| r.row.detail.as_deref())),
        col("area_m2", true, "region area (global and volume rows: of the region itself, which need not be convex)", Get::F64(|r: &R| r.row.area)),
        col("hull_area_m2", true, "global and volume rows: the area of the region's convex hull (the thesis's G)", Get::F64(|r: &R| r.row.hull_area)),
        col("area_inner_m2", true, "global and volume rows: the inner bound's area (SIP: every vertex certified feasible; grid, plain Voronoi: the cells whose neighbours are all feasible; refined Voronoi, trace: the crossings' feasible ends)", Get::F64(|r: &R| r.row.area_inner)),
        col("area_outer_m2", true, "global and volume rows: the outer bound's area (nothing feasible outside it, up to what the rays or cells resolve)", Get::F64(|r: &R| r.row.area_outer)),
        col(names::MARGIN, true, "signed distance of the whole-body CoM to the region's boundary, positive inside (global rows: of the CoM at the task's trunk pose)", Get::F64(|r: &R| r.row.margin)),
        col("volume_m3", true, "volume rows: the task's volume, the slices' areas integrated over the heights by the trapezoid rule (the same on each slice row)", Get::F64(|r: &R| r.row.volume)),
        col("volume_inner_m3", true, "volume rows: the same of the slices' inner bounds", Get::F64(|r: &R| r.row.volume_inner)),
        col("volume_outer_m3", true, "volume rows: the same of the slices' outer bounds", Get::F64(|r: &R| r.row.volume_outer)),
        col("hull_volume_m3", true, "volume rows: the volume of the convex hull of the stacked slices' hulls (the thesis's)", Get::F64(|r: &R| r.row.hull_volume)),
        col("feasibility_factor", true, "wrench-polytope rows: `s` of the static gravito-inertial wrench against the FWP (vertex-mean centre)", Get::F64(|r: &R| r.row.feasibility_factor)),
        col("cwc_factor", true, "wrench-polytope rows: `s` against the CWC capped like the FWP (vertex-mean centre)", Get::F64(|r: &R| r.row.cwc_factor)),
        col(names::COM_X, true, "whole-body CoM of the configuration", Get::F64(|r: &R| r.row.com.map(|c| c[0]))),
        col(names::COM_Y, true, "whole-body CoM of the configuration", Get::F64(|r: &R| r.row.com.map(|c| c[1]))),
        col("com_z_m", true, "whole-body CoM of the configuration", Get::F64(|r: &R| r.row.com.map(|c| c[2]))),
        col("mass_kg", true, "whole-body mass of the configuration (payload included)", Get::F64(|r: &R| r.row.mass)),
        col("centroid_x_m", true, "region centroid", Get::F64(|r: &R| r.row.centroid.map(|c| c[0]))),
        col("centroid_y_m", true, "region centroid", Get::F64(|r: &R| r.row.centroid.map(|c| c[1]))),
        col("chebyshev_x_m", true, "centre of the largest disc inside the region (global and volume rows: its hull)", Get::F64(|r: &R| r.row.chebyshev.map(|c| c.0[0]))),
        col("chebyshev_y_m", true, "centre of the largest disc inside the region", Get::F64(|r: &R| r.row.chebyshev.map(|c| c.0[1]))),
        col("chebyshev_radius_m", true, "radius of the largest disc inside the region (global and volume rows: its hull)", Get::F64(|r: &R| r.row.chebyshev.map(|c| c.1))),
        col("n_vertices", false, "polygon size", Get::U32(|r: &R| Some(r.row.vertices.len() as u32))),
        col("solves", false, "LP/SOCP solves", Get::U32(|r: &R| Some(r.row.solves))),
        col("wrench_vertices", true, "wrench-polytope rows: the FWP's vertex count", Get::U32(|r: &R| r.row.wrench_vertices)),
        col(names::VERTICES, false, "the region, counter-clockwise (global and volume rows: the region itself, a simple polygon that need not be convex)", Get::Pairs(|r: &R| Cow::Borrowed(&r.row.vertices), names::VERTEX_FIELDS)),
        col("inner_vertices", false, "global and volume rows: the inner bound, counter-clockwise (grid, plain Voronoi: its cells traced from the centre, for plots; refined Voronoi, trace: the crossings' feasible ends); empty otherwise", Get::Pairs(|r: &R| Cow::Borrowed(&r.row.inner_vertices), names::VERTEX_FIELDS)),
        col("outer_vertices", false, "global and volume rows: the outer bound, counter-clockwise (grid, plain Voronoi: traced, for plots; refined Voronoi, trace: the crossings' infeasible ends); empty otherwise", Get::Pairs(|r: &R| Cow::Borrowed(&r.row.outer_vertices), names::VERTEX_FIELDS)),
        col("compute_time_us", false, "computation time of the row (the stance's build and release count in the task's first row)", Get::F64(|r: &R| Some(r.compute_time_us))),
    ]);
    c
}

/// The columns of the `limit_cycles` table, in order.
pub fn cycles_columns() -> Vec<Column<CycleRecord>> {
    type R = CycleRecord;
    let mut c = vec![
        col(
            "task_id",
            false,
            "stable task id (row-major index of points × axes × stance times)",
            Get::U64(|r: &R| r.task_id),
        ),
        col(
            "chunk_id",
            false,
            "the chunk of the task (the unit of resume; a part holds one or more)",
            Get::U32(|r: &R| Some(r.chunk_id)),
        ),
        col("model", false, "`hyq_bounding`", Get::Model),
        col(
            "stance_time_s",
            false,
            "stance time",
            Get::F64(|r: &R| Some(r.solution.stance_time)),
        ),
    ];
    let params: [fn(&R) -> Option<f64>; 8] = [
        |r| Some(r.params.mass),
        |r| Some(r.params.gravity),
        |r| Some(r.params.radius_of_gyration),
        |r| Some(r.params.hip_spacing),
        |r| Some(r.params.com_offset),
        |r| Some(r.params.foot_depth),
        |r| Some(r.params.apex_height),
        |r| Some(r.params.dt),
    ];
    for (name, get) in CYCLE_COLUMNS.iter().zip(params) {
        c.push(col(
            name,
            false,
            "the task's bounding-model parameter",
            Get::F64(get),
        ));
    }
    c.extend([
        col(
            "status",
            false,
            "`converged`, `not_converged`, `diverged`, `too_many_steps`",
            Get::Str(|r: &R| Some(r.solution.status.name())),
        ),
        col(
            "theta0_rad",
            false,
            "pitch of the fixed point at the apex",
            Get::F64(|r: &R| Some(r.solution.theta0)),
        ),
        col(
            "theta_dot0_radps",
            false,
            "pitch rate of the fixed point at the apex",
            Get::F64(|r: &R| Some(r.solution.theta_dot0)),
        ),
        col(
            "front_x_ns",
            false,
            "impulse amplitude (N·s)",
            Get::F64(|r: &R| Some(r.solution.amplitudes.fx)),
        ),
        col(
            "front_z_ns",
            false,
            "impulse amplitude (N·s)",
            Get::F64(|r: &R| Some(r.solution.amplitudes.fz)),
        ),
        col(
            "hind_x_ns",
            false,
            "impulse amplitude (N·s)",
            Get::F64(|r: &R| Some(r.solution.amplitudes.hx)),
        ),
        col(
            "hind_z_ns",
            false,
            "impulse amplitude (N·s)",
            Get::F64(|r: &R| Some(r.solution.amplitudes.hz)),
        ),
        col(
            "residual",
            false,
            "periodicity residual (max abs)",
            Get::F64(|r: &R| Some(r.solution.residual)),
        ),
        col(
            "cost",
            false,
            "cost (Eq. 3-7)",
            Get::F64(|r: &R| Some(r.solution.cost)),
        ),
        col(
            "max_abs_eigenvalue",
            false,
            "largest modulus of the Poincaré map's eigenvalues",
            Get::F64(|r: &R| Some(r.solution.max_abs_eigenvalue)),
        ),
        col(
            "pitch_determinant",
            false,
            "`det Φ_θ`",
            Get::F64(|r: &R| Some(r.solution.pitch_determinant)),
        ),
        col(
            "conservation_vertical_ns",
            false,
            "Eq. 3-8 with `J = a`",
            Get::F64(|r: &R| Some(r.solution.conservation_vertical)),
        ),
        col(
            "conservation_vertical_relative",
            false,
            "Eq. 3-8 relative to `m g T`",
            Get::F64(|r: &R| Some(r.solution.conservation_vertical_relative)),
        ),
        col(
            "conservation_horizontal_ns",
            false,
            "Eq. 3-9",
            Get::F64(|r: &R| Some(r.solution.conservation_horizontal)),
        ),
        col(
            "eigenvalues",
            false,
            "spectrum of the exact Poincaré Jacobian, by decreasing modulus",
            Get::Pairs(
                |r: &R| {
                    Cow::Owned(
                        r.solution
                            .eigenvalues
                            .iter()
                            .map(|e| [e.re, e.im])
                            .collect(),
                    )
                },
                ["re", "im"],
            ),
        ),
        col(
            "stable",
            false,
            "no eigenvalue outside the unit circle",
            Get::Bool(|r: &R| r.solution.stable),
        ),
        col(
            "compute_time_us",
            false,
            "computation time of the row",
            Get::F64(|r: &R| Some(r.compute_time_us)),
        ),
    ]);
    c
}

/// The Arrow schema of a column table.
pub fn schema<R>(columns: &[Column<R>]) -> Arc<Schema> {
    Arc::new(Schema::new(
        columns.iter().map(Column::field).collect::<Vec<_>>(),
    ))
}

/// A column table as the README's Markdown table (`| column | type | meaning |`).
pub fn markdown<R>(columns: &[Column<R>]) -> String {
    let mut s = String::from("| column | type | meaning |\n|---|---|---|\n");
    for c in columns {
        s.push_str(&format!(
            "| `{}` | {} | {} |\n",
            c.name,
            c.type_name(),
            c.doc
        ));
    }
    s
}
