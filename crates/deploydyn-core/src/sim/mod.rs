//! Running scenarios, split by job: [`run`] wires one scenario to the dynamics, the integrator
//! and the output table; the observer (private) computes every output row and the running
//! maxima; [`summary`] holds what a run reports about itself; [`batch`] runs many in parallel.

mod batch;
mod observer;
mod runner;
pub mod summary;

pub use batch::{run_batch, run_batch_opts};
pub use runner::{run, run_opts, run_with};
pub use summary::{BodySummary, FinalState, Libration, RunStatus, Summary};

use std::sync::atomic::{AtomicBool, AtomicU64};
use std::sync::Arc;

/// The first 27 column names of the output table (the 0.1 `timeseries.csv` contract; a run
/// appends more, listed in [`RunOutput::columns`]).
pub const COLUMNS: [&str; 27] = [
    "t_s",
    "q0",
    "q1",
    "q2",
    "q3",
    "roll_deg",
    "pitch_deg",
    "yaw_deg",
    "wx_rad_s",
    "wy_rad_s",
    "wz_rad_s",
    "psi_rad",
    "s_m",
    "rk_m",
    "Jxx_kgm2",
    "Jyy_kgm2",
    "Jzz_kgm2",
    "Jxy_kgm2",
    "Jxz_kgm2",
    "Jyz_kgm2",
    "Krx_kgm2_s",
    "Kry_kgm2_s",
    "Krz_kgm2_s",
    "KNx_kgm2_s",
    "KNy_kgm2_s",
    "KNz_kgm2_s",
    "dKN_kgm2_s",
];
/// Number of base output columns.
pub const N_COLUMNS: usize = COLUMNS.len();

/// Columns appended after the 27 base columns on every run: the position of the system centre
/// of mass C relative to C1 in B [m].
pub const CM_COLUMNS: [&str; 3] = ["rCx_m", "rCy_m", "rCz_m"];
/// Columns of the system mass-property table ([`RunOptions::massprops`]): mass, the centre of
/// mass C relative to C1, Θ^C, dΘ^C/dt and K_r^C, dK_r^C/dt (B axes, derivatives taken in B),
/// at the output times — a prescribed-inertia input for other simulators.
pub const MASSPROPS_COLUMNS: [&str; 23] = [
    "t_s",
    "mass_kg",
    "rCx_m",
    "rCy_m",
    "rCz_m",
    "Jxx_kgm2",
    "Jyy_kgm2",
    "Jzz_kgm2",
    "Jxy_kgm2",
    "Jxz_kgm2",
    "Jyz_kgm2",
    "Jxx_dot_kgm2_s",
    "Jyy_dot_kgm2_s",
    "Jzz_dot_kgm2_s",
    "Jxy_dot_kgm2_s",
    "Jxz_dot_kgm2_s",
    "Jyz_dot_kgm2_s",
    "Krx_kgm2_s",
    "Kry_kgm2_s",
    "Krz_kgm2_s",
    "Krx_dot_kgm2_s2",
    "Kry_dot_kgm2_s2",
    "Krz_dot_kgm2_s2",
];

/// Columns appended when the gravity-gradient torque is on.
pub const GG_COLUMNS: [&str; 5] = ["Tgx_nm", "Tgy_nm", "Tgz_nm", "jacobi_j", "zenith_angle_deg"];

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
