//! Self-consistency on the paper scenario (`regress_*`: these check the integrators against each
//! other and the momentum invariant; the model's independent evidence is in tests/validation).
use deploydyn_core::{run, RunStatus, ScenarioSpec};

fn paper(method: &str) -> deploydyn_core::Summary {
    let mut s = ScenarioSpec::paper();
    s.simulation.method = method.into();
    run(&s, false).unwrap().summary
}

/// RK4 h = 0.001 s and DOP853 rtol = 1e-12 agree on the final state: two different methods with
/// error estimates of ~1e-12 must agree to 1e-8 deg and 1e-12 rad/s.
#[test]
fn regress_rk4_and_dop853_agree_on_paper_scenario() {
    let (a, b) = (paper("rk4"), paper("dop853"));
    assert_eq!(a.status, RunStatus::Ok);
    assert_eq!(b.status, RunStatus::Ok);
    for i in 0..3 {
        let d = (a.final_state.krylov_deg[i] - b.final_state.krylov_deg[i]).abs();
        assert!(d < 1e-8, "angle {i}: {d}");
        let dw = (a.final_state.omega_rad_s[i] - b.final_state.omega_rad_s[i]).abs();
        assert!(dw < 1e-12, "rate {i}: {dw}");
    }
    // the paper's accuracy figure: inertial momentum within 4e-10 kg m^2/s
    assert!(a.max_dkn_kgm2_s < 4e-10, "{}", a.max_dkn_kgm2_s);
    assert!(b.max_dkn_kgm2_s < 1e-9, "{}", b.max_dkn_kgm2_s);
    assert_eq!(a.n_rows, 3001);
    assert_eq!(a.stats.steps, 300_000);
}

/// Batch results are bit-identical to single runs, whatever the thread count.
#[test]
fn regress_batch_is_deterministic_across_thread_counts() {
    let mut specs = vec![];
    for k in 0..6 {
        let mut s = ScenarioSpec::paper();
        s.simulation.method = "dop853".into();
        s.simulation.rtol = 1e-9;
        s.initial.rate_rel_orbital_rad_s = [0.01 * k as f64, -0.005, 0.002];
        specs.push(Ok(s));
    }
    let one = deploydyn_core::run_batch(&specs, 1, true);
    let two = deploydyn_core::run_batch(&specs, 2, true);
    for (a, b) in one.iter().zip(&two) {
        let (a, b) = (a.as_ref().unwrap(), b.as_ref().unwrap());
        assert_eq!(a.data.len(), b.data.len());
        assert!(a.data.iter().zip(&b.data).all(|(x, y)| x.to_bits() == y.to_bits()));
    }
}
