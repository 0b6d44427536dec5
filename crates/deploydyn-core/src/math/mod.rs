//! Small math kernels: second-order time jets, quaternions, Krylov angles, skew matrices.

pub mod jet;
pub mod quat;

pub use jet::{Jet, Jet1};
pub use quat::*;
