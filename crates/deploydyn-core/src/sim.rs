//! Running one scenario: wiring the scenario to the dynamics, the integrator and the output
//! table, and summarising the run.

use crate::dynamics::{AttitudeDynamics, ConstantBodyTorque, STATE_DIM};
use crate::error::CoreError;
use crate::integrate::dop853::{dop853, Dop853Options};
use crate::integrate::rk4::rk4;
use crate::integrate::{SolveError, SolveStats};
use crate::mass::{MassPropsProvider, NoBodies};
use crate::math::{krylov_to_quat, quat_norm2, quat_normalized, quat_to_krylov, unwrap_angle};
use crate::scenario::{Method, ScenarioSpec};
use nalgebra::Vector3;
use std::time::Instant;

/// Column names of the output table (the `timeseries.csv` contract).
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
/// Number of output columns.
pub const N_COLUMNS: usize = COLUMNS.len();

/// Outcome class of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunStatus {
    /// Completed; momentum error within the threshold.
    Ok,
    /// Completed, but the momentum error exceeded `accuracy_rel_threshold`.
    Inaccurate,
    /// Stopped early; rows up to the failure are kept.
    Failed,
}

impl RunStatus {
    /// "ok" | "inaccurate" | "failed".
    pub fn as_str(self) -> &'static str {
        match self {
            RunStatus::Ok => "ok",
            RunStatus::Inaccurate => "inaccurate",
            RunStatus::Failed => "failed",
        }
    }
}

/// State at the last output time.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FinalState {
    /// Time [s].
    pub t_s: f64,
    /// Λ (O→B, scalar first).
    pub q: [f64; 4],
    /// Unwrapped Krylov angles [deg].
    pub krylov_deg: [f64; 3],
    /// ω in B [rad/s].
    pub omega_rad_s: [f64; 3],
}

/// Summary of one run (the engine's part of `summary.json`).
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Outcome.
    pub status: RunStatus,
    /// Why it failed or was flagged.
    pub message: Option<String>,
    /// Time of failure [s].
    pub t_fail_s: Option<f64>,
    /// Method used.
    pub method: Method,
    /// Integrator counters.
    pub stats: SolveStats,
    /// Distinct mass-property evaluations.
    pub props_evals: u64,
    /// Wall time of the integration itself [s].
    pub engine_wall_s: f64,
    /// max |KN(t) − KN(0)| [kg m²/s].
    pub max_dkn_kgm2_s: f64,
    /// max |K_r^C| [kg m²/s].
    pub max_kr_kgm2_s: f64,
    /// max |ω| [rad/s].
    pub max_omega_rad_s: f64,
    /// max ||Λ| − 1|.
    pub max_quat_norm_err: f64,
    /// KN(0) [kg m²/s].
    pub kn0_kgm2_s: [f64; 3],
    /// Final minus initial unwrapped Krylov angles [deg].
    pub turn_deg: [f64; 3],
    /// Last output row.
    pub final_state: FinalState,
    /// Rows produced.
    pub n_rows: u64,
}

/// Result of one run: the summary and (optionally) the output table, row-major.
#[derive(Debug, Clone)]
pub struct RunOutput {
    /// Summary.
    pub summary: Summary,
    /// `n_rows × N_COLUMNS` values, row-major (empty when rows were not kept).
    pub data: Vec<f64>,
}

/// Streaming observer of the output rows: computes the derived columns and the summary.
struct Observer<P: MassPropsProvider + Clone> {
    model: AttitudeDynamics<P>,
    keep_rows: bool,
    data: Vec<f64>,
    prev_angles: Option<[f64; 3]>,
    initial_angles: [f64; 3],
    kn0: Option<Vector3<f64>>,
    max_dkn: f64,
    max_kr: f64,
    max_w: f64,
    max_qn: f64,
    last: FinalState,
    n_rows: u64,
}

impl<P: MassPropsProvider + Clone> Observer<P> {
    fn observe(&mut self, t: f64, y: &[f64; STATE_DIM]) -> Result<(), CoreError> {
        let props = self.model.system_props(t)?;
        let q = [y[0], y[1], y[2], y[3]];
        let raw = quat_to_krylov(&quat_normalized(&q));
        let ang = match self.prev_angles {
            None => {
                self.initial_angles = raw;
                raw
            }
            Some(p) => [raw[0], unwrap_angle(p[1], raw[1]), unwrap_angle(p[2], raw[2])],
        };
        self.prev_angles = Some(ang);
        let kn = self.model.angular_momentum_n(t, y, &props);
        let kn0 = *self.kn0.get_or_insert(kn);
        let dkn = (kn - kn0).norm();
        let kr = props.kr_kgm2_s;
        let w = Vector3::new(y[4], y[5], y[6]);
        self.max_dkn = self.max_dkn.max(dkn);
        self.max_kr = self.max_kr.max(kr.norm());
        self.max_w = self.max_w.max(w.norm());
        self.max_qn = self.max_qn.max((quat_norm2(&q).sqrt() - 1.0).abs());
        let deg = ang.map(f64::to_degrees);
        self.last = FinalState { t_s: t, q, krylov_deg: deg, omega_rad_s: [w.x, w.y, w.z] };
        self.n_rows += 1;
        if self.keep_rows {
            let ds = self.model.bodies.deployment_state(t);
            let th = props.theta_kgm2;
            let row: [f64; N_COLUMNS] = [
                t,
                q[0],
                q[1],
                q[2],
                q[3],
                deg[0],
                deg[1],
                deg[2],
                w.x,
                w.y,
                w.z,
                ds.psi_rad,
                ds.s_m,
                ds.rk_m,
                th[(0, 0)],
                th[(1, 1)],
                th[(2, 2)],
                th[(0, 1)],
                th[(0, 2)],
                th[(1, 2)],
                kr.x,
                kr.y,
                kr.z,
                kn.x,
                kn.y,
                kn.z,
                dkn,
            ];
            self.data.extend_from_slice(&row);
        }
        Ok(())
    }
}

/// Run a validated scenario. `Err` only for invalid scenarios; numerical failures are reported
/// in the summary with the rows computed so far.
pub fn run(spec: &ScenarioSpec, keep_rows: bool) -> Result<RunOutput, CoreError> {
    spec.validate()?;
    match spec.ring()? {
        Some(ring) => run_with(spec, ring, keep_rows),
        None => run_with(spec, NoBodies, keep_rows),
    }
}

/// Run a validated scenario with custom carried bodies in place of the scenario's antenna
/// (studies, variants, new deployable kinds); `spec` supplies everything else.
pub fn run_with<P: MassPropsProvider + Clone + 'static>(
    spec: &ScenarioSpec,
    bodies: P,
    keep_rows: bool,
) -> Result<RunOutput, CoreError> {
    let method = spec.method()?;
    let orbit = spec.orbit();
    let s = &spec.simulation;
    let mut sys = AttitudeDynamics::new(spec.carrier(), bodies.clone(), orbit, s.norm_gain_per_s);
    let tq = Vector3::from(spec.torque.constant_body_nm);
    if tq != Vector3::zeros() {
        sys.torque = Some(Box::new(ConstantBodyTorque(tq)));
    }
    let a = spec.initial.krylov_angles_deg.map(f64::to_radians);
    let y0 = sys.initial_state(krylov_to_quat(a[0], a[1], a[2]), Vector3::from(spec.initial.rate_rel_orbital_rad_s));
    let times = spec.output_times();
    let mut obs = Observer {
        model: AttitudeDynamics::new(spec.carrier(), bodies, orbit, s.norm_gain_per_s),
        keep_rows,
        data: Vec::with_capacity(if keep_rows { times.len() * N_COLUMNS } else { 0 }),
        prev_angles: None,
        initial_angles: [0.0; 3],
        kn0: None,
        max_dkn: 0.0,
        max_kr: 0.0,
        max_w: 0.0,
        max_qn: 0.0,
        last: FinalState::default(),
        n_rows: 0,
    };
    let t_end = s.t_end_s;
    let breakpoints: Vec<f64> = sys.bodies.breakpoints_s().into_iter().filter(|&b| b > 0.0 && b < t_end).collect();
    let start = Instant::now();
    let result = match method {
        Method::Rk4 => rk4(&mut sys, y0, s.step_s, &times, |t, y| obs.observe(t, y)),
        Method::Dop853 => {
            let opts = Dop853Options {
                rtol: s.rtol,
                atol: s.atol,
                h_init: s.step_s,
                h_max: s.max_step_s,
                h_min: 1e-12 * t_end.max(1.0),
                max_steps: 100_000_000,
            };
            dop853(&mut sys, y0, &times, &breakpoints, &opts, |t, y| obs.observe(t, y))
        }
    };
    let engine_wall_s = start.elapsed().as_secs_f64();
    let (stats, status, message, t_fail) = match result {
        Ok(st) => {
            let scale = obs.max_kr.max(obs.kn0.map(|k| k.norm()).unwrap_or(0.0)).max(1e-300);
            if obs.max_dkn > s.accuracy_rel_threshold * scale {
                let msg = format!(
                    "max dKN = {:.3e} kg m^2/s exceeds accuracy_rel_threshold {:e} x {:.3e} kg m^2/s",
                    obs.max_dkn, s.accuracy_rel_threshold, scale
                );
                (st, RunStatus::Inaccurate, Some(msg), None)
            } else {
                (st, RunStatus::Ok, None, None)
            }
        }
        Err(e) => {
            let t = match &e {
                SolveError::Rhs { t, .. }
                | SolveError::Output { t, .. }
                | SolveError::NonFinite { t }
                | SolveError::StepTooSmall { t, .. }
                | SolveError::MaxSteps { t, .. } => Some(*t),
                SolveError::BadInput { .. } => None,
            };
            (SolveStats::default(), RunStatus::Failed, Some(e.to_string()), t)
        }
    };
    let turn = [0, 1, 2].map(|i| obs.last.krylov_deg[i] - obs.initial_angles[i].to_degrees());
    let kn0 = obs.kn0.unwrap_or_else(Vector3::zeros);
    Ok(RunOutput {
        summary: Summary {
            status,
            message,
            t_fail_s: t_fail,
            method,
            stats,
            props_evals: sys.props_evals(),
            engine_wall_s,
            max_dkn_kgm2_s: obs.max_dkn,
            max_kr_kgm2_s: obs.max_kr,
            max_omega_rad_s: obs.max_w,
            max_quat_norm_err: obs.max_qn,
            kn0_kgm2_s: [kn0.x, kn0.y, kn0.z],
            turn_deg: turn,
            final_state: obs.last,
            n_rows: obs.n_rows,
        },
        data: obs.data,
    })
}

/// Run many scenarios in parallel on `threads` worker threads (0 = all cores). Each entry is
/// independent: an invalid scenario yields its own `Err`, the others still run. Results are
/// bit-identical whatever the thread count (each run is sequential and deterministic).
pub fn run_batch(
    specs: &[Result<ScenarioSpec, CoreError>],
    threads: usize,
    keep_rows: bool,
) -> Vec<Result<RunOutput, CoreError>> {
    use rayon::prelude::*;
    let job = || {
        specs
            .par_iter()
            .map(|s| match s {
                Ok(spec) => run(spec, keep_rows),
                Err(e) => Err(e.clone()),
            })
            .collect()
    };
    match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
        Ok(pool) => pool.install(job),
        Err(_) => job(),
    }
}
