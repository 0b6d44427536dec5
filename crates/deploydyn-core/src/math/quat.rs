//! Quaternions (scalar first, Hamilton product) and Krylov angles.
//!
//! `Λ = (λ0, λ1, λ2, λ3)` takes the axes of frame A into those of frame B; then
//! `v_A = R(Λ) v_B` (see [`dcm_from_quat`]). Composition: if `Λ_ab` takes A into B and `Λ_bc` takes
//! B into C, `Λ_ac = Λ_ab ∘ Λ_bc`.

use nalgebra::{Matrix3, Vector3};

/// Quaternion, scalar first: `[λ0, λ1, λ2, λ3]`.
pub type Quat = [f64; 4];

/// Hamilton product `p ∘ q`.
#[inline]
pub fn quat_mul(p: &Quat, q: &Quat) -> Quat {
    [
        p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3],
        p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2],
        p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1],
        p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0],
    ]
}

/// `|Λ|²`.
#[inline]
pub fn quat_norm2(q: &Quat) -> f64 {
    q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]
}

/// `Λ / |Λ|`.
#[inline]
pub fn quat_normalized(q: &Quat) -> Quat {
    let n = quat_norm2(q).sqrt();
    [q[0] / n, q[1] / n, q[2] / n, q[3] / n]
}

/// Rotation matrix `R(Λ)` with `v_A = R v_B` when `Λ` takes A into B (columns: B axes in A).
/// Assumes `|Λ| = 1`.
#[inline]
pub fn dcm_from_quat(q: &Quat) -> Matrix3<f64> {
    let (l0, l1, l2, l3) = (q[0], q[1], q[2], q[3]);
    Matrix3::new(
        1.0 - 2.0 * (l2 * l2 + l3 * l3),
        2.0 * (l1 * l2 - l0 * l3),
        2.0 * (l1 * l3 + l0 * l2),
        2.0 * (l1 * l2 + l0 * l3),
        1.0 - 2.0 * (l1 * l1 + l3 * l3),
        2.0 * (l2 * l3 - l0 * l1),
        2.0 * (l1 * l3 - l0 * l2),
        2.0 * (l2 * l3 + l0 * l1),
        1.0 - 2.0 * (l1 * l1 + l2 * l2),
    )
}

/// Quaternion of a rotation matrix `R` (`v_A = R v_B`), scalar part chosen ≥ 0
/// (Shepperd's method: the largest of the four squared components is taken first).
pub fn quat_from_dcm(r: &Matrix3<f64>) -> Quat {
    let tr = r[(0, 0)] + r[(1, 1)] + r[(2, 2)];
    let cand = [tr, r[(0, 0)], r[(1, 1)], r[(2, 2)]];
    let mut k = 0;
    for i in 1..4 {
        if cand[i] > cand[k] {
            k = i;
        }
    }
    let q = match k {
        0 => {
            let s = (1.0 + tr).sqrt() * 2.0;
            [0.25 * s, (r[(2, 1)] - r[(1, 2)]) / s, (r[(0, 2)] - r[(2, 0)]) / s, (r[(1, 0)] - r[(0, 1)]) / s]
        }
        1 => {
            let s = (1.0 + r[(0, 0)] - r[(1, 1)] - r[(2, 2)]).sqrt() * 2.0;
            [(r[(2, 1)] - r[(1, 2)]) / s, 0.25 * s, (r[(0, 1)] + r[(1, 0)]) / s, (r[(0, 2)] + r[(2, 0)]) / s]
        }
        2 => {
            let s = (1.0 - r[(0, 0)] + r[(1, 1)] - r[(2, 2)]).sqrt() * 2.0;
            [(r[(0, 2)] - r[(2, 0)]) / s, (r[(0, 1)] + r[(1, 0)]) / s, 0.25 * s, (r[(1, 2)] + r[(2, 1)]) / s]
        }
        _ => {
            let s = (1.0 - r[(0, 0)] - r[(1, 1)] + r[(2, 2)]).sqrt() * 2.0;
            [(r[(1, 0)] - r[(0, 1)]) / s, (r[(0, 2)] + r[(2, 0)]) / s, (r[(1, 2)] + r[(2, 1)]) / s, 0.25 * s]
        }
    };
    if q[0] < 0.0 {
        [-q[0], -q[1], -q[2], -q[3]]
    } else {
        q
    }
}

/// Second row of `R(Λ)`: the A-frame y axis expressed in B (used for the orbital rate, eq. 5).
#[inline]
pub fn dcm_row2(q: &Quat) -> Vector3<f64> {
    let (l0, l1, l2, l3) = (q[0], q[1], q[2], q[3]);
    Vector3::new(2.0 * (l1 * l2 + l0 * l3), l0 * l0 - l1 * l1 + l2 * l2 - l3 * l3, 2.0 * (l2 * l3 - l0 * l1))
}

/// Third row of `R(Λ)`: the A-frame z axis (the local zenith) expressed in B (not divided by
/// |Λ|²; [`crate::torque::zenith_b`] is the normalised one).
#[inline]
pub fn dcm_row3(q: &Quat) -> Vector3<f64> {
    let (l0, l1, l2, l3) = (q[0], q[1], q[2], q[3]);
    Vector3::new(2.0 * (l1 * l3 - l0 * l2), 2.0 * (l2 * l3 + l0 * l1), l0 * l0 - l1 * l1 - l2 * l2 + l3 * l3)
}

/// Krylov angles (roll φ about x, pitch ϑ about y, yaw ψ about z; radians) to the quaternion
/// `Λ = M ∘ N ∘ P`, `M = cos(ϑ/2) + i2 sin(ϑ/2)`, `N = cos(φ/2) + i1 sin(φ/2)`,
/// `P = cos(ψ/2) + i3 sin(ψ/2)`, i.e. `R = Ry(ϑ) Rx(φ) Rz(ψ)` (corrected eq. 6 of the paper).
pub fn krylov_to_quat(roll: f64, pitch: f64, yaw: f64) -> Quat {
    let (sf, cf) = (0.5 * roll).sin_cos();
    let (st, ct) = (0.5 * pitch).sin_cos();
    let (sp, cp) = (0.5 * yaw).sin_cos();
    [cp * ct * cf + sp * st * sf, cp * ct * sf + sp * st * cf, cp * st * cf - sp * ct * sf, sp * ct * cf - cp * st * sf]
}

/// Krylov angles `(roll, pitch, yaw)` in radians of a unit quaternion (corrected eq. 7).
/// Roll is in [−π/2, π/2]; pitch and yaw in (−π, π].
pub fn quat_to_krylov(q: &Quat) -> [f64; 3] {
    let (l0, l1, l2, l3) = (q[0], q[1], q[2], q[3]);
    let s = (2.0 * (l0 * l1 - l2 * l3)).clamp(-1.0, 1.0);
    let roll = s.asin();
    let pitch = (2.0 * (l1 * l3 + l0 * l2)).atan2(l0 * l0 - l1 * l1 - l2 * l2 + l3 * l3);
    let yaw = (2.0 * (l1 * l2 + l0 * l3)).atan2(l0 * l0 - l1 * l1 + l2 * l2 - l3 * l3);
    [roll, pitch, yaw]
}

/// Add the multiple of 2π to `raw` that brings it closest to `prev` (continuous histories).
#[inline]
pub fn unwrap_angle(prev: f64, raw: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    raw + two_pi * ((prev - raw) / two_pi).round()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rx(a: f64) -> Matrix3<f64> {
        let (s, c) = a.sin_cos();
        Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
    }
    fn ry(a: f64) -> Matrix3<f64> {
        let (s, c) = a.sin_cos();
        Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
    }
    fn rz(a: f64) -> Matrix3<f64> {
        let (s, c) = a.sin_cos();
        Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
    }

    #[test]
    fn krylov_quaternion_equals_product_of_elementary_rotations() {
        let mut x = 0.123_f64;
        for _ in 0..200 {
            // deterministic pseudo-random angles
            x = (x * 9301.0 + 49297.0) % 233280.0;
            let a = x / 233280.0;
            let (roll, pitch, yaw) = ((a - 0.5) * 3.1, (a * 7.0 % 1.0 - 0.5) * 6.2, (a * 13.0 % 1.0 - 0.5) * 6.2);
            let q = krylov_to_quat(roll, pitch, yaw);
            let m = [(0.5 * pitch).cos(), 0.0, (0.5 * pitch).sin(), 0.0];
            let n = [(0.5 * roll).cos(), (0.5 * roll).sin(), 0.0, 0.0];
            let p = [(0.5 * yaw).cos(), 0.0, 0.0, (0.5 * yaw).sin()];
            let prod = quat_mul(&quat_mul(&m, &n), &p);
            for i in 0..4 {
                assert!((q[i] - prod[i]).abs() < 1e-15);
            }
            let r = dcm_from_quat(&q);
            let r_ref = ry(pitch) * rx(roll) * rz(yaw);
            assert!((r - r_ref).abs().max() < 1e-14);
            let back = quat_to_krylov(&q);
            assert!((back[0] - roll).abs() < 1e-9 && (back[1] - pitch).abs() < 1e-9 && (back[2] - yaw).abs() < 1e-9);
            let q2 = quat_from_dcm(&r);
            let sgn = if q[0] < 0.0 { -1.0 } else { 1.0 };
            for i in 0..4 {
                assert!((q2[i] - sgn * q[i]).abs() < 1e-13);
            }
        }
    }

    #[test]
    fn unwrap_follows_continuity() {
        assert!((unwrap_angle(3.1, -3.1) - (std::f64::consts::TAU - 3.1)).abs() < 1e-15);
        assert!((unwrap_angle(7.0, 0.8) - (0.8 + std::f64::consts::TAU)).abs() < 1e-15);
    }
}
