//! Thin PyO3 binding of `deploydyn-core` (Python module `deploydyn._core`). No physics here:
//! scenarios arrive as JSON text, results leave as dicts and NumPy arrays. Every call into the
//! core runs under `catch_unwind`, so a Rust panic becomes a `RuntimeError`, never a crash or a
//! `PanicException` in Python.

use deploydyn_core::mass::MassPropsProvider;
use deploydyn_core::math::{krylov_to_quat as k2q, quat_to_krylov as q2k};
use deploydyn_core::sim::{run, run_batch, RunOutput, N_COLUMNS};
use deploydyn_core::{CoreError, ScenarioSpec, COLUMNS};
use nalgebra::{Matrix3, Vector3};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::panic::{catch_unwind, AssertUnwindSafe};

fn core_err(e: CoreError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn guarded<T>(f: impl FnOnce() -> T) -> PyResult<T> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|p| {
        let msg = p
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_else(|| "unknown panic".into());
        PyRuntimeError::new_err(format!("internal error in deploydyn core: {msg}"))
    })
}

fn parse(spec_json: &str) -> Result<ScenarioSpec, CoreError> {
    ScenarioSpec::from_json(spec_json)
}

fn summary_dict<'py>(py: Python<'py>, out: &RunOutput) -> PyResult<Bound<'py, PyDict>> {
    let s = &out.summary;
    let d = PyDict::new(py);
    d.set_item("status", s.status.as_str())?;
    d.set_item("message", s.message.clone())?;
    d.set_item("t_fail_s", s.t_fail_s)?;
    d.set_item("method", s.method.as_str())?;
    d.set_item("steps", s.stats.steps)?;
    d.set_item("rhs_evals", s.stats.rhs_evals)?;
    d.set_item("rejected_steps", s.stats.rejected)?;
    d.set_item("mass_props_evals", s.props_evals)?;
    d.set_item("engine_wall_s", s.engine_wall_s)?;
    d.set_item("max_dKN_kgm2_s", s.max_dkn_kgm2_s)?;
    d.set_item("max_Kr_kgm2_s", s.max_kr_kgm2_s)?;
    d.set_item("max_omega_rad_s", s.max_omega_rad_s)?;
    d.set_item("max_quat_norm_err", s.max_quat_norm_err)?;
    d.set_item("KN0_kgm2_s", s.kn0_kgm2_s.to_vec())?;
    d.set_item("turn_deg", s.turn_deg.to_vec())?;
    d.set_item("n_rows", s.n_rows)?;
    let f = PyDict::new(py);
    f.set_item("t_s", s.final_state.t_s)?;
    f.set_item("q", s.final_state.q.to_vec())?;
    f.set_item("krylov_deg", s.final_state.krylov_deg.to_vec())?;
    f.set_item("omega_rad_s", s.final_state.omega_rad_s.to_vec())?;
    d.set_item("final", f)?;
    Ok(d)
}

fn output_dict<'py>(py: Python<'py>, out: RunOutput, with_data: bool) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("summary", summary_dict(py, &out)?)?;
    d.set_item("columns", COLUMNS.to_vec())?;
    if with_data {
        let n = out.data.len() / N_COLUMNS;
        let arr = PyArray1::from_vec(py, out.data).reshape([n, N_COLUMNS])?;
        d.set_item("data", arr)?;
    }
    Ok(d)
}

/// Version of the core.
#[pyfunction]
fn version() -> &'static str {
    deploydyn_core::VERSION
}

/// The built-in paper scenario as JSON (every key resolved).
#[pyfunction]
fn paper_scenario_json() -> String {
    ScenarioSpec::paper().to_json()
}

/// Validate a scenario in the core; raises ValueError("key.path: ...").
#[pyfunction]
fn validate(spec_json: &str) -> PyResult<()> {
    guarded(|| parse(spec_json).and_then(|s| s.validate()))?.map_err(core_err)
}

/// Run one scenario (GIL released). Returns {"summary", "columns", "data"}.
#[pyfunction]
fn simulate<'py>(py: Python<'py>, spec_json: &str) -> PyResult<Bound<'py, PyDict>> {
    let out = py.detach(|| guarded(|| parse(spec_json).and_then(|s| run(&s, true))))?.map_err(core_err)?;
    output_dict(py, out, true)
}

/// Run many scenarios in parallel in Rust (GIL released). An invalid scenario gives a failed
/// summary with its message instead of an exception.
#[pyfunction]
#[pyo3(signature = (spec_jsons, threads=0, full=false))]
fn simulate_batch<'py>(
    py: Python<'py>,
    spec_jsons: Vec<String>,
    threads: usize,
    full: bool,
) -> PyResult<Bound<'py, PyList>> {
    let results = py.detach(|| {
        guarded(|| {
            let specs: Vec<_> = spec_jsons.iter().map(|j| parse(j)).collect();
            run_batch(&specs, threads, full)
        })
    })?;
    let list = PyList::empty(py);
    for r in results {
        match r {
            Ok(out) => list.append(output_dict(py, out, full)?)?,
            Err(e) => {
                let d = PyDict::new(py);
                let s = PyDict::new(py);
                s.set_item("status", "failed")?;
                s.set_item("message", e.to_string())?;
                s.set_item("t_fail_s", py.None())?;
                d.set_item("summary", s)?;
                list.append(d)?;
            }
        }
    }
    Ok(list)
}

fn v3(v: &Vector3<f64>) -> Vec<f64> {
    vec![v.x, v.y, v.z]
}
fn m3(m: &Matrix3<f64>) -> Vec<Vec<f64>> {
    (0..3).map(|i| (0..3).map(|j| m[(i, j)]).collect()).collect()
}

/// Mass properties at `t_s` (for tests and inspection): the tape's closed forms about C1, the
/// ring's internal quantities, and the system aggregate about C.
#[pyfunction]
fn mass_props<'py>(py: Python<'py>, spec_json: &str, t_s: f64) -> PyResult<Bound<'py, PyDict>> {
    let spec = parse(spec_json).map_err(core_err)?;
    spec.validate().map_err(core_err)?;
    let ring = spec.ring().map_err(core_err)?;
    let carrier = spec.carrier();
    let d = PyDict::new(py);
    let body = match &ring {
        Some(r) => {
            let st = r.state(t_s);
            let jet = |j: deploydyn_core::math::Jet| vec![j.v, j.d, j.dd];
            d.set_item("psi", jet(st.psi))?;
            d.set_item("s", jet(st.s))?;
            d.set_item("rk", jet(st.rk))?;
            d.set_item("rL", jet(st.rl))?;
            d.set_item("m_ring", jet(st.m_ring))?;
            d.set_item("m_drum", jet(st.m_drum))?;
            d.set_item("phi_e", st.phi_e_rad)?;
            d.set_item("phi_a", r.phi_a_rad)?;
            d.set_item("phi_b", r.phi_b_rad)?;
            d.set_item("kappa", r.kappa_m)?;
            d.set_item("total_turn_rad", r.law.total_turn_rad)?;
            r.mass_props(t_s)
        }
        None => deploydyn_core::mass::MassProps::zero(),
    };
    let tape = PyDict::new(py);
    tape.set_item("mass_kg", body.mass_kg)?;
    tape.set_item("first_moment_kgm", v3(&body.first_moment_kgm))?;
    tape.set_item("first_moment_dot_kgm_s", v3(&body.first_moment_dot_kgm_s))?;
    tape.set_item("first_moment_ddot_kgm_s2", v3(&body.first_moment_ddot_kgm_s2))?;
    tape.set_item("inertia_kgm2", m3(&body.inertia_kgm2))?;
    tape.set_item("inertia_dot_kgm2_s", m3(&body.inertia_dot_kgm2_s))?;
    tape.set_item("h_rel_kgm2_s", v3(&body.h_rel_kgm2_s))?;
    tape.set_item("h_rel_dot_kgm2_s2", v3(&body.h_rel_dot_kgm2_s2))?;
    d.set_item("tape", tape)?;
    let sys = deploydyn_core::mass::SystemProps::aggregate(&carrier, &body, t_s).map_err(core_err)?;
    let s = PyDict::new(py);
    s.set_item("mass_kg", sys.mass_kg)?;
    s.set_item("r_c_m", v3(&sys.r_c_m))?;
    s.set_item("v_c_m_s", v3(&sys.v_c_m_s))?;
    s.set_item("a_c_m_s2", v3(&sys.a_c_m_s2))?;
    s.set_item("theta_c1_kgm2", m3(&sys.theta_c1_kgm2))?;
    s.set_item("theta_kgm2", m3(&sys.theta_kgm2))?;
    s.set_item("theta_dot_kgm2_s", m3(&sys.theta_dot_kgm2_s))?;
    s.set_item("kr_kgm2_s", v3(&sys.kr_kgm2_s))?;
    s.set_item("kr_dot_kgm2_s2", v3(&sys.kr_dot_kgm2_s2))?;
    d.set_item("system", s)?;
    Ok(d)
}

/// Krylov angles (roll, pitch, yaw) [rad] to Λ (scalar first).
#[pyfunction]
fn krylov_to_quat(roll: f64, pitch: f64, yaw: f64) -> Vec<f64> {
    k2q(roll, pitch, yaw).to_vec()
}

/// Λ (scalar first, unit) to Krylov angles (roll, pitch, yaw) [rad].
#[pyfunction]
fn quat_to_krylov(q: [f64; 4]) -> Vec<f64> {
    q2k(&q).to_vec()
}

/// Inertial attitude q_NB = q_NO ∘ Λ (scalar first, unit, sign continuous) at the times
/// `t_s` (n,) from the O→B quaternions `q_ob` (n, 4) of the scenario's orbit.
#[pyfunction]
fn inertial_attitude<'py>(
    py: Python<'py>,
    spec_json: &str,
    t_s: Vec<f64>,
    q_ob: Vec<[f64; 4]>,
) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
    if t_s.len() != q_ob.len() {
        return Err(PyValueError::new_err(format!(
            "inertial_attitude: {} times but {} quaternions",
            t_s.len(),
            q_ob.len()
        )));
    }
    let spec = parse(spec_json).map_err(core_err)?;
    let q = guarded(|| deploydyn_core::orbit::inertial_attitude(&spec.orbit(), &t_s, &q_ob))?;
    let n = q.len();
    let flat: Vec<f64> = q.into_iter().flatten().collect();
    PyArray1::from_vec(py, flat).reshape([n, 4])
}

/// The `deploydyn._core` module.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(version, m)?)?;
    m.add_function(wrap_pyfunction!(paper_scenario_json, m)?)?;
    m.add_function(wrap_pyfunction!(validate, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_batch, m)?)?;
    m.add_function(wrap_pyfunction!(mass_props, m)?)?;
    m.add_function(wrap_pyfunction!(krylov_to_quat, m)?)?;
    m.add_function(wrap_pyfunction!(inertial_attitude, m)?)?;
    m.add_function(wrap_pyfunction!(quat_to_krylov, m)?)?;
    m.add("COLUMNS", COLUMNS.to_vec())?;
    Ok(())
}
