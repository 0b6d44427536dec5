//! Thin PyO3 binding of `deploydyn-core` (Python module `deploydyn._core`). No physics here:
//! scenarios arrive as JSON text, results leave as dicts and NumPy arrays. Every call into the
//! core runs under `catch_unwind`, so a Rust panic becomes a `RuntimeError`, never a crash or a
//! `PanicException` in Python; core errors become `deploydyn.errors.ConfigError` /
//! `SimulationError` built from the structured error; long runs release the GIL and stop on
//! Ctrl-C with `KeyboardInterrupt`.

use deploydyn_core::mass::sketch::Primitive;
use deploydyn_core::mass::{CarriedBody, KindName, MassProps, MassPropsProvider};
use deploydyn_core::math::{krylov_to_quat as k2q, quat_to_krylov as q2k};
use deploydyn_core::sim::{run_batch_opts, run_opts, RunOptions, RunOutput};
use deploydyn_core::{CoreError, ScenarioSpec, COLUMNS};
use nalgebra::{Matrix3, Vector3};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;

/// The Python exception for a core error: `deploydyn.errors.ConfigError(key, value, problem,
/// allowed)` for invalid input (attributes, never parsed from text), `SimulationError` for
/// anything else the engine refuses, `KeyboardInterrupt` for a cancelled run.
fn core_err(py: Python<'_>, e: CoreError) -> PyErr {
    let build = || -> PyResult<PyErr> {
        let m = py.import("deploydyn.errors")?;
        match &e {
            CoreError::Config { key, value, problem, allowed } => {
                let cls = m.getattr("ConfigError")?.getattr("from_core")?;
                let obj = cls.call1((key.as_str(), value.as_str(), problem.as_str(), allowed.as_str()))?;
                Ok(PyErr::from_value(obj))
            }
            CoreError::Parse(msg) => {
                let cls = m.getattr("ConfigError")?;
                let kw = PyDict::new(py);
                kw.set_item("message", format!("scenario: {msg}"))?;
                let obj = cls.call(("scenario",), Some(&kw))?;
                Ok(PyErr::from_value(obj))
            }
            CoreError::Cancelled => Ok(pyo3::exceptions::PyKeyboardInterrupt::new_err("run cancelled")),
            other => {
                let cls = m.getattr("SimulationError")?;
                Ok(PyErr::from_value(cls.call1((other.to_string(),))?))
            }
        }
    };
    build().unwrap_or_else(|err| err)
}

fn panic_text(p: Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<String>()
        .cloned()
        .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "unknown panic".into())
}

fn guarded<T>(f: impl FnOnce() -> T) -> PyResult<T> {
    catch_unwind(AssertUnwindSafe(f))
        .map_err(|p| PyRuntimeError::new_err(format!("internal error in deploydyn core: {}", panic_text(p))))
}

/// Run `job` on a worker thread with the GIL released; the calling thread wakes every 50 ms to
/// let Python handle signals (`PyErr_CheckSignals`). On an exception from a signal handler (Ctrl-C
/// gives `KeyboardInterrupt`) the cancel flag stops the engine, the worker is joined, and the
/// exception propagates: no partial result, no panic crossing into Python.
fn interruptible<T: Send>(
    py: Python<'_>,
    cancel: Arc<AtomicBool>,
    mut tick: impl FnMut(Python<'_>) -> PyResult<()>,
    job: impl FnOnce() -> T + Send,
) -> PyResult<T> {
    // The worker signals completion through a condition variable: the caller wakes at once
    // when the run ends (small batches in a loop pay no polling delay), and at least every
    // 50 ms to let Python look at signals.
    let done = (Mutex::new(false), Condvar::new());
    std::thread::scope(|scope| {
        let done = &done;
        let handle = scope.spawn(move || {
            let r = catch_unwind(AssertUnwindSafe(job));
            if let Ok(mut d) = done.0.lock() {
                *d = true;
            }
            done.1.notify_all();
            r
        });
        loop {
            let finished = py.detach(|| {
                let Ok(guard) = done.0.lock() else { return true };
                if *guard {
                    return true;
                }
                match done.1.wait_timeout(guard, Duration::from_millis(50)) {
                    Ok((g, _)) => *g,
                    Err(_) => true,
                }
            });
            if finished {
                break;
            }
            if let Err(e) = py.check_signals().and_then(|_| tick(py)) {
                cancel.store(true, Ordering::Relaxed);
                let _ = py.detach(|| handle.join());
                return Err(e);
            }
        }
        match py.detach(|| handle.join()) {
            Ok(Ok(v)) => Ok(v),
            Ok(Err(p)) | Err(p) => {
                Err(PyRuntimeError::new_err(format!("internal error in deploydyn core: {}", panic_text(p))))
            }
        }
    })
}

fn parse(spec_json: &str) -> Result<ScenarioSpec, CoreError> {
    ScenarioSpec::from_json(spec_json)
}

fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.getattr("loads")?.call1((v.to_string(),))
}

fn output_dict<'py>(py: Python<'py>, out: RunOutput, with_data: bool) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("summary", json_to_py(py, &out.summary.to_json())?)?;
    let n_cols = out.columns.len();
    d.set_item("columns", out.columns)?;
    if !out.massprops.is_empty() {
        let m = deploydyn_core::sim::MASSPROPS_COLUMNS.len();
        let n = out.massprops.len() / m;
        d.set_item("massprops_columns", deploydyn_core::sim::MASSPROPS_COLUMNS.to_vec())?;
        d.set_item("massprops", PyArray1::from_vec(py, out.massprops).reshape([n, m])?)?;
    }
    if with_data {
        let n = out.data.len().checked_div(n_cols).unwrap_or(0);
        let arr = PyArray1::from_vec(py, out.data).reshape([n, n_cols])?;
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

/// Number of output rows of a run to `t_end_s` with rows every `output_step_s` (the core's rule).
#[pyfunction]
fn output_rows(t_end_s: f64, output_step_s: f64) -> u64 {
    deploydyn_core::scenario::output_rows(t_end_s, output_step_s)
}

/// The scenario schema as JSON (key path, type, unit, default, bounds, choices, doc).
#[pyfunction]
fn schema_json() -> String {
    deploydyn_core::scenario::schema_json()
}

/// Validate a scenario in the core; raises `deploydyn.ConfigError`; returns the warnings.
#[pyfunction]
#[pyo3(signature = (spec_json, max_rows=deploydyn_core::scenario::DEFAULT_MAX_ROWS))]
fn validate(py: Python<'_>, spec_json: &str, max_rows: u64) -> PyResult<Vec<String>> {
    guarded(|| parse(spec_json).and_then(|s| s.check(max_rows)))?.map(|c| c.warnings).map_err(|e| core_err(py, e))
}

/// Run one scenario (GIL released, Ctrl-C cancels). Returns {"summary", "columns", "data"}.
#[pyfunction]
#[pyo3(signature = (spec_json, max_rows=deploydyn_core::scenario::DEFAULT_MAX_ROWS, massprops=false, progress=None))]
fn simulate<'py>(
    py: Python<'py>,
    spec_json: &str,
    max_rows: u64,
    massprops: bool,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let cancel = Arc::new(AtomicBool::new(false));
    let t_now = Arc::new(AtomicU64::new(0f64.to_bits()));
    let opts = RunOptions {
        keep_rows: true,
        max_rows,
        cancel: Some(cancel.clone()),
        massprops,
        progress: Some(t_now.clone()),
        ..RunOptions::default()
    };
    let spec = spec_json.to_string();
    // `progress(t_s)` is called on the calling thread every 50 ms while the run goes on.
    let tick = |py: Python<'_>| -> PyResult<()> {
        if let Some(cb) = &progress {
            cb.call1(py, (f64::from_bits(t_now.load(Ordering::Relaxed)),))?;
        }
        Ok(())
    };
    let out = interruptible(py, cancel, tick, move || parse(&spec).and_then(|s| run_opts(&s, &opts)))?
        .map_err(|e| core_err(py, e))?;
    output_dict(py, out, true)
}

/// Run many scenarios in parallel in Rust (GIL released, Ctrl-C cancels all). An invalid
/// scenario gives a failed summary with its message instead of an exception. `threads` is
/// capped at the number of CPUs.
#[pyfunction]
#[pyo3(signature = (spec_jsons, threads=0, full=false, max_rows=deploydyn_core::scenario::DEFAULT_MAX_ROWS))]
fn simulate_batch<'py>(
    py: Python<'py>,
    spec_jsons: Vec<String>,
    threads: usize,
    full: bool,
    max_rows: u64,
) -> PyResult<Bound<'py, PyList>> {
    let cpus = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    let threads = threads.min(cpus);
    let cancel = Arc::new(AtomicBool::new(false));
    let opts = RunOptions {
        keep_rows: full,
        max_rows,
        cancel: Some(cancel.clone()),
        massprops: false,
        progress: None,
        ..RunOptions::default()
    };
    let results = interruptible(
        py,
        cancel,
        |_| Ok(()),
        move || {
            let specs: Vec<_> = spec_jsons.iter().map(|j| parse(j)).collect();
            run_batch_opts(&specs, threads, &opts)
        },
    )?;
    let list = PyList::empty(py);
    for r in results {
        match r {
            Ok(out) => list.append(output_dict(py, out, full)?)?,
            Err(CoreError::Cancelled) => {
                return Err(pyo3::exceptions::PyKeyboardInterrupt::new_err("run cancelled"));
            }
            Err(e) => {
                let d = PyDict::new(py);
                let s = PyDict::new(py);
                s.set_item("status", "failed")?;
                s.set_item("message", e.to_string())?;
                s.set_item("t_fail_s", py.None())?;
                if let CoreError::Config { key, .. } = &e {
                    s.set_item("error_key", key)?;
                }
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

fn props_dict<'py>(py: Python<'py>, body: &MassProps) -> PyResult<Bound<'py, PyDict>> {
    let tape = PyDict::new(py);
    tape.set_item("mass_kg", body.mass_kg)?;
    tape.set_item("first_moment_kgm", v3(&body.first_moment_kgm))?;
    tape.set_item("first_moment_dot_kgm_s", v3(&body.first_moment_dot_kgm_s))?;
    tape.set_item("first_moment_ddot_kgm_s2", v3(&body.first_moment_ddot_kgm_s2))?;
    tape.set_item("inertia_kgm2", m3(&body.inertia_kgm2))?;
    tape.set_item("inertia_dot_kgm2_s", m3(&body.inertia_dot_kgm2_s))?;
    tape.set_item("h_rel_kgm2_s", v3(&body.h_rel_kgm2_s))?;
    tape.set_item("h_rel_dot_kgm2_s2", v3(&body.h_rel_dot_kgm2_s2))?;
    Ok(tape)
}

/// Mass properties at `t_s` (for tests and inspection): each body's closed forms about C1
/// (`bodies`), the `[antenna]` ring's internal quantities and its tape (`tape`), and the system
/// aggregate about C (`system`).
#[pyfunction]
fn mass_props<'py>(py: Python<'py>, spec_json: &str, t_s: f64) -> PyResult<Bound<'py, PyDict>> {
    let spec = parse(spec_json).map_err(|e| core_err(py, e))?;
    let bodies =
        guarded(|| spec.check(deploydyn_core::scenario::DEFAULT_MAX_ROWS))?.map_err(|e| core_err(py, e))?.bodies;
    let carrier = spec.carrier();
    let d = PyDict::new(py);
    if let Some(deploydyn_core::mass::bodies::Body::Ring(r)) = bodies.get("antenna") {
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
        d.set_item("total_turn_rad", r.total_turn_rad)?;
        d.set_item("tape", props_dict(py, &r.mass_props(t_s))?)?;
    } else {
        d.set_item("tape", props_dict(py, &MassProps::zero())?)?;
    }
    let per = PyDict::new(py);
    for b in &bodies.items {
        let bd = props_dict(py, &b.body.mass_props(t_s))?;
        bd.set_item("kind", b.body.kind())?;
        bd.set_item("progress", b.body.progress(t_s))?;
        per.set_item(&b.name, bd)?;
    }
    d.set_item("bodies", per)?;
    let body = bodies.mass_props(t_s);
    let sys = deploydyn_core::mass::SystemProps::aggregate(&carrier, &body, t_s).map_err(|e| core_err(py, e))?;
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

/// One body's drawing at several times: per part its label, role, size, `near` flag, faces and
/// the points of every time (row-major, times × points × 3).
struct BodyDrawing {
    name: String,
    kind: &'static str,
    parts: Vec<(Primitive, Vec<f64>)>,
}

/// Each carried body's drawing at every time of `times` (from the kind's own `sketch`), in
/// scenario order: `[{"name", "kind", "parts": [{"label", "role", "size", "near", "faces",
/// "points"}]}]` with `points` an array (len(times), n, 3) in B about C1 [m].
fn sketches(spec: &ScenarioSpec, times: &[f64]) -> Result<Vec<BodyDrawing>, CoreError> {
    let bodies = spec.check(deploydyn_core::scenario::DEFAULT_MAX_ROWS)?.bodies;
    let mut out = vec![];
    for b in &bodies.items {
        let mut parts: Vec<(Primitive, Vec<f64>)> = vec![];
        for (k, &t) in times.iter().enumerate() {
            for (i, p) in b.body.sketch(t).into_iter().enumerate() {
                let flat = p.points_m.iter().flatten().copied();
                match parts.get_mut(i) {
                    Some((first, pts)) if first.points_m.len() == p.points_m.len() => pts.extend(flat),
                    Some(_) => {
                        return Err(CoreError::config(
                            format!("bodies.{}", b.name),
                            format!("t = {t} s"),
                            "changes the number of points of a drawn part",
                            "a sketch with fixed topology",
                        ))
                    }
                    None if k == 0 => {
                        let pts: Vec<f64> = flat.collect();
                        parts.push((p, pts));
                    }
                    None => {
                        return Err(CoreError::config(
                            format!("bodies.{}", b.name),
                            format!("t = {t} s"),
                            "changes the number of drawn parts",
                            "a sketch with fixed topology",
                        ))
                    }
                }
            }
        }
        out.push(BodyDrawing { name: b.name.clone(), kind: b.body.kind(), parts });
    }
    Ok(out)
}

/// The drawing of every carried body at the times `times_s` (see the core's `sketch`).
#[pyfunction]
fn body_sketch<'py>(py: Python<'py>, spec_json: &str, times_s: Vec<f64>) -> PyResult<Bound<'py, PyList>> {
    let spec = parse(spec_json).map_err(|e| core_err(py, e))?;
    let drawings = guarded(|| sketches(&spec, &times_s))?.map_err(|e| core_err(py, e))?;
    let out = PyList::empty(py);
    for b in drawings {
        let d = PyDict::new(py);
        d.set_item("name", b.name)?;
        d.set_item("kind", b.kind)?;
        let parts = PyList::empty(py);
        for (p, pts) in b.parts {
            let pd = PyDict::new(py);
            let n = p.points_m.len();
            pd.set_item("label", p.label)?;
            let role =
                serde_json::to_value(p.role).ok().and_then(|v| v.as_str().map(str::to_string)).unwrap_or_default();
            pd.set_item("role", role)?;
            pd.set_item("size", p.size)?;
            pd.set_item("near", p.near)?;
            pd.set_item("faces", p.faces.iter().map(|f| f.to_vec()).collect::<Vec<_>>())?;
            pd.set_item("points", PyArray1::from_vec(py, pts).reshape([times_s.len(), n, 3])?)?;
            parts.append(pd)?;
        }
        d.set_item("parts", parts)?;
        out.append(d)?;
    }
    Ok(out)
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
    let spec = parse(spec_json).map_err(|e| core_err(py, e))?;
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
    m.add_function(wrap_pyfunction!(schema_json, m)?)?;
    m.add_function(wrap_pyfunction!(output_rows, m)?)?;
    m.add_function(wrap_pyfunction!(validate, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_batch, m)?)?;
    m.add_function(wrap_pyfunction!(mass_props, m)?)?;
    m.add_function(wrap_pyfunction!(body_sketch, m)?)?;
    m.add_function(wrap_pyfunction!(krylov_to_quat, m)?)?;
    m.add_function(wrap_pyfunction!(inertial_attitude, m)?)?;
    m.add_function(wrap_pyfunction!(quat_to_krylov, m)?)?;
    m.add("COLUMNS", COLUMNS.to_vec())?;
    m.add("DEFAULT_MAX_ROWS", deploydyn_core::scenario::DEFAULT_MAX_ROWS)?;
    let titles = PyDict::new(m.py());
    for (kind, title) in deploydyn_core::mass::kinds::KIND_TITLES {
        titles.set_item(kind, title)?;
    }
    m.add("KIND_TITLES", titles)?;
    Ok(())
}
