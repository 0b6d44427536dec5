//! Many runs in parallel (rayon), each independent and deterministic.

use super::runner::run_opts;
use super::{RunOptions, RunOutput};
use crate::error::CoreError;
use crate::scenario::ScenarioSpec;
use std::sync::atomic::Ordering;
use std::sync::Arc;

/// Run many scenarios in parallel on `threads` worker threads (0 = all cores). Each entry is
/// independent: an invalid scenario yields its own `Err`, the others still run. Results are
/// bit-identical whatever the thread count (each run is sequential and deterministic).
pub fn run_batch(
    specs: &[Result<ScenarioSpec, CoreError>],
    threads: usize,
    keep_rows: bool,
) -> Vec<Result<RunOutput, CoreError>> {
    run_batch_opts(specs, threads, &RunOptions { keep_rows, ..RunOptions::default() })
}

/// [`run_batch`] with options (a cancel flag stops every run; cancelled runs give
/// `Err(CoreError::Cancelled)`).
pub fn run_batch_opts(
    specs: &[Result<ScenarioSpec, CoreError>],
    threads: usize,
    opts: &RunOptions,
) -> Vec<Result<RunOutput, CoreError>> {
    use rayon::prelude::*;
    let job = || {
        specs
            .par_iter()
            .map(|s| match s {
                Ok(spec) => {
                    if opts.cancel.as_ref().is_some_and(|c| c.load(Ordering::Relaxed)) {
                        return Err(CoreError::Cancelled);
                    }
                    run_opts(spec, opts)
                }
                Err(e) => Err(e.clone()),
            })
            .collect()
    };
    match pool(threads) {
        Some(pool) => pool.install(job),
        None => job(),
    }
}

/// One worker pool per thread count, built on first use and kept: a design or a sweep calls
/// the batch many times with small batches, and building threads each time costs more than
/// the runs.
fn pool(threads: usize) -> Option<Arc<rayon::ThreadPool>> {
    use std::collections::HashMap;
    use std::sync::{Mutex, OnceLock};
    static POOLS: OnceLock<Mutex<HashMap<usize, Arc<rayon::ThreadPool>>>> = OnceLock::new();
    let map = POOLS.get_or_init(|| Mutex::new(HashMap::new()));
    let mut map = map.lock().ok()?;
    if let Some(p) = map.get(&threads) {
        return Some(p.clone());
    }
    let p = Arc::new(rayon::ThreadPoolBuilder::new().num_threads(threads).build().ok()?);
    map.insert(threads, p.clone());
    Some(p)
}
