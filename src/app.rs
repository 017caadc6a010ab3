//! Layer 10 (app) — use cases over the library, no terminal formatting: [`plan_job`] and
//! [`run_job`] wire files in ([`crate::io`]), the plan ([`crate::job`]), the engine
//! ([`crate::exec`]) and the dataset ([`crate::store`]). The binary parses arguments and
//! prints; integration tests call these directly.

use crate::exec::{self, Counts, Progress};
use crate::io::FileModels;
use crate::job::{resolve, Plan};
use crate::store::{Dataset, Shard};
use std::path::{Path, PathBuf};

/// Reads and validates a job file.
pub fn plan_job(path: &Path) -> Result<Plan, String> {
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("{shown}: cannot read the job file: {e}"))?;
    let stem = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("job")
        .to_string();
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    resolve(&text, &shown, &stem, &FileModels { base }).map_err(|e| e.to_string())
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
}

/// Error of a run: bad input or an unusable output (exit 2).
pub type RunError = String;

/// Runs (or resumes) one shard of a job.
pub fn run_job(
    path: &Path,
    opts: &RunOptions,
    progress: &dyn Progress,
) -> Result<RunSummary, RunError> {
    let plan = plan_job(path)?;
    if opts.shard.count == 0 || opts.shard.index >= opts.shard.count {
        return Err(format!(
            "--shard-index {} is not below --shard-count {}",
            opts.shard.index, opts.shard.count
        ));
    }
    let root = opts
        .output
        .clone()
        .unwrap_or_else(|| PathBuf::from(&plan.output));
    let ds = Dataset::open(&plan, &root, opts.shard, opts.restart).map_err(|e| e.to_string())?;
    let chunks = plan.shard_chunks(opts.shard.index, opts.shard.count);
    let pending = ds.pending(&plan);
    let skipped = (chunks.end - chunks.start) - pending.len() as u64;
    let result = exec::run(&plan, &pending, opts.threads, &ds, progress);
    ds.close();
    let counts = result?;
    let too_many =
        counts.rows > 0 && counts.failures() as f64 > plan.max_failed_fraction * counts.rows as f64;
    Ok(RunSummary {
        output: root,
        chunks: chunks.end - chunks.start,
        skipped,
        counts,
        too_many_failures: too_many,
    })
}
