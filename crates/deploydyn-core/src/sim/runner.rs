//! One run: the scenario wired to the dynamics, the integrator and the observer, then summarised.

use super::observer::Observer;
use super::summary::{coordinate_peaks, BodySummary, Libration, RunStatus, Summary};
use super::{RunOptions, RunOutput};
use crate::dynamics::{AttitudeDynamics, GravityGradientOnly, STATE_DIM, STATE_DIM_IMPULSE};
use crate::error::{fmt_g4, fmt_val, CoreError};
use crate::integrate::dop853::{dop853, Dop853Options};
use crate::integrate::rk4::rk4;
#[cfg(target_arch = "x86_64")]
use crate::integrate::Avx2;
use crate::integrate::{OdeSystem, SolveError, SolveStats};
use crate::mass::bodies::Bodies;
use crate::mass::{CarriedBody, KindName, MassPropsProvider};
use crate::math::{krylov_to_quat, quat_normalized};
use crate::scenario::{Method, ScenarioSpec};
use crate::torque::TorqueTerm;
use nalgebra::Vector3;
use std::time::Instant;

/// Run a validated scenario. `Err` only for invalid scenarios; numerical failures are reported
/// in the summary with the rows computed so far.
pub fn run(spec: &ScenarioSpec, keep_rows: bool) -> Result<RunOutput, CoreError> {
    run_opts(spec, &RunOptions { keep_rows, ..RunOptions::default() })
}

/// Run a scenario with options. `Err` for an invalid scenario or a cancelled run.
pub fn run_opts(spec: &ScenarioSpec, opts: &RunOptions) -> Result<RunOutput, CoreError> {
    // The check builds the bodies once; the run uses those.
    let checked = spec.check(opts.max_rows)?;
    run_with(spec, checked.bodies, opts, checked.warnings)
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
    let (times, is_row) = spec.observation_times();
    let n_rows = spec.n_output_rows() as usize;
    let columns = crate::columns::run_columns(&bodies, spec.torque.gravity_gradient);
    let mut obs = Observer::new(spec, &bodies, opts, columns.len(), n_rows, is_row)?;
    let breakpoints: Vec<f64> = bodies.breakpoints_s().into_iter().filter(|&b| b > 0.0 && b < s.t_end_s).collect();
    let start = Instant::now();
    let (result, props_evals) =
        integrate_bodies(spec, bodies, torques, opts, with_impulse, y0, &times, &breakpoints, &mut obs);
    let engine_wall_s = start.elapsed().as_secs_f64();
    if let Err(e) = &result {
        if is_cancel(e) {
            return Err(CoreError::Cancelled);
        }
    }
    let (stats, mut status, mut message, t_fail) = outcome(result);
    let jacobi_rel = obs.jacobi_rel_drift();
    if status == RunStatus::Ok {
        if let Some(m) = accuracy_verdict(&obs, s.accuracy_rel_threshold, jacobi_rel) {
            status = RunStatus::Inaccurate;
            message = Some(m);
        }
    }
    let (bodies_out, all_complete, min_ramp) = body_summaries(&obs, s.t_end_s);
    if method == Method::Rk4 && status != RunStatus::Failed {
        warnings.extend(rk4_step_warnings(s.step_s, obs.max_w.max(orbit.rate_rad_s), min_ramp));
        if status == RunStatus::Ok {
            if let Some(m) = stepped_over(s.step_s, &bodies_out) {
                status = RunStatus::Inaccurate;
                message = Some(m);
            }
        }
    }
    let libration = libration(spec, &obs, &mut warnings);
    let kn0 = obs.kn0.unwrap_or_else(Vector3::zeros);
    let imp = obs.last_impulse;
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
            turn_deg: [0, 1, 2].map(|i| obs.last.krylov_deg[i] - obs.initial_angles[i].to_degrees()),
            final_state: obs.last,
            n_rows: obs.n_rows,
            deployment_complete: all_complete,
            bodies: bodies_out,
            max_gg_torque_nm: obs.gg.map(|_| obs.max_gg),
            jacobi_rel_drift: if obs.gg.is_some() { jacobi_rel } else { None },
            libration,
            attitude_error: attitude_error(spec, &obs),
            final_rate_rel_orbital_rad_s: obs.final_rate_rel_orbital,
            target_window: obs
                .window
                .as_ref()
                .filter(|w| w.samples > 0)
                .map(|w| (w.max_error_deg, spec.output.target_window_s.unwrap_or(0.0), w.samples)),
            warnings,
        },
        columns,
        data: obs.data,
        massprops: obs.massprops.unwrap_or_default(),
    })
}

/// Integrate `spec` with its `bodies` (see [`solve`]). One ring alone (the paper's case) runs
/// with the ring itself as the provider: the same arithmetic as through the list, with the
/// list's dispatch and copies compiled away.
#[allow(clippy::too_many_arguments)]
fn integrate_bodies(
    spec: &ScenarioSpec,
    bodies: Bodies,
    torques: Vec<TorqueTerm>,
    opts: &RunOptions,
    with_impulse: bool,
    y0: [f64; STATE_DIM],
    times: &[f64],
    breakpoints: &[f64],
    obs: &mut Observer,
) -> (Result<SolveStats, SolveError<CoreError>>, u64) {
    let (orbit, s, method) = (spec.orbit(), &spec.simulation, spec.simulation.method);
    let single_ring = match bodies.items.as_slice() {
        [only] => match &only.body {
            crate::mass::bodies::Body::Ring(r) => Some(r.clone()),
            _ => None,
        },
        _ => None,
    };
    match single_ring {
        Some(ring) => {
            let sys = AttitudeDynamics::new(spec.carrier(), ring, orbit, s.norm_gain_per_s);
            solve(sys, torques, opts, with_impulse, y0, method, s, times, breakpoints, obs)
        }
        None => {
            let sys = AttitudeDynamics::new(spec.carrier(), bodies, orbit, s.norm_gain_per_s);
            solve(sys, torques, opts, with_impulse, y0, method, s, times, breakpoints, obs)
        }
    }
}

/// The solver's result as (statistics, status, message, time of the failure).
fn outcome(result: Result<SolveStats, SolveError<CoreError>>) -> (SolveStats, RunStatus, Option<String>, Option<f64>) {
    match result {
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
    }
}

/// Why a completed run is inaccurate (the momentum balance or the Jacobi integral drifted beyond
/// the threshold), or `None`.
fn accuracy_verdict(obs: &Observer, threshold: f64, jacobi_rel: Option<f64>) -> Option<String> {
    let kn0 = obs.kn0.unwrap_or_else(Vector3::zeros);
    let scale = obs.max_kr.max(kn0.norm()).max(obs.max_kn).max(obs.max_imp).max(1e-300);
    let mut msgs = vec![];
    if obs.max_dkn > threshold * scale {
        msgs.push(format!(
            "max dKN (momentum balance) = {:.3e} kg m^2/s exceeds accuracy_rel_threshold {:e} x {:.3e} kg m^2/s",
            obs.max_dkn, threshold, scale
        ));
    }
    if let Some(j) = jacobi_rel {
        if j > threshold {
            msgs.push(format!("Jacobi integral drift {j:.3e} (relative) exceeds accuracy_rel_threshold {threshold:e}"));
        }
    }
    if msgs.is_empty() {
        None
    } else {
        Some(msgs.join("; "))
    }
}

/// Per-body summaries, whether every deployment completed, and the shortest ramp of a
/// three-phase programme (infinite when none).
fn body_summaries(obs: &Observer, t_end: f64) -> (Vec<BodySummary>, bool, f64) {
    let t_last = obs.last.t_s;
    let mut out = vec![];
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
        out.push(BodySummary {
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
    (out, all_complete, min_ramp)
}

/// Most of a programme one RK4 step may cover: fewer than 4 steps across a body's whole
/// motion cannot resolve it (the momentum balance does not notice: the step integrates the
/// mass properties it samples exactly, so a deployment stepped over still conserves K_N).
pub const MIN_STEPS_PER_PROGRAMME: f64 = 4.0;

/// Why an RK4 run steps over a body's programme (a step longer than a quarter of its motion),
/// or `None`.
fn stepped_over(h: f64, bodies: &[BodySummary]) -> Option<String> {
    let b = bodies
        .iter()
        .filter(|b| b.span_s.1 > b.span_s.0)
        .min_by(|a, b| (a.span_s.1 - a.span_s.0).total_cmp(&(b.span_s.1 - b.span_s.0)))?;
    let span = b.span_s.1 - b.span_s.0;
    (h * MIN_STEPS_PER_PROGRAMME > span).then(|| {
        format!(
            "the RK4 step simulation.step_s = {} s is longer than a quarter of bodies.{}'s programme ({} s, {} to {} s): \
             the deployment is stepped over; use step_s <= {} s (or well below) or method = \"dop853\"",
            fmt_val(h),
            b.name,
            fmt_g4(span),
            fmt_val(b.span_s.0),
            fmt_val(b.span_s.1),
            fmt_g4(span / MIN_STEPS_PER_PROGRAMME)
        )
    })
}

/// RK4 resolution (steps above 0.1 s): warn when a step covers more than 0.05 rad of the
/// fastest rotation seen (RK4's relative phase error per step is about (hω)⁵/120, 3e-9 at
/// 0.05 rad), or more than 1/20 of the shortest ramp of a programme.
fn rk4_step_warnings(h: f64, fastest: f64, min_ramp: f64) -> Vec<String> {
    let mut warnings = vec![];
    if h <= 0.1 {
        return warnings;
    }
    if h * fastest > 0.05 {
        warnings.push(format!(
            "simulation.step_s: {} s covers {:.3} rad of the fastest rotation ({:.4e} rad/s); RK4 needs <= 0.05 rad per step: use step_s <= {} s or method = \"dop853\"",
            fmt_val(h),
            h * fastest,
            fastest,
            fmt_g4(0.05 / fastest)
        ));
    }
    if h > min_ramp / 20.0 {
        warnings.push(format!(
            "simulation.step_s: {} s is coarser than 1/20 of the shortest programme ramp ({} s): use step_s <= {} s",
            fmt_val(h),
            fmt_val(min_ramp),
            fmt_g4(min_ramp / 20.0)
        ));
    }
    warnings
}

/// The libration over the last orbit under gravity gradient (a warning when the run is shorter).
fn libration(spec: &ScenarioSpec, obs: &Observer, warnings: &mut Vec<String>) -> Option<Libration> {
    if obs.gg.is_none() || obs.zenith.is_empty() {
        return None;
    }
    let t_last = obs.last.t_s;
    let period = std::f64::consts::TAU / spec.orbit().rate_rad_s;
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
}

/// The rotation angle between B and `output.target_krylov_deg` [deg] and when it was taken.
fn attitude_error(spec: &ScenarioSpec, obs: &Observer) -> Option<(f64, f64)> {
    match (spec.output.target_krylov_deg, obs.error_q.or(Some((obs.last.t_s, obs.last.q)))) {
        (Some(a), Some((t, q))) if obs.n_rows > 0 => {
            let a = a.map(f64::to_radians);
            let qt = krylov_to_quat(a[0], a[1], a[2]);
            Some((super::observer::error_angle_deg(&qt, &quat_normalized(&q)), t))
        }
        _ => None,
    }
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
