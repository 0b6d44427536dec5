//! AVX2 kernels of the right-hand sides, used only by the AVX2 build of the RK4 loop
//! (`sim::rk4_avx2`, chosen at run time when the CPU has AVX2).
//!
//! A 3-vector lives in the first three lanes of a `__m256d` (the fourth lane carries whatever
//! the load brought and is never read). Every lane does the same IEEE operations, in the same
//! order, as the portable code (nalgebra's `Vector3`/`Matrix3` arithmetic: products summed column
//! by column, `((M₀v₀ + M₁v₁) + M₂v₂)`; `cross` component by component), with no FMA, so the
//! results are bit-identical to the baseline loop (test `rk4_simd_is_bit_identical`).

use core::arch::x86_64::*;

use crate::mass::SystemProps;
use crate::math::{dcm_row2, dcm_row3};
use nalgebra::{Matrix3, Vector3};

/// Lanes `[y, z, x, ·]`.
#[inline]
#[target_feature(enable = "avx2")]
fn yzx(a: __m256d) -> __m256d {
    _mm256_permute4x64_pd::<0b11_00_10_01>(a)
}

/// Lanes `[z, x, y, ·]`.
#[inline]
#[target_feature(enable = "avx2")]
fn zxy(a: __m256d) -> __m256d {
    _mm256_permute4x64_pd::<0b11_01_00_10>(a)
}

/// `a × b` in lanes 0..3.
#[inline]
#[target_feature(enable = "avx2")]
fn cross(a: __m256d, b: __m256d) -> __m256d {
    _mm256_sub_pd(_mm256_mul_pd(yzx(a), zxy(b)), _mm256_mul_pd(zxy(a), yzx(b)))
}

/// The three columns of `m` (column-major storage, 9 values) in lanes 0..3.
#[inline]
#[target_feature(enable = "avx2")]
fn columns(m: &Matrix3<f64>) -> [__m256d; 3] {
    let d = m.as_slice();
    debug_assert_eq!(d.len(), 9);
    // SAFETY: each load reads four consecutive values inside the nine of `d` (0..4, 3..7, 5..9).
    let (c0, c1, c2) = unsafe {
        (_mm256_loadu_pd(d.as_ptr()), _mm256_loadu_pd(d.as_ptr().add(3)), _mm256_loadu_pd(d.as_ptr().add(5)))
    };
    // c2 holds [d5, d6, d7, d8]: move the column into lanes 0..3.
    [c0, c1, _mm256_permute4x64_pd::<0b00_11_10_01>(c2)]
}

/// `M v` in lanes 0..3, `((M₀v₀ + M₁v₁) + M₂v₂)` as nalgebra sums it.
#[inline]
#[target_feature(enable = "avx2")]
fn mat(m: &Matrix3<f64>, v: __m256d) -> __m256d {
    let [c0, c1, c2] = columns(m);
    let v0 = _mm256_permute4x64_pd::<0b00_00_00_00>(v);
    let v1 = _mm256_permute4x64_pd::<0b01_01_01_01>(v);
    let v2 = _mm256_permute4x64_pd::<0b10_10_10_10>(v);
    _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(c0, v0), _mm256_mul_pd(c1, v1)), _mm256_mul_pd(c2, v2))
}

/// Lanes 0..3 of `v` from three values.
#[inline]
#[target_feature(enable = "avx2")]
fn set3(x: f64, y: f64, z: f64) -> __m256d {
    _mm256_set_pd(0.0, z, y, x)
}

/// Lanes 0..3 from a `Vector3`.
#[inline]
#[target_feature(enable = "avx2")]
fn vec3(v: &Vector3<f64>) -> __m256d {
    set3(v.x, v.y, v.z)
}

/// `ω̇ = (Θ^C)⁻¹ (m − Θ̇^C ω − ω × (Θ^C ω + K_r^C) − K̇_r^C)` as `dynamics::omega_dot` evaluates it.
#[inline]
#[target_feature(enable = "avx2")]
fn omega_dot(p: &SystemProps, w: __m256d, m: __m256d) -> [f64; 4] {
    let h = _mm256_add_pd(mat(&p.theta_kgm2, w), vec3(&p.kr_kgm2_s));
    let rhs = _mm256_sub_pd(
        _mm256_sub_pd(_mm256_sub_pd(m, mat(&p.theta_dot_kgm2_s, w)), cross(w, h)),
        vec3(&p.kr_dot_kgm2_s2),
    );
    lanes(mat(&p.theta_inv, rhs))
}

#[inline]
#[target_feature(enable = "avx2")]
fn lanes(v: __m256d) -> [f64; 4] {
    let mut out = [0.0; 4];
    // SAFETY: `out` holds four values.
    unsafe { _mm256_storeu_pd(out.as_mut_ptr(), v) };
    out
}

/// `Λ̇` of the kinematics into `dy[0..4]`, as the portable code: `ω̃ = ω − ω_o (second row of
/// R(Λ))`, `2Λ̇ = Λ ∘ (0, ω̃) + k Λ (1 − |Λ|²)`.
#[inline]
#[target_feature(enable = "avx2")]
fn kinematics(w: __m256d, orbit_rate: f64, norm_gain: f64, y: &[f64], dy: &mut [f64]) {
    let (l0, l1, l2, l3) = (y[0], y[1], y[2], y[3]);
    let wr = _mm256_sub_pd(w, _mm256_mul_pd(_mm256_set1_pd(orbit_rate), vec3(&dcm_row2(&[l0, l1, l2, l3]))));
    let qv = set3(l1, l2, l3);
    let wrl = lanes(wr);
    let prod_s = -(l1 * wrl[0] + l2 * wrl[1] + l3 * wrl[2]);
    let prod_v = _mm256_add_pd(_mm256_mul_pd(_mm256_set1_pd(l0), wr), cross(qv, wr));
    let corr = norm_gain * (1.0 - (l0 * l0 + (l1 * l1 + l2 * l2 + l3 * l3)));
    let dq = lanes(_mm256_mul_pd(_mm256_set1_pd(0.5), _mm256_add_pd(prod_v, _mm256_mul_pd(_mm256_set1_pd(corr), qv))));
    dy[0] = 0.5 * (prod_s + corr * l0);
    dy[1] = dq[0];
    dy[2] = dq[1];
    dy[3] = dq[2];
}

/// The torque-free attitude right-hand side (`AttitudeDynamics` with no torque, 7 states): the
/// same arithmetic as the portable code, the zero torque included (`0 − Θ̇ω`).
#[inline]
#[target_feature(enable = "avx2")]
pub(crate) fn free_rhs(p: &SystemProps, orbit_rate: f64, norm_gain: f64, y: &[f64; 7], dy: &mut [f64; 7]) {
    // SAFETY: y[3..7] lies inside the seven values.
    let w = _mm256_permute4x64_pd::<0b00_11_10_01>(unsafe { _mm256_loadu_pd(y.as_ptr().add(3)) });
    let wd = omega_dot(p, w, _mm256_setzero_pd());
    kinematics(w, orbit_rate, norm_gain, y, dy);
    dy[4] = wd[0];
    dy[5] = wd[1];
    dy[6] = wd[2];
}

/// The attitude right-hand side with the gravity-gradient torque and the impulse in body axes
/// (`GravityGradientOnly`): the same arithmetic as its portable `rhs`.
#[inline]
#[target_feature(enable = "avx2")]
pub(crate) fn gg_impulse_rhs(
    p: &SystemProps,
    k: f64,
    orbit_rate: f64,
    norm_gain: f64,
    y: &[f64; 10],
    dy: &mut [f64; 10],
) {
    // SAFETY: y[4..8] and y[6..10] lie inside the ten values.
    let (w, p6) = unsafe { (_mm256_loadu_pd(y.as_ptr().add(4)), _mm256_loadu_pd(y.as_ptr().add(6))) };
    // [y6, y7, y8, y9] -> [y7, y8, y9, ·]
    let pb = _mm256_permute4x64_pd::<0b00_11_10_01>(p6);
    let z = vec3(&dcm_row3(&[y[0], y[1], y[2], y[3]]));
    let m = _mm256_mul_pd(_mm256_set1_pd(k), cross(z, mat(&p.theta_kgm2, z)));
    let wd = omega_dot(p, w, m);
    let dp = lanes(_mm256_sub_pd(m, cross(w, pb)));
    kinematics(w, orbit_rate, norm_gain, y, dy);
    dy[4] = wd[0];
    dy[5] = wd[1];
    dy[6] = wd[2];
    dy[7] = dp[0];
    dy[8] = dp[1];
    dy[9] = dp[2];
}
