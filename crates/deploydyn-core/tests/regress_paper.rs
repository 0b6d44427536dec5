//! Self-consistency on the paper scenario (`regress_*`: these check the integrators against each
//! other and the momentum invariant; the model's independent evidence is in tests/validation).
use deploydyn_core::mass::bodies::{Bodies, Body, CustomBody, NamedBody};
use deploydyn_core::mass::law::Law;
use deploydyn_core::mass::{CarriedBody, KindName, MassProps, MassPropsProvider};
use deploydyn_core::scenario::Method;
use deploydyn_core::sim::{run_with, RunOptions};
use deploydyn_core::{run, RunStatus, ScenarioSpec};
use std::sync::Arc;

fn method(m: &str) -> Method {
    if m == "rk4" {
        Method::Rk4
    } else {
        Method::Dop853
    }
}

fn paper(m: &str) -> deploydyn_core::Summary {
    let mut s = ScenarioSpec::paper();
    s.simulation.method = method(m);
    run(&s, false).unwrap().summary
}

/// A test provider as a carried body of kind "test".
struct Plain<P>(P);
impl<P: MassPropsProvider> MassPropsProvider for Plain<P> {
    fn mass_props(&self, t: f64) -> MassProps {
        self.0.mass_props(t)
    }
    fn is_static(&self) -> bool {
        self.0.is_static()
    }
}
impl<P: MassPropsProvider> KindName for Plain<P> {
    fn kind(&self) -> &'static str {
        "test"
    }
}

impl<P: MassPropsProvider> CarriedBody for Plain<P> {
    fn law(&self) -> Option<&Law> {
        None
    }
    fn progress(&self, _t: f64) -> f64 {
        0.0
    }
    fn coordinate_name(&self) -> Option<&'static str> {
        None
    }
}
fn custom<P: MassPropsProvider + 'static>(p: P) -> Bodies {
    Bodies::new(vec![NamedBody { name: "test".into(), body: Body::Custom(CustomBody(Arc::new(Plain(p)))) }])
}
fn rigid_paper() -> ScenarioSpec {
    let mut s = ScenarioSpec::paper();
    s.antenna = None;
    s.deployment = None;
    s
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
        s.simulation.method = Method::Dop853;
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

/// A carried body whose inertia drives Θ^C indefinite at t = 2 s: the run stops with a clear
/// error naming the time, keeps the rows computed before it, and reports "failed".
#[test]
fn regress_indefinite_inertia_mid_run_fails_cleanly_with_rows_kept() {
    use nalgebra::Matrix3;
    struct Shrinking;
    impl MassPropsProvider for Shrinking {
        fn mass_props(&self, t: f64) -> MassProps {
            let mut p = MassProps::zero();
            // carrier J = diag(4, 4, 6); this removes 2 kg m^2/s from Jxx: indefinite after 2 s
            p.inertia_kgm2 = Matrix3::from_diagonal(&nalgebra::Vector3::new(-2.0 * t, 0.0, 0.0));
            p.inertia_dot_kgm2_s = Matrix3::from_diagonal(&nalgebra::Vector3::new(-2.0, 0.0, 0.0));
            p
        }
    }
    for method in ["rk4", "dop853"] {
        let mut s = rigid_paper();
        s.simulation.method = self::method(method);
        s.simulation.t_end_s = 5.0;
        let out = run_with(&s, custom(Shrinking), &RunOptions::default(), vec![]).unwrap();
        let sm = &out.summary;
        assert_eq!(sm.status, RunStatus::Failed, "{method}");
        let msg = sm.message.as_deref().unwrap();
        assert!(msg.contains("not positive definite"), "{msg}");
        let t_fail = sm.t_fail_s.unwrap();
        // t_fail is the last good time: the start of the step whose stage met the singular
        // tensor (RK4: within one 1 ms step of 2 s; DOP853: its last accepted step)
        let lo = if method == "rk4" { 1.998 } else { 1.0 };
        assert!(t_fail > lo && t_fail <= 2.0, "{method}: {t_fail}");
        // rows up to the failure are kept (output every 0.1 s)
        let expect = (t_fail / 0.1).floor() as u64 + 1;
        assert!(sm.n_rows == expect || sm.n_rows == expect + 1, "{method}: {} rows", sm.n_rows);
        assert_eq!(out.data.len() as u64, sm.n_rows * out.columns.len() as u64);
    }
}

/// A torque that overflows the state: a failed run with a non-finite message, never a panic.
#[test]
fn regress_overflowing_state_fails_as_non_finite() {
    for method in ["rk4", "dop853"] {
        let mut s = rigid_paper();
        s.simulation.method = self::method(method);
        s.simulation.t_end_s = 10.0;
        s.torque.constant_body_nm = [1e306, 1e306, 0.0];
        let out = run(&s, true).unwrap();
        assert_eq!(out.summary.status, RunStatus::Failed, "{method}");
        let msg = out.summary.message.unwrap();
        assert!(msg.contains("non-finite") || msg.contains("collapsed"), "{method}: {msg}");
    }
}

/// The hub-only fast path (fixed geometry: mass properties evaluated once) gives the same
/// trajectory bits as evaluating them at every stage.
#[test]
fn regress_fixed_geometry_fast_path_matches_full_evaluation() {
    use deploydyn_core::mass::NoBodies;
    struct NotStatic;
    impl MassPropsProvider for NotStatic {
        fn mass_props(&self, _t: f64) -> MassProps {
            MassProps::zero()
        }
    }
    let mut s = rigid_paper();
    s.simulation.t_end_s = 20.0;
    s.initial.rate_rel_orbital_rad_s = [0.01, -0.01, 0.02];
    let o = RunOptions::default();
    let a = run_with(&s, custom(NoBodies), &o, vec![]).unwrap();
    let b = run_with(&s, custom(NotStatic), &o, vec![]).unwrap();
    assert_eq!(a.summary.props_evals, 1);
    assert_eq!(b.summary.props_evals, 40_001);
    assert!(a.data.iter().zip(&b.data).all(|(x, y)| x.to_bits() == y.to_bits()));
}
