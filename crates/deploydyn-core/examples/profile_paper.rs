//! The paper run repeated, for profiling the engine without Python (perf, callgrind):
//!
//! ```text
//! cargo run --release -p deploydyn-core --example profile_paper -- MODE N
//! ```
//!
//! MODE contains any of `py` (the options the Python binding passes: a cancel flag and a
//! progress counter), `thr` (each run on a fresh thread, as the binding does), `gg` (gravity
//! gradient on), `dop` (DOP853 rtol 1e-10 over 900 s, the design benchmark's setting); N runs.
//! An optional third argument is a scenario as JSON to run instead of the paper's. Prints the fastest and the median engine time (`summary.engine_wall_s`).
use deploydyn_core::scenario::ScenarioSpec;
use deploydyn_core::sim::{run_opts, RunOptions};
use std::sync::atomic::{AtomicBool, AtomicU64};
use std::sync::Arc;
fn main() {
    let mode = std::env::args().nth(1).unwrap_or_default();
    let n: usize = std::env::args().nth(2).map(|s| s.parse().unwrap()).unwrap_or(20);
    // A third argument names a scenario as JSON (e.g. from `Scenario.to_json()`) to run instead.
    let mut s = match std::env::args().nth(3) {
        Some(path) => ScenarioSpec::from_json(&std::fs::read_to_string(path).unwrap()).unwrap(),
        None => ScenarioSpec::paper(),
    };
    s.torque.gravity_gradient = mode.contains("gg");
    if mode.contains("dop") {
        s.simulation.method = deploydyn_core::scenario::Method::Dop853;
        s.simulation.rtol = 1e-10;
        s.simulation.t_end_s = 900.0;
        s.deployment.as_mut().unwrap().duration_s = 500.0;
        s.deployment.as_mut().unwrap().ramp_s = 5.0;
    }
    let opts = if mode.contains("py") {
        RunOptions {
            cancel: Some(Arc::new(AtomicBool::new(false))),
            progress: Some(Arc::new(AtomicU64::new(0))),
            ..RunOptions::default()
        }
    } else {
        RunOptions::default()
    };
    let thread = mode.contains("thr");
    let mut all = vec![];
    for _ in 0..n {
        let (s2, o2) = (s.clone(), opts.clone());
        let e = if thread {
            std::thread::spawn(move || run_opts(&s2, &o2).unwrap().summary.engine_wall_s).join().unwrap()
        } else {
            run_opts(&s2, &o2).unwrap().summary.engine_wall_s
        };
        all.push(e);
    }
    all.sort_by(f64::total_cmp);
    println!("{mode} best {:.2} median {:.2} ms", all[0] * 1e3, all[all.len() / 2] * 1e3);
}
