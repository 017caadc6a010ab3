//! Layer 8 (exec) — may use: everything below, rayon.
//!
//! Runs a [`Plan`]: it only schedules. One [`Worker`] per thread of a rayon pool (its solver
//! workspace and a cache of the last model variant) claims the next few pending chunks
//! ([`Claims`]: sized by measured work) and runs every task of each chunk in order: the
//! task's model variant and stance are built once, each analysis computes its rows
//! ([`crate::analysis::Analysis::run`]), or the limit cycle is solved; the rows get the
//! task's inputs and timings. Each finished chunk's records go into the thread's group of a
//! [`ChunkSink`] (which may turn them into its own form at once, while they are in cache),
//! and the group is written as one durable unit per ~0.5 s of work and at the end
//! ([`group_full`]: so that the fixed cost of a durable write cannot cost throughput),
//! counted for [`Progress`]. The engine never names Parquet or the terminal: the sink and
//! the progress are the edges' traits.
//!
//! [`batch`] is the path beside it for N independent items (the Python package's batch
//! forms): the same bounds and pool rules, the answers in order.
//!
//! Determinism: a chunk's records depend only on the plan and the chunk, never on the thread
//! that ran it or on what ran before (the workspace holds scratch, not state that changes
//! answers), so 1 and N threads, or any sharding, give the same rows.

pub mod batch;

use crate::analysis::Row;
use crate::cycle::{self, BoundingParams, CycleSolution};
use crate::feasibility::RegionWorkspace;
use crate::job::plan::Work;
use crate::job::Plan;
use crate::robot::stance::{build_stance, ModelStanceSpec};
use crate::robot::{Overrides, RobotModel};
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
    /// Values of the plan's job-specific parameter columns (shared by the rows of a thread
    /// while they do not change).
    pub extra: Arc<[f64]>,
    pub sample_id: Option<u32>,
    /// The sampling round of the sample (0 for `uniform` and `cvt`).
    pub sample_round: Option<u32>,
    /// Adaptive refinement samples: the sample whose uncertain cell this one refines.
    pub refines_sample: Option<u32>,
    /// The volume of the sample's Voronoi cell (methods `cvt` and `adaptive`).
    pub cell_volume: Option<f64>,
    /// Shared by the rows of a thread with the same stance legs.
    pub stance_legs: Arc<str>,
    pub friction_model: &'static str,
    /// What the analysis says ([`crate::analysis::Analysis::run`]).
    pub row: Row,
    /// Computation time (µs): the stance (its build: IK, Jacobians; and its release) is
    /// counted in the task's first analysis row.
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

/// Where the records of finished chunks go (the Parquet dataset, or memory in tests). A
/// thread fills a group of chunks ([`ChunkSink::Group`]: the sink may turn each chunk's
/// records into its own form as they come, while they are in cache) and has it written as
/// one durable unit.
pub trait ChunkSink: Sync {
    /// What a thread holds of the chunks it has computed and not yet written.
    type Group: Send;
    /// An empty group (one per thread, refilled after each write).
    fn new_group(&self) -> Self::Group;
    /// Adds the records of finished chunk `chunk` to `group` (a group's chunks come in the
    /// order run). After an error the group is not written.
    fn push(&self, group: &mut Self::Group, chunk: u64, records: Records) -> Result<(), SinkError>;
    /// Writes `group` as one durable unit: after it returns, every chunk of the group is
    /// finished, or, on a crash before, none is. The group is left empty.
    fn write_group(&self, group: &mut Self::Group) -> Result<(), SinkError>;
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
    /// Asked before each chunk: `true` stops the run (the chunk in progress on each thread
    /// finishes, and the chunks computed are written).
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
    type Group = Vec<(u64, Records)>;
    fn new_group(&self) -> Self::Group {
        Vec::new()
    }
    fn push(&self, g: &mut Self::Group, chunk: u64, records: Records) -> Result<(), SinkError> {
        g.push((chunk, records));
        Ok(())
    }
    fn write_group(&self, g: &mut Self::Group) -> Result<(), SinkError> {
        self.0.lock().unwrap().append(g);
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

/// Per-thread state: scratch, the last model variant used, and the last stance legs' text
/// and job-specific values (shared by the rows that have them).
#[derive(Default)]
pub struct Worker {
    region: RegionWorkspace,
    /// One task's inputs and stance, decoded into the same buffers task after task.
    task: Option<(crate::job::plan::TaskParams, ModelStanceSpec)>,
    model: Option<(Overrides, Variant)>,
    /// The fingerprint of the plan whose tasks all have its model (whose overrides do not
    /// vary: [`Plan::overrides_vary`]), if the model is that plan's.
    one_model: Option<String>,
    legs: Option<(Vec<usize>, Arc<str>)>,
    extra: Option<Arc<[f64]>>,
}

impl Worker {
    fn model(&mut self, plan: &Plan, cache: &ModelCache, o: &Overrides) -> Variant {
        // A job whose overrides no axis, point or sample sets has one model: its tasks'
        // overrides are the job's, not compared task after task.
        let one = self.one_model.as_deref() == Some(plan.fingerprint.as_str());
        if !self.model.as_ref().is_some_and(|(k, _)| one || k == o) {
            self.model = Some((o.clone(), cache.get(plan, o)));
            self.one_model = (!plan.overrides_vary()).then(|| plan.fingerprint.clone());
        }
        self.model.as_ref().unwrap().1.clone()
    }

    /// The job-specific values `v`, shared with the rows before while they are the same
    /// (bit for bit: a NaN is the value not set).
    fn extra(&mut self, v: &[f64]) -> Arc<[f64]> {
        let same = |a: &[f64]| {
            a.len() == v.len() && a.iter().zip(v).all(|(x, y)| x.to_bits() == y.to_bits())
        };
        if self.extra.as_deref().is_none_or(|a| !same(a)) {
            self.extra = Some(v.into());
        }
        self.extra.clone().unwrap()
    }

    fn legs_text(&mut self, plan: &Plan, legs: &[usize]) -> Arc<str> {
        if self.legs.as_ref().is_none_or(|(k, _)| k.as_slice() != legs) {
            self.legs = Some((legs.to_vec(), plan.legs_text(legs).into()));
        }
        self.legs.as_ref().unwrap().1.clone()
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
pub(crate) fn run_chunk(plan: &Plan, c: u64, w: &mut Worker, cache: &ModelCache) -> Records {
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
    let (mut tp, mut spec) = w.task.take().unwrap_or_else(|| {
        let spec = ModelStanceSpec::flat([0.0; 3], [], 0.0);
        (crate::job::plan::TaskParams::default(), spec)
    });
    for t in plan.chunk_range(c).filter(|&t| plan.has_task(t)) {
        plan.task_into(t, &mut tp);
        let stance_legs = w.legs_text(plan, &tp.legs);
        let extra = w.extra(&tp.extra);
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
                extra: extra.clone(),
                sample_id: tp.sample_id,
                sample_round: tp.sample_round,
                refines_sample: tp.refines,
                cell_volume: tp.cell_volume,
                stance_legs: stance_legs.clone(),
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
        plan.stance_spec_into(&tp, &mut spec);
        let built = build_stance(&model, &spec);
        // The stance (its build: IK, Jacobians; and its release) counts in the task's first
        // row; each analysis' time is shared by its rows. One clock reading ends a step and
        // starts the next (so the rows' pushes, a few ns, fall in the next step's time).
        let mut t1 = Instant::now();
        let mut stance_time = us(t1 - t0);
        let first = out.len();
        for a in analyses {
            let rows = a.run(&model, &spec, &built, &mut w.region);
            let t = Instant::now();
            let time = us(t - t1) / rows.len().max(1) as f64;
            t1 = t;
            for row in rows {
                out.push(record(a.name(), row, time + stance_time));
                stance_time = 0.0;
            }
        }
        drop(built);
        if let Some(r) = out.get_mut(first) {
            r.compute_time_us += us(t1.elapsed());
        }
    }
    w.task = Some((tp, spec));
    out
}

/// A duration in µs.
fn us(d: std::time::Duration) -> f64 {
    d.as_secs_f64() * 1e6
}

fn count(records: &Records, tasks: u64) -> Counts {
    let mut c = Counts {
        tasks,
        rows: records.len() as u64,
        ..Default::default()
    };
    // Counted by text first: a chunk's rows share a few statuses.
    let mut seen: Vec<(&str, u64)> = Vec::new();
    for st in records.statuses() {
        match seen.iter_mut().find(|(s, _)| *s == st) {
            Some((_, n)) => *n += 1,
            None => seen.push((st, 1)),
        }
    }
    for (st, n) in seen {
        *c.by_status.entry(st.to_string()).or_default() += n;
    }
    c
}

/// How the pending chunks are handed to the threads and grouped into durable writes, so that
/// the fixed cost of a write (a Parquet part, its fsyncs, a manifest line) cannot cost
/// throughput however small the job's chunks.
///
/// * **Claims.** A thread takes the next few chunks at a time: about [`CLAIM_SECONDS`] of
///   measured work (one chunk until a chunk has been timed), never more than half a thread's
///   share of what is left, so that the threads finish together.
/// * **Groups.** A thread keeps what it computed and writes it as one group once it holds
///   [`GROUP_SECONDS`] of work or [`GROUP_MAX_ROWS`] rows, and when no chunk is left (or the
///   run stops). A run shorter than `GROUP_SECONDS` writes one part per thread.
///
/// The chunk stays the unit of the plan (task ids, fingerprints, resume); neither a row nor a
/// task id depends on the claims or the groups.
pub struct Claims {
    next: usize,
    len: usize,
    threads: usize,
    /// Compute seconds per chunk, averaged over the claims done.
    per_chunk: Option<f64>,
}

/// Target work of one claim (s): small enough that the threads finish together, large
/// enough that claiming is not contended.
pub const CLAIM_SECONDS: f64 = 0.002;
/// Work held by a thread before it writes a group (s).
pub const GROUP_SECONDS: f64 = 0.5;
/// Most rows a thread holds for one group: with a region's vertices a row is ~0.5–1 kB, so a
/// thread holds at most a few tens of MB, whatever the speed of its rows.
pub const GROUP_MAX_ROWS: usize = 20_000;

impl Claims {
    pub fn new(len: usize, threads: usize) -> Self {
        Claims {
            next: 0,
            len,
            threads: threads.max(1),
            per_chunk: None,
        }
    }

    /// The next claim, as a range of indices into the pending chunks.
    pub fn take(&mut self) -> Option<std::ops::Range<usize>> {
        if self.next >= self.len {
            return None;
        }
        let left = self.len - self.next;
        let by_time = match self.per_chunk {
            None => 1.0,
            Some(t) if t > 0.0 && t.is_finite() => (CLAIM_SECONDS / t).floor().max(1.0),
            Some(_) => left as f64,
        };
        // 1 ≤ share ≤ left.
        let share = left.div_ceil(2 * self.threads) as f64;
        let n = by_time.min(share).max(1.0) as usize;
        let r = self.next..self.next + n;
        self.next = r.end;
        Some(r)
    }

    /// A claim of `chunks` took `seconds` to compute.
    pub fn done(&mut self, chunks: usize, seconds: f64) {
        let t = seconds / chunks.max(1) as f64;
        self.per_chunk = Some(match self.per_chunk {
            None => t,
            Some(p) => 0.5 * (p + t),
        });
    }
}

/// Whether a thread holding `rows` rows and `seconds` of work writes them now.
pub fn group_full(rows: usize, seconds: f64) -> bool {
    seconds >= GROUP_SECONDS || rows >= GROUP_MAX_ROWS
}

/// Runs `chunks` of `plan` on `threads` threads (0: rayon's default), each thread claiming
/// the next chunks ([`Claims`]) and pushing what it computed into `sink` as a group whenever
/// it holds enough ([`group_full`]). Stops at the first sink error, or after the chunk in
/// progress when `progress` says so (the chunks computed are written as a group); groups
/// written stay valid.
pub fn run<S: ChunkSink>(
    plan: &Plan,
    chunks: &[u64],
    threads: usize,
    sink: &S,
    progress: &dyn Progress,
) -> Result<Counts, ExecError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| ExecError::Threads {
            threads,
            message: e.to_string(),
        })?;
    let n = pool.current_num_threads();
    let run = Run::new(plan, chunks, n, sink, progress);
    pool.scope(|s| {
        for _ in 0..n {
            s.spawn(|_| run.work());
        }
    });
    run.finish()
}

/// [`run`] on the calling thread alone, without a thread pool (`legfeas bench` runs one
/// job per thread this way).
pub(crate) fn run_on_current_thread<S: ChunkSink>(
    plan: &Plan,
    chunks: &[u64],
    sink: &S,
    progress: &dyn Progress,
) -> Result<Counts, ExecError> {
    let run = Run::new(plan, chunks, 1, sink, progress);
    run.work();
    run.finish()
}

/// The state a run's threads share.
struct Run<'a, S> {
    plan: &'a Plan,
    chunks: &'a [u64],
    sink: &'a S,
    progress: &'a dyn Progress,
    claims: Mutex<Claims>,
    total: Mutex<Counts>,
    failed: Mutex<Option<ExecError>>,
    stop: std::sync::atomic::AtomicBool,
    cache: ModelCache,
}

impl<'a, S: ChunkSink> Run<'a, S> {
    fn new(
        plan: &'a Plan,
        chunks: &'a [u64],
        threads: usize,
        sink: &'a S,
        progress: &'a dyn Progress,
    ) -> Self {
        Run {
            plan,
            chunks,
            sink,
            progress,
            claims: Mutex::new(Claims::new(chunks.len(), threads)),
            total: Mutex::new(Counts::default()),
            failed: Mutex::new(None),
            stop: std::sync::atomic::AtomicBool::new(false),
            cache: ModelCache::default(),
        }
    }

    /// One thread's loop: claim chunks and compute them, writing a group whenever it is full
    /// ([`group_full`]), until no chunk is left or the run stops.
    fn work(&self) {
        use std::sync::atomic::Ordering::Relaxed;
        let mut w = Worker::default();
        let mut group = self.sink.new_group();
        // The chunks of the group and their counts, reported once it is written.
        let mut held: Vec<(u64, Counts)> = Vec::new();
        let (mut rows, mut seconds) = (0usize, 0.0f64);
        let fail = |e| {
            self.failed
                .lock()
                .unwrap()
                .get_or_insert(ExecError::Sink(e));
            self.stop.store(true, Relaxed);
        };
        loop {
            let mut stopping = self.stop.load(Relaxed);
            if !stopping && self.progress.cancelled() {
                self.failed
                    .lock()
                    .unwrap()
                    .get_or_insert(ExecError::Cancelled);
                self.stop.store(true, Relaxed);
                stopping = true;
            }
            let claim = if stopping {
                None
            } else {
                self.claims.lock().unwrap().take()
            };
            let last = claim.is_none();
            if let Some(range) = claim {
                let t0 = Instant::now();
                let mut n = 0;
                for (i, &c) in self.chunks[range].iter().enumerate() {
                    // A stop asked for during a claim ends it after the chunk in progress:
                    // the chunks computed are written, the rest stay pending.
                    if i > 0 && self.progress.cancelled() {
                        break;
                    }
                    let recs = run_chunk(self.plan, c, &mut w, &self.cache);
                    rows += recs.len();
                    held.push((c, count(&recs, self.plan.tasks_in(c))));
                    if let Err(e) = self.sink.push(&mut group, c, recs) {
                        fail(e);
                        return;
                    }
                    n += 1;
                }
                // Claims and groups are sized by compute time: the write's fixed cost (the
                // fsyncs) is what the grouping amortises, so it must not count as work.
                let t = t0.elapsed().as_secs_f64();
                seconds += t;
                self.claims.lock().unwrap().done(n, t);
                if !group_full(rows, seconds) {
                    continue;
                }
            }
            if !held.is_empty() {
                if let Err(e) = self.sink.write_group(&mut group) {
                    fail(e);
                    break;
                }
                for (c, cnt) in held.drain(..) {
                    self.progress.chunk_done(c, &cnt);
                    self.total.lock().unwrap().add(&cnt);
                }
                (rows, seconds) = (0, 0.0);
            }
            if last {
                break;
            }
        }
    }

    fn finish(self) -> Result<Counts, ExecError> {
        if let Some(e) = self.failed.into_inner().unwrap() {
            return Err(e);
        }
        Ok(self.total.into_inner().unwrap())
    }
}
