//! Time integration of first-order ODE systems `y' = f(t, y)` with a fixed, small state
//! dimension `N` (stack arrays, no allocation in the stepping loop).
//!
//! The integrators know nothing about spacecraft: they see an [`OdeSystem`], a list of output
//! times, and a callback that receives the state at each output time.
//!
//! * [`rk4`] — classical fixed-step Runge–Kutta of order 4 (the paper's method).
//! * [`dop853`] — Dormand–Prince 8(5,3) with step-size control and 7th-order dense output
//!   (Hairer, Nørsett & Wanner, *Solving ODEs I*, 2nd ed., Sec. II.10).

pub mod dop853;
pub mod rk4;

/// A first-order ODE system of dimension `N`.
pub trait OdeSystem<const N: usize> {
    /// Error the right-hand side may return (for example a singular inertia tensor).
    type Error;
    /// Evaluate `dy = f(t, y)`.
    fn rhs(&mut self, t: f64, y: &[f64; N], dy: &mut [f64; N]) -> Result<(), Self::Error>;
    /// [`OdeSystem::rhs`] as the AVX2 build of the RK4 loop calls it; a system may use AVX2
    /// intrinsics here, giving the same bits as `rhs`. Default: `rhs`.
    ///
    /// # Safety
    /// Call only on a CPU with AVX2.
    #[inline(always)]
    unsafe fn rhs_avx2(&mut self, t: f64, y: &[f64; N], dy: &mut [f64; N]) -> Result<(), Self::Error> {
        self.rhs(t, y, dy)
    }
    /// Called once per step, before it: an `Err` stops the integration (for example a
    /// cancellation request). Kept out of [`OdeSystem::rhs`] so the evaluations stay lean.
    #[inline]
    fn poll(&mut self) -> Result<(), Self::Error> {
        Ok(())
    }
}

/// `S` with [`OdeSystem::rhs_avx2`] as its right-hand side: an integrator run on it uses the
/// system's AVX2 kernels (inlined when the integrator itself is compiled for AVX2, as
/// `sim::rk4_avx2` does with RK4; called out of line otherwise).
pub struct Avx2<'a, S>(&'a mut S);

impl<'a, S> Avx2<'a, S> {
    /// Wrap `sys`.
    ///
    /// # Safety
    /// Integrate with the wrapper only on a CPU with AVX2.
    pub unsafe fn new(sys: &'a mut S) -> Self {
        Avx2(sys)
    }
}

impl<const N: usize, S: OdeSystem<N>> OdeSystem<N> for Avx2<'_, S> {
    type Error = S::Error;

    #[inline(always)]
    fn rhs(&mut self, t: f64, y: &[f64; N], dy: &mut [f64; N]) -> Result<(), S::Error> {
        // SAFETY: `new`'s contract: the CPU has AVX2.
        unsafe { self.0.rhs_avx2(t, y, dy) }
    }

    #[inline(always)]
    fn poll(&mut self) -> Result<(), S::Error> {
        self.0.poll()
    }
}

/// Counters reported by every integrator.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SolveStats {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps (adaptive methods only).
    pub rejected: u64,
    /// Right-hand-side evaluations.
    pub rhs_evals: u64,
}

/// Why an integration stopped early. `t` is the last time the state was known to be good.
#[derive(Debug, Clone, PartialEq)]
#[allow(missing_docs)] // fields: `t` [s] last good time, `h` step [s], `source` the cause
pub enum SolveError<E> {
    /// The right-hand side returned an error.
    Rhs { t: f64, source: E },
    /// The output callback returned an error.
    Output { t: f64, source: E },
    /// The state or its derivative became NaN or infinite.
    NonFinite { t: f64 },
    /// The adaptive step size fell below the floor `h_min`.
    StepTooSmall { t: f64, h: f64, h_min: f64 },
    /// The step budget was exhausted.
    MaxSteps { t: f64, max_steps: u64 },
    /// Invalid integrator settings or output times.
    BadInput { reason: String },
}

impl<E: std::fmt::Display> std::fmt::Display for SolveError<E> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SolveError::Rhs { t, source } => write!(f, "right-hand side failed at t = {t} s: {source}"),
            SolveError::Output { t, source } => write!(f, "output failed at t = {t} s: {source}"),
            SolveError::NonFinite { t } => write!(f, "state became non-finite near t = {t} s"),
            SolveError::StepTooSmall { t, h, h_min } => {
                write!(f, "step size collapsed to {h:e} s (floor {h_min:e} s) at t = {t} s")
            }
            SolveError::MaxSteps { t, max_steps } => {
                write!(f, "step budget of {max_steps} steps exhausted at t = {t} s")
            }
            SolveError::BadInput { reason } => write!(f, "invalid integrator input: {reason}"),
        }
    }
}

/// Check that output times are finite, non-decreasing and start at `t0`.
pub(crate) fn check_output_times<E>(t0: f64, output_times: &[f64]) -> Result<(), SolveError<E>> {
    if output_times.is_empty() {
        return Err(SolveError::BadInput { reason: "no output times".into() });
    }
    if (output_times[0] - t0).abs() > 0.0 {
        return Err(SolveError::BadInput {
            reason: format!("first output time {} differs from t0 = {t0}", output_times[0]),
        });
    }
    for w in output_times.windows(2) {
        if !(w[1] > w[0]) || !w[1].is_finite() {
            return Err(SolveError::BadInput {
                reason: format!("output times must increase strictly ({} then {})", w[0], w[1]),
            });
        }
    }
    Ok(())
}

#[inline]
pub(crate) fn all_finite<const N: usize>(y: &[f64; N]) -> bool {
    y.iter().all(|v| v.is_finite())
}
