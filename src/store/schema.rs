//! Layer 9 (store). The one place where output columns, types and units are defined
//! (output schema version [`crate::job::plan::OUTPUT_SCHEMA_VERSION`]).
//!
//! `regions` table, one row per task and analysis, columns in this order:
//!
//! | column | type | meaning |
//! |---|---|---|
//! | `task_id` | u64 | stable task id (row-major index of points × axes × samples) |
//! | `chunk_id` | u32 | the chunk (and part file) of the task |
//! | `analysis` | string | `friction`, `actuation`, `feasible`; `global_feasible`, `global_actuation` (one row per task); `volume_feasible`, `volume_actuation` (one row per height, `trunk_z_m` the height); `wrench_polytope` |
//! | `model` | string | model name |
//! | `stance_legs` | string | stance limbs, e.g. `lf,rf,lh` |
//! | `friction_model` | string | `pyramid_outer`, `pyramid_inner`, `cone` |
//! | `mu`, `payload_kg` | f64 | friction coefficient, payload mass |
//! | `trunk_x_m` … `trunk_z_m`, `trunk_roll_rad` … `trunk_yaw_rad` | f64 | trunk pose |
//! | `terrain_roll_rad`, `terrain_pitch_rad` | f64 | terrain tilt of the contact normals |
//! | `sample_id` | u32, null | the seeded sample, null without `[samples]` |
//! | *job-specific parameters* | f64, null | one per override or foot-offset parameter of the job's axes and points, e.g. `torque_scale_kfe`, `foot_lf_dz_m`; null where the task does not set it |
//! | `status` | string | `ok`, `degenerate`, `empty`, `unbounded`, `max_solves`, `solver_error`, `ik_unreachable`, `ik_joint_limit`, `model_error`; global rows: `ok`, `not_converged`, `ik_failure`, `empty`, `too_many_samples`; volume rows also `singular`; wrench-polytope rows `ok`, `empty`, `unbounded`, `solver_error`, `too_many_vertices` |
//! | `detail` | string, null | what failed (IK: the limbs and joints); global and volume rows: directions converged or samples feasible, and the singular ratio |
//! | `area_m2`, `margin_m` | f64, null | region area; signed distance of the CoM to its boundary (positive inside; for a global region, of the CoM at the task's trunk pose) |
//! | `volume_m3` | f64, null | volume rows: the volume of the hull of the task's slices (the same on each slice row) |
//! | `feasibility_factor`, `cwc_factor` | f64, null | wrench-polytope rows: `s` of the static gravito-inertial wrench against the FWP and the capped CWC (vertex-mean centres) |
//! | `com_x_m`, `com_y_m`, `com_z_m`, `mass_kg` | f64, null | whole-body CoM and mass of the configuration |
//! | `centroid_x_m`, `centroid_y_m`, `chebyshev_x_m`, `chebyshev_y_m`, `chebyshev_radius_m` | f64, null | region centroid, largest inscribed disc |
//! | `n_vertices`, `solves` | u32 | polygon size, LP/SOCP solves |
//! | `wrench_vertices` | u32, null | wrench-polytope rows: the FWP's vertex count |
//! | `vertices` | list<struct<x_m: f64, y_m: f64>> | the region, counter-clockwise |
//! | `compute_time_us` | f64 | computation time of the row (the stance build counts in a task's first row) |
//!
//! `limit_cycles` table, one row per task (parameter set and stance time):
//!
//! | column | type | meaning |
//! |---|---|---|
//! | `task_id`, `chunk_id` | u64, u32 | |
//! | `model` | string | `hyq_bounding` |
//! | `stance_time_s` | f64 | |
//! | `mass_kg`, `gravity_mps2`, `radius_of_gyration_m`, `hip_spacing_m`, `com_offset_m`, `foot_depth_m`, `apex_height_m`, `dt_s` | f64 | the task's model parameters |
//! | `status` | string | `converged`, `not_converged`, `diverged`, `too_many_steps` |
//! | `theta0_rad`, `theta_dot0_radps` | f64 | fixed point at the apex |
//! | `front_x_ns`, `front_z_ns`, `hind_x_ns`, `hind_z_ns` | f64 | impulse amplitudes (N·s) |
//! | `residual`, `cost` | f64 | periodicity residual (max abs), cost (Eq. 3-7) |
//! | `max_abs_eigenvalue`, `pitch_determinant` | f64 | |
//! | `eigenvalues` | list<struct<re: f64, im: f64>> | spectrum of the exact Poincaré Jacobian, by decreasing modulus |
//! | `conservation_vertical_ns`, `conservation_vertical_relative`, `conservation_horizontal_ns` | f64 | Eq. 3-8 (J = a), relative to m g T, Eq. 3-9 |
//! | `stable` | bool | no eigenvalue outside the unit circle |
//! | `compute_time_us` | f64 | |

use crate::exec::{CycleRecord, RegionRecord};
use crate::job::plan::{CYCLE_COLUMNS, TERRAIN_COLUMNS, TRUNK_COLUMNS};
use arrow_array::BooleanArray;
use arrow_array::{
    ArrayRef, Float64Array, ListArray, RecordBatch, StringArray, StructArray, UInt32Array,
    UInt64Array,
};
use arrow_buffer::OffsetBuffer;
use arrow_schema::{DataType, Field, Fields, Schema};
use std::sync::Arc;

/// The always-present parameter columns, in order: `mu`, `payload_kg`, the trunk pose, the
/// terrain tilt.
fn fixed_params() -> impl Iterator<Item = &'static str> {
    ["mu", "payload_kg"]
        .into_iter()
        .chain(TRUNK_COLUMNS)
        .chain(TERRAIN_COLUMNS)
}
const RESULTS: [&str; 15] = [
    "area_m2",
    "margin_m",
    "volume_m3",
    "feasibility_factor",
    "cwc_factor",
    "com_x_m",
    "com_y_m",
    "com_z_m",
    "mass_kg",
    "centroid_x_m",
    "centroid_y_m",
    "chebyshev_x_m",
    "chebyshev_y_m",
    "chebyshev_radius_m",
    "compute_time_us",
];

fn vertex_fields() -> Fields {
    Fields::from(vec![
        Field::new("x_m", DataType::Float64, false),
        Field::new("y_m", DataType::Float64, false),
    ])
}

/// The schema of the `regions` table for a job with these job-specific parameter columns.
pub fn regions_schema(extra: &[String]) -> Arc<Schema> {
    let mut f = vec![
        Field::new("task_id", DataType::UInt64, false),
        Field::new("chunk_id", DataType::UInt32, false),
        Field::new("analysis", DataType::Utf8, false),
        Field::new("model", DataType::Utf8, false),
        Field::new("stance_legs", DataType::Utf8, false),
        Field::new("friction_model", DataType::Utf8, false),
    ];
    for c in fixed_params() {
        f.push(Field::new(c, DataType::Float64, false));
    }
    f.push(Field::new("sample_id", DataType::UInt32, true));
    for c in extra {
        f.push(Field::new(c, DataType::Float64, true));
    }
    f.push(Field::new("status", DataType::Utf8, false));
    f.push(Field::new("detail", DataType::Utf8, true));
    for c in &RESULTS[..RESULTS.len() - 1] {
        f.push(Field::new(*c, DataType::Float64, true));
    }
    f.push(Field::new("n_vertices", DataType::UInt32, false));
    f.push(Field::new("solves", DataType::UInt32, false));
    f.push(Field::new("wrench_vertices", DataType::UInt32, true));
    f.push(Field::new(
        "vertices",
        DataType::List(Arc::new(Field::new(
            "item",
            DataType::Struct(vertex_fields()),
            false,
        ))),
        false,
    ));
    f.push(Field::new("compute_time_us", DataType::Float64, false));
    Arc::new(Schema::new(f))
}

fn f64s(it: impl Iterator<Item = Option<f64>>) -> ArrayRef {
    Arc::new(
        it.map(|x| x.filter(|v| v.is_finite()))
            .collect::<Float64Array>(),
    )
}

/// Records → one Arrow batch of `schema` (pure: no files).
pub fn to_record_batch(
    schema: &Arc<Schema>,
    model: &str,
    extra: &[String],
    r: &[RegionRecord],
) -> Result<RecordBatch, arrow_schema::ArrowError> {
    let mut cols: Vec<ArrayRef> = vec![
        Arc::new(r.iter().map(|x| x.task_id).collect::<UInt64Array>()),
        Arc::new(r.iter().map(|x| x.chunk_id).collect::<UInt32Array>()),
        Arc::new(r.iter().map(|x| Some(x.analysis)).collect::<StringArray>()),
        Arc::new(r.iter().map(|_| Some(model)).collect::<StringArray>()),
        Arc::new(
            r.iter()
                .map(|x| Some(x.stance_legs.as_str()))
                .collect::<StringArray>(),
        ),
        Arc::new(
            r.iter()
                .map(|x| Some(x.friction_model))
                .collect::<StringArray>(),
        ),
    ];
    let fixed = |x: &RegionRecord, i: usize| match i {
        0 => x.mu,
        1 => x.payload_kg,
        2..=7 => x.trunk[i - 2],
        _ => x.terrain[i - 8],
    };
    for i in 0..fixed_params().count() {
        cols.push(Arc::new(
            r.iter().map(|x| fixed(x, i)).collect::<Float64Array>(),
        ));
    }
    cols.push(Arc::new(
        r.iter().map(|x| x.sample_id).collect::<UInt32Array>(),
    ));
    for k in 0..extra.len() {
        cols.push(f64s(r.iter().map(|x| Some(x.extra[k]))));
    }
    cols.push(Arc::new(
        r.iter()
            .map(|x| Some(x.status.as_str()))
            .collect::<StringArray>(),
    ));
    cols.push(Arc::new(
        r.iter()
            .map(|x| x.detail.as_deref())
            .collect::<StringArray>(),
    ));
    let com = |x: &RegionRecord, i: usize| x.com.map(|c| c[i]);
    cols.push(f64s(r.iter().map(|x| x.area)));
    cols.push(f64s(r.iter().map(|x| x.margin)));
    cols.push(f64s(r.iter().map(|x| x.volume)));
    cols.push(f64s(r.iter().map(|x| x.feasibility_factor)));
    cols.push(f64s(r.iter().map(|x| x.cwc_factor)));
    for i in 0..3 {
        cols.push(f64s(r.iter().map(|x| com(x, i))));
    }
    cols.push(f64s(r.iter().map(|x| x.mass)));
    for i in 0..2 {
        cols.push(f64s(r.iter().map(|x| x.centroid.map(|c| c[i]))));
    }
    for i in 0..2 {
        cols.push(f64s(r.iter().map(|x| x.chebyshev.map(|c| c.0[i]))));
    }
    cols.push(f64s(r.iter().map(|x| x.chebyshev.map(|c| c.1))));
    cols.push(Arc::new(
        r.iter()
            .map(|x| x.vertices.len() as u32)
            .collect::<UInt32Array>(),
    ));
    cols.push(Arc::new(
        r.iter().map(|x| x.solves).collect::<UInt32Array>(),
    ));
    cols.push(Arc::new(
        r.iter().map(|x| x.wrench_vertices).collect::<UInt32Array>(),
    ));
    let xs: Float64Array = r
        .iter()
        .flat_map(|x| x.vertices.iter().map(|v| v[0]))
        .collect();
    let ys: Float64Array = r
        .iter()
        .flat_map(|x| x.vertices.iter().map(|v| v[1]))
        .collect();
    let points = StructArray::try_new(vertex_fields(), vec![Arc::new(xs), Arc::new(ys)], None)?;
    let offsets = OffsetBuffer::<i32>::from_lengths(r.iter().map(|x| x.vertices.len()));
    let item = Arc::new(Field::new("item", DataType::Struct(vertex_fields()), false));
    cols.push(Arc::new(ListArray::try_new(
        item,
        offsets,
        Arc::new(points),
        None,
    )?));
    cols.push(Arc::new(
        r.iter()
            .map(|x| x.compute_time_us)
            .collect::<Float64Array>(),
    ));
    RecordBatch::try_new(schema.clone(), cols)
}

fn eig_fields() -> Fields {
    Fields::from(vec![
        Field::new("re", DataType::Float64, false),
        Field::new("im", DataType::Float64, false),
    ])
}

const CYCLE_RESULTS: [&str; 14] = [
    "theta0_rad",
    "theta_dot0_radps",
    "front_x_ns",
    "front_z_ns",
    "hind_x_ns",
    "hind_z_ns",
    "residual",
    "cost",
    "max_abs_eigenvalue",
    "pitch_determinant",
    "conservation_vertical_ns",
    "conservation_vertical_relative",
    "conservation_horizontal_ns",
    "compute_time_us",
];

/// The schema of the `limit_cycles` table.
pub fn cycles_schema() -> Arc<Schema> {
    let mut f = vec![
        Field::new("task_id", DataType::UInt64, false),
        Field::new("chunk_id", DataType::UInt32, false),
        Field::new("model", DataType::Utf8, false),
        Field::new("stance_time_s", DataType::Float64, false),
    ];
    for c in CYCLE_COLUMNS {
        f.push(Field::new(c, DataType::Float64, false));
    }
    f.push(Field::new("status", DataType::Utf8, false));
    for c in &CYCLE_RESULTS[..13] {
        f.push(Field::new(*c, DataType::Float64, false));
    }
    f.push(Field::new(
        "eigenvalues",
        DataType::List(Arc::new(Field::new(
            "item",
            DataType::Struct(eig_fields()),
            false,
        ))),
        false,
    ));
    f.push(Field::new("stable", DataType::Boolean, false));
    f.push(Field::new("compute_time_us", DataType::Float64, false));
    Arc::new(Schema::new(f))
}

/// Limit-cycle records → one Arrow batch (pure: no files).
pub fn cycles_batch(
    schema: &Arc<Schema>,
    r: &[CycleRecord],
) -> Result<RecordBatch, arrow_schema::ArrowError> {
    let f64col = |g: &dyn Fn(&CycleRecord) -> f64| -> ArrayRef {
        Arc::new(r.iter().map(g).collect::<Float64Array>())
    };
    let mut cols: Vec<ArrayRef> = vec![
        Arc::new(r.iter().map(|x| x.task_id).collect::<UInt64Array>()),
        Arc::new(r.iter().map(|x| x.chunk_id).collect::<UInt32Array>()),
        Arc::new(
            r.iter()
                .map(|_| Some("hyq_bounding"))
                .collect::<StringArray>(),
        ),
        f64col(&|x| x.solution.stance_time),
    ];
    for i in 0..CYCLE_COLUMNS.len() {
        cols.push(f64col(&|x| x.params.get(i)));
    }
    cols.push(Arc::new(
        r.iter()
            .map(|x| Some(x.solution.status.name()))
            .collect::<StringArray>(),
    ));
    cols.push(f64col(&|x| x.solution.theta0));
    cols.push(f64col(&|x| x.solution.theta_dot0));
    cols.push(f64col(&|x| x.solution.amplitudes.fx));
    cols.push(f64col(&|x| x.solution.amplitudes.fz));
    cols.push(f64col(&|x| x.solution.amplitudes.hx));
    cols.push(f64col(&|x| x.solution.amplitudes.hz));
    cols.push(f64col(&|x| x.solution.residual));
    cols.push(f64col(&|x| x.solution.cost));
    cols.push(f64col(&|x| x.solution.max_abs_eigenvalue));
    cols.push(f64col(&|x| x.solution.pitch_determinant));
    cols.push(f64col(&|x| x.solution.conservation_vertical));
    cols.push(f64col(&|x| x.solution.conservation_vertical_relative));
    cols.push(f64col(&|x| x.solution.conservation_horizontal));
    let re: Float64Array = r
        .iter()
        .flat_map(|x| x.solution.eigenvalues.iter().map(|e| e.re))
        .collect();
    let im: Float64Array = r
        .iter()
        .flat_map(|x| x.solution.eigenvalues.iter().map(|e| e.im))
        .collect();
    let pairs = StructArray::try_new(eig_fields(), vec![Arc::new(re), Arc::new(im)], None)?;
    let offsets = OffsetBuffer::<i32>::from_lengths(r.iter().map(|x| x.solution.eigenvalues.len()));
    let item = Arc::new(Field::new("item", DataType::Struct(eig_fields()), false));
    cols.push(Arc::new(ListArray::try_new(
        item,
        offsets,
        Arc::new(pairs),
        None,
    )?));
    cols.push(Arc::new(
        r.iter()
            .map(|x| Some(x.solution.stable))
            .collect::<BooleanArray>(),
    ));
    cols.push(f64col(&|x| x.compute_time_us));
    RecordBatch::try_new(schema.clone(), cols)
}
