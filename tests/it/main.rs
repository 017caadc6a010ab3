#![allow(clippy::needless_range_loop)]
//! The single integration-test binary. What goes where:
//! * `architecture` — the layer rule of the crate doc;
//! * `geometry` — convex polygons and the iterative projection against analytic shapes;
//! * `lp` — the warm-started simplex against Clarabel on random programs;
//! * `regions` — physical invariants of the friction, actuation and feasible regions, with
//!   property tests over random stances (near-degenerate ones included);
//! * `reference` — agreement with data computed independently of legfeas
//!   (`tests/reference/`, see the PROVENANCE files there);
//! * `robot` — models from URDF: kinematics against Pinocchio, IK, overrides, model-based regions;
//! * `batch` — `legfeas plan` / `run` on job files: crash safety, determinism, bad jobs, locks;
//! * `sampling` — `[samples]` in jobs: uniform and CVT stance samples, their columns and values;
//! * `cli` — `legfeas eval` as a subprocess: results, timing, bad input and exit codes;
//! * `registry` — the one list of analysis kinds, shared by jobs and problems;
//! * `import` — `legfeas model import`: detection against the shipped sidecars, SRDF
//!   mistakes, hostile model files.

mod architecture;
mod batch;
mod cli;
mod common;
mod cycle;
mod fixtures;
mod fuzz;
mod geometry;
mod global;
mod global_bounds;
mod hostile;
mod import;
mod lp;
mod reference;
mod regions;
mod registry;
mod robot;
mod sampling;
mod schema;
mod soles;
mod wrench;
