//! Gravity-gradient torque: independent evidence (conservation of the Jacobi integral, small
//! pitch libration period, equilibria and their stability, comparison with the exact torque of
//! the central field on a cloud of point masses). Orbit: circular, 600 km (ω_o = 1.0831e-3
//! rad/s, period 5801 s). Run with `--release` (the whole file takes 0.3 s).

use deploydyn_core::dynamics::{AttitudeDynamics, STATE_DIM};
use deploydyn_core::integrate::dop853::{dop853, Dop853Options};
use deploydyn_core::integrate::rk4::rk4;
use deploydyn_core::integrate::OdeSystem;
use deploydyn_core::mass::{Carrier, MassProps, MassPropsProvider, NoBodies, SystemProps};
use deploydyn_core::math::{krylov_to_quat, quat_mul, quat_to_krylov, unwrap_angle, Quat};
use deploydyn_core::orbit::{CircularOrbit, MU_EARTH_M3_S2, R_EARTH_M};
use deploydyn_core::torque::TorqueTerm;
use deploydyn_core::torque::{jacobi_integral, GravityGradient};
use nalgebra::{Matrix3, Vector3};
use std::f64::consts::{FRAC_PI_2, TAU};

const ALTITUDE_M: f64 = 600e3;

/// The ONE place that builds the equations of motion: carrier of inertia `inertia_kgm2` (about
/// its centre of mass, which is C for fixed geometry), carried bodies `bodies`, the 600 km
/// orbit, norm-correction gain 1 /s, and the gravity-gradient torque when `gravity` is true.
fn gg_dynamics<P: MassPropsProvider>(inertia_kgm2: Matrix3<f64>, bodies: P, gravity: bool) -> AttitudeDynamics<P> {
    let orbit = CircularOrbit::new(ALTITUDE_M, 0.0, 1.0, 0.0);
    let carrier = Carrier { mass_kg: 55.0, inertia_kgm2 };
    let mut d = AttitudeDynamics::new(carrier, bodies, orbit, 1.0);
    if gravity {
        d.torques.push(TorqueTerm::GravityGradient { rate_rad_s: GravityGradient::from_orbit(&orbit).rate_rad_s });
    }
    d
}

/// A rotor of fixed geometry spinning at constant relative speed: constant `K_r`, nothing else.
#[derive(Debug, Clone, Copy)]
struct ConstantRotor(Vector3<f64>);

impl MassPropsProvider for ConstantRotor {
    fn mass_props(&self, _t_s: f64) -> MassProps {
        MassProps { h_rel_kgm2_s: self.0, ..MassProps::zero() }
    }
    fn is_static(&self) -> bool {
        true
    }
}

fn orbit_rate() -> f64 {
    CircularOrbit::new(ALTITUDE_M, 0.0, 1.0, 0.0).rate_rad_s
}

fn full_inertia() -> Matrix3<f64> {
    Matrix3::new(4.0, -0.3, 0.2, -0.3, 5.0, -0.4, 0.2, -0.4, 6.0)
}

/// Jx = 5 (velocity), Jy = 6 (orbit normal), Jz = 4 (zenith): the Lagrange region Jy > Jx > Jz.
fn stable_inertia() -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(5.0, 6.0, 4.0))
}

fn quat_of(y: &[f64; STATE_DIM]) -> Quat {
    [y[0], y[1], y[2], y[3]]
}

fn omega_of(y: &[f64; STATE_DIM]) -> Vector3<f64> {
    Vector3::new(y[4], y[5], y[6])
}

/// Rotation angle [rad] between two attitudes (either sign of either quaternion).
fn angle_between(a: &Quat, b: &Quat) -> f64 {
    let ac = [a[0], -a[1], -a[2], -a[3]];
    let d = quat_mul(&ac, b);
    let v = (d[1] * d[1] + d[2] * d[2] + d[3] * d[3]).sqrt();
    2.0 * v.atan2(d[0].abs())
}

fn times(t_end: f64, dt: f64) -> Vec<f64> {
    let n = (t_end / dt).round() as usize;
    (0..=n).map(|k| k as f64 * t_end / n as f64).collect()
}

fn dop(rtol: f64) -> Dop853Options {
    Dop853Options { rtol, atol: rtol * 1e-3, ..Dop853Options::default() }
}

/// Max relative drift of the Jacobi integral (with the given K_r) over 10 orbits, for DOP853
/// (`h = None`, rtol 1e-12) or RK4 with step `h`.
fn jacobi_drift<P: MassPropsProvider>(
    sys: &mut AttitudeDynamics<P>,
    y0: [f64; STATE_DIM],
    h: Option<f64>,
) -> (f64, f64) {
    let wo = sys.orbit.rate_rad_s;
    let props = sys.system_props(0.0).unwrap();
    let (th, kr) = (props.theta_kgm2, props.kr_kgm2_s);
    let t = times(10.0 * TAU / wo, 50.0);
    let h0 = jacobi_integral(&quat_of(&y0), &omega_of(&y0), &th, &kr, wo);
    let h0_nokr = jacobi_integral(&quat_of(&y0), &omega_of(&y0), &th, &Vector3::zeros(), wo);
    let (mut drift, mut drift_nokr) = (0.0_f64, 0.0_f64);
    let mut cb = |_t: f64, y: &[f64; STATE_DIM]| {
        let (q, w) = (quat_of(y), omega_of(y));
        drift = drift.max((jacobi_integral(&q, &w, &th, &kr, wo) - h0).abs() / h0.abs());
        let hn = jacobi_integral(&q, &w, &th, &Vector3::zeros(), wo);
        drift_nokr = drift_nokr.max((hn - h0_nokr).abs() / h0_nokr.abs());
        Ok(())
    };
    match h {
        None => dop853(sys, y0, &t, &[], &dop(1e-12), &mut cb).map(|_| ()),
        Some(h) => rk4(sys, y0, h, &t, &mut cb).map(|_| ()),
    }
    .unwrap();
    (drift, drift_nokr)
}

/// Check 1: Jacobi integral of a tumbling rigid body (full inertia tensor, relative rate
/// (2, −3, 1.5)e-3 rad/s, |h| ≈ 3.5e-5 J) under the gravity gradient over 10 orbits.
/// Measured (release, x86-64, 2026-12-15): DOP853 rtol 1e-12 relative drift 3.8e-14, RK4 h = 0.1 s
/// 3.0e-14 (round-off level). Control: with the torque off the same expression drifts by 7.0e-2, so the
/// torque is what keeps it constant.
#[test]
fn jacobi_integral_is_conserved_for_rigid_body() {
    let q0 = krylov_to_quat(0.3, -0.5, 1.0);
    let rate = Vector3::new(2e-3, -3e-3, 1.5e-3);
    let mut sys = gg_dynamics(full_inertia(), NoBodies, true);
    let y0 = sys.initial_state(q0, rate);
    let (d_dop, _) = jacobi_drift(&mut sys, y0, None);
    let mut sys = gg_dynamics(full_inertia(), NoBodies, true);
    let (d_rk4, _) = jacobi_drift(&mut sys, y0, Some(0.1));
    println!("Jacobi drift rigid: DOP853 {d_dop:.2e}, RK4 {d_rk4:.2e}");
    assert!(d_dop <= 1e-10, "DOP853 drift {d_dop:e}");
    assert!(d_rk4 <= 1e-7, "RK4 drift {d_rk4:e}");
    // control: without the torque the (gravity) Jacobi integral is not conserved
    let mut free = gg_dynamics(full_inertia(), NoBodies, false);
    let (d_free, _) = jacobi_drift(&mut free, y0, None);
    println!("Jacobi drift, torque off: {d_free:.2e}");
    assert!(d_free > 1e-2, "torque-free drift {d_free:e}");
}

/// Check 1b: Gyrostat: fixed geometry plus a rotor with constant K_r = (0.05, 0.2, −0.1) kg m²/s. The
/// conserved quantity is `½ω̃ᵀΘω̃ + (3/2)ω_o²ẑᵀΘẑ − ½ω_o²ŷᵀΘŷ − ω_o ŷᵀK_r`.
/// Measured: DOP853 rtol 1e-12 drift 1.9e-14, RK4 h = 0.1 s 4.9e-14; the expression without the
/// `−ω_o ŷᵀK_r` term drifts by 2.7e-1 relative (so the term is needed and has the right sign).
#[test]
fn jacobi_integral_with_constant_rotor_momentum() {
    let kr = Vector3::new(0.05, 0.2, -0.1);
    let q0 = krylov_to_quat(-0.4, 0.8, 0.2);
    let rate = Vector3::new(1e-3, 2e-3, -2e-3);
    let mut sys = gg_dynamics(full_inertia(), ConstantRotor(kr), true);
    let y0 = sys.initial_state(q0, rate);
    let (d_dop, d_nokr) = jacobi_drift(&mut sys, y0, None);
    let mut sys = gg_dynamics(full_inertia(), ConstantRotor(kr), true);
    let (d_rk4, _) = jacobi_drift(&mut sys, y0, Some(0.1));
    println!("Jacobi drift gyrostat: DOP853 {d_dop:.2e}, RK4 {d_rk4:.2e}; without the K_r term {d_nokr:.2e}");
    assert!(d_dop <= 1e-10, "DOP853 drift {d_dop:e}");
    assert!(d_rk4 <= 1e-7, "RK4 drift {d_rk4:e}");
    assert!(d_nokr > 1e-4, "without the K_r term the integral should drift, got {d_nokr:e}");
}

/// Times where `x` crosses zero, by linear interpolation between samples.
fn zero_crossings(t: &[f64], x: &[f64]) -> Vec<f64> {
    let mut out = vec![];
    for i in 1..t.len() {
        if (x[i - 1] < 0.0) != (x[i] < 0.0) {
            out.push(t[i - 1] + (t[i] - t[i - 1]) * x[i - 1] / (x[i - 1] - x[i]));
        }
    }
    out
}

/// Check 2: Small pitch libration (amplitude 1e-3 rad, ω̃(0) = 0) of Θ = diag(5, 6, 4): the period from
/// interpolated zero crossings of the pitch angle over about 5.5 periods against
/// `2π/(ω_o √(3(J_x − J_z)/J_y))` = 8204.18 s. Derivation: `J_y ϑ̈ = −3ω_o²(J_x − J_z) sin ϑ cos ϑ`,
/// stable for J_x > J_z in our axes (x velocity, z zenith), as docs/model.md ("Gravity-gradient torque") states. The
/// amplitude correction (1 + ϑ₀²/4) is 2.5e-7. Measured relative error 2.50e-7 against the
/// small-amplitude formula, 5.5e-11 against the amplitude-corrected period.
#[test]
fn small_pitch_libration_period() {
    let (jx, jy, jz) = (5.0_f64, 6.0, 4.0);
    let mut sys = gg_dynamics(stable_inertia(), NoBodies, true);
    let wo = sys.orbit.rate_rad_s;
    let expected = TAU / (wo * (3.0 * (jx - jz) / jy).sqrt());
    let y0 = sys.initial_state(krylov_to_quat(0.0, 1e-3, 0.0), Vector3::zeros());
    let t = times(5.6 * expected, 5.0);
    let mut pitch = Vec::with_capacity(t.len());
    let mut off_plane = 0.0_f64;
    dop853(&mut sys, y0, &t, &[], &dop(1e-12), |_, y| {
        let k = quat_to_krylov(&quat_of(y));
        pitch.push(k[1]);
        off_plane = off_plane.max(k[0].abs()).max(k[2].abs());
        Ok(())
    })
    .unwrap();
    let c = zero_crossings(&t, &pitch);
    assert!(c.len() >= 11, "{} crossings", c.len());
    let period = 2.0 * (c[c.len() - 1] - c[0]) / (c.len() - 1) as f64;
    let rel = (period - expected).abs() / expected;
    println!("pitch period {period:.4} s, expected {expected:.4} s, relative error {rel:.2e}");
    assert!(rel < 1e-4, "relative error {rel:e}");
    // the finite amplitude lengthens the period: ϑ̈ = −(n²/2) sin 2ϑ is a pendulum in 2ϑ with
    // amplitude 2ϑ₀, T = T₀ (1 + (2ϑ₀)²/16 + ...) = T₀ (1 + ϑ₀²/4)
    let corrected = expected * (1.0 + 1e-6 / 4.0);
    let rel_corr = (period - corrected).abs() / corrected;
    println!("against the amplitude-corrected period {corrected:.4} s: relative error {rel_corr:.2e}");
    assert!(rel_corr < 1e-8, "{rel_corr:e}");
    // the motion stays in the orbit plane (roll and yaw are not excited)
    assert!(off_plane < 1e-12, "{off_plane:e}");
    // and the wrong sign, J_x < J_z (swap x and z), is not a libration: pitch runs away
    let mut bad = gg_dynamics(Matrix3::from_diagonal(&Vector3::new(jz, jy, jx)), NoBodies, true);
    let mut last = 0.0;
    dop853(&mut bad, y0, &times(2.0 * expected, 100.0), &[], &dop(1e-10), |_, y| {
        last = unwrap_angle(last, quat_to_krylov(&quat_of(y))[1]);
        Ok(())
    })
    .unwrap();
    assert!(last.abs() > 0.5, "{last}");
}

/// Max rotation angle [rad] from `q_eq` over `[0, t_end]` (DOP853 rtol 1e-12, output every 20 s)
/// and the first output time where it exceeds `threshold` (NaN if never).
fn deviation_history(inertia: Matrix3<f64>, q_eq: Quat, q0: Quat, t_end: f64, threshold: f64) -> (f64, f64) {
    let mut sys = gg_dynamics(inertia, NoBodies, true);
    // at rest in O: ω̃ = 0, ω = ω_o ŷ
    let y0 = sys.initial_state(q0, Vector3::zeros());
    let (mut max_dev, mut t_cross) = (0.0_f64, f64::NAN);
    dop853(&mut sys, y0, &times(t_end, 20.0), &[], &dop(1e-12), |t, y| {
        let d = angle_between(&q_eq, &quat_of(y));
        max_dev = max_dev.max(d);
        if d > threshold && t_cross.is_nan() {
            t_cross = t;
        }
        Ok(())
    })
    .unwrap();
    (max_dev, t_cross)
}

/// Check 3: Equilibria. Θ = diag(5, 6, 4) aligned with O and ω = ω_o ŷ stays there over 10 orbits
/// (measured max deviation 0 rad: the torque vanishes exactly); seeded with 1e-6 rad about each
/// axis it stays within 2.4e-6 rad (stable: Lagrange region). Turned 90° about x (J = 6 on the
/// zenith, 4 on the orbit normal), the pitch is unstable with rate λ = ω_o √(3(J_z,O − J_x,O)/J_y,O)
/// = ω_o √(3/4): a 1e-6 rad pitch seed grows as cosh λt and exceeds 1e-2 rad at the output
/// t = 10 562 s (20 s output grid; prediction acosh(1e4)/λ = 10 558 s, 1.8 orbits), and the body
/// ends up tumbling (max deviation 2.5 rad in 3 orbits).
#[test]
fn equilibrium_stable_and_unstable() {
    let wo = orbit_rate();
    let orbit_s = TAU / wo;
    let id = [1.0, 0.0, 0.0, 0.0];
    let (dev, _) = deviation_history(stable_inertia(), id, id, 10.0 * orbit_s, 1.0);
    println!("stable equilibrium: max deviation {dev:.2e} rad");
    assert!(dev <= 1e-9, "{dev:e}");
    let seeded = krylov_to_quat(1e-6, 1e-6, 1e-6);
    let (dev, _) = deviation_history(stable_inertia(), id, seeded, 10.0 * orbit_s, 1.0);
    println!("stable equilibrium seeded 1e-6 rad/axis: max deviation {dev:.2e} rad");
    assert!(dev < 1e-5, "{dev:e}");

    let q_eq = krylov_to_quat(FRAC_PI_2, 0.0, 0.0);
    let q0 = krylov_to_quat(FRAC_PI_2, 1e-6, 0.0);
    let (dev, t_cross) = deviation_history(stable_inertia(), q_eq, q0, 3.0 * orbit_s, 1e-2);
    let lambda = wo * (3.0_f64 / 4.0).sqrt();
    let predicted = (1e-2_f64 / 1e-6).acosh() / lambda;
    println!(
        "unstable equilibrium: max deviation {dev:.2e} rad, > 1e-2 at {t_cross:.0} s (predicted {predicted:.0} s)"
    );
    assert!(dev > 1e-2, "{dev:e}");
    assert!((t_cross - predicted).abs() < 40.0, "{t_cross} vs {predicted}");
}

/// Exact torque about C of the central field on point masses (B axes), `R = r ẑ`:
/// `Σ ρ_i × (−μ m_i (R + ρ_i)/|R + ρ_i|³)`. Written without cancellation, algebraically the same:
/// `ρ × (R + ρ) = ρ × R` and `Σ m ρ = 0` remove `Σ m ρ × R / r³`, leaving
/// `−μ Σ m (ρ × R)(|R + ρ|⁻³ − r⁻³)`, with `|R + ρ|⁻³ − r⁻³ = r⁻³ expm1(−1.5 ln1p(d/r²))`,
/// `d = 2R·ρ + |ρ|²`.
fn exact_cloud_torque(masses: &[f64], rho: &[Vector3<f64>], zenith_b: Vector3<f64>, r: f64) -> Vector3<f64> {
    let big_r = r * zenith_b;
    let mut out = Vector3::zeros();
    for (m, p) in masses.iter().zip(rho) {
        let d = 2.0 * big_r.dot(p) + p.norm_squared();
        let f = (-1.5 * (d / (r * r)).ln_1p()).exp_m1() / (r * r * r);
        out -= MU_EARTH_M3_S2 * m * f * p.cross(&big_r);
    }
    out
}

/// The same sum written literally (loses about log10(r/|ρ|) digits to cancellation).
fn literal_cloud_torque(masses: &[f64], rho: &[Vector3<f64>], zenith_b: Vector3<f64>, r: f64) -> Vector3<f64> {
    let big_r = r * zenith_b;
    masses
        .iter()
        .zip(rho)
        .map(|(m, p)| p.cross(&(-MU_EARTH_M3_S2 * m * (big_r + p) / (big_r + p).norm().powi(3))))
        .sum()
}

/// A lopsided cloud of 9 point masses, centre of mass moved to C, largest |ρ| = `size_m`; with
/// `symmetric` each point gets a twin at −ρ.
fn cloud(size_m: f64, symmetric: bool) -> (Vec<f64>, Vec<Vector3<f64>>, Matrix3<f64>) {
    let mut s = 0.271_828_f64;
    let mut next = || {
        s = (s * 9301.0 + 49297.0) % 233280.0;
        s / 233280.0 * 2.0 - 1.0
    };
    let mut m: Vec<f64> = (0..9).map(|k| 1.0 + k as f64 * 0.7).collect();
    let mut p: Vec<Vector3<f64>> = (0..9).map(|_| Vector3::new(next(), 0.6 * next(), 0.3 * next() + 0.2)).collect();
    if symmetric {
        let twins: Vec<Vector3<f64>> = p.iter().map(|v| -v).collect();
        m.extend(m.clone());
        p.extend(twins);
    }
    let mt: f64 = m.iter().sum();
    let c: Vector3<f64> = m.iter().zip(&p).map(|(mi, pi)| *mi * pi).sum::<Vector3<f64>>() / mt;
    let p: Vec<Vector3<f64>> = p.iter().map(|v| v - c).collect();
    let scale = size_m / p.iter().map(|v| v.norm()).fold(0.0, f64::max);
    let p: Vec<Vector3<f64>> = p.iter().map(|v| v * scale).collect();
    let th = m
        .iter()
        .zip(&p)
        .fold(Matrix3::zeros(), |a, (mi, v)| a + *mi * (Matrix3::identity() * v.norm_squared() - v * v.transpose()));
    (m, p, th)
}

/// Check 4: The formula against the exact torque of the central field on a cloud of point masses
/// (centre of mass at C) at 6 attitudes. Relative error for |ρ|max = 10 m at 600 km
/// (|ρ|/r = 1.43e-6): at most 6.1e-7 (lopsided cloud), ratio 2.000 when the cloud doubles (first
/// order in |ρ|/r, as the derivation says); a cloud symmetric about C has error 2.5e-12, ratio
/// 4.000 (second order: odd terms cancel). The literal sum agrees with the cancellation-free one to
/// 1e-9 relative at 10 m.
#[test]
fn torque_matches_exact_central_field_on_point_cloud() {
    let r = R_EARTH_M + ALTITUDE_M;
    let gg = GravityGradient { rate_rad_s: (MU_EARTH_M3_S2 / (r * r * r)).sqrt() };
    let attitudes =
        [(0.3, -0.5, 1.0), (1.2, 0.4, -2.0), (-0.7, 2.5, 0.3), (0.05, 0.9, 0.0), (1.5, -1.0, 2.2), (-0.2, -2.9, -1.1)];
    for symmetric in [false, true] {
        let mut worst = [0.0_f64; 2];
        for (k, size) in [10.0, 20.0].into_iter().enumerate() {
            let (m, p, th) = cloud(size, symmetric);
            for &(a, b, c) in &attitudes {
                let q = krylov_to_quat(a, b, c);
                let z = deploydyn_core::torque::zenith_b(&q);
                let exact = exact_cloud_torque(&m, &p, z, r);
                let formula = gg.torque(&q, &th);
                let rel = (exact - formula).norm() / formula.norm();
                worst[k] = worst[k].max(rel);
                if size == 10.0 && !symmetric {
                    let lit = literal_cloud_torque(&m, &p, z, r);
                    assert!(
                        (lit - exact).norm() < 1e-8 * exact.norm(),
                        "literal vs exact {:e}",
                        (lit - exact).norm() / exact.norm()
                    );
                }
            }
        }
        let ratio = worst[1] / worst[0];
        println!(
            "cloud symmetric={symmetric}: worst relative error 10 m {:.2e}, 20 m {:.2e}, ratio {ratio:.3}",
            worst[0], worst[1]
        );
        let eps = 10.0 / r;
        if symmetric {
            assert!(worst[0] < 10.0 * eps * eps, "{:e}", worst[0]);
            assert!((ratio - 4.0).abs() < 0.1, "{ratio}");
        } else {
            assert!(worst[0] < 5.0 * eps && worst[0] > 0.1 * eps, "{:e}", worst[0]);
            assert!((ratio - 2.0).abs() < 0.05, "{ratio}");
        }
    }
}

/// Extra check: The model uses the aggregated Θ^C (about the system centre of mass), not the carrier's or
/// Θ^{C1}: a carried point mass off C1 shifts C, and the torque follows the parallel-axis tensor.
#[test]
fn torque_model_uses_system_inertia_about_c() {
    use deploydyn_core::torque::TorqueModel;
    let carrier = Carrier { mass_kg: 55.0, inertia_kgm2: full_inertia() };
    let (mp, pos) = (5.0, Vector3::new(1.0, 0.5, -0.8));
    let body = MassProps {
        mass_kg: mp,
        first_moment_kgm: mp * pos,
        inertia_kgm2: mp * (Matrix3::identity() * pos.norm_squared() - pos * pos.transpose()),
        ..MassProps::zero()
    };
    let props = SystemProps::aggregate(&carrier, &body, 0.0).unwrap();
    let gg = GravityGradient { rate_rad_s: orbit_rate() };
    let q = krylov_to_quat(0.3, 0.7, -0.2);
    let m = gg.torque_b_nm(0.0, &q, &Vector3::zeros(), &props);
    // independent Θ^C: carrier about C1 plus both point-mass offsets from C
    let rc = mp * pos / (55.0 + mp);
    let pp = |m: f64, v: Vector3<f64>| m * (Matrix3::identity() * v.norm_squared() - v * v.transpose());
    let th_c = full_inertia() + pp(55.0, -rc) + pp(mp, pos - rc);
    assert!((m - gg.torque(&q, &th_c)).norm() < 1e-12 * m.norm());
    assert!((m - gg.torque(&q, &props.theta_c1_kgm2)).norm() > 1e-3 * m.norm());
}

/// Cost of the torque per right-hand-side call (release, x86-64, shared 2-core host): measured
/// torque alone 6.7 ns in a throughput loop; rigid-body RHS 22.5 ns without torque, 23.4 ns with
/// the gravity gradient (+0.6 to 1.0 ns: it overlaps with the rest of the RHS).
/// `cargo test --release --test gravity_gradient -- --ignored --nocapture`.
#[test]
#[ignore]
fn bench_torque_cost_per_rhs_call() {
    use std::hint::black_box;
    use std::time::Instant;
    let n = 5_000_000;
    let gg = GravityGradient { rate_rad_s: orbit_rate() };
    let th = full_inertia();
    let qs: Vec<Quat> = (0..1024).map(|k| krylov_to_quat(0.3 + 1e-3 * k as f64, -0.5, 1.0)).collect();
    let t0 = Instant::now();
    let mut acc = Vector3::zeros();
    for k in 0..n {
        acc += gg.torque(&qs[k & 1023], black_box(&th));
    }
    let t_torque = t0.elapsed().as_secs_f64() / n as f64;
    black_box(acc);
    let q = qs[0];
    let rhs_cost = |gravity: bool| {
        let mut sys = gg_dynamics(full_inertia(), NoBodies, gravity);
        let mut y = sys.initial_state(q, Vector3::new(2e-3, -3e-3, 1.5e-3));
        let mut dy = [0.0; STATE_DIM];
        let t0 = Instant::now();
        for _ in 0..n {
            sys.rhs(black_box(0.0), black_box(&y), &mut dy).unwrap();
            y[4] += 1e-15 * dy[4];
        }
        black_box(y);
        t0.elapsed().as_secs_f64() / n as f64
    };
    let (off, on) = (rhs_cost(false), rhs_cost(true));
    println!(
        "torque alone {:.1} ns; RHS without torque {:.1} ns, with gravity gradient {:.1} ns (+{:.1} ns)",
        t_torque * 1e9,
        off * 1e9,
        on * 1e9,
        (on - off) * 1e9
    );
}

/// The AVX2 paths (used when the CPU has AVX2: the RK4 loop's AVX2 build, and DOP853 with the
/// AVX2 right-hand-side kernels) give the same bits as the baseline ones, torque-free, with
/// gravity gradient alone and with gravity gradient plus a constant body torque: the paper
/// through the ramp (RK4 1 ms over 40 s; DOP853 rtol 1e-10 over 300 s), every column of every
/// row and the summary's momentum figure compared bit for bit. Tolerance: none. On a CPU without
/// AVX2 both runs take the baseline paths (the test then only checks determinism).
#[test]
fn rk4_simd_is_bit_identical() {
    use deploydyn_core::scenario::{Method, ScenarioSpec};
    use deploydyn_core::sim::{run_opts, RunOptions};
    // Torque-free; gravity gradient alone (its own right-hand side, `GravityGradientOnly`);
    // gravity gradient and a constant torque (the general torqued right-hand side).
    for (torqued, method) in [0, 1, 2].into_iter().flat_map(|k| [(k, Method::Rk4), (k, Method::Dop853)]) {
        let mut s = ScenarioSpec::paper();
        if torqued > 0 {
            s.torque.gravity_gradient = true;
        }
        if torqued > 1 {
            s.torque.constant_body_nm = [1e-4, -2e-4, 5e-5];
        }
        s.simulation.method = method;
        if method == Method::Rk4 {
            s.simulation.t_end_s = 40.0;
        } else {
            s.simulation.rtol = 1e-10;
        }
        let with = run_opts(&s, &RunOptions { simd: true, ..RunOptions::default() }).unwrap();
        let without = run_opts(&s, &RunOptions { simd: false, ..RunOptions::default() }).unwrap();
        assert_eq!(with.columns, without.columns);
        assert_eq!(with.data.len(), without.data.len());
        let differing = with.data.iter().zip(&without.data).filter(|(a, b)| a.to_bits() != b.to_bits()).count();
        assert_eq!(
            differing, 0,
            "torqued {torqued}, {method:?}: {differing} values differ between the AVX2 and the baseline path"
        );
        assert_eq!(with.summary.max_dkn_kgm2_s.to_bits(), without.summary.max_dkn_kgm2_s.to_bits());
    }
}
