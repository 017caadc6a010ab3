//! Layer 8 (exec) — may use: everything below, rayon.
//!
//! Runs a [`Plan`]: chunks in parallel with rayon (one [`Worker`] per thread: its solver
//! workspace and a cache of the last model variant), every task of a chunk in order — a
//! stance and its regions (local ones, or global regions and volumes that move the trunk), or a
//! limit cycle — the chunk's [`Records`] pushed into a
//! [`ChunkSink`] and counted for [`Progress`]. The engine never
//! names Parquet or the terminal: the sink and the progress are the edges' traits.
//!
//! Determinism: a chunk's records depend only on the plan and the chunk, never on the thread
//! that ran it or on what ran before (the workspace holds scratch, not state that changes
//! answers), so 1 and N threads, or any sharding, give the same rows.

use crate::analysis::Analysis;
use crate::cycle::{self, BoundingParams, CycleSolution};
use crate::feasibility::{compute_region, RegionStatus, RegionWorkspace};
use crate::global::{global_region, volume, GlobalMethod};
use crate::job::plan::Work;
use crate::job::Plan;
use crate::robot::stance::{build_stance, ModelStanceSpec, StanceOutcome};
use crate::robot::{IkStatus, Overrides, RobotModel};
use rayon::prelude::*;
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// One output row of the `regions` table: a task's inputs, one analysis' result.
#[derive(Clone, Debug, PartialEq)]
pub struct RegionRecord {
    pub task_id: u64,
    pub chunk_id: u32,
    pub analysis: &'static str,
    /// Trunk x, y, z (m), roll, pitch, yaw (rad).
    pub trunk: [f64; 6],
    pub mu: f64,
    pub payload_kg: f64,
    pub terrain: [f64; 2],
    /// Values of the plan's job-specific parameter columns.
    pub extra: Vec<f64>,
    pub sample_id: Option<u32>,
    pub stance_legs: String,
    pub friction_model: &'static str,
    /// `ok`, `degenerate`, `empty`, `unbounded`, `max_solves`, `solver_error`, or the stance
    /// failures `ik_unreachable`, `ik_joint_limit`, `model_error`.
    pub status: String,
    /// For IK failures: `limb: status (joint)` of the failing limbs.
    pub detail: Option<String>,
    pub area: Option<f64>,
    pub margin: Option<f64>,
    /// Volume rows: the volume of the hull of all the task's slices (m³), on every slice row.
    pub volume: Option<f64>,
    /// Wrench-polytope rows: the feasibility factor of the static gravito-inertial wrench
    /// against the FWP and against the capped CWC (about their vertex means), and the FWP's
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
    /// Computation time (µs): the stance build (IK, Jacobians) is counted in the task's
    /// first analysis row.
    pub compute_time_us: f64,
}

/// Counts by status.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Counts {
    pub tasks: u64,
    pub rows: u64,
    pub by_status: std::collections::BTreeMap<String, u64>,
}

impl Counts {
    pub fn add(&mut self, o: &Counts) {
        self.tasks += o.tasks;
        self.rows += o.rows;
        for (k, v) in &o.by_status {
            *self.by_status.entry(k.clone()).or_default() += v;
        }
    }
    /// Rows that ended in a solver failure.
    pub fn failures(&self) -> u64 {
        self.by_status.get("solver_error").copied().unwrap_or(0)
    }
}

/// Why a sink could not take a chunk (the sink's own error, e.g. the store's).
pub type SinkError = Box<dyn std::error::Error + Send + Sync>;

/// Where the records of a finished chunk go (the Parquet dataset, or memory in tests).
pub trait ChunkSink: Sync {
    fn write_chunk(&self, chunk: u64, records: &Records) -> Result<(), SinkError>;
}

/// Why a run stopped early (chunks already written stay valid).
#[derive(Debug, thiserror::Error)]
pub enum ExecError {
    #[error("--threads {threads}: cannot start the worker threads: {message}")]
    Threads { threads: usize, message: String },
    #[error(transparent)]
    Sink(SinkError),
}

/// Progress of a run, called from the worker threads.
pub trait Progress: Sync {
    fn chunk_done(&self, _chunk: u64, _counts: &Counts) {}
}

/// A progress that shows nothing.
pub struct NoProgress;
impl Progress for NoProgress {}

/// A sink that keeps records in memory (tests, small runs).
#[derive(Default)]
pub struct MemorySink(pub Mutex<Vec<(u64, Records)>>);
impl ChunkSink for MemorySink {
    fn write_chunk(&self, chunk: u64, records: &Records) -> Result<(), SinkError> {
        self.0.lock().unwrap().push((chunk, records.clone()));
        Ok(())
    }
}

type Variant = Result<Arc<RobotModel>, String>;

/// Model variants (design overrides) built so far, shared by the workers: a variant is built
/// once, whichever thread first needs it. Bounded: the oldest are dropped beyond
/// [`ModelCache::CAPACITY`].
#[derive(Default)]
pub struct ModelCache(Mutex<Vec<(Overrides, Variant)>>);

impl ModelCache {
    pub const CAPACITY: usize = 64;

    pub fn get(&self, plan: &Plan, o: &Overrides) -> Variant {
        if let Some((_, m)) = self.0.lock().unwrap().iter().find(|(k, _)| k == o) {
            return m.clone();
        }
        // Built outside the lock; two threads may build the same variant once each.
        let m = plan
            .regions()
            .model
            .build(o)
            .map(Arc::new)
            .map_err(|e| e.to_string());
        let mut c = self.0.lock().unwrap();
        if c.len() >= Self::CAPACITY {
            let _ = c.remove(0);
        }
        c.push((o.clone(), m.clone()));
        m
    }
}

/// Per-thread state: scratch and the last model variant used.
#[derive(Default)]
pub struct Worker {
    region: RegionWorkspace,
    model: Option<(Overrides, Variant)>,
}

impl Worker {
    fn model(&mut self, plan: &Plan, cache: &ModelCache, o: &Overrides) -> Variant {
        if self.model.as_ref().is_none_or(|(k, _)| k != o) {
            self.model = Some((o.clone(), cache.get(plan, o)));
        }
        self.model.as_ref().unwrap().1.clone()
    }
}

fn opt(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// One output row of the `limit_cycles` table: a task's parameters and stance time, the
/// periodic orbit and its stability.
#[derive(Clone, Debug, PartialEq)]
pub struct CycleRecord {
    pub task_id: u64,
    pub chunk_id: u32,
    pub params: BoundingParams,
    pub solution: CycleSolution,
    pub compute_time_us: f64,
}

/// The records of one chunk, by table.
#[derive(Clone, Debug, PartialEq)]
pub enum Records {
    Regions(Vec<RegionRecord>),
    Cycles(Vec<CycleRecord>),
}

impl Records {
    pub fn len(&self) -> usize {
        match self {
            Records::Regions(r) => r.len(),
            Records::Cycles(c) => c.len(),
        }
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    fn statuses(&self) -> Vec<&str> {
        match self {
            Records::Regions(r) => r.iter().map(|x| x.status.as_str()).collect(),
            Records::Cycles(c) => c.iter().map(|x| x.solution.status.name()).collect(),
        }
    }
}

/// Computes every task of chunk `c`.
pub fn run_chunk(plan: &Plan, c: u64, w: &mut Worker, cache: &ModelCache) -> Records {
    match &plan.work {
        Work::Regions(_) => Records::Regions(region_chunk(plan, c, w, cache)),
        Work::Cycles(_) => Records::Cycles(
            plan.chunk_range(c)
                .map(|t| {
                    let task = plan.cycle_task(t);
                    let t0 = Instant::now();
                    let solution = cycle::solve(&task.params, task.stance_time);
                    CycleRecord {
                        task_id: t,
                        chunk_id: c as u32,
                        params: task.params,
                        solution,
                        compute_time_us: t0.elapsed().as_secs_f64() * 1e6,
                    }
                })
                .collect(),
        ),
    }
}

fn region_chunk(plan: &Plan, c: u64, w: &mut Worker, cache: &ModelCache) -> Vec<RegionRecord> {
    let analyses = &plan.regions().analyses;
    let mut out = Vec::with_capacity(plan.chunk_range(c).count() * analyses.len());
    for t in plan.chunk_range(c) {
        let tp = plan.task(t);
        let base = |analysis: &'static str, status: String, detail: Option<String>, time: f64| {
            RegionRecord {
                task_id: t,
                chunk_id: c as u32,
                analysis,
                trunk: tp.trunk,
                mu: tp.mu,
                payload_kg: tp.payload_kg,
                terrain: tp.terrain,
                extra: tp.extra.clone(),
                sample_id: tp.sample_id,
                stance_legs: plan.legs_text(&tp.legs),
                friction_model: tp.friction.name(),
                status,
                detail,
                area: None,
                margin: None,
                volume: None,
                feasibility_factor: None,
                cwc_factor: None,
                wrench_vertices: None,
                com: None,
                mass: None,
                centroid: None,
                chebyshev: None,
                vertices: Vec::new(),
                solves: 0,
                compute_time_us: time,
            }
        };
        let t0 = Instant::now();
        let model = match w.model(plan, cache, &tp.overrides) {
            Ok(m) => m,
            Err(e) => {
                for a in analyses {
                    out.push(base(a.name(), "model_error".into(), Some(e.clone()), 0.0));
                }
                continue;
            }
        };
        let spec = plan.stance_spec(&tp);
        let built = build_stance(&model, &spec);
        let mut stance_time = t0.elapsed().as_secs_f64() * 1e6;
        match built {
            StanceOutcome::IkFailed { ik, .. } => {
                let unreachable = ik
                    .iter()
                    .any(|k| matches!(k.status, IkStatus::Unreachable { .. }));
                let detail = spec
                    .contacts
                    .iter()
                    .zip(&ik)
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
                for a in analyses {
                    if matches!(a, Analysis::Global { .. } | Analysis::Volume { .. }) {
                        // Global analyses move the trunk: the task's own pose failing is one
                        // outcome among others, reported by the analysis itself.
                        let rows = global_rows(&model, &spec, a, None, &mut w.region);
                        out.extend(rows.into_iter().map(|r| r.into_record(&base, a)));
                        continue;
                    }
                    out.push(base(
                        a.name(),
                        status.into(),
                        Some(detail.clone()),
                        stance_time,
                    ));
                    stance_time = 0.0;
                }
            }
            StanceOutcome::Ready(ms) => {
                for a in analyses {
                    let (kind, config) = match a {
                        Analysis::WrenchPolytope => {
                            let t1 = Instant::now();
                            let f = crate::analysis::wrench::static_factor(&ms.stance, ms.com);
                            let mut rec = base(a.name(), f.status.name().into(), None, 0.0);
                            rec.com = Some(ms.com);
                            rec.mass = Some(ms.stance.mass);
                            rec.wrench_vertices = f.vertices.map(|n| n as u32);
                            rec.feasibility_factor = f.factor;
                            rec.cwc_factor = f.cwc_factor;
                            rec.compute_time_us = t1.elapsed().as_secs_f64() * 1e6 + stance_time;
                            stance_time = 0.0;
                            out.push(rec);
                            continue;
                        }
                        Analysis::Global { .. } | Analysis::Volume { .. } => {
                            let t1 = Instant::now();
                            let com = Some((ms.com, ms.stance.mass));
                            let rows = global_rows(&model, &spec, a, com, &mut w.region);
                            let n = rows.len().max(1) as f64;
                            let time = t1.elapsed().as_secs_f64() * 1e6 / n;
                            out.extend(rows.into_iter().map(|r| {
                                let mut rec = r.into_record(&base, a);
                                rec.compute_time_us = time + stance_time;
                                stance_time = 0.0;
                                rec
                            }));
                            continue;
                        }
                        Analysis::Local { kind, config } => (*kind, config),
                    };
                    let t1 = Instant::now();
                    let r = compute_region(&ms.stance, kind, config, &mut w.region);
                    let mut rec = base(a.name(), r.status.name().into(), None, 0.0);
                    rec.com = Some(ms.com);
                    rec.mass = Some(ms.stance.mass);
                    rec.solves = r.solves as u32;
                    if r.status != RegionStatus::Empty {
                        // The derived quantities are part of the analysis (and of its time).
                        rec.area = opt(r.area);
                        rec.margin = r.polygon.signed_distance([ms.com[0], ms.com[1]]);
                        rec.centroid = r.polygon.centroid();
                        rec.chebyshev = r.polygon.chebyshev().map(|c| (c.center, c.radius));
                        rec.vertices = r.polygon.into_vertices();
                    }
                    rec.compute_time_us = t1.elapsed().as_secs_f64() * 1e6 + stance_time;
                    stance_time = 0.0;
                    out.push(rec);
                }
            }
        }
    }
    out
}

/// One row of a global analysis: a global region (one per task) or a volume slice.
struct GlobalRow {
    height: Option<f64>,
    status: &'static str,
    detail: String,
    polygon: crate::geometry::ConvexPolygon,
    solves: usize,
    volume: Option<f64>,
    /// The default configuration's CoM and mass, when it could be built.
    com: Option<([f64; 3], f64)>,
}

impl GlobalRow {
    fn into_record(
        self,
        base: &dyn Fn(&'static str, String, Option<String>, f64) -> RegionRecord,
        a: &Analysis,
    ) -> RegionRecord {
        let mut rec = base(a.name(), self.status.into(), Some(self.detail), 0.0);
        if let Some(h) = self.height {
            rec.trunk[2] = h;
        }
        rec.solves = self.solves as u32;
        rec.volume = self.volume;
        if let Some((c, m)) = self.com {
            rec.com = Some(c);
            rec.mass = Some(m);
            if self.height.is_none() {
                rec.margin = self.polygon.signed_distance([c[0], c[1]]);
            }
        }
        if !self.polygon.is_empty() {
            rec.area = opt(self.polygon.area());
            rec.centroid = self.polygon.centroid();
            rec.chebyshev = self.polygon.chebyshev().map(|c| (c.center, c.radius));
        }
        rec.vertices = self.polygon.into_vertices();
        rec
    }
}

/// What a global region says of itself in the `detail` column.
fn global_detail(g: &crate::global::GlobalRegion) -> String {
    match g.method {
        GlobalMethod::Sip(_) => {
            let ok = g
                .directions
                .iter()
                .filter(|d| d.status == crate::global::SipStatus::Converged)
                .count();
            format!("sip: {ok} of {} directions converged", g.directions.len())
        }
        _ => format!(
            "{}: {} of {} samples feasible",
            g.method.name(),
            g.counts.feasible,
            g.counts.total
        ),
    }
}

/// The rows of a global analysis on the task's stance `spec`.
fn global_rows(
    model: &RobotModel,
    spec: &ModelStanceSpec,
    a: &Analysis,
    com: Option<([f64; 3], f64)>,
    ws: &mut RegionWorkspace,
) -> Vec<GlobalRow> {
    match a {
        Analysis::Global {
            kind,
            config,
            method,
        } => {
            let r = global_region(model, spec, *kind, config, method, ws);
            vec![GlobalRow {
                height: None,
                status: r.status.name(),
                detail: global_detail(&r),
                solves: r.solves,
                polygon: r.polygon,
                volume: None,
                com,
            }]
        }
        Analysis::Volume {
            kind,
            config,
            method,
            heights,
        } => {
            let v = volume(model, spec, *kind, config, method, heights, ws);
            v.slices
                .into_iter()
                .map(|s| GlobalRow {
                    height: Some(s.height),
                    status: s.status.name(),
                    detail: match s.singular_ratio {
                        Some(r) => format!("{}; singular_ratio {r:.3e}", global_detail(&s.region)),
                        None => "the default pose is out of reach at this height".into(),
                    },
                    solves: s.region.solves,
                    polygon: s.region.polygon,
                    volume: Some(v.volume),
                    com: None,
                })
                .collect()
        }
        Analysis::Local { .. } | Analysis::WrenchPolytope => Vec::new(),
    }
}

fn count(records: &Records, tasks: u64) -> Counts {
    let mut c = Counts {
        tasks,
        rows: records.len() as u64,
        ..Default::default()
    };
    for st in records.statuses() {
        *c.by_status.entry(st.to_string()).or_default() += 1;
    }
    c
}

/// Runs `chunks` of `plan` on `threads` threads (0: rayon's default), pushing each finished
/// chunk into `sink`. Stops at the first sink error; chunks already written stay valid.
pub fn run(
    plan: &Plan,
    chunks: &[u64],
    threads: usize,
    sink: &dyn ChunkSink,
    progress: &dyn Progress,
) -> Result<Counts, ExecError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| ExecError::Threads {
            threads,
            message: e.to_string(),
        })?;
    let total = Mutex::new(Counts::default());
    let cache = ModelCache::default();
    pool.install(|| {
        chunks
            .par_iter()
            .try_for_each_init(Worker::default, |w, &c| {
                let recs = run_chunk(plan, c, w, &cache);
                sink.write_chunk(c, &recs).map_err(ExecError::Sink)?;
                let n = plan.chunk_range(c).count() as u64;
                let cnt = count(&recs, n);
                progress.chunk_done(c, &cnt);
                total.lock().unwrap().add(&cnt);
                Ok::<(), ExecError>(())
            })
    })?;
    Ok(total.into_inner().unwrap())
}
