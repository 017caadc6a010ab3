//! Layer 8 (exec) — may use: everything below, rayon.
//!
//! Runs a [`Plan`]: it only schedules. Chunks run in parallel with rayon (one [`Worker`]
//! per thread: its solver workspace and a cache of the last model variant), every task of a
//! chunk in order: the task's model variant and stance are built once, each analysis
//! computes its rows ([`crate::analysis::Analysis::run`]), or the limit cycle is solved; the
//! rows get the task's inputs and timings and the chunk's [`Records`] go into a
//! [`ChunkSink`], counted for [`Progress`]. The engine never names Parquet or the terminal:
//! the sink and the progress are the edges' traits.
//!
//! Determinism: a chunk's records depend only on the plan and the chunk, never on the thread
//! that ran it or on what ran before (the workspace holds scratch, not state that changes
//! answers), so 1 and N threads, or any sharding, give the same rows.

use crate::analysis::Row;
use crate::cycle::{self, BoundingParams, CycleSolution};
use crate::feasibility::RegionWorkspace;
use crate::job::plan::Work;
use crate::job::Plan;
use crate::robot::stance::build_stance;
use crate::robot::{Overrides, RobotModel};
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
    /// What the analysis says ([`crate::analysis::Analysis::run`]).
    pub row: Row,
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
    /// [`Progress::cancelled`] said stop: the chunks written stay, a later run resumes.
    #[error("the run was interrupted; the finished chunks are kept: run again to resume")]
    Cancelled,
}

/// Progress of a run, called from the worker threads.
pub trait Progress: Sync {
    fn chunk_done(&self, _chunk: u64, _counts: &Counts) {}
    /// Asked before each chunk starts: `true` stops the run (chunks in flight finish and
    /// are written).
    fn cancelled(&self) -> bool {
        false
    }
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
            Records::Regions(r) => r.iter().map(|x| x.row.status.as_str()).collect(),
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
        let record = |analysis: &'static str, row: Row, time: f64| {
            let mut trunk = tp.trunk;
            if let Some(h) = row.height {
                trunk[2] = h;
            }
            RegionRecord {
                task_id: t,
                chunk_id: c as u32,
                analysis,
                trunk,
                mu: tp.mu,
                payload_kg: tp.payload_kg,
                terrain: tp.terrain,
                extra: tp.extra.clone(),
                sample_id: tp.sample_id,
                stance_legs: plan.legs_text(&tp.legs),
                friction_model: tp.friction.name(),
                row,
                compute_time_us: time,
            }
        };
        let t0 = Instant::now();
        let model = match w.model(plan, cache, &tp.overrides) {
            Ok(m) => m,
            Err(e) => {
                for a in analyses {
                    out.push(record(a.name(), Row::failed("model_error", e.clone()), 0.0));
                }
                continue;
            }
        };
        let spec = plan.stance_spec(&tp);
        let built = build_stance(&model, &spec);
        // The stance build (IK, Jacobians) counts in the task's first row; each analysis'
        // time is shared by its rows.
        let mut stance_time = t0.elapsed().as_secs_f64() * 1e6;
        for a in analyses {
            let t1 = Instant::now();
            let rows = a.run(&model, &spec, &built, &mut w.region);
            let time = t1.elapsed().as_secs_f64() * 1e6 / rows.len().max(1) as f64;
            for row in rows {
                out.push(record(a.name(), row, time + stance_time));
                stance_time = 0.0;
            }
        }
    }
    out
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
                if progress.cancelled() {
                    return Err(ExecError::Cancelled);
                }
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
