//! Classical fixed-step Runge–Kutta method of order 4.
//!
//! Each output interval `[t_i, t_{i+1}]` is divided into `n_i = ceil((t_{i+1} - t_i)/h)` equal
//! steps (so the requested step is an upper bound and every output time is hit exactly). Stage
//! times are computed as `t_i + k h_i` (no accumulated round-off in t).

use super::{all_finite, check_output_times, OdeSystem, SolveError, SolveStats};

/// Relative slack when deciding how many steps of size `h` fit into an output interval, so that
/// 0.1 / 0.001 gives 100 steps and not 101 because of round-off.
const STEP_COUNT_SLACK: f64 = 1e-9;

/// Number of RK4 steps needed to cover `span` with steps no longer than `h`.
pub fn steps_for_interval(span: f64, h: f64) -> u64 {
    let r = span / h;
    let n = (r * (1.0 - STEP_COUNT_SLACK)).ceil();
    (n.max(1.0)) as u64
}

/// Integrate `sys` from `output_times[0]` through every output time with fixed steps of at most
/// `h`, calling `on_output(t, y)` at each output time (including the first).
#[inline(always)] // so that a caller compiled with more target features gets the loop too
pub fn rk4<const N: usize, S, F>(
    sys: &mut S,
    y0: [f64; N],
    h: f64,
    output_times: &[f64],
    mut on_output: F,
) -> Result<SolveStats, SolveError<S::Error>>
where
    S: OdeSystem<N>,
    F: FnMut(f64, &[f64; N]) -> Result<(), S::Error>,
{
    if !(h > 0.0 && h.is_finite()) {
        return Err(SolveError::BadInput { reason: format!("step h = {h} must be > 0") });
    }
    let t0 = *output_times.first().ok_or(SolveError::BadInput { reason: "no output times".into() })?;
    check_output_times(t0, output_times)?;
    let mut stats = SolveStats::default();
    let mut y = y0;
    if !all_finite(&y) {
        return Err(SolveError::NonFinite { t: t0 });
    }
    on_output(t0, &y).map_err(|source| SolveError::Output { t: t0, source })?;
    let (mut k1, mut k2, mut k3, mut k4) = ([0.0; N], [0.0; N], [0.0; N], [0.0; N]);
    let mut tmp = [0.0; N];
    for w in output_times.windows(2) {
        let (ta, tb) = (w[0], w[1]);
        let n = steps_for_interval(tb - ta, h);
        let hi = (tb - ta) / n as f64;
        for k in 0..n {
            let t = ta + k as f64 * hi;
            let tm = t + 0.5 * hi;
            let te = if k + 1 == n { tb } else { ta + (k + 1) as f64 * hi };
            let err = |source| SolveError::Rhs { t, source };
            sys.poll().map_err(err)?;
            sys.rhs(t, &y, &mut k1).map_err(err)?;
            for i in 0..N {
                tmp[i] = y[i] + 0.5 * hi * k1[i];
            }
            sys.rhs(tm, &tmp, &mut k2).map_err(err)?;
            for i in 0..N {
                tmp[i] = y[i] + 0.5 * hi * k2[i];
            }
            sys.rhs(tm, &tmp, &mut k3).map_err(err)?;
            for i in 0..N {
                tmp[i] = y[i] + hi * k3[i];
            }
            sys.rhs(te, &tmp, &mut k4).map_err(err)?;
            for i in 0..N {
                y[i] += hi / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
            }
            stats.rhs_evals += 4;
            stats.steps += 1;
            if !all_finite(&y) {
                return Err(SolveError::NonFinite { t });
            }
        }
        on_output(tb, &y).map_err(|source| SolveError::Output { t: tb, source })?;
    }
    Ok(stats)
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Decay;
    impl OdeSystem<1> for Decay {
        type Error = ();
        fn rhs(&mut self, _t: f64, y: &[f64; 1], dy: &mut [f64; 1]) -> Result<(), ()> {
            dy[0] = -y[0];
            Ok(())
        }
    }

    #[test]
    fn step_count_is_robust_to_roundoff() {
        assert_eq!(steps_for_interval(0.1, 0.001), 100);
        assert_eq!(steps_for_interval(0.3, 0.1), 3);
        assert_eq!(steps_for_interval(0.25, 0.1), 3);
    }

    #[test]
    fn rk4_is_fourth_order_on_decay() {
        let mut errs = vec![];
        for &h in &[0.1, 0.05, 0.025] {
            let mut last = 0.0;
            rk4(&mut Decay, [1.0], h, &[0.0, 1.0, 2.0], |_, y| {
                last = y[0];
                Ok(())
            })
            .unwrap();
            errs.push((last - (-2.0f64).exp()).abs());
        }
        for w in errs.windows(2) {
            let p = (w[0] / w[1]).log2();
            assert!((p - 4.0).abs() < 0.1, "observed order {p}");
        }
    }
}
