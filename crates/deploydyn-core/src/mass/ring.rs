//! Ring antenna unwound from a tape drum (MODEL-NOTES "Ring antenna deployed from a tape drum").
//!
//! Tape: linear density μ, thickness δ, width b; `κ = δ/(2π)`. The wound tape is the Archimedean
//! spiral `ρ = κφ` on a drum of core radius r0 centred at D with its axis along B's y axis; the
//! drum turns by `psi_drum` about +y. Arc length from φ = 0: `F(φ) = (κ/2)(φ√(1+φ²) + asinh φ)`.
//! `φ_B = r0/κ`; `φ_A` solves `F(φ_A) − F(φ_B) = L = 2π R_k`; total drum turn `Ψ = φ_A − φ_B − 2π`.
//! With `φ_e = φ_A − 2π − ψ`: ring tape length `s = F(φ_A) − F(φ_e)`, ring radius `r_k = s/(2π)`,
//! outer winding radius `r_L = κ φ_e`, masses `m_kl = μ s` (ring) and `m_dl = μ (L − s)` (drum).
//!
//! The wound tape is idealised as a hollow cylinder (radii r0, r_L, length b) at D; the ring is a
//! full circle of radius r_k in the B x–z plane at y = a_y, tangent inside to the outer winding at
//! `A = (a_x − r_L, a_y, a_z)`, centred at `O' = (a_x − r_L + r_k, a_y, a_z)`; its material moves
//! along the ring at `(2π − σ) ṙ_k`. All quantities are written once with [`Jet`]s of ψ, so their
//! time derivatives are exact (chain rule through ψ, ψ̇, ψ̈).
//!
//! Velocity of the centre of mass: we take `v_C = d/dt (Σ m r')/M` of the closed-form first
//! moment `m_dl D + m_kl O'` (consistent with the mass distribution we integrate), which differs
//! from the ring's material momentum `m_kl (2ṙ_k − ṙ_L)` by `μ ṡ r_L` along x: the real wound
//! spiral carries that momentum because its outer end stays at A while it turns, and we add its
//! moment about C1, `μṡ r_L (0, −a_z, a_y)`, to `K_r^{C1}` (eq. 23 omits it; docs/model.md).

use super::law::{Law, RampLaw, RampShape};
use super::{CarriedBody, DeploymentState, MassProps, MassPropsProvider};
use crate::error::CoreError;
use crate::math::{Jet, Jet1};
use nalgebra::{Matrix3, Vector3};
use std::f64::consts::{PI, TAU};

/// Physical parameters of the tape, ring and drum.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RingAntennaParams {
    /// Tape linear density μ [kg/m].
    pub tape_linear_density_kg_m: f64,
    /// Tape thickness δ [m].
    pub tape_thickness_m: f64,
    /// Tape width b [m].
    pub tape_width_m: f64,
    /// Deployed ring radius R_k [m].
    pub ring_radius_m: f64,
    /// Drum core radius r0 [m].
    pub drum_core_radius_m: f64,
    /// Drum moment of inertia about its own axis J_d [kg m²].
    pub drum_inertia_kgm2: f64,
    /// Drum centre D in B relative to C1 [m].
    pub drum_center_m: Vector3<f64>,
}

/// Timing of the deployment programme.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeploymentTiming {
    /// Start t0 [s].
    pub start_s: f64,
    /// Duration T [s].
    pub duration_s: f64,
    /// Ramp time τ [s].
    pub ramp_s: f64,
    /// Ramp shape.
    pub shape: RampShape,
}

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

/// The ring-antenna deployer: a [`MassPropsProvider`] for the tape (drum part plus ring part).
#[derive(Debug, Clone, PartialEq)]
pub struct RingAntenna {
    /// Parameters.
    pub params: RingAntennaParams,
    /// `κ = δ/(2π)` [m/rad].
    pub kappa_m: f64,
    /// Spiral angle at the core, `φ_B = r0/κ` [rad].
    pub phi_b_rad: f64,
    /// Spiral angle of the outer end of the stowed tape, `φ_A` [rad].
    pub phi_a_rad: f64,
    /// Whole tape length `L = 2π R_k` [m].
    pub tape_length_m: f64,
    /// `F(φ_A)` [m].
    f_a_m: f64,
    /// Total drum turn `Ψ = φ_A − φ_B − 2π` [rad].
    pub total_turn_rad: f64,
    /// The programme of the drum angle (ψ = law.coordinate(t, Ψ)).
    pub law: Law,
}

/// Internal ring quantities at one time, with exact derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RingState {
    /// Drum angle ψ.
    pub psi: Jet,
    /// Spiral angle of the current outer end, `φ_e` [rad].
    pub phi_e_rad: f64,
    /// Ring tape length s.
    pub s: Jet,
    /// Ring radius r_k.
    pub rk: Jet,
    /// Outer winding radius r_L.
    pub rl: Jet,
    /// Ring mass m_kl.
    pub m_ring: Jet,
    /// Mass still on the drum m_dl.
    pub m_drum: Jet,
    /// x coordinate of the ring centre, a_xr.
    pub axr: Jet,
}

impl RingAntenna {
    /// Build the deployer with the three-phase law of `timing`.
    pub fn new(params: RingAntennaParams, timing: DeploymentTiming) -> Result<Self, CoreError> {
        let law = Law::Ramp(RampLaw {
            start_s: timing.start_s,
            duration_s: timing.duration_s,
            ramp_s: timing.ramp_s,
            shape: timing.shape,
        });
        Self::with_law(params, law)
    }

    /// Build the deployer with any programme; fails on non-physical input (the full checks
    /// live in validation).
    pub fn with_law(params: RingAntennaParams, law: Law) -> Result<Self, CoreError> {
        let kappa = params.tape_thickness_m / TAU;
        let phi_b = params.drum_core_radius_m / kappa;
        let length = TAU * params.ring_radius_m;
        let phi_a = solve_phi_a(kappa, phi_b, length)?;
        let total_turn = phi_a - phi_b - TAU;
        if !(total_turn > 0.0) {
            return Err(CoreError::config(
                "antenna.ring_radius_m",
                params.ring_radius_m,
                "gives less than one turn of tape",
                "a ring longer than one winding of the drum",
            ));
        }
        Ok(RingAntenna {
            params,
            kappa_m: kappa,
            phi_b_rad: phi_b,
            phi_a_rad: phi_a,
            tape_length_m: length,
            f_a_m: spiral_arc_length(kappa, phi_a),
            total_turn_rad: total_turn,
            law,
        })
    }

    /// Total tape mass μ L [kg].
    pub fn tape_mass_kg(&self) -> f64 {
        self.params.tape_linear_density_kg_m * self.tape_length_m
    }

    /// Ring quantities at `t_s` from the drum angle law.
    #[inline]
    pub fn state(&self, t_s: f64) -> RingState {
        self.state_from_psi(self.law.coordinate(t_s, self.total_turn_rad))
    }

    /// Ring quantities for a given drum-angle jet `(ψ, ψ̇, ψ̈)`.
    #[inline]
    pub fn state_from_psi(&self, psi: Jet) -> RingState {
        let kappa = self.kappa_m;
        let mu = self.params.tape_linear_density_kg_m;
        let phi_e = self.phi_a_rad - TAU - psi.v;
        let sq = (1.0 + phi_e * phi_e).sqrt();
        let s = Jet::new(
            self.f_a_m - spiral_arc_length_sq(kappa, phi_e, sq),
            kappa * sq * psi.d,
            kappa * (sq * psi.dd - phi_e * psi.d * psi.d / sq),
        );
        let rk = s * (1.0 / TAU);
        let rl = Jet::new(kappa * phi_e, -kappa * psi.d, -kappa * psi.dd);
        let m_ring = s * mu;
        let m_drum = Jet::c(mu * self.tape_length_m) - m_ring;
        let axr = rk - rl + self.params.drum_center_m.x;
        RingState { psi, phi_e_rad: phi_e, s, rk, rl, m_ring, m_drum, axr }
    }

    /// Mass properties of the tape for a given ring state.
    pub fn props_from_state(&self, st: &RingState) -> MassProps {
        let p = &self.params;
        let (ax, ay, az) = (p.drum_center_m.x, p.drum_center_m.y, p.drum_center_m.z);
        let (r0, b, delta) = (p.drum_core_radius_m, p.tape_width_m, p.tape_thickness_m);
        // Inertia needs first derivatives only; the first moment and K_r need second ones.
        let (md, mk, rl, rk, axr) =
            (Jet1::from(st.m_drum), Jet1::from(st.m_ring), Jet1::from(st.rl), Jet1::from(st.rk), Jet1::from(st.axr));
        // Hollow cylinder (drum tape) about its centre: transverse and axial moments per unit mass.
        let cyl_t = (rl.sq() * 3.0 + (3.0 * r0 * r0 + b * b)) * (1.0 / 12.0);
        let cyl_a = (rl.sq() + r0 * r0) * 0.5;
        // Thin band (ring) about its centre.
        let ring_t = (rk.sq() * 6.0 + (1.5 * delta * delta + b * b)) * (1.0 / 12.0);
        let ring_a = rk.sq() + 0.25 * delta * delta;
        let axr2 = axr.sq();
        let ixx = md * (cyl_t + (ay * ay + az * az)) + mk * (ring_t + (ay * ay + az * az));
        let iyy = md * (cyl_a + (ax * ax + az * az)) + mk * (ring_a + axr2 + az * az);
        let izz = md * (cyl_t + (ax * ax + ay * ay)) + mk * (ring_t + axr2 + ay * ay);
        let ixy = -(md * (ax * ay) + mk * axr * ay);
        let ixz = -(md * (ax * az) + mk * axr * az);
        // The tape mass is constant, so the yz product is too.
        let m_tape = st.m_drum.v + st.m_ring.v;
        let iyz = Jet1 { v: -m_tape * ay * az, d: 0.0 };
        let sx = st.m_drum * ax + st.m_ring * st.axr;
        let (sy, sz) = (m_tape * ay, m_tape * az);
        let mat = |f: fn(&Jet1) -> f64| {
            Matrix3::new(f(&ixx), f(&ixy), f(&ixz), f(&ixy), f(&iyy), f(&iyz), f(&ixz), f(&iyz), f(&izz))
        };
        // Relative angular momentum about C1 (eq. 23, corrected) and its derivative.
        let psi = st.psi;
        let (mk, rk, rl) = (st.m_ring, st.rk, st.rl);
        let a_drum = Jet1::from(st.m_drum) * cyl_a + p.drum_inertia_kgm2;
        let bj = Jet1::from(rk) * PI + 2.0 * az;
        let ky_ring = bj.v * rk.d - az * rl.d;
        let ky_ring_dot = bj.d * rk.d + bj.v * rk.dd - az * rl.dd;
        // The wound spiral turns with its outer end held at A, so it carries the steady momentum
        // −μṡ r_L x̂ (the difference between Ṡ and the ring's material momentum); its moment
        // about C1 is D × (−μṡ r_L x̂) = μṡ r_L (0, −a_z, a_y). Eq. 23 omits it (docs/model.md).
        let spiral = mk.d * rl.v; // μ ṡ r_L
        let spiral_dot = mk.dd * rl.v + mk.d * rl.d;
        let ky = a_drum.v * psi.d + mk.v * ky_ring - az * spiral;
        let ky_dot = a_drum.d * psi.d + a_drum.v * psi.dd + mk.d * ky_ring + mk.v * ky_ring_dot - az * spiral_dot;
        let flow = 2.0 * rk.d - rl.d;
        let flow_dot = 2.0 * rk.dd - rl.dd;
        let kz = -ay * mk.v * flow + ay * spiral;
        let kz_dot = -ay * (mk.d * flow + mk.v * flow_dot) + ay * spiral_dot;
        MassProps {
            mass_kg: m_tape,
            first_moment_kgm: Vector3::new(sx.v, sy, sz),
            first_moment_dot_kgm_s: Vector3::new(sx.d, 0.0, 0.0),
            first_moment_ddot_kgm_s2: Vector3::new(sx.dd, 0.0, 0.0),
            inertia_kgm2: mat(|j| j.v),
            inertia_dot_kgm2_s: mat(|j| j.d),
            h_rel_kgm2_s: Vector3::new(0.0, ky, kz),
            h_rel_dot_kgm2_s2: Vector3::new(0.0, ky_dot, kz_dot),
        }
    }
}

impl MassPropsProvider for RingAntenna {
    #[inline]
    fn mass_props(&self, t_s: f64) -> MassProps {
        self.props_from_state(&self.state(t_s))
    }
    fn breakpoints_s(&self) -> Vec<f64> {
        self.law.breakpoints_s()
    }
    fn deployment_state(&self, t_s: f64) -> DeploymentState {
        let st = self.state(t_s);
        DeploymentState { psi_rad: st.psi.v, s_m: st.s.v, rk_m: st.rk.v }
    }
    fn static_after_s(&self) -> f64 {
        self.law.end_s()
    }
}

impl CarriedBody for RingAntenna {
    fn kind(&self) -> &'static str {
        "ring"
    }
    fn law(&self) -> Option<&Law> {
        Some(&self.law)
    }
    fn progress(&self, t_s: f64) -> f64 {
        self.law.coordinate(t_s, self.total_turn_rad).v / self.total_turn_rad
    }
    fn coordinate_name(&self) -> Option<&'static str> {
        Some("psi_rad")
    }
    fn coordinate(&self, t_s: f64) -> Jet {
        self.law.coordinate(t_s, self.total_turn_rad)
    }
    fn extra_columns(&self) -> &'static [&'static str] {
        &["rk_m", "rL_m"]
    }
    fn extra_values(&self, t_s: f64, out: &mut Vec<f64>) {
        let st = self.state(t_s);
        out.push(st.rk.v);
        out.push(st.rl.v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn paper_ring() -> RingAntenna {
        RingAntenna::new(
            RingAntennaParams {
                tape_linear_density_kg_m: 0.148,
                tape_thickness_m: 0.002,
                tape_width_m: 0.05,
                ring_radius_m: 15.0,
                drum_core_radius_m: 0.2,
                drum_inertia_kgm2: 0.01,
                drum_center_m: Vector3::new(1.0, 0.2, 0.2),
            },
            DeploymentTiming { start_s: 0.0, duration_s: 300.0, ramp_s: 50.0, shape: RampShape::Septic },
        )
        .unwrap()
    }

    /// The derived numbers quoted in MODEL-NOTES for the paper's example.
    #[test]
    fn paper_geometry_matches_model_notes() {
        let r = paper_ring();
        assert!((r.phi_b_rad - 628.3185).abs() < 1e-4);
        assert!((r.phi_a_rad - r.phi_b_rad - 365.14).abs() < 0.01, "Phi = {}", r.phi_a_rad - r.phi_b_rad);
        assert!((r.total_turn_rad - 358.857).abs() < 0.01);
        let Law::Ramp(l) = &r.law;
        assert!((l.drum(r.total_turn_rad).coast_speed_rad_s() - 1.4354).abs() < 1e-3);
        assert!((r.tape_mass_kg() - 13.95).abs() < 0.01);
        // F(φ_A) − F(φ_B) = L to round-off
        let l = spiral_arc_length(r.kappa_m, r.phi_a_rad) - spiral_arc_length(r.kappa_m, r.phi_b_rad);
        assert!((l - TAU * 15.0).abs() < 1e-10);
        // end of deployment: whole tape in the ring, r_L = r0, r_k = R_k
        let st = r.state(300.0);
        assert!((st.rk.v - 15.0).abs() < 1e-9 && (st.rl.v - 0.2).abs() < 1e-12);
    }

    /// Every exact derivative against an 8th-order central difference (relative 1e-7).
    #[test]
    fn exact_derivatives_match_high_order_finite_differences() {
        let r = paper_ring();
        let h = 2e-3;
        let w = [(1.0, 4.0 / 5.0), (2.0, -1.0 / 5.0), (3.0, 4.0 / 105.0), (4.0, -1.0 / 280.0)];
        let fd = |f: &dyn Fn(f64) -> MassProps, t: f64| {
            let mut d = MassProps::zero();
            for &(k, c) in &w {
                let (a, b) = (f(t + k * h), f(t - k * h));
                d.first_moment_kgm += (a.first_moment_kgm - b.first_moment_kgm) * (c / h);
                d.first_moment_dot_kgm_s += (a.first_moment_dot_kgm_s - b.first_moment_dot_kgm_s) * (c / h);
                d.inertia_kgm2 += (a.inertia_kgm2 - b.inertia_kgm2) * (c / h);
                d.h_rel_kgm2_s += (a.h_rel_kgm2_s - b.h_rel_kgm2_s) * (c / h);
            }
            d
        };
        let f = |t: f64| r.mass_props(t);
        for i in 0..25 {
            let t = 3.7 + 11.9 * i as f64; // avoids the breakpoints 50, 250 by > 4h
            let (p, d) = (f(t), fd(&f, t));
            let rel = |a: f64, b: f64, scale: f64| (a - b).abs() / scale.max(1e-300);
            let s_i = p.inertia_dot_kgm2_s.abs().max().max(1e-3);
            assert!((d.inertia_kgm2 - p.inertia_dot_kgm2_s).abs().max() / s_i < 1e-7, "I' at {t}");
            let s_s = p.first_moment_dot_kgm_s.norm();
            assert!((d.first_moment_kgm - p.first_moment_dot_kgm_s).norm() / s_s < 1e-7, "S' at {t}");
            let s_ss = p.first_moment_ddot_kgm_s2.norm().max(1e-6);
            assert!((d.first_moment_dot_kgm_s - p.first_moment_ddot_kgm_s2).norm() / s_ss < 1e-6, "S'' at {t}");
            let s_h = p.h_rel_dot_kgm2_s2.norm().max(1e-3);
            assert!(rel(d.h_rel_kgm2_s.y, p.h_rel_dot_kgm2_s2.y, s_h) < 1e-7, "K' at {t}");
            assert!(rel(d.h_rel_kgm2_s.z, p.h_rel_dot_kgm2_s2.z, s_h) < 1e-7, "K'z at {t}");
        }
    }
}
