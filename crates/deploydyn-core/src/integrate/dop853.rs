//! TEMPORARY STUB (replaced by the real DOP853 implementation).
use super::{OdeSystem, SolveError, SolveStats};
/// Options.
#[derive(Debug, Clone, Copy)]
#[allow(missing_docs)]
pub struct Dop853Options { pub rtol: f64, pub atol: f64, pub h_init: f64, pub h_max: f64, pub h_min: f64, pub max_steps: u64 }
/// Stub.
pub fn dop853<const N: usize, S, F>(_sys: &mut S, _y0: [f64; N], _t: &[f64], _b: &[f64], _o: &Dop853Options, _f: F) -> Result<SolveStats, SolveError<S::Error>>
where S: OdeSystem<N>, F: FnMut(f64, &[f64; N]) -> Result<(), S::Error> {
    Err(SolveError::BadInput { reason: "stub".into() })
}
