//! Layer 10 (app) — use cases over the library, no terminal formatting: [`plan_job`],
//! [`read_problem`], [`run_plan`] and [`run_job`] wire files in ([`crate::io`]), the plan ([`crate::job`]), the engine
//! ([`crate::exec`]) and the dataset ([`crate::store`]). The binary parses arguments and
//! prints; integration tests call these directly.
//!
//! [`planning_pool`] builds the rayon pool that a plan's own parallel work (the CVT, the
//! adaptive rounds) runs in, so that planning keeps to `--threads` as the run does.

use crate::exec::{self, Counts, Progress};
use crate::io::FileModels;
use crate::job::{resolve, Plan};
use crate::store::{Dataset, Shard};
use std::path::{Path, PathBuf};

/// An error of a use case: each layer's own error, wrapped (bad input of every kind, an
/// unusable output, a failed write, a figure that cannot be drawn). All mean exit 2.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    File(#[from] crate::io::FileError),
    #[error("{file}: {error}")]
    Problem {
        file: String,
        error: crate::analysis::InputError,
    },
    #[error(transparent)]
    Job(#[from] crate::job::JobError),
    /// A model file (URDF, SRDF, MJCF, sidecar) that cannot be used.
    #[error(transparent)]
    Model(#[from] crate::robot::ModelError),
    #[error(transparent)]
    Store(#[from] crate::store::StoreError),
    #[error(transparent)]
    Exec(#[from] crate::exec::ExecError),
    #[error(transparent)]
    Plot(#[from] crate::plot::PlotError),
    /// A command-line value that cannot be used: the flag (or variable) and the fix.
    #[error("{0}")]
    Usage(String),
    /// A figure that cannot be made from what it was given.
    #[error("{0}")]
    Figure(String),
}

/// A pool of `threads` threads for a run's own rayon work (a plan's CVT and the rounds of
/// adaptive samples; the rows have their own pool of the same size), or `None` for rayon's
/// global pool (one thread a core): `threads` 0, or beyond the bound (which `run_plan`
/// refuses before any work). Use it with [`within`].
pub fn planning_pool(threads: usize) -> Result<Option<rayon::ThreadPool>, Error> {
    if !(1..=crate::bounds::MAX_THREADS).contains(&threads) {
        return Ok(None);
    }
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map(Some)
        .map_err(|e| {
            Error::Exec(crate::exec::ExecError::Threads {
                threads,
                message: e.to_string(),
            })
        })
}

/// Runs `f` with its rayon work in `pool` ([`planning_pool`]), or as it is.
pub fn within<T: Send>(pool: Option<&rayon::ThreadPool>, f: impl FnOnce() -> T + Send) -> T {
    match pool {
        Some(p) => p.install(f),
        None => f(),
    }
}

/// Reads and validates a job file.
pub fn plan_job(path: &Path) -> Result<Plan, Error> {
    let shown = path.display().to_string();
    let text = crate::io::read_text(path, "job file")?;
    let stem = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("job")
        .to_string();
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    Ok(resolve(&text, &shown, &stem, &FileModels { base })?)
}

/// Reads and validates an `eval` problem file (models resolved relative to it).
pub fn read_problem(path: &Path) -> Result<crate::eval::Problem, Error> {
    let text = crate::io::read_text(path, "problem file")?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    crate::eval::parse_with(&text, &FileModels { base }).map_err(|error| Error::Problem {
        file: path.display().to_string(),
        error,
    })
}

/// How to run a job: execution concerns only (the job file alone fixes the numbers).
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Threads (0: all cores).
    pub threads: usize,
    pub shard: Shard,
    /// Output directory instead of the job's `output`.
    pub output: Option<PathBuf>,
    /// Replace the results of a different job in the output directory.
    pub restart: bool,
}

#[derive(Clone, Debug)]
pub struct RunSummary {
    pub output: PathBuf,
    /// Chunks of this shard, and how many were already finished.
    pub chunks: u64,
    pub skipped: u64,
    pub counts: Counts,
    /// Whether solver failures exceeded the job's `run.max_failed_fraction`.
    pub too_many_failures: bool,
    /// Adaptive samples: the round that waits for other shards to finish the rounds before
    /// it (run this shard again when they have).
    pub waiting_for_round: Option<usize>,
}

/// When every row of a run ended in the same failure, what that says and the key to look
/// at (a trunk height typed 5.8 for 0.58 m makes every task `ik_unreachable`).
pub fn uniform_failure(counts: &Counts) -> Option<String> {
    let (status, n) = counts.by_status.iter().next()?;
    if counts.by_status.len() != 1 || *n < 2 {
        return None;
    }
    let hint = match status.as_str() {
        "ik_unreachable" => "no foothold is within reach of its leg from the trunk pose: check [stance] trunk_position (metres) and [stance.feet] (world frame, m), and the axes that move them",
        "ik_joint_limit" => "every foothold is reachable only beyond a joint limit: check [stance.feet], trunk_rpy (rad) and the model's default pose",
        "empty" => "every region is empty: check mu, payload_kg, the torque overrides (torque_scale, torque_max) and the stance's legs",
        "model_error" => "the model could not be built for any task: check [model] overrides and the axes that set them",
        "solver_error" => "every solve failed: try [[analysis]] solver = \"clarabel\" and report the job",
        _ => return None,
    };
    Some(format!("all {n} rows are {status}: {hint}"))
}

/// Runs (or resumes) one shard of a job file.
pub fn run_job(
    path: &Path,
    opts: &RunOptions,
    progress: &dyn Progress,
) -> Result<RunSummary, Error> {
    run_plan(&plan_job(path)?, opts, progress)
}

/// Runs (or resumes) one shard of a planned job.
pub fn run_plan(
    plan: &Plan,
    opts: &RunOptions,
    progress: &dyn Progress,
) -> Result<RunSummary, Error> {
    if opts.shard.count == 0 || opts.shard.index >= opts.shard.count {
        return Err(Error::Usage(format!(
            "--shard-index {} is not below --shard-count {}",
            opts.shard.index, opts.shard.count
        )));
    }
    if opts.threads > crate::bounds::MAX_THREADS {
        return Err(Error::Usage(format!(
            "--threads {}: give 0 (all cores) to {}",
            opts.threads,
            crate::bounds::MAX_THREADS
        )));
    }
    let root = opts
        .output
        .clone()
        .unwrap_or_else(|| PathBuf::from(&plan.output));
    let ds = Dataset::open(plan, &root, opts.shard, opts.restart)?;
    let chunks = plan.shard_chunks(opts.shard.index, opts.shard.count);
    let result = if plan.round_start.is_empty() {
        let pending = ds.pending(plan);
        let skipped = chunks.len() - pending.len() as u64;
        exec::run(plan, &pending, opts.threads, &ds, progress)
            .map(|c| (c, skipped, None))
            .map_err(Error::from)
    } else {
        run_rounds(plan, &root, &ds, opts, progress)
    };
    let closed = ds.close();
    let (counts, skipped, waiting) = result?;
    closed?;
    let too_many =
        counts.rows > 0 && counts.failures() as f64 > plan.max_failed_fraction * counts.rows as f64;
    Ok(RunSummary {
        output: root,
        chunks: chunks.len(),
        skipped,
        counts,
        too_many_failures: too_many,
        waiting_for_round: waiting,
    })
}

/// The rounds of adaptive samples, each planned from the dataset's rows of the rounds
/// before it: this shard's chunks of round 0, then of round 1 once every shard's chunks of
/// round 0 are finished, and so on. A round whose inputs another shard has not finished
/// yet stops the run (`waiting`: run the shard again then). When every chunk of every round
/// is done, `samples.parquet` gets every sample with its final cell volume.
fn run_rounds(
    plan: &Plan,
    root: &std::path::Path,
    ds: &Dataset,
    opts: &RunOptions,
    progress: &dyn Progress,
) -> Result<(Counts, u64, Option<usize>), Error> {
    let mut p = plan.clone();
    let mine = plan.shard_chunks(opts.shard.index, opts.shard.count);
    let (mut total, mut skipped) = (Counts::default(), 0u64);
    for r in 0..p.n_rounds() {
        if r > 0 {
            if !ds
                .pending_of((0..r).flat_map(|q| p.round_chunks(q)))
                .is_empty()
            {
                return Ok((total, skipped, Some(r)));
            }
            let answers = crate::store::sample_answers(root, &p, r)?;
            let round = p.plan_round(r, &answers);
            if let Some(a) = p.samples.as_mut().and_then(|s| s.adaptive.as_mut()) {
                a.planned.push(round);
            }
        }
        let pending = ds.pending_of(mine.0[r].clone());
        skipped += (mine.0[r].end - mine.0[r].start) - pending.len() as u64;
        total.add(&exec::run(&p, &pending, opts.threads, ds, progress)?);
    }
    // The last shard to finish writes the samples (their answers need every shard's rows).
    let last = p.n_rounds();
    if ds.pending_of(0..p.n_chunks()).is_empty() {
        let answers = crate::store::sample_answers(root, &p, last)?;
        crate::store::write_samples(root, &p, &answers)?;
    }
    Ok((total, skipped, None))
}

/// The shard of a run (`legfeas run` and Python's `legfeas.run` alike): the index given
/// (`--shard-index`), else the scheduler's variable when the job is split, else 0; checked against the count, naming where the index came from.
pub fn shard_of(index: Option<u64>, count: u64) -> Result<Shard, Error> {
    if count == 0 {
        return Err(Error::Usage("--shard-count 0: give at least 1".into()));
    }
    let (index, from) = match index {
        Some(i) => (i, "--shard-index".to_string()),
        None if count > 1 => match shard_from_env()? {
            Some((i, v)) => (i, v.to_string()),
            None => (0, "the default shard index".into()),
        },
        None => (0, "the default shard index".into()),
    };
    if index >= count {
        return Err(Error::Usage(format!(
            "{from} {index} is not below --shard-count {count} (shards are numbered 0 to {})",
            count - 1
        )));
    }
    Ok(Shard { index, count })
}

/// The shard index a cluster scheduler gives, with the variable it came from: the first of
/// these that is set. A value that is not an index is an error naming the variable.
fn shard_from_env() -> Result<Option<(u64, &'static str)>, Error> {
    for v in [
        "SLURM_ARRAY_TASK_ID",
        "JOB_COMPLETION_INDEX",
        "AWS_BATCH_JOB_ARRAY_INDEX",
        "HQ_TASK_ID",
    ] {
        if let Some(s) = std::env::var_os(v) {
            let s = s.to_string_lossy();
            return match s.trim().parse() {
                Ok(i) => Ok(Some((i, v))),
                Err(_) => Err(Error::Usage(format!(
                    "{v}={}: not a shard index (a non-negative integer); unset it or give --shard-index",
                    crate::bounds::echo(&s)
                ))),
            };
        }
    }
    Ok(None)
}

pub mod figures;
pub mod models;
