//! Test helpers: 8th-order central differences of mass properties, point-mass clouds.

use super::MassProps;
use nalgebra::{Matrix3, Vector3};

/// 8th-order central differences with step `h` of S, Ṡ, Θ and K_r at `t`, stored in the fields
/// `first_moment_kgm` (≈ Ṡ), `first_moment_dot_kgm_s` (≈ S̈), `inertia_kgm2` (≈ Θ̇),
/// `h_rel_kgm2_s` (≈ K̇_r).
pub(crate) fn fd8(f: &dyn Fn(f64) -> MassProps, t: f64, h: f64) -> MassProps {
    let w = [(1.0, 4.0 / 5.0), (2.0, -1.0 / 5.0), (3.0, 4.0 / 105.0), (4.0, -1.0 / 280.0)];
    let mut d = MassProps::zero();
    for &(k, c) in &w {
        let (a, b) = (f(t + k * h), f(t - k * h));
        d.first_moment_kgm += (a.first_moment_kgm - b.first_moment_kgm) * (c / h);
        d.first_moment_dot_kgm_s += (a.first_moment_dot_kgm_s - b.first_moment_dot_kgm_s) * (c / h);
        d.inertia_kgm2 += (a.inertia_kgm2 - b.inertia_kgm2) * (c / h);
        d.h_rel_kgm2_s += (a.h_rel_kgm2_s - b.h_rel_kgm2_s) * (c / h);
    }
    d
}

/// Worst errors of (Ṡ, S̈, Θ̇, K̇_r) against [`fd8`] over `times`, each relative to the largest
/// magnitude of that analytic derivative over all the times.
pub(crate) fn worst_fd_errors(f: &dyn Fn(f64) -> MassProps, times: &[f64], h: f64) -> [f64; 4] {
    let mut err = [0.0f64; 4];
    let mut scale = [0.0f64; 4];
    for &t in times {
        let (p, d) = (f(t), fd8(f, t, h));
        let e = [
            (d.first_moment_kgm - p.first_moment_dot_kgm_s).norm(),
            (d.first_moment_dot_kgm_s - p.first_moment_ddot_kgm_s2).norm(),
            (d.inertia_kgm2 - p.inertia_dot_kgm2_s).abs().max(),
            (d.h_rel_kgm2_s - p.h_rel_dot_kgm2_s2).norm(),
        ];
        let s = [
            p.first_moment_dot_kgm_s.norm(),
            p.first_moment_ddot_kgm_s2.norm(),
            p.inertia_dot_kgm2_s.abs().max(),
            p.h_rel_dot_kgm2_s2.norm(),
        ];
        for k in 0..4 {
            err[k] = err[k].max(e[k]);
            scale[k] = scale[k].max(s[k]);
        }
    }
    [err[0] / scale[0], err[1] / scale[1], err[2] / scale[2], err[3] / scale[3]]
}

/// Largest relative difference of S, Ṡ, S̈, Θ, Θ̇, K_r, K̇_r between two property sets, each
/// relative to `scale` (the magnitudes of those quantities).
pub(crate) fn max_rel_diff(a: &MassProps, b: &MassProps, scale: &[f64; 7]) -> [f64; 7] {
    [
        (a.first_moment_kgm - b.first_moment_kgm).norm() / scale[0],
        (a.first_moment_dot_kgm_s - b.first_moment_dot_kgm_s).norm() / scale[1],
        (a.first_moment_ddot_kgm_s2 - b.first_moment_ddot_kgm_s2).norm() / scale[2],
        (a.inertia_kgm2 - b.inertia_kgm2).abs().max() / scale[3],
        (a.inertia_dot_kgm2_s - b.inertia_dot_kgm2_s).abs().max() / scale[4],
        (a.h_rel_kgm2_s - b.h_rel_kgm2_s).norm() / scale[5],
        (a.h_rel_dot_kgm2_s2 - b.h_rel_dot_kgm2_s2).norm() / scale[6],
    ]
}

/// Direct sums over point masses `(m_i, p_i, v_i, a_i)` about C1: S = Σ m p, Ṡ = Σ m v,
/// S̈ = Σ m a, Θ = Σ m(|p|²E − ppᵀ), Θ̇ = Σ m(2p·v E − v pᵀ − p vᵀ), K_r = Σ m p × v,
/// K̇_r = Σ m p × a.
/// A moving point mass: `(m [kg], position [m], velocity [m/s], acceleration [m/s²])`.
pub(crate) type MovingPoint = (f64, Vector3<f64>, Vector3<f64>, Vector3<f64>);

pub(crate) fn point_sum(points: &[MovingPoint]) -> MassProps {
    let e = Matrix3::identity();
    let mut s = MassProps::zero();
    for &(m, p, v, a) in points {
        s.mass_kg += m;
        s.first_moment_kgm += m * p;
        s.first_moment_dot_kgm_s += m * v;
        s.first_moment_ddot_kgm_s2 += m * a;
        s.inertia_kgm2 += m * (p.dot(&p) * e - p * p.transpose());
        s.inertia_dot_kgm2_s += m * (2.0 * p.dot(&v) * e - v * p.transpose() - p * v.transpose());
        s.h_rel_kgm2_s += m * p.cross(&v);
        s.h_rel_dot_kgm2_s2 += m * p.cross(&a);
    }
    s
}

/// An irregular rigid cloud: a 5×4 rectangular plate grid (in a tilted plane, unequal masses)
/// plus a few off-plane points. Returns the points `(m_i, p_i)` [kg, m] in B.
pub(crate) fn cloud() -> Vec<(f64, Vector3<f64>)> {
    let mut pts = Vec::new();
    let (u, w) = (Vector3::new(0.8, 0.1, 0.3).normalize(), Vector3::new(-0.2, 0.9, 0.25).normalize());
    let origin = Vector3::new(0.6, -0.3, 0.4);
    for i in 0..5 {
        for j in 0..4 {
            let m = 0.3 + 0.05 * ((i * 3 + j * 7) % 5) as f64;
            pts.push((m, origin + u * (0.25 * i as f64) + w * (0.2 * j as f64)));
        }
    }
    pts.push((0.7, Vector3::new(0.9, 0.1, 0.9)));
    pts.push((0.4, Vector3::new(0.5, -0.6, -0.1)));
    pts.push((0.25, Vector3::new(1.3, 0.2, 0.0)));
    pts
}

/// Mass [kg], centre of mass [m] and inertia about its centre of mass [kg m²] of a cloud.
pub(crate) fn cloud_props(pts: &[(f64, Vector3<f64>)]) -> (f64, Vector3<f64>, Matrix3<f64>) {
    let m: f64 = pts.iter().map(|p| p.0).sum();
    let c = pts.iter().map(|p| p.0 * p.1).sum::<Vector3<f64>>() / m;
    let e = Matrix3::identity();
    let i = pts.iter().map(|(mi, p)| {
        let r = p - c;
        *mi * (r.dot(&r) * e - r * r.transpose())
    });
    (m, c, i.sum())
}

/// `[1.0e-13, ...]` formatting of a slice.
pub(crate) fn fmt_e(x: &[f64]) -> String {
    let v: Vec<String> = x.iter().map(|v| format!("{v:.1e}")).collect();
    format!("[{}]", v.join(", "))
}
