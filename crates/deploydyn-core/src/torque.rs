//! Gravity-gradient torque on a circular orbit, and the attitude quantities that go with it.
//!
//! ## Derivation (sign included)
//!
//! Let R = r ẑ be the position of the system centre of mass C from the Earth's centre (ẑ the
//! local zenith, the z axis of O) and ρ the position of a mass element dm from C, with
//! `∫ρ dm = 0`. The central field pulls dm with `dF = −μ_E dm (R + ρ)/|R + ρ|³`. To first order
//! in |ρ|/r, `|R + ρ|⁻³ = r⁻³ (1 − 3 ẑ·ρ/r)`, so
//! `(R + ρ)/|R + ρ|³ = r⁻³ (r ẑ + ρ − 3 (ẑ·ρ) ẑ)`. The torque about C is
//! `m^C = ∫ρ × dF = −(μ_E/r³) [r (∫ρ dm) × ẑ − 3 ∫(ẑ·ρ) ρ × ẑ dm] = 3 ω_o² ∫(ẑ·ρ) ρ × ẑ dm`
//! (the ρ × ρ term vanishes and so does the first one because C is the centre of mass). With
//! `Θ^C = ∫(|ρ|² E − ρρᵀ) dm`, `ẑ × Θ^C ẑ = −∫(ρ·ẑ) ẑ × ρ dm = ∫(ρ·ẑ) ρ × ẑ dm`, hence
//!
//! `m^C = 3 ω_o² ẑ × (Θ^C ẑ)`,   ω_o² = μ_E/r³,
//!
//! with ẑ in B (the third row of R(Λ), since `v_O = R v_B` gives `v_B = Rᵀ v_O`). The neglected
//! terms are of relative order |ρ|/r (of order (|ρ|/r)² for a mass distribution symmetric
//! about C). It is the torque of the potential `V = (3/2) ω_o² ẑᵀΘ^C ẑ` (plus terms that do not
//! depend on the attitude): turning B by a small angle δ about a body axis e changes ẑ_B by
//! `−δ e × ẑ` and V by `−δ e·m^C`. Sign check: a thin rod along a body axis b,
//! `Θ = I (E − bbᵀ)`, gets `m = −3ω_o² I (b·ẑ) ẑ × b`, which turns b towards ẑ when b·ẑ > 0:
//! the long axis is pulled back to the vertical.
//!
//! ## Orientation and stability (our axes: x velocity, y orbit normal, z zenith)
//!
//! Pitch ϑ about y with principal axes otherwise along O: `ẑ_B = (−sin ϑ, 0, cos ϑ)` and
//! `J_y ϑ̈ = −3 ω_o² (J_x − J_z) sin ϑ cos ϑ`, so the small libration frequency is
//! `ω_o √(3 (J_x − J_z)/J_y)` (docs/model.md, "Gravity-gradient torque") and the pitch is stable for `J_x > J_z`:
//! the axis of least inertia points to the zenith. Roll φ about x gives
//! `J_x φ̈ = −3 ω_o² (J_y − J_z) sin φ cos φ` plus the gyroscopic coupling with yaw; the whole
//! linearised motion is stable (Lagrange region) for `J_y > J_x > J_z`.
//!
//! ## Jacobi integral
//!
//! In the orbital frame, which turns uniformly at ω_o ŷ about an inertially fixed axis, the
//! restricted attitude problem (the orbit is not affected) has a Lagrangian with no explicit
//! time: with ω = ω̃ + ω_o ŷ and a constant relative momentum K_r (a gyrostat: fixed geometry,
//! rotor at constant relative speed), `L = ½ωᵀΘω + ωᵀK_r − V` (its Euler–Poincaré equation is
//! `Θω̇ + ω × (Θω + K_r) = m`, our equation of motion with Θ̇ = K̇_r = 0). Split L into the parts
//! of degree 2, 1 and 0 in ω̃; the Jacobi integral is `L₂ − L₀`:
//!
//! `h = ½ ω̃ᵀΘω̃ + (3/2) ω_o² ẑᵀΘẑ − ½ ω_o² ŷᵀΘŷ − ω_o ŷᵀK_r`,
//!
//! equivalently `h = ½ωᵀΘω + V − ω_o ŷ·(Θω + K_r)`: kinetic energy plus potential minus the
//! frame rate times the angular momentum. For K_r = 0 it is the rigid-body Jacobi integral of docs/model.md. It is
//! not conserved while Θ or K_r change (deployment).

use crate::mass::SystemProps;
use crate::math::Quat;
use crate::orbit::CircularOrbit;
use nalgebra::{Matrix3, Vector3};

/// External torque about C in B axes [N m]; the hook for gravity gradient, control, etc.
pub trait TorqueModel: Send + Sync {
    /// Torque at time `t_s` for attitude `q_ob` (O→B) and body rate `omega_b`.
    fn torque_b_nm(&self, t_s: f64, q_ob: &Quat, omega_b: &Vector3<f64>, props: &SystemProps) -> Vector3<f64>;
}

/// One external torque about C. The built-in models are enum variants (no virtual call);
/// `Custom` takes any [`TorqueModel`].
pub enum TorqueTerm {
    /// A torque constant in body axes [N m].
    ConstantBody(Vector3<f64>),
    /// The gravity-gradient torque of the circular orbit, `3ω_o² ẑ × (Θ^C ẑ)` with the
    /// time-varying `Θ^C` (this module).
    GravityGradient {
        /// Orbital rate ω_o [rad/s].
        rate_rad_s: f64,
    },
    /// A user model.
    Custom(Box<dyn TorqueModel>),
}

impl TorqueTerm {
    /// The torque in B [N m].
    #[inline]
    pub fn torque_b_nm(&self, t: f64, q: &Quat, w: &Vector3<f64>, p: &SystemProps) -> Vector3<f64> {
        match self {
            TorqueTerm::ConstantBody(m) => *m,
            TorqueTerm::GravityGradient { rate_rad_s } => gravity_gradient_b(q, &p.theta_kgm2, *rate_rad_s),
            TorqueTerm::Custom(m) => m.torque_b_nm(t, q, w, p),
        }
    }
}

/// Gravity-gradient torque of the central field on a circular orbit about the system centre of
/// mass C: `m^C = 3 ω_o² ẑ × (Θ^C ẑ)` [N m] in B, with the time-varying `Θ^C` of
/// [`SystemProps::theta_kgm2`] and ẑ = [`zenith_b`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GravityGradient {
    /// Orbital rate ω_o = √(μ_E/r³) of the circular orbit [rad/s].
    pub rate_rad_s: f64,
}

impl GravityGradient {
    /// The gravity gradient of `orbit` (its rate ω_o).
    pub fn from_orbit(orbit: &CircularOrbit) -> Self {
        GravityGradient { rate_rad_s: orbit.rate_rad_s }
    }

    /// `3 ω_o² ẑ × (Θ ẑ)` [N m] for the attitude `q_ob` (O→B; any non-zero norm) and the
    /// inertia tensor `theta_kgm2` about C in B [kg m²].
    #[inline]
    pub fn torque(&self, q_ob: &Quat, theta_kgm2: &Matrix3<f64>) -> Vector3<f64> {
        let z = zenith_b(q_ob);
        (3.0 * self.rate_rad_s * self.rate_rad_s) * z.cross(&(theta_kgm2 * z))
    }

    /// Potential energy `V = (3/2) ω_o² ẑᵀΘẑ` [J] whose attitude gradient is the torque (up to
    /// terms independent of the attitude).
    pub fn potential_j(&self, q_ob: &Quat, theta_kgm2: &Matrix3<f64>) -> f64 {
        let z = zenith_b(q_ob);
        1.5 * self.rate_rad_s * self.rate_rad_s * z.dot(&(theta_kgm2 * z))
    }
}

impl TorqueModel for GravityGradient {
    #[inline]
    fn torque_b_nm(&self, _t_s: f64, q_ob: &Quat, _omega_b: &Vector3<f64>, props: &SystemProps) -> Vector3<f64> {
        self.torque(q_ob, &props.theta_kgm2)
    }
}

/// Local zenith unit vector (the z axis of O) in B components: the third row of R(Λ). The
/// quaternion need not be normalised: the homogeneous form is divided by |Λ|², so the result is
/// the unit vector of Λ/|Λ|.
#[inline]
pub fn zenith_b(q_ob: &Quat) -> Vector3<f64> {
    let (l0, l1, l2, l3) = (q_ob[0], q_ob[1], q_ob[2], q_ob[3]);
    let inv_n2 = 1.0 / (l0 * l0 + l1 * l1 + l2 * l2 + l3 * l3);
    crate::math::dcm_row3(q_ob) * inv_n2
}

/// Orbit-normal unit vector (the y axis of O) in B components: the second row of R(Λ)
/// (normalised by |Λ|² like [`zenith_b`]).
#[inline]
pub fn orbit_normal_b(q_ob: &Quat) -> Vector3<f64> {
    let (l0, l1, l2, l3) = (q_ob[0], q_ob[1], q_ob[2], q_ob[3]);
    let inv_n2 = 1.0 / (l0 * l0 + l1 * l1 + l2 * l2 + l3 * l3);
    crate::math::dcm_row2(q_ob) * inv_n2
}

/// Jacobi integral of the restricted attitude problem in the orbital frame [J]:
///
/// `h = ½ ω̃ᵀΘω̃ + (3/2) ω_o² ẑᵀΘẑ − ½ ω_o² ŷᵀΘŷ − ω_o ŷᵀK_r`,  `ω̃ = ω − ω_o ŷ`,
///
/// with `q_ob` the attitude (O→B), `omega_b` the absolute rate of B in B [rad/s], `theta_kgm2`
/// the inertia tensor about C in B [kg m²], `kr_kgm2_s` the relative angular momentum K_r about
/// C in B [kg m²/s] and `rate_rad_s` = ω_o [rad/s]. Exactly conserved under the gravity-gradient
/// torque when Θ and K_r are constant (see the module documentation for the derivation); pass
/// `Vector3::zeros()` for a rigid body.
pub fn jacobi_integral(
    q_ob: &Quat,
    omega_b: &Vector3<f64>,
    theta_kgm2: &Matrix3<f64>,
    kr_kgm2_s: &Vector3<f64>,
    rate_rad_s: f64,
) -> f64 {
    let y = orbit_normal_b(q_ob);
    let z = zenith_b(q_ob);
    let wo2 = rate_rad_s * rate_rad_s;
    let wr = omega_b - rate_rad_s * y;
    0.5 * wr.dot(&(theta_kgm2 * wr)) + 1.5 * wo2 * z.dot(&(theta_kgm2 * z))
        - 0.5 * wo2 * y.dot(&(theta_kgm2 * y))
        - rate_rad_s * y.dot(kr_kgm2_s)
}

/// Angle between the body axis `axis_b` (B components, any non-zero length) and the local
/// zenith [deg], in `[0, 180]` (computed with `atan2(|a × ẑ|, a·ẑ)`, accurate near 0 and 180).
pub fn zenith_angle_deg(q_ob: &Quat, axis_b: Vector3<f64>) -> f64 {
    let z = zenith_b(q_ob);
    axis_b.cross(&z).norm().atan2(axis_b.dot(&z)).to_degrees()
}

/// Gravity-gradient torque of a circular orbit in B [N m], `3 ω_o² ẑ × (Θ^C ẑ)` (the function
/// behind [`GravityGradient::torque`], used by the dynamics' built-in torque list).
#[inline]
pub fn gravity_gradient_b(q_ob: &Quat, theta_kgm2: &Matrix3<f64>, rate_rad_s: f64) -> Vector3<f64> {
    GravityGradient { rate_rad_s }.torque(q_ob, theta_kgm2)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{dcm_from_quat, krylov_to_quat, quat_mul, quat_normalized};

    fn theta_full() -> Matrix3<f64> {
        Matrix3::new(4.0, -0.3, 0.2, -0.3, 5.0, -0.4, 0.2, -0.4, 6.0)
    }

    /// ẑ and ŷ are the third and second rows of R(Λ), for unit and non-unit quaternions.
    #[test]
    fn zenith_and_normal_are_rows_of_the_dcm() {
        for &(a, b, c) in &[(0.3, -1.2, 2.5), (1.4, 2.9, -0.7), (-0.2, 0.1, 0.05)] {
            let q = krylov_to_quat(a, b, c);
            let r = dcm_from_quat(&q);
            let q3 = [3.0 * q[0], 3.0 * q[1], 3.0 * q[2], 3.0 * q[3]];
            for qq in [q, q3] {
                assert!((zenith_b(&qq) - r.row(2).transpose()).norm() < 1e-15);
                assert!((orbit_normal_b(&qq) - r.row(1).transpose()).norm() < 1e-15);
            }
        }
    }

    /// Pitch and roll torques of a diagonal body against the hand-derived expressions
    /// `−3ω_o²(J_x − J_z) sin ϑ cos ϑ` (about y) and `−3ω_o²(J_y − J_z) sin φ cos φ` (about x).
    #[test]
    fn pitch_and_roll_torques_match_hand_derivation() {
        let gg = GravityGradient { rate_rad_s: 1.1e-3 };
        let (jx, jy, jz) = (5.0, 6.0, 4.0);
        let th = Matrix3::from_diagonal(&Vector3::new(jx, jy, jz));
        let k = 3.0 * 1.1e-3 * 1.1e-3;
        let t = 0.3_f64;
        let m = gg.torque(&krylov_to_quat(0.0, t, 0.0), &th);
        assert!((m - Vector3::new(0.0, -k * (jx - jz) * t.sin() * t.cos(), 0.0)).norm() < 1e-20);
        let m = gg.torque(&krylov_to_quat(t, 0.0, 0.0), &th);
        assert!((m - Vector3::new(-k * (jy - jz) * t.sin() * t.cos(), 0.0, 0.0)).norm() < 1e-20);
        // yaw alone leaves the zenith axis on the body z axis: no torque
        assert!(gg.torque(&krylov_to_quat(0.0, 0.0, 1.0), &th).norm() < 1e-22);
    }

    /// The torque is minus the attitude gradient of V = (3/2)ω_o² ẑᵀΘẑ: turning B by δ about the
    /// body axis e (Λ' = Λ ∘ (cos δ/2, e sin δ/2)) changes V by −δ e·m (central differences).
    #[test]
    fn torque_is_minus_gradient_of_potential() {
        let gg = GravityGradient { rate_rad_s: 1.083e-3 };
        let th = theta_full();
        let q = quat_normalized(&krylov_to_quat(0.4, 1.1, -0.6));
        let m = gg.torque(&q, &th);
        let d = 1e-5;
        for i in 0..3 {
            let mut e = Vector3::zeros();
            e[i] = 1.0;
            let rot = |a: f64| {
                let (s, c) = (0.5 * a).sin_cos();
                quat_mul(&q, &[c, s * e.x, s * e.y, s * e.z])
            };
            let dv = (gg.potential_j(&rot(d), &th) - gg.potential_j(&rot(-d), &th)) / (2.0 * d);
            assert!((dv + m[i]).abs() < 1e-9 * m.norm(), "axis {i}: dV/dδ {dv:e}, m {:e}", m[i]);
        }
    }

    /// Hand values: identity attitude, Θ = diag(4, 5, 6), ω_o = 1e-3, ω = (2e-3, 4e-3, 0):
    /// ω̃ = (2e-3, 3e-3, 0), h = ½(4·4 + 5·9)e-6 + 1.5·6e-6 − 0.5·5e-6 = 37e-6; with
    /// K_r = (1, 2, 3), h − ω_o·2 = −1.963e-3. Pitch 90°: ẑ_B = (−1, 0, 0), ŷ_B = (0, 1, 0),
    /// ω = (0, 1e-3, 0) → h = 1.5·4e-6 − 2.5e-6 = 3.5e-6.
    #[test]
    fn jacobi_integral_hand_values() {
        let th = Matrix3::from_diagonal(&Vector3::new(4.0, 5.0, 6.0));
        let id = [1.0, 0.0, 0.0, 0.0];
        let w = Vector3::new(2e-3, 4e-3, 0.0);
        let h = jacobi_integral(&id, &w, &th, &Vector3::zeros(), 1e-3);
        assert!((h - 37e-6).abs() < 1e-18, "{h:e}");
        let h = jacobi_integral(&id, &w, &th, &Vector3::new(1.0, 2.0, 3.0), 1e-3);
        assert!((h + 1.963e-3).abs() < 1e-17, "{h:e}");
        let q = krylov_to_quat(0.0, std::f64::consts::FRAC_PI_2, 0.0);
        let h = jacobi_integral(&q, &Vector3::new(0.0, 1e-3, 0.0), &th, &Vector3::zeros(), 1e-3);
        assert!((h - 3.5e-6).abs() < 1e-18, "{h:e}");
    }

    /// Hand values of the zenith angle: identity (z 0°, x 90°, −z 180°), pitch 30° (body z 30°
    /// and body x 120° from the zenith), roll 90° (body y on the zenith), a non-unit quaternion.
    #[test]
    fn zenith_angle_hand_values() {
        let id = [1.0, 0.0, 0.0, 0.0];
        assert!(zenith_angle_deg(&id, Vector3::z()).abs() < 1e-12);
        assert!((zenith_angle_deg(&id, Vector3::x()) - 90.0).abs() < 1e-12);
        assert!((zenith_angle_deg(&id, -Vector3::z()) - 180.0).abs() < 1e-12);
        let p = krylov_to_quat(0.0, 30f64.to_radians(), 0.0);
        assert!((zenith_angle_deg(&p, Vector3::z()) - 30.0).abs() < 1e-12);
        assert!((zenith_angle_deg(&p, 2.0 * Vector3::x()) - 120.0).abs() < 1e-12);
        // roll +90°: R = Rx(90°) puts body y on O's z (v_O = R e_y = (0, 0, 1))
        let r = krylov_to_quat(std::f64::consts::FRAC_PI_2, 0.0, 0.0);
        assert!(zenith_angle_deg(&r, Vector3::y()).abs() < 1e-12);
        assert!((zenith_angle_deg(&r, Vector3::z()) - 90.0).abs() < 1e-12);
        let p2 = [2.0 * p[0], 2.0 * p[1], 2.0 * p[2], 2.0 * p[3]];
        assert!((zenith_angle_deg(&p2, Vector3::z()) - 30.0).abs() < 1e-12);
    }
}
