//! # legfeas — actuation-aware feasibility analysis of legged robots
//!
//! Where can a legged robot put its centre of mass without slipping or exceeding a joint
//! torque limit? This crate computes the friction region `Y_f`, the actuation region `Y_a`
//! and the local feasible region `Y_fa` of R. Orsolino's thesis (Alg. 1 and 2, §5-2, §5-3) by
//! projecting the static-equilibrium set onto the CoM plane: exactly, by the simplex's
//! parametric sweep, where the program is linear; by the thesis's iterative projection for
//! friction cones.
//!
//! ## Architecture map
//!
//! Layers, lowest first; a module uses only modules of lower layers (numerics never depend on
//! I/O):
//!
//! ```text
//! math(0), bounds(0) ← lp(1) ← geometry(2) ← feasibility(3), cycle(3) ← robot(4), wrench(4)
//!   ← global(5) ← analysis(6) ← eval(7), job(7) ← exec(8) ← io, store, plot(9)
//!   ← app, bench(10) ← bin: main.rs(11)
//! ```
//!
//! Siblings do not use each other: `eval` and `job` are two front ends over `analysis`;
//! `io` and `store` are the two file edges.
//!
//! * [`bounds`] — the one table of accepted input: the physical range of every kind of
//!   numeric input (finite, with its unit) and the upper bound of every size, checked by the
//!   front ends under each value's own key before any work.
//! * [`math`] — the point types, vector helpers, tolerances and constants; SI units.
//! * [`lp`] — the solvers behind one trait: a warm-started dense bounded simplex for
//!   polyhedral programs (the fast path), with the parametric objective sweep that walks a
//!   projection's vertices one pivot at a time, and Clarabel for second-order cones and as
//!   the reference; the caller's choice ([`lp::Backend`]) reaches every LP of an analysis.
//! * [`geometry`] — pure 2-D geometry ([`geometry::ConvexPolygon`]: hull, area,
//!   centroid, containment, signed distance, Chebyshev centre, scaling, clipping, closest
//!   point, Hausdorff distance; [`geometry::SimplePolygon`], which need not be convex, and
//!   the trace of a union of convex pieces from a centre), the iterative projection over any
//!   [`geometry::SupportOracle`], testable against analytic shapes, a 3-D convex hull
//!   with its volume, and centroidal Voronoi tessellations of boxes in any dimension
//!   ([`geometry::cvt`]: Lloyd iterations over seeded probes and a k-d tree) for the jobs'
//!   stance samples.
//! * [`feasibility`] — contacts and friction models, leg force polytopes (and the shared
//!   torques of a limb that touches at several points: a sole), the 6-D static
//!   equilibrium program, and the region computation (`friction`, `actuation`, `feasible`)
//!   with its statuses, recession directions, the point-feasibility check and the ray exit
//!   (the farthest feasible CoM on a line, one LP).
//! * [`cycle`] — the planar bounding model of thesis Ch. 3 (`shared/specs/limit-cycle.md`):
//!   periodic orbits per stance time, the Poincaré map's exact and finite-difference
//!   Jacobians, spectra, conservation checks; parallel sweeps over stance times.
//! * [`robot`] — robot models: a description (URDF or MJCF, parsed behind the XML guards of
//!   [`robot::xml`]) read into a format-neutral kinematic tree ([`robot::tree`]), built with
//!   a sidecar into the immutable [`robot::RobotModel`] (shared by threads) in named steps
//!   ([`robot::build`]); the import that writes a sidecar from a description and its SRDF
//!   ([`robot::import`], [`robot::srdf`]); design overrides; limb kinematics (forward
//!   kinematics, contact Jacobians, gravity torques, whole-body CoM, IK with statuses) and
//!   model-based stances (trunk pose + footholds, soles → a [`feasibility::Stance`]). The
//!   shipped models are compiled in.
//! * [`wrench`] — wrench polytopes (Ch. 4): bounded friction cones by exact 3-D vertex
//!   enumeration, the FWP / AWP / capped CWC in V form with only true vertices (normal-cone
//!   LPs), the gravito-inertial wrench, the feasibility factor from the vertices and directly
//!   from the contacts, face forms by double description.
//! * [`global`] — global regions and volumes (§5-3-3, §5-3-4, §5-4) as they really are:
//!   non-convex, with inner and outer bounds, the thesis's convex hull alongside. Trunk
//!   placement for a CoM (warm-started, with a continuation from the default pose), point
//!   membership, a feasible start, adaptive SIP (Alg. 3 with rays added where the bounds'
//!   gap or a failed check says so), the grid and Voronoi methods (samples evaluated in
//!   parallel, merged in order; areas with margin-interpolated boundaries, or for a refined
//!   Voronoi the boundary bracketed on the samples' Delaunay edges), the trace (the
//!   boundary followed by membership, for regions that are not star-shaped), and volumes
//!   over trunk heights with the reasons a slice vanishes.
//! * [`analysis`] — one home per analysis: the one registry of kinds
//!   ([`analysis::registry`]: each kind's name, the keys of its settings struct and its
//!   validation, declared in the kind's own file; jobs' `[[analysis]]` tables and `eval`
//!   problems are both read through it, a problem's settings split from its stance keys),
//!   the resolved type ([`analysis::Analysis`], an enum whose variants carry exactly their
//!   settings), the shared settings parsers
//!   (tolerance, solver, friction model, global method, heights, work bounds), what each
//!   analysis computes on a task's stance (its rows: local regions, global regions and
//!   volumes, the wrench polytope and its factors, the reachable region; the limit cycle's
//!   parameter table), and where model names are looked up. One file per kind.
//! * [`eval`] — the `legfeas eval` contract of SPEC §4: the JSON problem (unknown keys
//!   rejected, bad input named by field), its validation into a resolved problem, and the
//!   JSON result. Reads no files itself: it takes text and a [`eval::ModelSource`].
//! * [`job`] — job files (TOML): the spec mirror, validation into a [`job::Plan`] (the task
//!   grid of design axes × stance variations × samples, uniform or CVT, chunks, shards,
//!   fingerprints). Pure.
//! * [`exec`] — runs a plan, scheduling only (and [`exec::batch`], the same pool and bounds
//!   for N independent items: the Python package's batch forms): one worker (solver workspace, model variants)
//!   per thread of a rayon pool, claiming a few chunks at a time by measured work
//!   ([`exec::Claims`]), each analysis' rows from `analysis`, what a thread computed pushed
//!   into a thread's group of an [`exec::ChunkSink`] chunk by chunk, the group written as one
//!   durable unit per ~0.5 s of work and at the end; never names Parquet or the terminal.
//! * [`io`] — the edge that reads files: bounded UTF-8 text (a byte-order mark dropped),
//!   models given by the path of their folder or sidecar, an MJCF's includes kept inside the
//!   model's folder; and writes an imported model's folder, all or nothing.
//! * [`store`] — the edge that writes files: the Parquet dataset (one fixed schema,
//!   [`store::schema`]; one part per group of chunks, its rows gathered into column
//!   vectors as each chunk finishes and written by the parquet crate's `ArrowWriter` a row
//!   group of 4 MiB at a time into its staging file, [`store::part`]), staging and atomic
//!   renames, the manifest, locks (written whole by a hard link, broken when stale; a live
//!   run of another shard layout refused), resume from any state a kill leaves (parts no
//!   manifest line names removed); for adaptive samples, the rows' answers read back and
//!   `samples.parquet`.
//! * [`bench`](mod@bench) — `legfeas bench`: the criterion workloads from the installed binary on 1 and
//!   2 threads (median, min, max, items per second, scaling), as a table and JSON.
//! * [`plot`] — the edge that draws: SVG (and PNG) figures from records — regions with feet,
//!   CoM and margin; volume slices; line charts (`max |λ|` against stance time, design
//!   studies). Never called from the numerics.
//! * [`app`] — use cases (plan a job, run a job — round by round for adaptive samples, each
//!   round planned from the dataset's rows — read a problem, figures, import and show a
//!   model) over the layers,
//!   for the binary and tests, and the crate's one [`Error`]: each layer's error wrapped
//!   (bad input, an unusable output, a failed write, a figure that cannot be drawn).
//! * `main.rs` (binary only) — argument parsing, file reading, timing, printing, exit codes
//!   (0 answer, 2 bad input).
//!
//! Outside this crate, `python/` (a workspace member, PyO3) is the `legfeas` Python
//! package: thin bindings over [`eval::parse_value_with`] (the same validation as `eval`),
//! the region, wrench and global analyses, [`exec::batch`] for its batch forms, and
//! [`app`]'s plan and run (the shard index from the scheduler as `legfeas run` takes it,
//! [`app::shard_of`]; [`exec::Progress::cancelled`] for Ctrl-C); the core crate has no
//! PyO3 dependency.
//!
//! ## The library API
//!
//! What a program (the Python package, a benchmark, an integration test) is meant to call;
//! the rest is `pub` for those callers' convenience, and `pub(crate)` where no caller
//! outside the crate uses it.
//!
//! * problems: [`eval::parse`] / [`eval::parse_with`] / [`eval::parse_value_with`] →
//!   [`eval::solve`] → [`eval::to_json`];
//! * jobs: [`app::plan_job`], [`app::run_plan`], [`app::run_job`] (with [`app::RunOptions`],
//!   [`app::shard_of`]), [`exec::run`] into any [`exec::ChunkSink`], [`exec::batch::map`];
//! * models: [`robot::load_model`], [`robot::ModelDescription`], [`robot::RobotModel`],
//!   [`robot::stance::build_stance`];
//! * regions: [`feasibility::compute_region`] on a [`feasibility::Stance`],
//!   [`global::global_region`], [`global::volume()`](fn@global::volume), [`wrench`]'s polytopes and factors;
//! * analyses: [`analysis::registry`] (the kinds), [`analysis::Analysis::run`];
//! * output: [`store::Dataset`], [`store::schema`] (the columns), [`store::rows`].
//!
//! Conventions are in [`math`]'s doc: SI units, world z up, contact forces applied by the
//! environment on the robot, polygons counter-clockwise without a repeated vertex.
//!
//! Determinism: no unseeded randomness, no hash-map iteration, fixed initial projection
//! directions and single-threaded solvers; parallel work is merged in a fixed order, so the
//! same input gives bit-identical output on any number of threads.

#![deny(clippy::print_stdout, clippy::print_stderr)]
// Index loops read better than iterator chains in the dense numerical kernels.
#![allow(clippy::needless_range_loop)]

pub mod analysis;
pub mod app;
pub mod bench;
pub mod bounds;
pub mod cycle;
pub mod eval;
pub mod exec;
pub mod feasibility;
pub mod geometry;
pub mod global;
pub mod io;
pub mod job;
pub mod lp;
pub mod math;
pub mod plot;
pub mod robot;
pub mod store;
pub mod wrench;

pub use app::Error;
