//! Running scenarios, split by job: [`run`] wires one scenario to the dynamics, the integrator
//! and the output table; the observer (private) computes every output row and the running
//! maxima; [`summary`] holds what a run reports about itself; [`batch`] runs many in parallel.

mod batch;
mod memory;
mod observer;
mod runner;
pub mod summary;

pub use crate::columns::{CM_COLUMNS, COLUMNS, GG_COLUMNS, MASSPROPS_COLUMNS, N_COLUMNS};
pub use batch::{run_batch, run_batch_opts};
pub use runner::{run, run_opts, run_with};
pub use summary::{BodySummary, FinalState, Libration, RunStatus, Summary};

use std::sync::atomic::{AtomicBool, AtomicU64};
use std::sync::Arc;

/// Result of one run: the summary and (optionally) the output table, row-major.
#[derive(Debug, Clone)]
pub struct RunOutput {
    /// Summary.
    pub summary: Summary,
    /// Column names, in order (the 27 base columns first).
    pub columns: Vec<String>,
    /// `n_rows × columns.len()` values, row-major (empty when rows were not kept).
    pub data: Vec<f64>,
    /// `n_rows × MASSPROPS_COLUMNS.len()` values, row-major, when asked for.
    pub massprops: Vec<f64>,
}

/// How to run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Keep the output rows (else only the summary).
    pub keep_rows: bool,
    /// Limit on the number of output rows.
    pub max_rows: u64,
    /// Set to stop the run from another thread (the run then returns `CoreError::Cancelled`).
    pub cancel: Option<Arc<AtomicBool>>,
    /// Also keep the system mass-property table ([`MASSPROPS_COLUMNS`]).
    pub massprops: bool,
    /// Updated with the time of each output row (`f64::to_bits`), for progress displays.
    pub progress: Option<Arc<AtomicU64>>,
    /// Allow the AVX2 paths when the CPU has AVX2: the AVX2 build of the RK4 loop, and the AVX2
    /// right-hand-side kernels under both methods (`DEPLOYDYN_NO_SIMD` in the environment also
    /// turns them off). The results are bit-identical either way.
    pub simd: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            keep_rows: true,
            max_rows: crate::scenario::DEFAULT_MAX_ROWS,
            cancel: None,
            massprops: false,
            progress: None,
            simd: true,
        }
    }
}
