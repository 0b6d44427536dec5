//! The tape drum shared by every tape-fed body (ring antenna, boom): the Archimedean spiral of the
//! wound tape and the hollow-cylinder idealisation of the tape still on the drum.
//!
//! Tape of thickness δ wound on a drum core of radius r0: spiral `ρ = κφ`, `κ = δ/(2π)`, arc length
//! from φ = 0 `F(φ) = (κ/2)(φ√(1+φ²) + asinh φ)` (docs/model.md, "The ring-antenna deployer", eq. 8). The core is at
//! `φ_B = r0/κ`; a tape of length L wound on it ends at `φ_A`, `F(φ_A) − F(φ_B) = L` (eq. 9). When
//! the outer end of the wound part is at spiral angle `φ_e`, the paid-out length is
//! `s = F(φ_A) − F(φ_e)` and the outer winding radius `r_L = κ φ_e`. Each body decides how the drum
//! angle ψ maps to `φ_e` (the ring starts with one turn out, `φ_e = φ_A − 2π − ψ`; the boom with
//! none, `φ_e = φ_A − ψ`); with `dφ_e/dψ = −1` in both, [`paid_out`] gives the exact jets.

use super::ctx::Ctx;
use crate::error::{fmt_val, CoreError};
use crate::keys::KeyType::*;
use crate::keys::{k, KeyDoc, MAX_LENGTH_M};
use crate::math::{Jet, Jet1};
use std::f64::consts::TAU;

/// Spiral arc length `F(φ) = (κ/2)(φ√(1+φ²) + asinh φ)` from φ = 0 (eq. 8).
#[inline]
pub fn spiral_arc_length(kappa: f64, phi: f64) -> f64 {
    spiral_arc_length_sq(kappa, phi, (1.0 + phi * phi).sqrt())
}

/// [`spiral_arc_length`] for φ ≥ 0 given `sq = √(1+φ²)`: `asinh φ = ln(φ + √(1+φ²))`, exact in
/// floating point for φ ≥ 0 (no cancellation), saving a second square root.
#[inline]
pub fn spiral_arc_length_sq(kappa: f64, phi: f64, sq: f64) -> f64 {
    0.5 * kappa * (phi * sq + (phi + sq).ln())
}

/// Solve `F(φ) − F(φ_B) = L` for φ ≥ φ_B: Newton's method safeguarded by bisection on the bracket
/// `[φ_B, φ_B + L/κ]` (F' = κ√(1+φ²) ≥ κ makes the upper end a bound). Converges to machine precision.
pub fn solve_phi_a(kappa: f64, phi_b: f64, length: f64) -> Result<f64, CoreError> {
    let target = spiral_arc_length(kappa, phi_b) + length;
    let g = |phi: f64| spiral_arc_length(kappa, phi) - target;
    let (mut lo, mut hi) = (phi_b, phi_b + length / kappa);
    if !(g(lo) <= 0.0 && g(hi) >= 0.0) {
        return Err(CoreError::config("antenna", "", "spiral root not bracketed", "a physical tape and drum"));
    }
    // Start from the area estimate: κ(φ_A² − φ_B²)/2 ≈ L.
    let mut phi = (phi_b * phi_b + 2.0 * length / kappa).sqrt().clamp(lo, hi);
    for _ in 0..200 {
        let f = g(phi);
        if f > 0.0 {
            hi = phi;
        } else {
            lo = phi;
        }
        let fp = kappa * (1.0 + phi * phi).sqrt();
        let mut next = phi - f / fp;
        if !(next > lo && next < hi) {
            next = 0.5 * (lo + hi);
        }
        if (next - phi).abs() <= 4.0 * f64::EPSILON * phi.abs().max(1.0) {
            return Ok(next);
        }
        phi = next;
    }
    Ok(phi)
}

/// The spiral constants of a tape of length L on a drum: `κ`, `φ_B`, `φ_A`, `F(φ_A)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TapeSpiral {
    /// `κ = δ/(2π)` [m/rad].
    pub kappa_m: f64,
    /// Spiral angle at the core, `φ_B = r0/κ` [rad].
    pub phi_b_rad: f64,
    /// Spiral angle of the outer end of the fully wound tape, `φ_A` [rad].
    pub phi_a_rad: f64,
    /// `F(φ_A)` [m].
    pub f_a_m: f64,
}

impl TapeSpiral {
    /// Spiral of a tape of thickness `thickness_m` and length `length_m` on a core of radius
    /// `core_radius_m`. Fails when the root of eq. 9 cannot be bracketed (non-physical input).
    pub fn new(thickness_m: f64, core_radius_m: f64, length_m: f64) -> Result<Self, CoreError> {
        let kappa = thickness_m / TAU;
        let phi_b = core_radius_m / kappa;
        let phi_a = solve_phi_a(kappa, phi_b, length_m)?;
        Ok(TapeSpiral { kappa_m: kappa, phi_b_rad: phi_b, phi_a_rad: phi_a, f_a_m: spiral_arc_length(kappa, phi_a) })
    }
}

/// Paid-out length `s = F(φ_A) − F(φ_e)` and outer winding radius `r_L = κφ_e` as jets, for an
/// outer-end angle `phi_e` that falls as the drum angle jet `psi` rises (`dφ_e/dψ = −1`):
/// `ṡ = κ√(1+φ_e²) ψ̇`, `s̈ = κ(√(1+φ_e²) ψ̈ − φ_e ψ̇²/√(1+φ_e²))`, `ṙ_L = −κψ̇`, `r̈_L = −κψ̈`.
#[inline]
pub fn paid_out(kappa: f64, f_a: f64, phi_e: f64, psi: Jet) -> (Jet, Jet) {
    let sq = (1.0 + phi_e * phi_e).sqrt();
    let s = Jet::new(
        f_a - spiral_arc_length_sq(kappa, phi_e, sq),
        kappa * sq * psi.d,
        kappa * (sq * psi.dd - phi_e * psi.d * psi.d / sq),
    );
    let rl = Jet::new(kappa * phi_e, -kappa * psi.d, -kappa * psi.dd);
    (s, rl)
}

/// Moments of inertia per unit mass of the wound tape idealised as a hollow cylinder (radii r0
/// and `r_L`, length b) about its centre: `(transverse, axial)` =
/// `((3r_L² + 3r0² + b²)/12, (r_L² + r0²)/2)`, with their time derivatives through `r_L`.
#[inline]
pub fn hollow_cylinder_moments(rl: Jet1, r0: f64, b: f64) -> (Jet1, Jet1) {
    let transverse = (rl.sq() * 3.0 + (3.0 * r0 * r0 + b * b)) * (1.0 / 12.0);
    let axial = (rl.sq() + r0 * r0) * 0.5;
    (transverse, axial)
}

// ---- the scenario side: the tape-drum keys and rules of the ring and the boom -------------

/// The tape-drum keys shared by the ring and the boom.
pub const KEYS: &[KeyDoc] = &[
    k("bodies.*.tape_linear_density_kg_m", Float, "kg/m", "tape mass per length").gt(0.0).le(1e3).req(),
    k("bodies.*.tape_thickness_m", Float, "m", "tape thickness").gt(0.0).extra("< drum_core_radius_m").req(),
    k("bodies.*.tape_width_m", Float, "m", "tape width (drum length)").gt(0.0).le(MAX_LENGTH_M).req(),
    k("bodies.*.drum_core_radius_m", Float, "m", "radius of the empty drum core").gt(0.0).le(MAX_LENGTH_M).req(),
    k("bodies.*.drum_inertia_kgm2", Float, "kg m^2", "drum's own moment about its axis (spin momentum only)")
        .ge(0.0)
        .le(1e12)
        .req(),
    k("bodies.*.drum_center_m", Vec3, "m", "drum centre D in B axes").req(),
];

/// Validate the tape-drum keys shared by ring and boom; returns nothing, errors name the key.
#[allow(clippy::too_many_arguments)]
pub fn check_tape(c: &Ctx, mu: f64, th: f64, width: f64, r0: f64, jd: f64, d: &[f64; 3]) -> Result<(), CoreError> {
    c.f("tape_linear_density_kg_m", mu)?;
    c.f("tape_thickness_m", th)?;
    c.f("tape_width_m", width)?;
    c.f("drum_core_radius_m", r0)?;
    c.f("drum_inertia_kgm2", jd)?;
    c.vec("drum_center_m", d)?;
    check_thickness(&c.shown("tape_thickness_m"), &c.shown("drum_core_radius_m"), th, r0)
}

/// Thickness against the drum core: thinner than the core, and not so thin that the spiral
/// cannot be resolved in double precision.
pub fn check_thickness(th_key: &str, r0_key: &str, th: f64, r0: f64) -> Result<(), CoreError> {
    if !(th < r0) {
        return Err(CoreError::config(
            th_key,
            fmt_val(th),
            format!("is not thinner than {r0_key} ({})", fmt_val(r0)),
            format!("0 < tape_thickness_m < drum_core_radius_m = {} m", fmt_val(r0)),
        ));
    }
    if !(th >= MIN_THICKNESS_RATIO * r0) {
        return Err(CoreError::config(
            th_key,
            fmt_val(th),
            format!("is too thin against {r0_key} ({}) to be resolved in double precision", fmt_val(r0)),
            format!("{} x drum_core_radius_m <= tape_thickness_m < drum_core_radius_m", fmt_val(MIN_THICKNESS_RATIO)),
        ));
    }
    Ok(())
}

/// Thinnest tape, relative to the drum core radius, whose spiral is resolved in double precision.
pub const MIN_THICKNESS_RATIO: f64 = 1e-9;
