//! The batch path beside a job's: N independent items (stances, regions, wrenches) mapped in
//! parallel on one rayon pool of the caller's thread count, one workspace per thread, the
//! answers in the items' order. The Python package's batch forms run here, so that a
//! script's batch and a job share the bounds (the thread count, the number of items) and the
//! pool rules (`threads` 0: the current pool, all cores by default).
//!
//! Determinism: each answer depends only on its item (a workspace holds scratch, not
//! state), so the answers are the same on any number of threads.

use crate::bounds;
use rayon::prelude::*;

/// Why a batch was refused before any work.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BatchError {
    #[error("threads: {0}; give 0 (all cores) to {max}", max = bounds::MAX_THREADS)]
    Threads(usize),
    #[error("{what}: {n} items; give at most {max}", max = bounds::MAX_TASKS)]
    TooMany { what: &'static str, n: usize },
    #[error("{0}")]
    Pool(String),
}

/// Checks a batch's size (`what` names the argument that holds the items) and thread count
/// before anything is allocated for it.
pub fn check(what: &'static str, n: usize, threads: usize) -> Result<(), BatchError> {
    if threads > bounds::MAX_THREADS {
        return Err(BatchError::Threads(threads));
    }
    if n as u64 > bounds::MAX_TASKS {
        return Err(BatchError::TooMany { what, n });
    }
    Ok(())
}

/// `f(workspace, item)` for every item, in parallel on `threads` threads (0: the current
/// pool), the answers in the items' order; `init` makes one workspace per thread.
pub fn map<T, W, R>(
    what: &'static str,
    items: &[T],
    threads: usize,
    init: impl Fn() -> W + Send + Sync,
    f: impl Fn(&mut W, &T) -> R + Send + Sync,
) -> Result<Vec<R>, BatchError>
where
    T: Sync,
    R: Send,
{
    check(what, items.len(), threads)?;
    let run = || items.par_iter().map_init(&init, |w, t| f(w, t)).collect();
    if threads == 0 {
        return Ok(run());
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| BatchError::Pool(format!("threads: {e}")))?;
    Ok(pool.install(run))
}
