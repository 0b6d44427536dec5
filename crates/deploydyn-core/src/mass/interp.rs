//! Interpolants shared by the table law, the table body and the designed law: a C² cubic spline
//! with zero end slopes, the monotone (shape-preserving) cubic Hermite of Fritsch and Carlson and
//! the quintic Hermite interpolant, all over strictly increasing sample times, and the exact range
//! of each on one interval (to check that an interpolant stays within its samples).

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

/// Node slopes of the monotone cubic Hermite interpolant from the `n − 1` interval secants
/// `Δ_i = (y_{i+1} − y_i)/h_i`: zero at both ends (rest to rest: the held values outside the
/// samples join with a continuous first derivative) and at every interior node where the secants
/// differ in sign or one is zero (a local extremum stays at the node), otherwise the mean of the
/// two secants limited in magnitude to `3 min(|Δ_{i−1}|, |Δ_i|)`. Fritsch and Carlson (1980):
/// with `0 ≤ m/Δ ≤ 3` at both ends of an interval the cubic is monotone on it, so the
/// interpolant never leaves the range of its two samples. Needs at least one secant.
pub(crate) fn monotone_slopes(secant: &[f64]) -> Vec<f64> {
    let n = secant.len() + 1;
    let mut slope = vec![0.0; n];
    for j in 1..n - 1 {
        let (a, b) = (secant[j - 1], secant[j]);
        if a * b > 0.0 {
            let mean = 0.5 * (a + b);
            let lim = 3.0 * a.abs().min(b.abs());
            slope[j] = mean.signum() * mean.abs().min(lim);
        }
    }
    slope
}

/// Cubic Hermite value and its first two derivatives on interval `i` at `x`, from the values `y`
/// and the node slopes `m` (dy/dx).
#[inline]
pub(crate) fn hermite_eval(t: &[f64], y: &[f64], m: &[f64], i: usize, x: f64) -> Jet {
    let h = t[i + 1] - t[i];
    let s = (x - t[i]) / h;
    let (y0, y1, m0, m1) = (y[i], y[i + 1], m[i] * h, m[i + 1] * h);
    let s2 = s * s;
    let s3 = s2 * s;
    let v = (2.0 * s3 - 3.0 * s2 + 1.0) * y0 + (s3 - 2.0 * s2 + s) * m0 + (3.0 * s2 - 2.0 * s3) * y1 + (s3 - s2) * m1;
    let d = (6.0 * s2 - 6.0 * s) * (y0 - y1) + (3.0 * s2 - 4.0 * s + 1.0) * m0 + (3.0 * s2 - 2.0 * s) * m1;
    let dd = (12.0 * s - 6.0) * (y0 - y1) + (6.0 * s - 4.0) * m0 + (6.0 * s - 2.0) * m1;
    Jet::new(v, d / h, dd / (h * h))
}

/// Smallest and largest value of the cubic spline on interval `i` (end values and the interior
/// stationary points, from the quadratic first derivative in `b = (x − t_i)/h`:
/// `y' = (h/2)(M_{i+1} − M_i) b² + h M_i b + Δ − h (2M_i + M_{i+1})/6`). Non-finite when the
/// spline's arithmetic overflows on the interval (the midpoint is always evaluated).
pub(crate) fn cubic_range(t: &[f64], y: &[f64], m: &[f64], i: usize) -> (f64, f64) {
    let h = t[i + 1] - t[i];
    let (mi, mj) = (m[i], m[i + 1]);
    let qa = 0.5 * h * (mj - mi);
    let qb = h * mi;
    let qc = (y[i + 1] - y[i]) / h - h * (2.0 * mi + mj) / 6.0;
    let mut bs = vec![0.5];
    if qa.abs() > 1e-300 {
        let disc = qb * qb - 4.0 * qa * qc;
        if disc >= 0.0 {
            let r = disc.sqrt();
            bs.extend([(-qb + r) / (2.0 * qa), (-qb - r) / (2.0 * qa)]);
        }
    } else if qb != 0.0 {
        bs.push(-qc / qb);
    }
    let (mut lo, mut hi) = (y[i].min(y[i + 1]), y[i].max(y[i + 1]));
    for b in bs {
        if (b > 0.0 && b < 1.0) || b == 0.5 {
            let v = cubic_eval(t, y, m, i, t[i] + b * h).v;
            if !v.is_finite() {
                return (f64::NAN, f64::NAN);
            }
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    (lo, hi)
}

/// Smallest and largest value of the quintic Hermite on interval `i`: the end values, and the
/// stationary points located by sign changes of the derivative on 64 sub-intervals and refined
/// by bisection (a pair of stationary points closer than 1/64 of the interval is a dip whose
/// depth is at most the sub-interval times the largest slope there, below the tolerances this
/// range is compared with for the smooth programmes a table law describes).
pub(crate) fn quintic_range(t: &[f64], p: &[f64], v: &[f64], acc: &[f64], i: usize) -> (f64, f64) {
    const SUB: usize = 64;
    let h = t[i + 1] - t[i];
    let at = |s: f64| quintic_eval(t, p, v, acc, i, t[i] + s * h);
    let (mut lo, mut hi) = (p[i].min(p[i + 1]), p[i].max(p[i + 1]));
    let mut prev = (0.0, at(0.0).d);
    for k in 1..=SUB {
        let s = k as f64 / SUB as f64;
        let j = at(s);
        if !(j.v.is_finite() && j.d.is_finite()) {
            return (f64::NAN, f64::NAN);
        }
        lo = lo.min(j.v);
        hi = hi.max(j.v);
        if prev.1 * j.d < 0.0 {
            let (mut a, mut b, da) = (prev.0, s, prev.1);
            for _ in 0..60 {
                let c = 0.5 * (a + b);
                if at(c).d * da > 0.0 {
                    a = c;
                } else {
                    b = c;
                }
            }
            let e = at(0.5 * (a + b)).v;
            lo = lo.min(e);
            hi = hi.max(e);
        }
        prev = (s, j.d);
    }
    (lo, hi)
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
