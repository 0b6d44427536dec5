//! Ring antenna unwound from a tape drum (docs/model.md, "The ring-antenna deployer").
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

use super::BuildCtx;
use crate::error::{fmt_val, CoreError};
use crate::keys::KeyType::*;
use crate::keys::{k, KeyDoc, MAX_LENGTH_M};
use crate::mass::law::{self, DrumLaw, Law, LawShape, LawSpec, RampLaw, RampShape, RAMP_SHAPES};
use crate::mass::sketch::{self, Primitive, Role};
use crate::mass::tape::{self, hollow_cylinder_moments, paid_out, TapeSpiral};
use crate::mass::{CarriedBody, DeploymentState, MassProps, MassPropsProvider};
use crate::math::{Jet, Jet1};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};

/// Physical parameters of the tape, ring and drum: also the `[antenna]` table of a scenario
/// (the same struct, so the scenario and the provider cannot drift apart).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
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

/// The spiral functions moved to [`crate::mass::tape`]; re-exported here for existing callers.
pub use crate::mass::tape::{solve_phi_a, spiral_arc_length, spiral_arc_length_sq};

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
    /// The programme of the drum angle (ψ = law.coordinate(t, Ψ)); read it through
    /// [`CarriedBody::law`], change it by building a new ring ([`RingAntenna::with_law`]).
    pub(crate) law: Law,
    /// The three-phase law with Ψ bound, when `law` is one: the drum angle then costs no
    /// dispatch (the same arithmetic as `law.coordinate(t, Ψ)`).
    drum: Option<DrumLaw>,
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
        let length = TAU * params.ring_radius_m;
        let sp = TapeSpiral::new(params.tape_thickness_m, params.drum_core_radius_m, length)?;
        let (kappa, phi_b, phi_a) = (sp.kappa_m, sp.phi_b_rad, sp.phi_a_rad);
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
            f_a_m: sp.f_a_m,
            total_turn_rad: total_turn,
            drum: match &law {
                Law::Ramp(r) => Some(r.drum(total_turn)),
                _ => None,
            },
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
        let psi = match &self.drum {
            Some(d) => d.psi(t_s),
            None => self.law.coordinate(t_s, self.total_turn_rad),
        };
        self.state_from_psi(psi)
    }

    /// Ring quantities for a given drum-angle jet `(ψ, ψ̇, ψ̈)`.
    #[inline]
    pub fn state_from_psi(&self, psi: Jet) -> RingState {
        let kappa = self.kappa_m;
        let mu = self.params.tape_linear_density_kg_m;
        let phi_e = self.phi_a_rad - TAU - psi.v;
        let (s, rl) = paid_out(kappa, self.f_a_m, phi_e, psi);
        let rk = s * (1.0 / TAU);
        let m_ring = s * mu;
        let m_drum = Jet::c(mu * self.tape_length_m) - m_ring;
        let axr = rk - rl + self.params.drum_center_m.x;
        RingState { psi, phi_e_rad: phi_e, s, rk, rl, m_ring, m_drum, axr }
    }

    /// Mass properties of the tape for a given ring state.
    #[inline(always)]
    pub fn props_from_state(&self, st: &RingState) -> MassProps {
        let p = &self.params;
        let (ax, ay, az) = (p.drum_center_m.x, p.drum_center_m.y, p.drum_center_m.z);
        let (r0, b, delta) = (p.drum_core_radius_m, p.tape_width_m, p.tape_thickness_m);
        // Inertia needs first derivatives only; the first moment and K_r need second ones.
        let (md, mk, rl, rk, axr) =
            (Jet1::from(st.m_drum), Jet1::from(st.m_ring), Jet1::from(st.rl), Jet1::from(st.rk), Jet1::from(st.axr));
        // Hollow cylinder (drum tape) about its centre: transverse and axial moments per unit mass.
        let (cyl_t, cyl_a) = hollow_cylinder_moments(rl, r0, b);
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
    /// The drum (axis y, radius the current outer winding r_L) and the ring (radius r_k in the
    /// x–z plane at the drum's y, tangent inside to the outer winding at A = D − r_L x̂).
    fn sketch(&self, t_s: f64) -> Vec<Primitive> {
        let st = self.state(t_s);
        let d = self.params.drum_center_m;
        let (rl, rk) = (st.rl.v, st.rk.v);
        let centre = Vector3::new(d.x - rl + rk, d.y, d.z);
        vec![
            Primitive::mesh(
                "drum (tape still wound)",
                Role::Drum,
                true,
                sketch::drum(&d, &Vector3::y(), rl, self.params.tape_width_m),
            ),
            Primitive::new(
                "ring (deployed tape)",
                Role::Line,
                5.0,
                false,
                sketch::circle(&centre, &Vector3::x(), &Vector3::z(), rk),
            ),
        ]
    }
}

// ---- the scenario side: `kind = "ring"` and the `[antenna]` + `[deployment]` shorthand -----

/// What the kind is called in titles ("a ring antenna deployment").
pub const TITLE: &str = "ring antenna";

/// `kind = "ring"`: the paper's ring antenna, its drum axis along B's y axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RingSpec {
    /// Unique body name.
    pub name: String,
    /// Tape mass per length μ [kg/m].
    pub tape_linear_density_kg_m: f64,
    /// Tape thickness δ [m].
    pub tape_thickness_m: f64,
    /// Tape width b (drum length along y) [m].
    pub tape_width_m: f64,
    /// Deployed ring radius R_k [m].
    pub ring_radius_m: f64,
    /// Empty drum core radius r0 [m].
    pub drum_core_radius_m: f64,
    /// Drum's own moment about its axis J_d [kg m²].
    pub drum_inertia_kgm2: f64,
    /// Drum centre D in B about C1 [m].
    pub drum_center_m: [f64; 3],
    /// Programme of the drum angle.
    pub law: LawSpec,
}

/// `[deployment]`: timing of the drum-angle programme of the `[antenna]` shorthand.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeploymentSpec {
    /// t0 [s].
    pub start_s: f64,
    /// T [s].
    pub duration_s: f64,
    /// τ [s].
    pub ramp_s: f64,
    /// Ramp shape (`"septic"` | `"cycloidal"`).
    #[serde(default)]
    pub ramp_shape: RampShape,
}

/// The ring's own key.
const OWN_KEYS: &[KeyDoc] = &[k("bodies.*.ring_radius_m", Float, "m", "radius of the deployed ring")
    .gt(0.0)
    .le(MAX_LENGTH_M)
    .extra("> the drum's outer winding radius at start")
    .req()];

/// The ring's schema rows.
pub const KEYS: &[&[KeyDoc]] = &[tape::KEYS, OWN_KEYS, law::KEYS];

/// The rows of the `[antenna]` + `[deployment]` shorthand (top-level keys of the table).
pub const SHORTHAND_KEYS: &[KeyDoc] = &[
    k("antenna.tape_linear_density_kg_m", Float, "kg/m", "tape mass per length").gt(0.0).le(1e3),
    k("antenna.tape_thickness_m", Float, "m", "tape thickness").gt(0.0).extra("< antenna.drum_core_radius_m"),
    k("antenna.tape_width_m", Float, "m", "tape width (drum length)").gt(0.0).le(MAX_LENGTH_M),
    k("antenna.ring_radius_m", Float, "m", "radius of the deployed ring")
        .gt(0.0)
        .le(MAX_LENGTH_M)
        .extra("> the drum's outer winding radius at start"),
    k("antenna.drum_core_radius_m", Float, "m", "radius of the empty drum core").gt(0.0).le(MAX_LENGTH_M),
    k("antenna.drum_inertia_kgm2", Float, "kg m^2", "drum's own moment about its axis (feeds its spin momentum only)")
        .ge(0.0)
        .le(1e12),
    k("antenna.drum_center_m", Vec3, "m", "drum centre D in B axes (drum axis along y)"),
    k("deployment.start_s", Float, "s", "start time of the unwinding").ge(0.0),
    k("deployment.duration_s", Float, "s", "duration of the unwinding").gt(0.0),
    k("deployment.ramp_s", Float, "s", "opening and closing ramp time").gt(0.0).extra("<= deployment.duration_s/2"),
    k("deployment.ramp_shape", Enum, "", "ramp law of the drum speed").choices(RAMP_SHAPES),
];

/// The groups the shorthand's checks look their rows up in.
pub const SHORTHAND_GROUPS: &[&[KeyDoc]] = &[SHORTHAND_KEYS];

/// The shorthand as the ring body it stands for: `bodies[0] = ring "antenna"`.
pub fn desugar(a: &RingAntennaParams, d: &DeploymentSpec) -> RingSpec {
    RingSpec {
        name: "antenna".into(),
        tape_linear_density_kg_m: a.tape_linear_density_kg_m,
        tape_thickness_m: a.tape_thickness_m,
        tape_width_m: a.tape_width_m,
        ring_radius_m: a.ring_radius_m,
        drum_core_radius_m: a.drum_core_radius_m,
        drum_inertia_kgm2: a.drum_inertia_kgm2,
        drum_center_m: [a.drum_center_m.x, a.drum_center_m.y, a.drum_center_m.z],
        law: LawSpec {
            start_s: d.start_s,
            duration_s: Some(d.duration_s),
            ramp_s: Some(d.ramp_s),
            shape: match d.ramp_shape {
                RampShape::Septic => LawShape::Septic,
                RampShape::Cycloidal => LawShape::Cycloidal,
            },
            file: None,
            knots: None,
        },
    }
}

/// Check every rule of a ring and build it.
pub fn build(s: &RingSpec, b: &BuildCtx) -> Result<RingAntenna, CoreError> {
    let c = &b.ctx;
    tape::check_tape(
        c,
        s.tape_linear_density_kg_m,
        s.tape_thickness_m,
        s.tape_width_m,
        s.drum_core_radius_m,
        s.drum_inertia_kgm2,
        &s.drum_center_m,
    )?;
    c.f("ring_radius_m", s.ring_radius_m)?;
    let law = law::build_law(c, &s.law, b.base_dir)?;
    let params = RingAntennaParams {
        tape_linear_density_kg_m: s.tape_linear_density_kg_m,
        tape_thickness_m: s.tape_thickness_m,
        tape_width_m: s.tape_width_m,
        ring_radius_m: s.ring_radius_m,
        drum_core_radius_m: s.drum_core_radius_m,
        drum_inertia_kgm2: s.drum_inertia_kgm2,
        drum_center_m: Vector3::from(s.drum_center_m),
    };
    build_ring(params, law, &c.shown("ring_radius_m"))
}

/// Build a ring with the spiral solvability checks; `rk_key` names the radius in messages.
pub fn build_ring(params: RingAntennaParams, law: Law, rk_key: &str) -> Result<RingAntenna, CoreError> {
    let rk = params.ring_radius_m;
    let bad = |problem: String, allowed: String| CoreError::config(rk_key, fmt_val(rk), problem, allowed);
    // The outer winding radius first: it is the binding condition for small rings.
    if let Ok(sp) = TapeSpiral::new(params.tape_thickness_m, params.drum_core_radius_m, std::f64::consts::TAU * rk) {
        let r_out = sp.kappa_m * sp.phi_a_rad;
        if r_out.is_finite() && !(rk > r_out) {
            return Err(bad(
                format!(
                    "is not larger than the drum's outer winding radius at start ({r_out:.6} m for {:.6} m of tape)",
                    std::f64::consts::TAU * rk
                ),
                format!("ring_radius_m > {r_out:.6} m"),
            ));
        }
    }
    let ring = RingAntenna::with_law(params, law).map_err(|e| match e {
        CoreError::Config { problem, allowed, .. } => bad(problem, allowed),
        other => other,
    })?;
    let r_out = ring.kappa_m * ring.phi_a_rad;
    if !r_out.is_finite() {
        return Err(bad(
            "puts the stowed tape beyond double precision".into(),
            "a ring and a drum of physical size".into(),
        ));
    }
    if !(rk > r_out) {
        return Err(bad(
            format!(
                "is not larger than the drum's outer winding radius at start ({r_out:.6} m for {:.6} m of tape)",
                ring.tape_length_m
            ),
            format!("ring_radius_m > {r_out:.6} m"),
        ));
    }
    Ok(ring)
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

    /// The derived numbers of docs/model.md, "The paper's numerical example".
    #[test]
    fn paper_geometry_matches_model_notes() {
        let r = paper_ring();
        assert!((r.phi_b_rad - 628.3185).abs() < 1e-4);
        assert!((r.phi_a_rad - r.phi_b_rad - 365.14).abs() < 0.01, "Phi = {}", r.phi_a_rad - r.phi_b_rad);
        assert!((r.total_turn_rad - 358.857).abs() < 0.01);
        let Law::Ramp(l) = &r.law else { panic!("ramp law expected") };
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

    /// The ring's numbers are promised bit-for-bit across refactors (0.1 output): `mass_props`
    /// of the paper ring at 11 times, every field as its exact IEEE bit pattern, recorded before
    /// the spiral and hollow-cylinder code moved to `mass/tape.rs` (and checked then at 2000 times).
    #[test]
    fn paper_ring_mass_props_are_bit_identical_to_recorded_patterns() {
        #[rustfmt::skip]
        const RECORDED: [(f64, [u64; 34]); 11] = [
        (-5.0, [0x402be5b8416027cf, 0x402be5deaee6903c, 0x40065160344ceca6, 0x40065160344ceca6, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x3ff9b648d035cfcb, 0xc006517ef2520cfe, 0xc006517ef2520cfe, 0xc006517ef2520cfe, 0x402ef79bf04fca3e, 0xbfe1dab35d0a56eb, 0xc006517ef2520cfe, 0xbfe1dab35d0a56eb, 0x402dff230a79dcdc, 0x0000000000000000, 0x8000000000000000, 0x8000000000000000, 0x8000000000000000, 0x0000000000000000, 0x0000000000000000, 0x8000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, ]),
        (0.0, [0x402be5b8416027cf, 0x402be5deaee6903c, 0x40065160344ceca6, 0x40065160344ceca6, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x3ff9b648d035cfcb, 0xc006517ef2520cfe, 0xc006517ef2520cfe, 0xc006517ef2520cfe, 0x402ef79bf04fca3e, 0xbfe1dab35d0a56eb, 0xc006517ef2520cfe, 0xbfe1dab35d0a56eb, 0x402dff230a79dcdc, 0x0000000000000000, 0x8000000000000000, 0x8000000000000000, 0x8000000000000000, 0x0000000000000000, 0x0000000000000000, 0x8000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, ]),
        (12.5, [0x402be5b8416027cf, 0x402be82349023ccf, 0x40065160344ceca6, 0x40065160344ceca6, 0x3f5ac64360ab0354, 0x0000000000000000, 0x0000000000000000, 0x3f3f2666fcc92008, 0x0000000000000000, 0x0000000000000000, 0x3ff9bc18e6f091e7, 0xc006534f6d9b63d9, 0xc006534f6d9b63d9, 0xc006534f6d9b63d9, 0x402efda2aaa333a2, 0xbfe1dab35d0a56eb, 0xc006534f6d9b63d9, 0xbfe1dab35d0a56eb, 0x402e046fc1f5edfc, 0x3f4185a254073227, 0xbf356b691a226910, 0xbf356b691a226910, 0xbf356b691a226910, 0x3f71f82f2b5dcdd0, 0x0000000000000000, 0xbf356b691a226910, 0x0000000000000000, 0x3f6f8ef5c1b9cf10, 0x0000000000000000, 0x3fb947d56ae23542, 0xbf356b691a226912, 0x0000000000000000, 0x3f9a76fb2665ca88, 0xbf18eb8597074cd4, ]),
        (37.3, [0x402be5b8416027cf, 0x402de8732b285538, 0x40065160344ceca6, 0x40065160344ceca6, 0x3fc062fff3f95c92, 0x0000000000000000, 0x0000000000000000, 0x3f855b192c2db13c, 0x0000000000000000, 0x0000000000000000, 0x4002eee225f7b1ef, 0xc007ed28ef537761, 0xc007ed28ef537761, 0xc007ed28ef537761, 0x4033ea25b302eb67, 0xbfe1dab35d0a56eb, 0xc007ed28ef537761, 0xbfe1dab35d0a56eb, 0x4032ab71885c5b75, 0x3fc08e4fd9962acd, 0xbf9a37ffecc22db7, 0xbf9a37ffecc22db7, 0xbf9a37ffecc22db7, 0x3fe642132e1a28f8, 0x0000000000000000, 0xbf9a37ffecc22db7, 0x0000000000000000, 0x3fe21e7f37b49e45, 0x0000000000000000, 0x3ff77c819c172d9e, 0xbf9a37ffecc22db8, 0x0000000000000000, 0x3fab7d9217c7934d, 0xbf6115adbcf15a96, ]),
        (50.0, [0x402be5b8416027cf, 0x4031605cc2c962b5, 0x40065160344ceca6, 0x40065160344ceca6, 0x3fcfd42abc38db68, 0x0000000000000000, 0x0000000000000000, 0x3f819513c47b7cfc, 0x0000000000000000, 0x0000000000000000, 0x4016ba87f605727d, 0xc00bcd6137a89def, 0xc00bcd6137a89def, 0xc00bcd6137a89def, 0x4042491fe54ccb26, 0xbfe1dab35d0a56eb, 0xc00bcd6137a89def, 0xbfe1dab35d0a56eb, 0x40400162f3984ffd, 0x3fda75a4046ff782, 0xbfa976889693e2bb, 0xbfa976889693e2bb, 0xbfa976889693e2bb, 0x400008700c328f38, 0x0000000000000000, 0xbfa976889693e2bb, 0x0000000000000000, 0x3ff9737717492090, 0x0000000000000000, 0x4000935abf30fcc7, 0xbfa976889693e2ba, 0x0000000000000000, 0x3fa99bd81dcd13fb, 0xbf5c21b93a5f2e60, ]),
        (101.7, [0x402be5b8416027cf, 0x4044657e44aa5496, 0x40065160344ceca6, 0x40065160344ceca6, 0x3fe479fcdfd5be16, 0x0000000000000000, 0x0000000000000000, 0x3f7aeffeef939f76, 0x0000000000000000, 0x0000000000000000, 0x4053d5b1946d6993, 0xc0205131d08843ab, 0xc0205131d08843ab, 0xc0205131d08843ab, 0x4076d2ac118a7a68, 0xbfe1dab35d0a56eb, 0xc0205131d08843ab, 0xbfe1dab35d0a56eb, 0x4071ef322e10a666, 0x40059f7b457158cd, 0xbfc061971977cb45, 0xbfc061971977cb45, 0xbfc061971977cb45, 0x402785068c124900, 0x0000000000000000, 0xbfc061971977cb45, 0x0000000000000000, 0x40221d27bab5f2cd, 0x0000000000000000, 0x401a380d3b1ecf17, 0xbfc061971977cb46, 0x0000000000000000, 0x3fbdd125922df2f5, 0xbf558ccbf2dc7f91, ]),
        (199.9, [0x402be5b8416027cf, 0x40603621b0599624, 0x40065160344ceca6, 0x40065160344ceca6, 0x3ff1d9500d1a6db6, 0x0000000000000000, 0x0000000000000000, 0x3f6a4965f4c80ffa, 0x0000000000000000, 0x0000000000000000, 0x4084dc0b01cc543d, 0xc039f035e6f5bd08, 0xc039f035e6f5bd08, 0xc039f035e6f5bd08, 0x40a6511de66dd767, 0xbfe1dab35d0a56eb, 0xc039f035e6f5bd08, 0xbfe1dab35d0a56eb, 0x40a11c59762ef324, 0x4022faa2cb039418, 0xbfcc8ee67b5d7c57, 0xbfcc8ee67b5d7c57, 0xbfcc8ee67b5d7c57, 0x4043e320b5b4efb7, 0x0000000000000000, 0xbfcc8ee67b5d7c57, 0x0000000000000000, 0x403e48f005e81562, 0x0000000000000000, 0x403459e35cfb4bf7, 0xbfcc8ee67b5d7c56, 0x0000000000000000, 0x3fc2c79e5fcdcc69, 0xbf450784c3d33ffd, ]),
        (250.0, [0x402be5b8416027cf, 0x40679ef7ea4d53ff, 0x40065160344ceca6, 0x40065160344ceca6, 0x3ff3d0115b12f38e, 0x0000000000000000, 0x0000000000000000, 0x3f5c1f9e738e693e, 0x0000000000000000, 0x0000000000000000, 0x4093370960e48d22, 0xc042e59321d77666, 0xc042e59321d77666, 0xc042e59321d77666, 0x40b4547ab0229e11, 0xbfe1dab35d0a56eb, 0xc042e59321d77666, 0xbfe1dab35d0a56eb, 0x40af0faf0007265c, 0x4029c0a37be69b41, 0xbfcfb34ef81e527d, 0xbfcfb34ef81e527d, 0xbfcfb34ef81e527d, 0x404acf69233c2dff, 0x0000000000000000, 0xbfcfb34ef81e527d, 0x0000000000000000, 0x40445f404442872e, 0x0000000000000000, 0x403b4c694cdad038, 0xbfcfb34ef81e527d, 0x0000000000000000, 0x3fc0560f2aef3134, 0xbf367fb1f60b8767, ]),
        (271.3, [0x402be5b8416027cf, 0x406aaa6701d2d326, 0x40065160344ceca6, 0x40065160344ceca6, 0x3feaae324f174dca, 0x0000000000000000, 0x0000000000000000, 0xbfaa483ab4d1ad6b, 0x0000000000000000, 0x0000000000000000, 0x40974da7ad227b10, 0xc045551f34a8a8ec, 0xc045551f34a8a8ec, 0xc045551f34a8a8ec, 0x40b8951a4f3efb5c, 0xbfe1dab35d0a56eb, 0xc045551f34a8a8ec, 0xbfe1dab35d0a56eb, 0x40b2c2cf8c1074fe, 0x402279679ea1a967, 0xbfc558283f45d7d5, 0xbfc558283f45d7d5, 0xbfc558283f45d7d5, 0x4043332f4e6b529b, 0x0000000000000000, 0xbfc558283f45d7d5, 0x0000000000000000, 0x403d29aacd85d082, 0x0000000000000000, 0x4033885f5f753003, 0xbfc558283f45d7d5, 0x0000000000000000, 0xbff2a10c0c8b003f, 0x3f8506955d748abd, ]),
        (300.0, [0x402be5b8416027cf, 0x406b8c72c08ef445, 0x40065160344ceca6, 0x40065160344ceca6, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x4098896099e95f78, 0xc04609f566d8c36b, 0xc04609f566d8c36b, 0xc04609f566d8c36b, 0x40b9dd27c4b977a9, 0xbfe1dab35d0a56eb, 0xc04609f566d8c36b, 0xbfe1dab35d0a56eb, 0x40b3bbeec6593831, 0x0000000000000000, 0x8000000000000000, 0x8000000000000000, 0x8000000000000000, 0x0000000000000000, 0x0000000000000000, 0x8000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, ]),
        (310.0, [0x402be5b8416027cf, 0x406b8c72c08ef445, 0x40065160344ceca6, 0x40065160344ceca6, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x4098896099e95f78, 0xc04609f566d8c36b, 0xc04609f566d8c36b, 0xc04609f566d8c36b, 0x40b9dd27c4b977a9, 0xbfe1dab35d0a56eb, 0xc04609f566d8c36b, 0xbfe1dab35d0a56eb, 0x40b3bbeec6593831, 0x0000000000000000, 0x8000000000000000, 0x8000000000000000, 0x8000000000000000, 0x0000000000000000, 0x0000000000000000, 0x8000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, 0x0000000000000000, ]),
        ];
        let r = paper_ring();
        for (t, want) in RECORDED {
            let p = r.mass_props(t);
            let mut got = vec![p.mass_kg];
            got.extend(p.first_moment_kgm.iter());
            got.extend(p.first_moment_dot_kgm_s.iter());
            got.extend(p.first_moment_ddot_kgm_s2.iter());
            got.extend(p.inertia_kgm2.iter());
            got.extend(p.inertia_dot_kgm2_s.iter());
            got.extend(p.h_rel_kgm2_s.iter());
            got.extend(p.h_rel_dot_kgm2_s2.iter());
            let got: Vec<u64> = got.iter().map(|x| x.to_bits()).collect();
            assert_eq!(got, want.to_vec(), "ring mass_props bits changed at t = {t}");
        }
    }
}
