//! Interpolants shared by the table law and the table body: a C² cubic spline with zero end
//! slopes and the quintic Hermite interpolant, both over strictly increasing sample times.

use crate::math::Jet;

/// Index `i` of the interval `[t[i], t[i+1]]` holding `x`, for `t[0] < x < t[n-1]` (`n ≥ 2`).
#[inline]
pub(crate) fn locate(t: &[f64], x: f64) -> usize {
    let k = t.partition_point(|&ti| ti <= x);
    k.saturating_sub(1).min(t.len() - 2)
}

/// Second derivatives `M_i` of the complete (clamped) cubic spline through `(t_i, y_i)` with zero
/// first derivative at both ends, solved by the Thomas algorithm (the system is strictly
/// diagonally dominant, so no pivoting is needed). Needs `t.len() = y.len() ≥ 2`.
///
/// Zero end slopes make the spline join the held values outside the table (constant, zero
/// derivatives) with a continuous first derivative; only the second derivative may jump there.
pub(crate) fn clamped_spline_m(t: &[f64], y: &[f64]) -> Vec<f64> {
    let n = t.len();
    debug_assert!(n >= 2 && y.len() == n);
    // Tridiagonal rows a_i M_{i-1} + b_i M_i + c_i M_{i+1} = r_i.
    let h = |i: usize| t[i + 1] - t[i];
    let slope = |i: usize| (y[i + 1] - y[i]) / h(i);
    let mut c_prime = vec![0.0; n];
    let mut r_prime = vec![0.0; n];
    // Row 0: 2h0 M0 + h0 M1 = 6 (slope0 − 0).
    let (b0, c0, r0) = (2.0 * h(0), h(0), 6.0 * slope(0));
    c_prime[0] = c0 / b0;
    r_prime[0] = r0 / b0;
    for i in 1..n {
        let (a, b, c, r) = if i < n - 1 {
            (h(i - 1), 2.0 * (h(i - 1) + h(i)), h(i), 6.0 * (slope(i) - slope(i - 1)))
        } else {
            // Row n−1: h M_{n−2} + 2h M_{n−1} = 6 (0 − slope_{n−2}).
            (h(i - 1), 2.0 * h(i - 1), 0.0, -6.0 * slope(i - 1))
        };
        let den = b - a * c_prime[i - 1];
        c_prime[i] = c / den;
        r_prime[i] = (r - a * r_prime[i - 1]) / den;
    }
    let mut m = r_prime;
    for i in (0..n - 1).rev() {
        m[i] -= c_prime[i] * m[i + 1];
    }
    m
}

/// Cubic spline value and its first two derivatives on interval `i` at `x`.
#[inline]
pub(crate) fn cubic_eval(t: &[f64], y: &[f64], m: &[f64], i: usize, x: f64) -> Jet {
    let h = t[i + 1] - t[i];
    let a = (t[i + 1] - x) / h;
    let b = (x - t[i]) / h;
    let (mi, mj) = (m[i], m[i + 1]);
    let v = a * y[i] + b * y[i + 1] + ((a * a * a - a) * mi + (b * b * b - b) * mj) * (h * h / 6.0);
    let d = (y[i + 1] - y[i]) / h + ((1.0 - 3.0 * a * a) * mi + (3.0 * b * b - 1.0) * mj) * (h / 6.0);
    let dd = a * mi + b * mj;
    Jet::new(v, d, dd)
}

/// Quintic Hermite interpolant on interval `i` matching value, first and second derivative at
/// both ends. In `s = (x − t_i)/h`, `p = Σ c_k s^k` with `c0 = p_i`, `c1 = h v_i`,
/// `c2 = h² a_i/2` and, with the end defects `P = p_{i+1} − c0 − c1 − c2`,
/// `V = h v_{i+1} − c1 − 2c2`, `A = h² a_{i+1} − 2c2`: `c3 = 10P − 4V + A/2`,
/// `c4 = −15P + 7V − A`, `c5 = 6P − 3V + A/2`.
#[inline]
pub(crate) fn quintic_eval(t: &[f64], p: &[f64], v: &[f64], acc: &[f64], i: usize, x: f64) -> Jet {
    let h = t[i + 1] - t[i];
    let s = (x - t[i]) / h;
    let c0 = p[i];
    let c1 = h * v[i];
    let c2 = 0.5 * h * h * acc[i];
    let big_p = p[i + 1] - c0 - c1 - c2;
    let big_v = h * v[i + 1] - c1 - 2.0 * c2;
    let big_a = h * h * acc[i + 1] - 2.0 * c2;
    let c3 = 10.0 * big_p - 4.0 * big_v + 0.5 * big_a;
    let c4 = -15.0 * big_p + 7.0 * big_v - big_a;
    let c5 = 6.0 * big_p - 3.0 * big_v + 0.5 * big_a;
    let val = c0 + s * (c1 + s * (c2 + s * (c3 + s * (c4 + s * c5))));
    let ds = c1 + s * (2.0 * c2 + s * (3.0 * c3 + s * (4.0 * c4 + s * 5.0 * c5)));
    let dds = 2.0 * c2 + s * (6.0 * c3 + s * (12.0 * c4 + s * 20.0 * c5));
    Jet::new(val, ds / h, dds / (h * h))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The clamped spline reproduces any cubic with zero end slopes exactly, and the quintic
    /// Hermite reproduces any quintic.
    #[test]
    fn interpolants_are_exact_on_their_polynomials() {
        // f = x²(3 − 2x) on [0, 1] has f'(0) = f'(1) = 0.
        let t: Vec<f64> = vec![0.0, 0.13, 0.3, 0.55, 0.7, 1.0];
        let f = |x: f64| Jet::new(x * x * (3.0 - 2.0 * x), 6.0 * x - 6.0 * x * x, 6.0 - 12.0 * x);
        let y: Vec<f64> = t.iter().map(|&x| f(x).v).collect();
        let m = clamped_spline_m(&t, &y);
        let g = |x: f64| {
            Jet::new(x.powi(5) - 0.3 * x.powi(3) + x, 5.0 * x.powi(4) - 0.9 * x * x + 1.0, 20.0 * x.powi(3) - 1.8 * x)
        };
        let (gp, gv, ga): (Vec<f64>, Vec<f64>, Vec<f64>) = (
            t.iter().map(|&x| g(x).v).collect(),
            t.iter().map(|&x| g(x).d).collect(),
            t.iter().map(|&x| g(x).dd).collect(),
        );
        for k in 0..=200 {
            let x = k as f64 / 200.0 * 0.9999 + 1e-6;
            let i = locate(&t, x);
            let (a, b) = (cubic_eval(&t, &y, &m, i, x), f(x));
            assert!((a.v - b.v).abs() < 1e-14 && (a.d - b.d).abs() < 1e-13 && (a.dd - b.dd).abs() < 1e-12, "{x}");
            let (a, b) = (quintic_eval(&t, &gp, &gv, &ga, i, x), g(x));
            assert!((a.v - b.v).abs() < 1e-14 && (a.d - b.d).abs() < 1e-13 && (a.dd - b.dd).abs() < 1e-11, "{x}");
        }
    }
}
