//! # deploydyn-core
//!
//! Attitude motion about the centre of mass of a spacecraft whose stabilisation is off while a
//! carried body changes its geometry by a prescribed programme (reference case: a ring antenna
//! unwound from a tape drum; Zakrzhevskii, Tkachenko & Khoroshilov, *Space Science and
//! Technology* 15(6), 2009). Pure Rust: no Python in the dependency tree.
//!
//! ## Conventions (the one convention block; `docs/model.md` repeats it)
//!
//! * **Units**: SI throughout (m, kg, s, rad, N m); degrees only at the scenario boundary, in keys
//!   ending `_deg`. Names carry units and frames: `omega_rad_s`, `inertia_kgm2`, `dcm_no`.
//! * **Frames**: N inertial (X to the vernal equinox, Z to the pole; EME2000-like). O orbital,
//!   origin at the system centre of mass C: x along the orbital velocity, y along the orbit
//!   normal, z = x × y to the zenith; O turns at `ω_o ŷ_O` on a circular orbit. B carrier body
//!   axes, origin C1 = carrier centre of mass (bus + drum, without tape).
//! * **Quaternion** `Λ = (λ0, λ1, λ2, λ3)`: scalar first, Hamilton product, the rotation taking the
//!   O axes into the B axes, so `v_O = R(Λ) v_B` ([`math::dcm_from_quat`]). The state keeps Λ
//!   continuous (no sign flips). `dcm_no` maps O components to N: `v_N = dcm_no v_O`.
//! * **Kinematics**: `2Λ̇ = Λ ∘ ω̃ + k Λ (1 − |Λ|²)`, `ω̃ = ω − ω_O^B`, ω the absolute angular
//!   velocity of B in B axes.
//! * **Krylov angles** (roll φ about x, pitch ϑ about y, yaw ψ about z): `Λ = M ∘ N ∘ P`,
//!   `R = Ry(ϑ) Rx(φ) Rz(ψ)`; pitch first, so a full turn about y has no gimbal lock. The drum
//!   angle is `psi_drum`/`psi_rad`, not the yaw.
//! * **Inertia tensors**: off-diagonal entries are tensor entries `−Σ m x y` (not products of
//!   inertia). Time derivatives of mass properties are taken in B.
//! * **Equations of motion** about C in B axes:
//!   `Θ^C ω̇ + Θ̇^C ω + ω × (Θ^C ω + K_r^C) + K̇_r^C = m^C`, with `Θ^C`, `K_r^C` aggregated from the
//!   carrier and every carried body ([`mass::SystemProps::aggregate`]).
//!
//! ## Layout
//! The modules form layers; none imports one above it (checked by `tests/module_graph.rs`):
//! [`error`] (errors, value formatters) → [`keys`] (the schema row type) → [`math`] (jets,
//! quaternions, Krylov angles) → [`mass`] (mass properties and their aggregation; the body kinds,
//! one file each, in [`mass::kinds`], with their scenario structs, schema rows, rules, providers
//! and drawings) → [`columns`] (the output column names) → [`schema`] (the table of every key) → [`orbit`] → [`torque`] (torque terms,
//! gravity gradient, Jacobi integral) → [`dynamics`] (equations of motion); [`integrate`] knows
//! only [`integrate::OdeSystem`]; [`scenario`] (the scenario, its checks) and [`sim`] (the run,
//! its observer, summary and batches) wire them together.

#![warn(missing_docs)]
// `!(x > 0.0)` is how we reject NaN together with out-of-range values; keep it readable.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod columns;
pub mod dynamics;
pub mod error;
pub mod integrate;
pub mod keys;
pub mod mass;
pub mod math;
pub mod orbit;
pub mod scenario;
pub mod schema;
pub mod sim;
#[cfg(target_arch = "x86_64")]
mod simd;
pub mod torque;

pub use error::CoreError;
pub use scenario::ScenarioSpec;
pub use sim::{run, run_batch, RunOutput, RunStatus, Summary, COLUMNS};

/// Crate version.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
