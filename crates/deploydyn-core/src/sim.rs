//! Running one scenario: wiring the scenario to the dynamics, the integrator and the output
//! table, and summarising the run.

use crate::dynamics::{AttitudeDynamics, GravityGradientOnly, STATE_DIM, STATE_DIM_IMPULSE};
use crate::error::fmt_val;
use crate::error::CoreError;
use crate::integrate::dop853::{dop853, Dop853Options};
use crate::integrate::rk4::rk4;
#[cfg(target_arch = "x86_64")]
use crate::integrate::Avx2;
use crate::integrate::{OdeSystem, SolveError, SolveStats};
use crate::mass::bodies::Bodies;
use crate::mass::{CarriedBody, KindName, MassPropsProvider};
use crate::math::{dcm_from_quat, krylov_to_quat, quat_mul, quat_norm2, quat_normalized, quat_to_krylov, unwrap_angle};
use crate::scenario::{Method, ScenarioSpec};
use crate::torque::TorqueTerm;
use crate::torque::{gravity_gradient_b, jacobi_integral, zenith_angle_deg};
use nalgebra::{Matrix3, Vector3};
use serde_json::{json, Value};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;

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

/// Outcome class of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunStatus {
    /// Completed; momentum balance (and Jacobi integral) within the threshold.
    Ok,
    /// Completed, but an accuracy check exceeded `accuracy_rel_threshold`.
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

/// What one carried body did.
#[derive(Debug, Clone, PartialEq)]
pub struct BodySummary {
    /// Name.
    pub name: String,
    /// Kind.
    pub kind: &'static str,
    /// Mass [kg].
    pub mass_kg: f64,
    /// Column suffix of the natural coordinate (with its unit), if any.
    pub coordinate: Option<&'static str>,
    /// Progress at the last output row.
    pub final_progress: f64,
    /// Natural coordinate at the last output row.
    pub final_coordinate: f64,
    /// max |K_r^{C1}| of this body alone over the output rows [kg m²/s].
    pub peak_kr_kgm2_s: f64,
    /// max |rate| of the natural coordinate (unit/s), sampled densely over the programme.
    pub peak_rate: f64,
    /// max |acceleration| of the natural coordinate (unit/s²).
    pub peak_accel: f64,
    /// Start and end of the programme [s].
    pub span_s: (f64, f64),
    /// The programme started and finished within the run.
    pub deployment_complete: bool,
}

/// Where the zenith axis went over the last orbit.
#[derive(Debug, Clone, PartialEq)]
pub struct Libration {
    /// Largest zenith angle over the last orbit [deg].
    pub max_zenith_angle_deg: f64,
    /// Smallest zenith angle over the last orbit [deg].
    pub min_zenith_angle_deg: f64,
    /// "captured" | "inverted" | "tumbling".
    pub state: &'static str,
    /// Start of the window [s] (the last orbit, or the whole run when shorter).
    pub window_start_s: f64,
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
    /// max |K_N(t) − K_N(0) − ∫₀ᵗ m_N dt| [kg m²/s] (the momentum balance; without torques the
    /// drift of K_N).
    pub max_dkn_kgm2_s: f64,
    /// max |K_r^C| [kg m²/s].
    pub max_kr_kgm2_s: f64,
    /// max |ω| [rad/s].
    pub max_omega_rad_s: f64,
    /// max ||Λ| − 1|.
    pub max_quat_norm_err: f64,
    /// KN(0) [kg m²/s].
    pub kn0_kgm2_s: [f64; 3],
    /// ∫ m_N dt over the run [kg m²/s].
    pub impulse_n_kgm2_s: [f64; 3],
    /// Final minus initial unwrapped Krylov angles [deg].
    pub turn_deg: [f64; 3],
    /// Last output row.
    pub final_state: FinalState,
    /// Rows produced.
    pub n_rows: u64,
    /// Every body's programme started and ended within the run.
    pub deployment_complete: bool,
    /// Per carried body.
    pub bodies: Vec<BodySummary>,
    /// max |gravity-gradient torque| [N m] (gravity gradient on).
    pub max_gg_torque_nm: Option<f64>,
    /// max |J − J0| / scale of the Jacobi integral over the fixed-geometry part of the run
    /// (gravity gradient on, no other torque, geometry fixed for some of the run).
    pub jacobi_rel_drift: Option<f64>,
    /// The libration block (gravity gradient on).
    pub libration: Option<Libration>,
    /// Rotation angle [deg] between B and `output.target_krylov_deg` (relative to O) at the
    /// time `output.target_at` names, and that time [s].
    pub attitude_error: Option<(f64, f64)>,
    /// Warnings (one line each, `key.path: what`).
    pub warnings: Vec<String>,
}

fn opt(v: Option<f64>) -> Value {
    v.map(|x| json!(x)).unwrap_or(Value::Null)
}

impl Summary {
    /// The summary as the JSON object of `summary.json` (the one definition of its schema;
    /// the binding hands it to Python as is).
    pub fn to_json(&self) -> Value {
        let f = &self.final_state;
        let bodies: serde_json::Map<String, Value> = self
            .bodies
            .iter()
            .map(|b| {
                (
                    b.name.clone(),
                    json!({
                        "kind": b.kind,
                        "mass_kg": b.mass_kg,
                        "coordinate": b.coordinate,
                        "final_progress": b.final_progress,
                        "final_coordinate": b.final_coordinate,
                        "peak_Kr_kgm2_s": b.peak_kr_kgm2_s,
                        "peak_rate": b.peak_rate,
                        "peak_accel": b.peak_accel,
                        "start_s": b.span_s.0,
                        "end_s": b.span_s.1,
                        "deployment_complete": b.deployment_complete,
                    }),
                )
            })
            .collect();
        let mut v = json!({
            "status": self.status.as_str(),
            "message": self.message,
            "t_fail_s": opt(self.t_fail_s),
            "method": self.method.as_str(),
            "steps": self.stats.steps,
            "rhs_evals": self.stats.rhs_evals,
            "rejected_steps": self.stats.rejected,
            "mass_props_evals": self.props_evals,
            "engine_wall_s": self.engine_wall_s,
            "max_dKN_kgm2_s": self.max_dkn_kgm2_s,
            "max_Kr_kgm2_s": self.max_kr_kgm2_s,
            "max_omega_rad_s": self.max_omega_rad_s,
            "max_quat_norm_err": self.max_quat_norm_err,
            "KN0_kgm2_s": self.kn0_kgm2_s,
            "impulse_N_kgm2_s": self.impulse_n_kgm2_s,
            "turn_deg": self.turn_deg,
            "n_rows": self.n_rows,
            "final": {"t_s": f.t_s, "q": f.q, "krylov_deg": f.krylov_deg, "omega_rad_s": f.omega_rad_s},
            "deployment_complete": self.deployment_complete,
            "bodies": bodies,
            "warnings": self.warnings,
        });
        if let Some(o) = v.as_object_mut() {
            if let Some(g) = self.max_gg_torque_nm {
                o.insert("max_gg_torque_nm".into(), json!(g));
                o.insert("jacobi_rel_drift".into(), opt(self.jacobi_rel_drift));
            }
            if let Some((e, t)) = self.attitude_error {
                o.insert("final_attitude_error_deg".into(), json!(e));
                o.insert("attitude_error_t_s".into(), json!(t));
            }
            if let Some(l) = &self.libration {
                o.insert(
                    "libration".into(),
                    json!({
                        "max_zenith_angle_deg": l.max_zenith_angle_deg,
                        "min_zenith_angle_deg": l.min_zenith_angle_deg,
                        "state": l.state,
                        "window_start_s": l.window_start_s,
                    }),
                );
            }
        }
        v
    }
}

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

/// The Jacobi integral ([`jacobi_integral`]) and its scale, the sum of its terms' magnitudes
/// (the reference for its relative drift).
fn jacobi(q: &[f64; 4], w: &Vector3<f64>, theta: &Matrix3<f64>, kr: &Vector3<f64>, rate: f64) -> (f64, f64) {
    let r = dcm_from_quat(q);
    let y = Vector3::new(r[(1, 0)], r[(1, 1)], r[(1, 2)]);
    let z = Vector3::new(r[(2, 0)], r[(2, 1)], r[(2, 2)]);
    let wr = w - rate * y;
    let scale = (0.5 * wr.dot(&(theta * wr))).abs()
        + (1.5 * rate * rate * z.dot(&(theta * z))).abs()
        + (0.5 * rate * rate * y.dot(&(theta * y))).abs()
        + (rate * y.dot(kr)).abs();
    (jacobi_integral(q, w, theta, kr, rate), scale)
}

/// Streaming observer of the output rows: computes the derived columns and the summary.
struct Observer {
    model: AttitudeDynamics<Bodies>,
    keep_rows: bool,
    n_columns: usize,
    data: Vec<f64>,
    row: Vec<f64>,
    prev_angles: Option<[f64; 3]>,
    initial_angles: [f64; 3],
    kn0: Option<Vector3<f64>>,
    max_dkn: f64,
    max_kn: f64,
    max_imp: f64,
    max_kr: f64,
    max_w: f64,
    max_qn: f64,
    last: FinalState,
    last_impulse: Vector3<f64>,
    n_rows: u64,
    body_peak_kr: Vec<f64>,
    gg: Option<f64>,
    zenith_axis: Vector3<f64>,
    max_gg: f64,
    jacobi_from_s: f64,
    jacobi0: Option<f64>,
    jacobi_scale: f64,
    max_dj: f64,
    jacobi_rows: u64,
    zenith: Vec<(f64, f64)>,
    /// Attitude at the first row at or after `error_at_s` (NaN: not yet).
    error_at_s: f64,
    error_q: Option<(f64, [f64; 4])>,
    cancel: Option<Arc<AtomicBool>>,
    massprops: Option<Vec<f64>>,
    progress: Option<Arc<AtomicU64>>,
}

impl Observer {
    fn observe(&mut self, t: f64, y: &[f64]) -> Result<(), CoreError> {
        if let Some(c) = &self.cancel {
            if c.load(Ordering::Relaxed) {
                return Err(CoreError::Cancelled);
            }
        }
        if let Some(p) = &self.progress {
            p.store(t.to_bits(), Ordering::Relaxed);
        }
        let props = self.model.system_props(t)?;
        let q = [y[0], y[1], y[2], y[3]];
        let qn = quat_normalized(&q);
        let raw = quat_to_krylov(&qn);
        let ang = match self.prev_angles {
            None => {
                self.initial_angles = raw;
                raw
            }
            Some(p) => [raw[0], unwrap_angle(p[1], raw[1]), unwrap_angle(p[2], raw[2])],
        };
        self.prev_angles = Some(ang);
        let kn = self.model.angular_momentum_n(t, y, &props);
        let impulse = if y.len() >= STATE_DIM_IMPULSE { self.model.impulse_n(t, y) } else { Vector3::zeros() };
        let kn0 = *self.kn0.get_or_insert(kn);
        let dkn = if y.len() >= STATE_DIM_IMPULSE { (kn - kn0 - impulse).norm() } else { (kn - kn0).norm() };
        let kr = props.kr_kgm2_s;
        let w = Vector3::new(y[4], y[5], y[6]);
        self.max_dkn = self.max_dkn.max(dkn);
        self.max_kn = self.max_kn.max(kn.norm());
        self.max_imp = self.max_imp.max(impulse.norm());
        self.max_kr = self.max_kr.max(kr.norm());
        self.max_w = self.max_w.max(w.norm());
        self.max_qn = self.max_qn.max((quat_norm2(&q).sqrt() - 1.0).abs());
        self.last_impulse = impulse;
        for i in 0..self.body_peak_kr.len() {
            let h = self.model.bodies.body_props(i, t).h_rel_kgm2_s.norm();
            self.body_peak_kr[i] = self.body_peak_kr[i].max(h);
        }
        if self.error_q.is_none() && t >= self.error_at_s {
            self.error_q = Some((t, qn));
        }
        let deg = ang.map(f64::to_degrees);
        self.last = FinalState { t_s: t, q, krylov_deg: deg, omega_rad_s: [w.x, w.y, w.z] };
        self.n_rows += 1;
        let mut gg_vals = None;
        if let Some(rate) = self.gg {
            let tg = gravity_gradient_b(&qn, &props.theta_kgm2, rate);
            self.max_gg = self.max_gg.max(tg.norm());
            let (j, scale) = jacobi(&qn, &w, &props.theta_kgm2, &props.kr_kgm2_s, rate);
            if t >= self.jacobi_from_s {
                let j0 = *self.jacobi0.get_or_insert(j);
                self.jacobi_scale = self.jacobi_scale.max(scale);
                self.max_dj = self.max_dj.max((j - j0).abs());
                self.jacobi_rows += 1;
            }
            let za = zenith_angle_deg(&qn, self.zenith_axis);
            self.zenith.push((t, za));
            gg_vals = Some((tg, j, za));
        }
        if self.keep_rows {
            let ds = self.model.bodies.deployment_state(t);
            let th = props.theta_kgm2;
            let rc = props.r_c_m;
            self.row.clear();
            self.row.extend_from_slice(&[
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
                rc.x,
                rc.y,
                rc.z,
            ]);
            for b in &self.model.bodies.items {
                self.row.push(b.body.progress(t));
                if b.body.coordinate_name().is_some() {
                    self.row.push(b.body.coordinate(t).v);
                }
                b.body.extra_values(t, &mut self.row);
            }
            if let Some((tg, j, za)) = gg_vals {
                self.row.extend_from_slice(&[tg.x, tg.y, tg.z, j, za]);
            }
            debug_assert_eq!(self.row.len(), self.n_columns);
            self.data.extend_from_slice(&self.row);
        }
        if let Some(mp) = &mut self.massprops {
            let (th, td, rc, kd) = (props.theta_kgm2, props.theta_dot_kgm2_s, props.r_c_m, props.kr_dot_kgm2_s2);
            mp.extend_from_slice(&[
                t,
                props.mass_kg,
                rc.x,
                rc.y,
                rc.z,
                th[(0, 0)],
                th[(1, 1)],
                th[(2, 2)],
                th[(0, 1)],
                th[(0, 2)],
                th[(1, 2)],
                td[(0, 0)],
                td[(1, 1)],
                td[(2, 2)],
                td[(0, 1)],
                td[(0, 2)],
                td[(1, 2)],
                kr.x,
                kr.y,
                kr.z,
                kd.x,
                kd.y,
                kd.z,
            ]);
        }
        Ok(())
    }
}

/// Largest |rate| and |acceleration| of a body's natural coordinate, sampled at 4001 points over
/// its programme plus the law's breakpoints (independent of the output step).
fn coordinate_peaks(b: &crate::mass::bodies::Body) -> (f64, f64) {
    let (t0, t1) = b.motion_span_s();
    if b.coordinate_name().is_none() || !(t1 > t0) {
        return (0.0, 0.0);
    }
    let mut times: Vec<f64> = (0..=4000).map(|k| t0 + (t1 - t0) * k as f64 / 4000.0).collect();
    times.extend(b.breakpoints_s());
    let (mut r, mut a) = (0.0f64, 0.0f64);
    for t in times {
        for tt in [t, t - 1e-9 * t1.abs().max(1.0), t + 1e-9 * t1.abs().max(1.0)] {
            let j = b.coordinate(tt);
            r = r.max(j.d.abs());
            a = a.max(j.dd.abs());
        }
    }
    (r, a)
}

/// Run a validated scenario. `Err` only for invalid scenarios; numerical failures are reported
/// in the summary with the rows computed so far.
pub fn run(spec: &ScenarioSpec, keep_rows: bool) -> Result<RunOutput, CoreError> {
    run_opts(spec, &RunOptions { keep_rows, ..RunOptions::default() })
}

/// Run a scenario with options. `Err` for an invalid scenario or a cancelled run.
pub fn run_opts(spec: &ScenarioSpec, opts: &RunOptions) -> Result<RunOutput, CoreError> {
    let checked = spec.check(opts.max_rows)?;
    let bodies = spec.bodies()?;
    run_with(spec, bodies, opts, checked.warnings)
}

fn torque_terms(spec: &ScenarioSpec) -> Vec<TorqueTerm> {
    let mut v = vec![];
    let tq = Vector3::from(spec.torque.constant_body_nm);
    if tq != Vector3::zeros() {
        v.push(TorqueTerm::ConstantBody(tq));
    }
    if spec.torque.gravity_gradient {
        v.push(TorqueTerm::GravityGradient { rate_rad_s: spec.orbit().rate_rad_s });
    }
    v
}

/// Run a validated scenario with the given carried bodies in place of the scenario's (studies,
/// variants); `spec` supplies everything else.
pub fn run_with(
    spec: &ScenarioSpec,
    bodies: Bodies,
    opts: &RunOptions,
    mut warnings: Vec<String>,
) -> Result<RunOutput, CoreError> {
    let method = spec.method()?;
    let orbit = spec.orbit();
    let s = &spec.simulation;
    let torques = torque_terms(spec);
    let with_impulse = !torques.is_empty();
    let a = spec.initial.krylov_angles_deg.map(f64::to_radians);
    let y0 = AttitudeDynamics::new(spec.carrier(), crate::mass::NoBodies, orbit, s.norm_gain_per_s)
        .initial_state(krylov_to_quat(a[0], a[1], a[2]), Vector3::from(spec.initial.rate_rel_orbital_rad_s));
    let times = spec.output_times();
    let gg = if spec.torque.gravity_gradient { Some(orbit.rate_rad_s) } else { None };
    let mut columns: Vec<String> = COLUMNS.iter().map(|c| c.to_string()).collect();
    columns.extend(CM_COLUMNS.iter().map(|c| c.to_string()));
    columns.extend(bodies.columns());
    if gg.is_some() {
        columns.extend(GG_COLUMNS.iter().map(|c| c.to_string()));
    }
    let n_columns = columns.len();
    let n_bodies = bodies.items.len();
    let static_after = bodies.static_after_s();
    // The Jacobi integral holds only for fixed geometry under gravity gradient alone.
    let jacobi_from_s =
        if gg.is_some() && spec.torque.constant_body_nm == [0.0; 3] { static_after.max(0.0) } else { f64::INFINITY };
    let mut obs = Observer {
        model: AttitudeDynamics::new(spec.carrier(), bodies.clone(), orbit, s.norm_gain_per_s),
        keep_rows: opts.keep_rows,
        n_columns,
        data: Vec::with_capacity(if opts.keep_rows { times.len() * n_columns } else { 0 }),
        row: Vec::with_capacity(n_columns),
        prev_angles: None,
        initial_angles: [0.0; 3],
        kn0: None,
        max_dkn: 0.0,
        max_kn: 0.0,
        max_imp: 0.0,
        max_kr: 0.0,
        max_w: 0.0,
        max_qn: 0.0,
        last: FinalState::default(),
        last_impulse: Vector3::zeros(),
        n_rows: 0,
        body_peak_kr: vec![0.0; n_bodies],
        gg,
        zenith_axis: spec.zenith_axis_b()?,
        max_gg: 0.0,
        jacobi_from_s,
        jacobi0: None,
        jacobi_scale: 0.0,
        max_dj: 0.0,
        jacobi_rows: 0,
        zenith: vec![],
        error_at_s: if spec.output.target_at == crate::scenario::TargetAt::DeploymentEnd {
            static_after.max(0.0)
        } else {
            s.t_end_s
        },
        error_q: None,
        cancel: opts.cancel.clone(),
        massprops: if opts.massprops { Some(Vec::with_capacity(times.len() * MASSPROPS_COLUMNS.len())) } else { None },
        progress: opts.progress.clone(),
    };
    let t_end = s.t_end_s;
    let breakpoints: Vec<f64> = bodies.breakpoints_s().into_iter().filter(|&b| b > 0.0 && b < t_end).collect();
    let start = Instant::now();
    // One ring alone (the paper's case) runs with the ring itself as the provider: the same
    // arithmetic as through the list, with the list's dispatch and copies compiled away.
    let single_ring = match bodies.items.as_slice() {
        [only] => match &only.body {
            crate::mass::bodies::Body::Ring(r) => Some(r.clone()),
            _ => None,
        },
        _ => None,
    };
    let (result, props_evals) = match single_ring {
        Some(ring) => {
            let sys = AttitudeDynamics::new(spec.carrier(), ring, orbit, s.norm_gain_per_s);
            solve(sys, torques, opts, with_impulse, y0, method, s, &times, &breakpoints, &mut obs)
        }
        None => {
            let sys = AttitudeDynamics::new(spec.carrier(), bodies.clone(), orbit, s.norm_gain_per_s);
            solve(sys, torques, opts, with_impulse, y0, method, s, &times, &breakpoints, &mut obs)
        }
    };
    let engine_wall_s = start.elapsed().as_secs_f64();
    if let Err(e) = &result {
        if is_cancel(e) {
            return Err(CoreError::Cancelled);
        }
    }
    let kn0 = obs.kn0.unwrap_or_else(Vector3::zeros);
    let (stats, mut status, mut message, t_fail) = match result {
        Ok(st) => (st, RunStatus::Ok, None, None),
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
    // Judged only when the geometry is fixed over at least two output rows.
    let jacobi_rel =
        if obs.jacobi_rows >= 2 { obs.jacobi0.map(|_| obs.max_dj / obs.jacobi_scale.max(1e-300)) } else { None };
    if status == RunStatus::Ok {
        let scale = obs.max_kr.max(kn0.norm()).max(obs.max_kn).max(obs.max_imp).max(1e-300);
        let mut msgs = vec![];
        if obs.max_dkn > s.accuracy_rel_threshold * scale {
            msgs.push(format!(
                "max dKN (momentum balance) = {:.3e} kg m^2/s exceeds accuracy_rel_threshold {:e} x {:.3e} kg m^2/s",
                obs.max_dkn, s.accuracy_rel_threshold, scale
            ));
        }
        if let Some(j) = jacobi_rel {
            if j > s.accuracy_rel_threshold {
                msgs.push(format!(
                    "Jacobi integral drift {j:.3e} (relative) exceeds accuracy_rel_threshold {:e}",
                    s.accuracy_rel_threshold
                ));
            }
        }
        if !msgs.is_empty() {
            status = RunStatus::Inaccurate;
            message = Some(msgs.join("; "));
        }
    }
    let turn = [0, 1, 2].map(|i| obs.last.krylov_deg[i] - obs.initial_angles[i].to_degrees());
    // Per-body summaries.
    let t_last = obs.last.t_s;
    let mut bodies_out = vec![];
    let mut all_complete = true;
    let mut min_ramp = f64::INFINITY;
    for (i, b) in obs.model.bodies.items.iter().enumerate() {
        let (t0, t1) = b.body.motion_span_s();
        let complete = b.body.law().is_none() || (t1 <= t_end * (1.0 + 1e-12) && t0 < t_end);
        all_complete &= complete;
        if let Some(crate::mass::law::Law::Ramp(r)) = b.body.law() {
            min_ramp = min_ramp.min(r.ramp_s);
        }
        let (peak_rate, peak_accel) = coordinate_peaks(&b.body);
        bodies_out.push(BodySummary {
            name: b.name.clone(),
            kind: b.body.kind(),
            mass_kg: b.body.mass_props(0.0).mass_kg,
            coordinate: b.body.coordinate_name(),
            final_progress: b.body.progress(t_last),
            final_coordinate: b.body.coordinate(t_last).v,
            peak_kr_kgm2_s: obs.body_peak_kr[i],
            peak_rate,
            peak_accel,
            span_s: (t0, t1),
            deployment_complete: complete,
        });
    }
    // RK4 resolution (steps above 0.1 s): warn when a step covers more than 0.05 rad of the
    // fastest rotation seen (RK4's relative phase error per step is about (hω)⁵/120, 3e-9 at
    // 0.05 rad), or more than 1/20 of the shortest ramp of a programme.
    if method == Method::Rk4 && status != RunStatus::Failed && s.step_s > 0.1 {
        let h = s.step_s;
        let fastest = obs.max_w.max(orbit.rate_rad_s);
        if h * fastest > 0.05 {
            warnings.push(format!(
                "simulation.step_s: {} s covers {:.3} rad of the fastest rotation ({:.4e} rad/s); RK4 needs <= 0.05 rad per step: use step_s <= {} s or method = \"dop853\"",
                fmt_val(h),
                h * fastest,
                fastest,
                crate::error::fmt_g4(0.05 / fastest)
            ));
        }
        if h > min_ramp / 20.0 {
            warnings.push(format!(
                "simulation.step_s: {} s is coarser than 1/20 of the shortest programme ramp ({} s): use step_s <= {} s",
                fmt_val(h),
                fmt_val(min_ramp),
                crate::error::fmt_g4(min_ramp / 20.0)
            ));
        }
    }
    let libration = if gg.is_some() && !obs.zenith.is_empty() {
        let period = std::f64::consts::TAU / orbit.rate_rad_s;
        let from = (t_last - period).max(0.0);
        let win: Vec<f64> = obs.zenith.iter().filter(|(t, _)| *t >= from).map(|(_, z)| *z).collect();
        let mx = win.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mn = win.iter().copied().fold(f64::INFINITY, f64::min);
        let cap = spec.output.capture_deg;
        let state = if mx < cap {
            "captured"
        } else if mn > 180.0 - cap {
            "inverted"
        } else {
            "tumbling"
        };
        if t_last < period {
            warnings.push(format!(
                "simulation.t_end_s: {t_last} s is shorter than one orbit ({period:.1} s): libration is judged over the whole run"
            ));
        }
        Some(Libration { max_zenith_angle_deg: mx, min_zenith_angle_deg: mn, state, window_start_s: from })
    } else {
        None
    };
    let imp = obs.last_impulse;
    let attitude_error = match (spec.output.target_krylov_deg, obs.error_q.or(Some((obs.last.t_s, obs.last.q)))) {
        (Some(a), Some((t, q))) if obs.n_rows > 0 => {
            let a = a.map(f64::to_radians);
            let qt = krylov_to_quat(a[0], a[1], a[2]);
            // δ = q_t* ∘ Λ; angle = 2 atan2(|vec δ|, |scalar δ|): accurate near 0 and 180 deg.
            let d = quat_mul(&[qt[0], -qt[1], -qt[2], -qt[3]], &quat_normalized(&q));
            let v = (d[1] * d[1] + d[2] * d[2] + d[3] * d[3]).sqrt();
            Some(((2.0 * v.atan2(d[0].abs())).to_degrees(), t))
        }
        _ => None,
    };
    Ok(RunOutput {
        summary: Summary {
            status,
            message,
            t_fail_s: t_fail,
            method,
            stats,
            props_evals,
            engine_wall_s,
            max_dkn_kgm2_s: obs.max_dkn,
            max_kr_kgm2_s: obs.max_kr,
            max_omega_rad_s: obs.max_w,
            max_quat_norm_err: obs.max_qn,
            kn0_kgm2_s: [kn0.x, kn0.y, kn0.z],
            impulse_n_kgm2_s: [imp.x, imp.y, imp.z],
            turn_deg: turn,
            final_state: obs.last,
            n_rows: obs.n_rows,
            deployment_complete: all_complete,
            bodies: bodies_out,
            max_gg_torque_nm: gg.map(|_| obs.max_gg),
            jacobi_rel_drift: if gg.is_some() { jacobi_rel } else { None },
            libration,
            attitude_error,
            warnings,
        },
        columns,
        data: obs.data,
        massprops: obs.massprops.unwrap_or_default(),
    })
}

fn is_cancel(e: &SolveError<CoreError>) -> bool {
    matches!(
        e,
        SolveError::Rhs { source: CoreError::Cancelled, .. } | SolveError::Output { source: CoreError::Cancelled, .. }
    )
}

/// Integrate with the provider `P`, with or without the impulse state; returns the result and
/// the number of distinct mass-property evaluations.
#[allow(clippy::too_many_arguments)]
fn solve<P: MassPropsProvider>(
    mut sys: AttitudeDynamics<P>,
    torques: Vec<TorqueTerm>,
    opts: &RunOptions,
    with_impulse: bool,
    y0: [f64; STATE_DIM],
    method: Method,
    s: &crate::scenario::SimulationSpec,
    times: &[f64],
    breakpoints: &[f64],
    obs: &mut Observer,
) -> (Result<SolveStats, SolveError<CoreError>>, u64) {
    sys.torques = torques;
    sys.cancel = opts.cancel.clone();
    let r = if with_impulse {
        let mut y = [0.0; STATE_DIM_IMPULSE];
        y[..STATE_DIM].copy_from_slice(&y0);
        match GravityGradientOnly::new(&mut sys) {
            Some(mut gg) => {
                integrate::<STATE_DIM_IMPULSE, _>(&mut gg, y, method, s, times, breakpoints, obs, opts.simd)
            }
            None => integrate::<STATE_DIM_IMPULSE, _>(&mut sys, y, method, s, times, breakpoints, obs, opts.simd),
        }
    } else {
        integrate::<STATE_DIM, _>(&mut sys, y0, method, s, times, breakpoints, obs, opts.simd)
    };
    (r, sys.props_evals())
}

#[allow(clippy::too_many_arguments)]
fn integrate<const N: usize, S: OdeSystem<N, Error = CoreError>>(
    sys: &mut S,
    y0: [f64; N],
    method: Method,
    s: &crate::scenario::SimulationSpec,
    times: &[f64],
    breakpoints: &[f64],
    obs: &mut Observer,
    simd: bool,
) -> Result<SolveStats, SolveError<CoreError>> {
    #[cfg_attr(not(target_arch = "x86_64"), allow(unused_variables))]
    let avx2 = avx2_enabled(simd);
    match method {
        #[cfg(target_arch = "x86_64")]
        Method::Rk4 if avx2 => {
            // SAFETY: the CPU supports AVX2 (`avx2_enabled`), the only requirement of `rk4_avx2`.
            unsafe { rk4_avx2(sys, y0, s.step_s, times, obs) }
        }
        Method::Rk4 => rk4(sys, y0, s.step_s, times, |t, y| obs.observe(t, y)),
        Method::Dop853 => {
            let opts = Dop853Options {
                rtol: s.rtol,
                atol: s.atol,
                h_init: s.step_s,
                h_max: s.max_step_s,
                h_min: 1e-12 * s.t_end_s.max(1.0),
                max_steps: 100_000_000,
                n_err: STATE_DIM,
            };
            #[cfg(target_arch = "x86_64")]
            if avx2 {
                // SAFETY: the CPU supports AVX2 (`avx2_enabled`).
                let mut sys = unsafe { Avx2::new(sys) };
                return dop853(&mut sys, y0, times, breakpoints, &opts, |t, y| obs.observe(t, y));
            }
            dop853(sys, y0, times, breakpoints, &opts, |t, y| obs.observe(t, y))
        }
    }
}

/// Whether a run takes the AVX2 paths: asked for (`RunOptions::simd`), not ruled out by
/// `DEPLOYDYN_NO_SIMD` in the environment, and the CPU has AVX2.
fn avx2_enabled(simd: bool) -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        simd && std::env::var_os("DEPLOYDYN_NO_SIMD").is_none() && std::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = simd;
        false
    }
}

/// The RK4 loop (attitude state, with or without the impulse) compiled for AVX2. It calls
/// [`OdeSystem::rhs_avx2`]: the torque-free and the gravity-gradient-only right-hand sides then run
/// as AVX2 kernels (module `simd`, a 3-vector per 256-bit register), the others as their
/// portable code inlined into this loop; the mass-property functions stay baseline. No FMA and
/// no reassociation: the same IEEE operations in the same order, so the results are bit-identical
/// to the baseline loop (tests `rk4_simd_is_bit_identical`, `gravity_gradient_fast_path_is_bit_identical`;
/// the paper's 27 columns still equal 0.1's).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn rk4_avx2<const N: usize, S: OdeSystem<N, Error = CoreError>>(
    sys: &mut S,
    y0: [f64; N],
    h: f64,
    times: &[f64],
    obs: &mut Observer,
) -> Result<SolveStats, SolveError<CoreError>> {
    // SAFETY: this function runs only on a CPU with AVX2 (its own contract).
    let mut sys = unsafe { Avx2::new(sys) };
    rk4(&mut sys, y0, h, times, |t, y| obs.observe(t, y))
}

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
