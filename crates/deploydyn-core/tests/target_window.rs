//! The hand-over metrics (issue 20, section 1): `final_rate_rel_orbital_rad_s` and, with
//! `output.target_window_s`, `max_attitude_error_deg`, taken from the integration, not the rows.

use deploydyn_core::scenario::{InertiaSpec, Method};
use deploydyn_core::{run, ScenarioSpec};
use std::f64::consts::PI;

/// A spherical carrier (no bodies) that pitches relative to O at a constant rate `r` about the
/// orbit normal: exactly a rotation about y_O by r t, so the error from the initial attitude is
/// min(θ, 360° − θ) with θ = r t, and |ω − ω_O| = r at every time.
fn pitching(method: Method, r: f64) -> ScenarioSpec {
    let mut s = ScenarioSpec::paper();
    s.antenna = None;
    s.deployment = None;
    s.spacecraft.inertia_kgm2 = InertiaSpec::Principal([4.0, 4.0, 4.0]);
    s.initial.krylov_angles_deg = [0.0; 3];
    s.initial.rate_rel_orbital_rad_s = [0.0, r, 0.0];
    s.simulation.method = method;
    s.simulation.t_end_s = 20.0;
    s.simulation.output_step_s = 10.0;
    s.simulation.step_s = 0.01;
    s.output.target_krylov_deg = Some([0.0; 3]);
    s.output.target_window_s = Some(20.0);
    s
}

/// The error peaks at 180° at t = 15 s, between the rows at 10 s and 20 s (both 120°): the
/// windowed maximum finds the peak, a maximum over the rows would say 120°.
#[test]
fn the_window_maximum_is_found_between_the_rows() {
    let r = PI / 15.0; // 180° at 15 s
    for method in [Method::Rk4, Method::Dop853] {
        let out = run(&pitching(method, r), true).unwrap();
        let s = &out.summary;
        let (max_err, w, n) = s.target_window.expect("window");
        assert_eq!(w, 20.0);
        // RK4: every step of 0.01 s is observed (2000) plus the row at 0; DOP853: the same grid
        assert_eq!(n, 2001, "{method:?}");
        assert!((max_err - 180.0).abs() < 1e-6, "{method:?}: {max_err}");
        let rows_max = s.attitude_error.unwrap().0;
        assert!((rows_max - 120.0).abs() < 1e-6, "{method:?}: final error {rows_max}");
        assert!((s.final_rate_rel_orbital_rad_s - r).abs() < 1e-12, "{}", s.final_rate_rel_orbital_rad_s);
        assert_eq!(s.n_rows, 3);
        let j = s.to_json();
        assert_eq!(j["max_attitude_error_deg"].as_f64(), Some(max_err));
        assert_eq!(j["target_window_s"].as_f64(), Some(20.0));
    }
}

/// A window over the last 4 s only (16..20 s): the error falls from 168° to 120° there, so the
/// maximum is at its start, 168° (θ = 192°), and only the points from 16 s on count.
#[test]
fn only_the_closing_window_counts() {
    let r = PI / 15.0;
    let mut s = pitching(Method::Rk4, r);
    s.output.target_window_s = Some(4.0);
    let out = run(&s, true).unwrap();
    let (max_err, _, n) = out.summary.target_window.unwrap();
    assert!((max_err - 168.0).abs() < 1e-6, "{max_err}");
    assert_eq!(n, 401);
    // the rows are those of a run without the window (RK4 divides the intervals the same way)
    let mut plain = pitching(Method::Rk4, r);
    plain.output.target_window_s = None;
    let p = run(&plain, true).unwrap();
    assert!(p.summary.target_window.is_none());
    let dmax = out.data.iter().zip(&p.data).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(dmax < 1e-12, "{dmax}");
}

/// At rest relative to O the hand-over rate is 0; inertially at rest (ω = 0) it is the orbital
/// rate n.
#[test]
fn the_hand_over_rate_is_relative_to_the_orbital_frame() {
    let mut s = pitching(Method::Rk4, 0.0);
    s.output.target_window_s = None;
    let out = run(&s, false).unwrap();
    assert!(out.summary.final_rate_rel_orbital_rad_s < 1e-15);
    let n = s.orbit().rate_rad_s;
    assert!(n > 1e-3 && n < 1.3e-3, "{n}"); // a low orbit: about 1.1e-3 rad/s
    s.initial.rate_rel_orbital_rad_s = [0.0, -n, 0.0];
    let out = run(&s, false).unwrap();
    assert!((out.summary.final_rate_rel_orbital_rad_s - n).abs() < 1e-15);
}

/// A window needs a target and must lie within the run.
#[test]
fn a_window_is_checked() {
    let mut s = pitching(Method::Rk4, 0.1);
    s.output.target_krylov_deg = None;
    let e = s.validate().unwrap_err().to_string();
    assert!(e.starts_with("output.target_window_s: 20.0 has no effect without output.target_krylov_deg"), "{e}");
    let mut s = pitching(Method::Rk4, 0.1);
    s.output.target_window_s = Some(21.0);
    let e = s.validate().unwrap_err().to_string();
    assert!(e.contains("0 < target_window_s <= simulation.t_end_s = 20.0 s"), "{e}");
}
