//! What a run reports about itself: status, final state, per-body summaries, libration, and the
//! peak rates of a body's coordinate.

use crate::integrate::SolveStats;
use crate::mass::{CarriedBody, MassPropsProvider};
use crate::scenario::Method;
use serde_json::{json, Value};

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
    /// |ω − ω_O| at the last row [rad/s]: the rate relative to the orbital frame that attitude
    /// control must remove at hand-over (NaN for a run without rows).
    pub final_rate_rel_orbital_rad_s: f64,
    /// With `output.target_window_s`: the largest attitude error [deg] from the target over the
    /// closing window, the window W [s] and the number of observed times in it.
    pub target_window: Option<(f64, f64, u64)>,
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
            if let Some((e, w, n)) = self.target_window {
                o.insert("max_attitude_error_deg".into(), json!(e));
                o.insert("target_window_s".into(), json!(w));
                o.insert("target_window_samples".into(), json!(n));
            }
            o.insert(
                "final_rate_rel_orbital_rad_s".into(),
                opt(Some(self.final_rate_rel_orbital_rad_s).filter(|x| x.is_finite())),
            );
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

/// Largest |rate| and |acceleration| of a body's natural coordinate, sampled at 4001 points over
/// its programme plus the law's breakpoints (independent of the output step).
pub(super) fn coordinate_peaks(b: &crate::mass::bodies::Body) -> (f64, f64) {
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
