//! A straight boom formed from tape paid out of a drum (a STEM or tape gravity-gradient boom;
//! docs/model.md, "Carried bodies", boom).
//!
//! The drum (centre D, unit axis a) carries the tape wound as the ring's Archimedean spiral
//! ([`crate::mass::tape`]) in the plane ⊥ a through D and turns by ψ about +a. The boom leaves the outer
//! winding tangentially along the unit direction d ⊥ a at `A = D + r_L n`, `n = d × a` (so
//! `(n, d, a)` is right-handed and `a × n = d`: a point of the outer winding at A moves at
//! `ψ̇ r_L d`). Unlike the ring, the stowed boom has zero length: `φ_e = φ_A − ψ`, total turn
//! `Ψ = Φ = φ_A − φ_B`, paid-out length `s = F(φ_A) − F(φ_e)` (0 at ψ = 0, L at ψ = Ψ),
//! `r_L = κφ_e`. The boom occupies `A + x d`, 0 ≤ x ≤ s, with the tip mass at `A + s d`; its
//! material (and the tip) moves at `w = ṡ d + ṙ_L n`.
//!
//! Closed forms about C1 (B components), with `M_b = μs + m_tip`, `q_n = M_b r_L`,
//! `q_d = μs²/2 + m_tip s` (the boom's first moment about D is `q_n n + q_d d`) and
//! `P(D) = |D|²E − DDᵀ`:
//!
//! * wound tape (mass `m_w = μ(L − s)`), the ring's hollow cylinder (radii r0, r_L, length b) at D
//!   with its axial moment `c_a = (r_L² + r0²)/2` about a and transverse `c_t = (3r_L² + 3r0² + b²)/12`
//!   about d and n: `S_w = m_w D`, `Θ_w = m_w (c_t E + (c_a − c_t) aaᵀ + P(D))`,
//!   `K_w = (J_d + m_w c_a) ψ̇ a + μṡ r_L D × n`. The last term is the moment of the real spiral's
//!   steady momentum `μṡ r_L n` (its outer end stays at A while it turns; for the ring, n = −x, it is
//!   the ring's `μṡ r_L (0, −a_z, a_y)`).
//! * boom line and tip: `S_b = M_b D + q_n n + q_d d`,
//!   `Θ_b = M_b P(D) + 2(D·Q)E − (DQᵀ + QDᵀ) + (I_nn + I_dd)E − I_nn nnᵀ − I_dd ddᵀ − I_nd (ndᵀ + dnᵀ)`
//!   with `Q = q_n n + q_d d`, `I_nn = q_n r_L`, `I_dd = μs³/3 + m_tip s²`, `I_nd = q_d r_L`;
//!   `K_b = S_b × w = (q_n ṡ − q_d ṙ_L) a + M_b ṙ_L D × n + M_b ṡ D × d`.
//!
//! Every scalar coefficient is a [`Jet`] of ψ, so Ṡ, S̈, Θ̇ and K̇_r are exact derivatives of the
//! closed forms (the material velocity jumps at A from `ψ̇ r_L d` to `w`, so `Σ m r × a` would not
//! give them). `Ṡ = M_b w + μṡ r_L n` is the boom's momentum plus the spiral's steady momentum.

use super::BuildCtx;
use crate::error::CoreError;
use crate::keys::KeyType::*;
use crate::keys::{k, DefaultValue, KeyDoc, MAX_LENGTH_M, MAX_MASS_KG};
use crate::mass::law::{self, Law, LawSpec};
use crate::mass::sketch::{self, Primitive, Role};
use crate::mass::tape::{self, hollow_cylinder_moments, paid_out, TapeSpiral};
use crate::mass::{CarriedBody, MassProps, MassPropsProvider};
use crate::math::{Jet, Jet1};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// Physical parameters of the tape, drum and boom.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TapeBoomParams {
    /// Tape linear density μ [kg/m].
    pub tape_linear_density_kg_m: f64,
    /// Tape thickness δ [m].
    pub tape_thickness_m: f64,
    /// Tape width b [m] (width of the wound pack along the drum axis).
    pub tape_width_m: f64,
    /// Drum core radius r0 [m].
    pub drum_core_radius_m: f64,
    /// Drum moment of inertia about its own axis J_d [kg m²].
    pub drum_inertia_kgm2: f64,
    /// Drum centre D in B relative to C1 [m].
    pub drum_center_m: Vector3<f64>,
    /// Drum axis a in B (normalised by the constructor); the drum turns about +a.
    pub drum_axis: Vector3<f64>,
    /// Boom direction d in B, ⊥ a (normalised by the constructor).
    pub boom_direction: Vector3<f64>,
    /// Deployed boom length L = whole tape length [m].
    pub length_m: f64,
    /// Tip mass at the boom's free end [kg] (≥ 0).
    pub tip_mass_kg: f64,
}

/// Boom quantities at one time, with exact derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoomState {
    /// Drum angle ψ [rad].
    pub psi: Jet,
    /// Spiral angle of the outer end of the wound tape, `φ_e = φ_A − ψ` [rad].
    pub phi_e_rad: f64,
    /// Boom length s [m].
    pub s: Jet,
    /// Outer winding radius r_L [m].
    pub rl: Jet,
}

/// Where the boom is at one time (for drawing), B components about C1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoomGeometry {
    /// Root A = D + r_L n, where the tape leaves the drum [m].
    pub root_m: Vector3<f64>,
    /// Tip A + s d [m].
    pub tip_m: Vector3<f64>,
    /// Boom length s [m].
    pub length_m: f64,
    /// Outer winding radius r_L [m].
    pub winding_radius_m: f64,
}

/// Constant vectors and matrices of the drum frame.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Frame {
    a: Vector3<f64>,
    d: Vector3<f64>,
    n: Vector3<f64>,
    aa: Matrix3<f64>,
    nn: Matrix3<f64>,
    dd: Matrix3<f64>,
    nd_sym: Matrix3<f64>,
    dn_sym_d: Matrix3<f64>,
    dd_sym_d: Matrix3<f64>,
    par_d: Matrix3<f64>,
    d_dot_n: f64,
    d_dot_d: f64,
    d_cross_n: Vector3<f64>,
    d_cross_d: Vector3<f64>,
}

/// The tape boom deployer: a [`CarriedBody`] (wound tape, boom line and tip mass).
#[derive(Debug, Clone, PartialEq)]
pub struct TapeBoom {
    /// Parameters (axis and direction as given).
    pub params: TapeBoomParams,
    /// Spiral constants κ, φ_B, φ_A, F(φ_A).
    pub spiral: TapeSpiral,
    /// Total drum turn `Ψ = φ_A − φ_B` [rad].
    pub total_turn_rad: f64,
    /// The deployment programme of the drum angle (total Ψ).
    pub law: Law,
    frame: Frame,
}

fn check_pos(key: &str, v: f64) -> Result<(), CoreError> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(CoreError::config(format!("boom.{key}"), v, "is not positive and finite", "a value > 0"))
    }
}

fn check_nonneg(key: &str, v: f64) -> Result<(), CoreError> {
    if v >= 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(CoreError::config(format!("boom.{key}"), v, "is negative or not finite", "a value ≥ 0"))
    }
}

fn unit(key: &str, v: Vector3<f64>) -> Result<Vector3<f64>, CoreError> {
    let norm = v.norm();
    if norm > 0.0 && norm.is_finite() {
        Ok(v / norm)
    } else {
        Err(CoreError::config(
            format!("boom.{key}"),
            format!("{:?}", v.as_slice()),
            "is not a direction",
            "a non-zero finite vector",
        ))
    }
}

impl TapeBoom {
    /// Build the boom deployer. The law's coordinate is the drum angle, with total `Ψ = φ_A − φ_B`.
    /// Fails on non-physical input or a boom direction not perpendicular to the drum axis
    /// (`|â·d̂| > 1e-9`; d is then made exactly perpendicular to a).
    pub fn new(params: TapeBoomParams, law: Law) -> Result<Self, CoreError> {
        let p = &params;
        check_pos("tape_linear_density_kg_m", p.tape_linear_density_kg_m)?;
        check_pos("tape_thickness_m", p.tape_thickness_m)?;
        check_nonneg("tape_width_m", p.tape_width_m)?;
        check_pos("drum_core_radius_m", p.drum_core_radius_m)?;
        check_nonneg("drum_inertia_kgm2", p.drum_inertia_kgm2)?;
        check_pos("length_m", p.length_m)?;
        check_nonneg("tip_mass_kg", p.tip_mass_kg)?;
        if !p.drum_center_m.iter().all(|x| x.is_finite()) {
            return Err(CoreError::config(
                "boom.drum_center_m",
                format!("{:?}", p.drum_center_m.as_slice()),
                "is not finite",
                "finite coordinates",
            ));
        }
        let a = unit("drum_axis", p.drum_axis)?;
        let d0 = unit("boom_direction", p.boom_direction)?;
        if !(a.dot(&d0).abs() <= 1e-9) {
            return Err(CoreError::config(
                "boom.boom_direction",
                format!("{:?}", p.boom_direction.as_slice()),
                "is not perpendicular to the drum axis",
                "a direction with |â·d̂| ≤ 1e-9",
            ));
        }
        let d = (d0 - a * a.dot(&d0)).normalize();
        let n = d.cross(&a);
        let dc = p.drum_center_m;
        let e = Matrix3::identity();
        let frame = Frame {
            a,
            d,
            n,
            aa: a * a.transpose(),
            nn: n * n.transpose(),
            dd: d * d.transpose(),
            nd_sym: n * d.transpose() + d * n.transpose(),
            dn_sym_d: dc * n.transpose() + n * dc.transpose(),
            dd_sym_d: dc * d.transpose() + d * dc.transpose(),
            par_d: e * dc.dot(&dc) - dc * dc.transpose(),
            d_dot_n: dc.dot(&n),
            d_dot_d: dc.dot(&d),
            d_cross_n: dc.cross(&n),
            d_cross_d: dc.cross(&d),
        };
        let spiral = TapeSpiral::new(p.tape_thickness_m, p.drum_core_radius_m, p.length_m).map_err(|_| {
            CoreError::config("boom.length_m", p.length_m, "spiral root not bracketed", "a physical tape and drum")
        })?;
        let total_turn = spiral.phi_a_rad - spiral.phi_b_rad;
        if !(total_turn > 0.0) {
            return Err(CoreError::config("boom.length_m", p.length_m, "gives no drum turn", "a longer boom"));
        }
        Ok(TapeBoom { params, spiral, total_turn_rad: total_turn, law, frame })
    }

    /// Unit drum axis a.
    pub fn axis(&self) -> Vector3<f64> {
        self.frame.a
    }

    /// Unit boom direction d (exactly ⊥ a).
    pub fn direction(&self) -> Vector3<f64> {
        self.frame.d
    }

    /// Unit `n = d × a`, from D towards the root A.
    pub fn normal(&self) -> Vector3<f64> {
        self.frame.n
    }

    /// Mass of the body, `μL + m_tip` [kg].
    pub fn mass_kg(&self) -> f64 {
        self.params.tape_linear_density_kg_m * self.params.length_m + self.params.tip_mass_kg
    }

    /// Boom quantities at `t_s` from the law.
    #[inline]
    pub fn state(&self, t_s: f64) -> BoomState {
        self.state_from_psi(self.law.coordinate(t_s, self.total_turn_rad))
    }

    /// Boom quantities for a drum-angle jet `(ψ, ψ̇, ψ̈)`.
    #[inline]
    pub fn state_from_psi(&self, psi: Jet) -> BoomState {
        let phi_e = self.spiral.phi_a_rad - psi.v;
        let (s, rl) = paid_out(self.spiral.kappa_m, self.spiral.f_a_m, phi_e, psi);
        BoomState { psi, phi_e_rad: phi_e, s, rl }
    }

    /// The boom's current geometry (root A, tip, length, winding radius) for drawing.
    pub fn geometry(&self, t_s: f64) -> BoomGeometry {
        let st = self.state(t_s);
        let root = self.params.drum_center_m + self.frame.n * st.rl.v;
        BoomGeometry { root_m: root, tip_m: root + self.frame.d * st.s.v, length_m: st.s.v, winding_radius_m: st.rl.v }
    }

    /// Root A = D + r_L n at `t_s` [m].
    pub fn root_position_m(&self, t_s: f64) -> Vector3<f64> {
        self.geometry(t_s).root_m
    }

    /// Tip position A + s d at `t_s` [m].
    pub fn tip_position_m(&self, t_s: f64) -> Vector3<f64> {
        self.geometry(t_s).tip_m
    }

    /// Boom length s at `t_s` [m].
    pub fn deployed_length_m(&self, t_s: f64) -> f64 {
        self.state(t_s).s.v
    }

    /// The two parts' mass properties: (wound tape with the drum's spin, boom line with tip).
    pub fn parts_from_state(&self, st: &BoomState) -> (MassProps, MassProps) {
        let p = &self.params;
        let f = &self.frame;
        let mu = p.tape_linear_density_kg_m;
        let m_tip = p.tip_mass_kg;
        let dc = p.drum_center_m;
        let e = Matrix3::identity();
        let (s, rl, psi) = (st.s, st.rl, st.psi);
        // mass on the drum and in the boom (line + tip)
        let m_w = Jet::c(mu * p.length_m) - s * mu;
        let m_b = s * mu + m_tip;
        // boom first moment about D: q_n n + q_d d
        let q_n = m_b * rl;
        let q_d = s * s * (0.5 * mu) + s * m_tip;
        // second moments of the boom about D in the (n, d) plane
        let i_nn = q_n * rl;
        let i_dd = s * s * s * (mu / 3.0) + s * s * m_tip;
        let i_nd = q_d * rl;

        // --- wound tape ---
        let (c_t, c_a) = hollow_cylinder_moments(Jet1::from(rl), p.drum_core_radius_m, p.tape_width_m);
        let m_w1 = Jet1::from(m_w);
        let w_t = m_w1 * c_t;
        let w_at = m_w1 * (c_a - c_t);
        let th_w = |g: fn(&Jet1) -> f64, h: fn(&Jet) -> f64| e * g(&w_t) + f.aa * g(&w_at) + f.par_d * h(&m_w);
        let s_w = |h: fn(&Jet) -> f64| dc * h(&m_w);
        // K_w = (J_d + m_w c_a) ψ̇ a + μṡ r_L D × n
        let psid = Jet1 { v: psi.d, d: psi.dd };
        let sd = Jet1 { v: s.d, d: s.dd };
        let rld = Jet1 { v: rl.d, d: rl.dd };
        let spin = (m_w1 * c_a + p.drum_inertia_kgm2) * psid;
        let spiral = sd * Jet1::from(rl) * mu;
        let wound = MassProps {
            mass_kg: m_w.v,
            first_moment_kgm: s_w(|j| j.v),
            first_moment_dot_kgm_s: s_w(|j| j.d),
            first_moment_ddot_kgm_s2: s_w(|j| j.dd),
            inertia_kgm2: th_w(|j| j.v, |j| j.v),
            inertia_dot_kgm2_s: th_w(|j| j.d, |j| j.d),
            h_rel_kgm2_s: f.a * spin.v + f.d_cross_n * spiral.v,
            h_rel_dot_kgm2_s2: f.a * spin.d + f.d_cross_n * spiral.d,
        };

        // --- boom line and tip ---
        let s_b = |h: fn(&Jet) -> f64| dc * h(&m_b) + f.n * h(&q_n) + f.d * h(&q_d);
        let dq = q_n * f.d_dot_n + q_d * f.d_dot_d; // D·Q
        let diag = dq * 2.0 + i_nn + i_dd;
        let th_b = |h: fn(&Jet) -> f64| {
            f.par_d * h(&m_b) + e * h(&diag)
                - f.dn_sym_d * h(&q_n)
                - f.dd_sym_d * h(&q_d)
                - f.nn * h(&i_nn)
                - f.dd * h(&i_dd)
                - f.nd_sym * h(&i_nd)
        };
        // K_b = S_b × w = (q_n ṡ − q_d ṙ_L) a + M_b ṙ_L D × n + M_b ṡ D × d
        let (m_b1, q_n1, q_d1) = (Jet1::from(m_b), Jet1::from(q_n), Jet1::from(q_d));
        let k_a = q_n1 * sd - q_d1 * rld;
        let k_n = m_b1 * rld;
        let k_d = m_b1 * sd;
        let k_b = |g: fn(&Jet1) -> f64| f.a * g(&k_a) + f.d_cross_n * g(&k_n) + f.d_cross_d * g(&k_d);
        let boom = MassProps {
            mass_kg: m_b.v,
            first_moment_kgm: s_b(|j| j.v),
            first_moment_dot_kgm_s: s_b(|j| j.d),
            first_moment_ddot_kgm_s2: s_b(|j| j.dd),
            inertia_kgm2: th_b(|j| j.v),
            inertia_dot_kgm2_s: th_b(|j| j.d),
            h_rel_kgm2_s: k_b(|j| j.v),
            h_rel_dot_kgm2_s2: k_b(|j| j.d),
        };
        (wound, boom)
    }

    /// Mass properties of the whole body (wound tape, drum spin, boom, tip) for a state.
    pub fn props_from_state(&self, st: &BoomState) -> MassProps {
        let (wound, boom) = self.parts_from_state(st);
        let mut out = wound.add(&boom);
        // mass moves between the parts, never leaves the body
        out.mass_kg = self.mass_kg();
        out
    }
}

impl MassPropsProvider for TapeBoom {
    #[inline]
    fn mass_props(&self, t_s: f64) -> MassProps {
        self.props_from_state(&self.state(t_s))
    }
    fn breakpoints_s(&self) -> Vec<f64> {
        self.law.breakpoints_s()
    }
    fn static_after_s(&self) -> f64 {
        self.law.end_s()
    }
}

impl CarriedBody for TapeBoom {
    fn law(&self) -> Option<&Law> {
        Some(&self.law)
    }
    fn progress(&self, t_s: f64) -> f64 {
        self.law.progress(t_s).v
    }
    fn coordinate_name(&self) -> Option<&'static str> {
        Some("length_m")
    }
    /// The boom length s and its rates [m, m/s, m/s²].
    fn coordinate(&self, t_s: f64) -> Jet {
        self.state(t_s).s
    }
    /// The drum (radius the current outer winding r_L, at least 1 mm), the boom from its root
    /// A = D + r_L n to the tip, and the tip mass when there is one.
    fn sketch(&self, t_s: f64) -> Vec<Primitive> {
        let g = self.geometry(t_s);
        let p = &self.params;
        let drum = sketch::drum(&p.drum_center_m, &self.frame.a, g.winding_radius_m.max(1e-3), p.tape_width_m);
        let mut v = vec![
            Primitive::mesh("drum", Role::Drum, true, drum),
            Primitive::new("(boom)", Role::Line, 7.0, false, vec![g.root_m, g.tip_m]),
        ];
        if p.tip_mass_kg > 0.0 {
            v.push(Primitive::new("tip mass", Role::Point, 7.0, false, vec![g.tip_m]));
        }
        v
    }
}

// ---- the scenario side: `kind = "boom"` ---------------------------------------------------

/// What the kind is called in titles ("a tape boom deployment").
pub const TITLE: &str = "tape boom";

/// `kind = "boom"`: a tape drum feeding a straight boom.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoomSpec {
    /// Unique body name.
    pub name: String,
    /// Tape mass per length μ [kg/m].
    pub tape_linear_density_kg_m: f64,
    /// Tape thickness δ [m].
    pub tape_thickness_m: f64,
    /// Tape width b (wound pack along the drum axis) [m].
    pub tape_width_m: f64,
    /// Empty drum core radius r0 [m].
    pub drum_core_radius_m: f64,
    /// Drum's own moment about its axis J_d [kg m²].
    pub drum_inertia_kgm2: f64,
    /// Drum centre D in B about C1 [m].
    pub drum_center_m: [f64; 3],
    /// Drum axis a in B (normalised on input; default +y) [-].
    #[serde(default = "default_drum_axis")]
    pub drum_axis: [f64; 3],
    /// Boom direction d in B, ⊥ drum_axis (normalised on input) [-].
    pub boom_direction: [f64; 3],
    /// Deployed boom length L (the whole tape) [m].
    pub length_m: f64,
    /// Mass at the boom tip [kg].
    #[serde(default)]
    pub tip_mass_kg: f64,
    /// Programme of the drum angle.
    pub law: LawSpec,
}

fn default_drum_axis() -> [f64; 3] {
    [0.0, 1.0, 0.0]
}

/// The boom's own keys.
const OWN_KEYS: &[KeyDoc] = &[
    k("bodies.*.drum_axis", Vec3, "", "drum axis a, unit vector in B (normalised on input; default [0, 1, 0])")
        .default(DefaultValue::Vec3([0.0, 1.0, 0.0])),
    k("bodies.*.boom_direction", Vec3, "", "boom direction d, unit vector in B, perpendicular to drum_axis").req(),
    k("bodies.*.length_m", Float, "m", "deployed boom length").gt(0.0).le(MAX_LENGTH_M).req(),
    k("bodies.*.tip_mass_kg", Float, "kg", "mass at the boom tip (default 0)")
        .ge(0.0)
        .le(MAX_MASS_KG)
        .default(DefaultValue::Float(0.0)),
];

/// The boom's schema rows.
pub const KEYS: &[&[KeyDoc]] = &[tape::KEYS, OWN_KEYS, law::KEYS];

/// Check every rule of a boom and build it.
pub fn build(s: &BoomSpec, b: &BuildCtx) -> Result<TapeBoom, CoreError> {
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
    c.f("length_m", s.length_m)?;
    c.f("tip_mass_kg", s.tip_mass_kg)?;
    let a = c.unit("drum_axis", &s.drum_axis)?;
    let d = c.unit("boom_direction", &s.boom_direction)?;
    if a.dot(&d).abs() > 1e-9 {
        return Err(c.err(
            "boom_direction",
            format!("{:?}", s.boom_direction),
            format!("is not perpendicular to drum_axis (cosine {:.3e} after normalising)", a.dot(&d)),
            "a unit vector perpendicular to drum_axis (|cos| <= 1e-9)",
        ));
    }
    let law = law::build_law(c, &s.law, b.base_dir)?;
    let params = TapeBoomParams {
        tape_linear_density_kg_m: s.tape_linear_density_kg_m,
        tape_thickness_m: s.tape_thickness_m,
        tape_width_m: s.tape_width_m,
        drum_core_radius_m: s.drum_core_radius_m,
        drum_inertia_kgm2: s.drum_inertia_kgm2,
        drum_center_m: Vector3::from(s.drum_center_m),
        drum_axis: a,
        boom_direction: d,
        length_m: s.length_m,
        tip_mass_kg: s.tip_mass_kg,
    };
    // Every key is checked above; what the constructor can still refuse is the spiral of this
    // tape length (its root not bracketed, no drum turn): reported at `length_m`.
    TapeBoom::new(params, law).map_err(|e| match e {
        CoreError::Config { value, problem, allowed, .. } => c.err("length_m", value, problem, allowed),
        other => other,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mass::law::{RampLaw, RampShape};
    use std::f64::consts::PI;

    type V3 = Vector3<f64>;

    /// The gravity-gradient boom: 6 m of the paper's tape (r0 = 0.05 m, J_d = 0.001),
    /// 1 kg tip, deployed over 120 s (20 s ramps) from t = 10 s.
    fn example(axis: V3, dir: V3, center: V3) -> TapeBoom {
        TapeBoom::new(
            TapeBoomParams {
                tape_linear_density_kg_m: 0.148,
                tape_thickness_m: 0.002,
                tape_width_m: 0.05,
                drum_core_radius_m: 0.05,
                drum_inertia_kgm2: 0.001,
                drum_center_m: center,
                drum_axis: axis,
                boom_direction: dir,
                length_m: 6.0,
                tip_mass_kg: 1.0,
            },
            Law::Ramp(RampLaw { start_s: 10.0, duration_s: 120.0, ramp_s: 20.0, shape: RampShape::Septic }),
        )
        .unwrap()
    }

    /// Ring-like: a = y, d = z (so n = −x, the ring's drum).
    fn ring_like() -> TapeBoom {
        example(V3::y(), V3::z(), V3::new(0.5, 0.2, 0.3))
    }

    /// Drum axis and boom direction not aligned with B.
    fn skewed() -> TapeBoom {
        let a = V3::new(0.3, 1.0, 0.1).normalize();
        let d = (V3::z() - a * a.z).normalize();
        example(a, d, V3::new(0.4, -0.3, 0.6))
    }

    fn cases() -> [(&'static str, TapeBoom); 2] {
        [("ring-like", ring_like()), ("skewed", skewed())]
    }

    fn rel_m(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
        (a - b).abs().max() / b.abs().max().max(1e-300)
    }

    fn rel_v(a: &V3, b: &V3) -> f64 {
        (a - b).norm() / b.norm().max(1e-300)
    }

    #[test]
    fn example_geometry() {
        let b = ring_like();
        let sp = b.spiral;
        assert!((sp.phi_b_rad - 0.05 / (0.002 / (2.0 * PI))).abs() < 1e-12);
        // Ψ = Φ: the stowed boom has zero length, the deployed one L
        assert!((b.total_turn_rad - (sp.phi_a_rad - sp.phi_b_rad)).abs() == 0.0);
        let area = (sp.phi_b_rad.powi(2) + 2.0 * 6.0 / sp.kappa_m).sqrt() - sp.phi_b_rad;
        assert!((b.total_turn_rad - area).abs() < 0.01, "Ψ = {} vs area estimate {area}", b.total_turn_rad);
        assert!((b.mass_kg() - (0.148 * 6.0 + 1.0)).abs() < 1e-15);
        eprintln!(
            "example boom: phi_B = {:.4}, phi_A = {:.4}, Psi = {:.4} rad ({:.2} turns), r_L(0) = {:.5} m",
            sp.phi_b_rad,
            sp.phi_a_rad,
            b.total_turn_rad,
            b.total_turn_rad / (2.0 * PI),
            sp.kappa_m * sp.phi_a_rad
        );
    }

    /// Every exact derivative (Ṡ, S̈, Θ̇, K̇_r) against an 8th-order central difference, at 25
    /// times away from the law's breakpoints (10, 30, 110, 130 s), relative ≤ 1e-7.
    #[test]
    fn exact_derivatives_match_eighth_order_finite_differences() {
        let h = 2e-3;
        let w = [(1.0, 4.0 / 5.0), (2.0, -1.0 / 5.0), (3.0, 4.0 / 105.0), (4.0, -1.0 / 280.0)];
        for (name, b) in cases() {
            let f = |t: f64| b.mass_props(t);
            let fd = |t: f64| {
                let mut d = MassProps::zero();
                for &(k, c) in &w {
                    let (p, m) = (f(t + k * h), f(t - k * h));
                    d.first_moment_kgm += (p.first_moment_kgm - m.first_moment_kgm) * (c / h);
                    d.first_moment_dot_kgm_s += (p.first_moment_dot_kgm_s - m.first_moment_dot_kgm_s) * (c / h);
                    d.inertia_kgm2 += (p.inertia_kgm2 - m.inertia_kgm2) * (c / h);
                    d.h_rel_kgm2_s += (p.h_rel_kgm2_s - m.h_rel_kgm2_s) * (c / h);
                }
                d
            };
            let mut worst = [0.0f64; 4];
            for i in 0..25 {
                let t = 12.1 + 4.73 * i as f64;
                for bp in b.breakpoints_s() {
                    assert!((t - bp).abs() > 4.0 * h + 0.1);
                }
                let (p, d) = (f(t), fd(t));
                let e = [
                    rel_v(&d.first_moment_kgm, &p.first_moment_dot_kgm_s),
                    rel_v(&d.first_moment_dot_kgm_s, &p.first_moment_ddot_kgm_s2),
                    rel_m(&d.inertia_kgm2, &p.inertia_dot_kgm2_s),
                    rel_v(&d.h_rel_kgm2_s, &p.h_rel_dot_kgm2_s2),
                ];
                for (k, x) in e.iter().enumerate() {
                    worst[k] = worst[k].max(*x);
                    assert!(*x < 1e-7, "{name} t = {t}: derivative {k} relative error {x:e}");
                }
            }
            eprintln!(
                "{name}: max relative FD error S' {:.1e}  S'' {:.1e}  Theta' {:.1e}  K' {:.1e}",
                worst[0], worst[1], worst[2], worst[3]
            );
        }
    }

    // ---------------------------------------------------------------------------------------
    // Reference: the tape as material points, summed directly (nothing from the closed forms
    // but the law's ψ jet and the spiral constants κ, φ_B, φ_A).
    // ---------------------------------------------------------------------------------------

    /// Gauss–Legendre nodes and weights on [−1, 1] (Newton on the Legendre recurrence).
    fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
        (0..n)
            .map(|i| {
                let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
                let mut dp = 0.0;
                for _ in 0..100 {
                    let (mut p0, mut p1) = (1.0, x);
                    for k in 2..=n {
                        let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                        p0 = p1;
                        p1 = p2;
                    }
                    dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
                    let dx = p1 / dp;
                    x -= dx;
                    if dx.abs() < 1e-16 {
                        break;
                    }
                }
                (x, 2.0 / ((1.0 - x * x) * dp * dp))
            })
            .collect()
    }

    /// Composite Gauss–Legendre (8 nodes) nodes and weights on [lo, hi], panels of about `panel`.
    fn panels(lo: f64, hi: f64, panel: f64) -> Vec<(f64, f64)> {
        if !(hi > lo) {
            return Vec::new();
        }
        let gl = gauss_legendre(8);
        let n = ((hi - lo) / panel).ceil().max(1.0) as usize;
        let w = (hi - lo) / n as f64;
        let mut out = Vec::with_capacity(8 * n);
        for k in 0..n {
            let mid = lo + (k as f64 + 0.5) * w;
            for &(x, wt) in &gl {
                out.push((mid + 0.5 * w * x, 0.5 * w * wt));
            }
        }
        out
    }

    /// Material points: mass, position and velocity relative to B, about C1.
    #[derive(Default)]
    struct Pts {
        m: Vec<f64>,
        p: Vec<V3>,
        v: Vec<V3>,
    }

    impl Pts {
        fn push(&mut self, m: f64, p: V3, v: V3) {
            self.m.push(m);
            self.p.push(p);
            self.v.push(v);
        }
        fn mass(&self) -> f64 {
            self.m.iter().sum()
        }
        fn first_moment(&self) -> V3 {
            self.m.iter().zip(&self.p).map(|(m, p)| p * *m).sum()
        }
        fn momentum(&self) -> V3 {
            self.m.iter().zip(&self.v).map(|(m, v)| v * *m).sum()
        }
        fn inertia(&self) -> Matrix3<f64> {
            let e = Matrix3::identity();
            self.m.iter().zip(&self.p).map(|(m, p)| (e * p.dot(p) - p * p.transpose()) * *m).sum()
        }
        fn inertia_dot(&self) -> Matrix3<f64> {
            let e = Matrix3::identity();
            let it = self.m.iter().zip(self.p.iter().zip(&self.v));
            it.map(|(m, (p, v))| (e * (2.0 * p.dot(v)) - v * p.transpose() - p * v.transpose()) * *m).sum()
        }
        fn h_rel(&self) -> V3 {
            self.m.iter().zip(self.p.iter().zip(&self.v)).map(|(m, (p, v))| p.cross(v) * *m).sum()
        }
    }

    struct Reference {
        wound: Pts,
        boom: Pts,
        /// Drum's own spin J_d ψ̇ a.
        spin: V3,
        /// μ ṡ r_L from the reference geometry.
        mu_sdot_rl: f64,
    }

    /// The wound tape on the real spiral ρ = κφ, φ ∈ [φ_B, φ_e]: the material point whose
    /// Lagrangian coordinate (from the tip) is l = ∫_φ^{φ_A} κ√(1+u²) du keeps its spiral angle φ
    /// and sits at polar angle φ − φ_e from n towards d about D (the outer end φ_e at A), turning
    /// with the drum: v = ψ̇ a × (p − D). Each centreline point is spread over the thickness
    /// (radius ρ + ζ, weight (ρ + ζ)/ρ) and the width (offset η a), 3 × 3 Gauss points. The boom:
    /// the line A + (s − l) d, l ∈ [0, s] (s itself by quadrature of the arc length), velocity
    /// ṡ d + ṙ_L n, and the tip mass at A + s d with the same velocity.
    fn reference(b: &TapeBoom, t: f64) -> Reference {
        reference_with(b, t, 3)
    }

    /// [`reference`] with `n_cs` Gauss points across the thickness and the width (1: centreline).
    fn reference_with(b: &TapeBoom, t: f64, n_cs: usize) -> Reference {
        let p = &b.params;
        let (a, d) = (p.drum_axis.normalize(), p.boom_direction.normalize());
        let n = d.cross(&a);
        let (mu, delta, width, dc) = (p.tape_linear_density_kg_m, p.tape_thickness_m, p.tape_width_m, p.drum_center_m);
        let kappa = p.tape_thickness_m / (2.0 * PI);
        let psi = b.law.coordinate(t, b.total_turn_rad);
        let phi_e = b.spiral.phi_a_rad - psi.v;
        let arc = |u: f64| kappa * (1.0 + u * u).sqrt();
        let s: f64 = panels(phi_e, b.spiral.phi_a_rad, PI / 8.0).iter().map(|&(u, w)| arc(u) * w).sum();
        let sdot = arc(phi_e) * psi.d;
        let (rl, rldot) = (kappa * phi_e, -kappa * psi.d);
        let cs: Vec<(f64, f64)> = gauss_legendre(n_cs).iter().map(|&(x, w)| (0.5 * x, 0.5 * w)).collect();
        let mut wound = Pts::default();
        for (phi, w) in panels(b.spiral.phi_b_rad, phi_e, PI / 8.0) {
            let rho = kappa * phi;
            let dm = mu * arc(phi) * w;
            let (sa, ca) = (phi - phi_e).sin_cos();
            let er = n * ca + d * sa;
            for &(z, wz) in &cs {
                let r = rho + delta * z;
                for &(y, wy) in &cs {
                    let rel = er * r + a * (width * y);
                    wound.push(dm * (r / rho) * wz * wy, dc + rel, a.cross(&rel) * psi.d);
                }
            }
        }
        let root = dc + n * rl;
        let vel = d * sdot + n * rldot;
        let mut boom = Pts::default();
        for (l, w) in panels(0.0, s, 0.05) {
            boom.push(mu * w, root + d * (s - l), vel);
        }
        boom.push(p.tip_mass_kg, root + d * s, vel);
        Reference { wound, boom, spin: a * (p.drum_inertia_kgm2 * psi.d), mu_sdot_rl: mu * sdot * rl }
    }

    /// Self-check of the reference: the whole tape is a closed material system, so the central
    /// difference (h = 1e-4 s) of the summed first moment and inertia must equal the summed
    /// momentum Σ m v and Σ m (2 p·v E − v pᵀ − p vᵀ) (the velocity fields are the time
    /// derivatives of the position fields, including the transfer of tape at A). Relative 1e-6.
    /// Done on the centreline (one point per cross-section): a wound section of width b and
    /// thickness δ becomes a point of the thin boom line at A, so with the cross-section spread
    /// the summed inertia is not that of a closed material system (rate μṡ(b² + δ²)/12).
    #[test]
    fn reference_points_are_materially_consistent() {
        let h = 1e-4;
        for (name, b) in cases() {
            let mut worst = (0.0f64, 0.0f64);
            for t in [13.0, 25.0, 47.0, 80.0, 112.0, 126.0] {
                let (rp, rm, r0) =
                    (reference_with(&b, t + h, 1), reference_with(&b, t - h, 1), reference_with(&b, t, 1));
                let sum_s = |r: &Reference| r.wound.first_moment() + r.boom.first_moment();
                let sum_i = |r: &Reference| r.wound.inertia() + r.boom.inertia();
                let mom = r0.wound.momentum() + r0.boom.momentum();
                let idot = r0.wound.inertia_dot() + r0.boom.inertia_dot();
                let es = rel_v(&((sum_s(&rp) - sum_s(&rm)) / (2.0 * h)), &mom);
                let ei = rel_m(&((sum_i(&rp) - sum_i(&rm)) / (2.0 * h)), &idot);
                worst = (worst.0.max(es), worst.1.max(ei));
                assert!(es < 1e-6 && ei < 1e-6, "{name} t = {t}: {es:e} {ei:e}");
            }
            eprintln!(
                "{name}: reference self-consistency dS/dt vs momentum {:.1e}, dTheta/dt {:.1e}",
                worst.0, worst.1
            );
        }
    }

    /// 25 times through the deployment (including before the start and after the end).
    const TIMES: [f64; 25] = [
        0.0, 10.0, 11.0, 13.0, 16.0, 20.0, 25.0, 30.0, 35.0, 45.0, 55.0, 65.0, 75.0, 85.0, 95.0, 105.0, 110.0, 113.0,
        117.0, 121.0, 125.0, 127.0, 129.0, 130.0, 140.0,
    ];

    /// The closed forms against the material-point sums at 25 times, for the ring-like and the
    /// skewed drum. Measured numbers are printed (run with --nocapture) and quoted in the report;
    /// the tolerances are about 3x the measured maxima.
    #[test]
    fn closed_forms_match_material_point_quadrature() {
        for (name, b) in cases() {
            let mut w = [0.0f64; 9];
            for t in TIMES {
                let r = reference(&b, t);
                let st = b.state(t);
                let (cw, cb) = b.parts_from_state(&st);
                let total = b.mass_props(t);
                // mass, exactly conserved and split like the quadrature
                assert!((r.wound.mass() + r.boom.mass() - b.mass_kg()).abs() < 1e-12, "{name} {t}");
                assert!((r.boom.mass() - cb.mass_kg).abs() < 1e-12, "{name} {t}");
                assert_eq!(total.mass_kg, b.mass_kg());
                // boom line + tip: exact up to quadrature (polynomial integrands)
                let e_bs = rel_v(&r.boom.first_moment(), &cb.first_moment_kgm);
                let e_bi = rel_m(&r.boom.inertia(), &cb.inertia_kgm2);
                let e_bk = if cb.h_rel_kgm2_s.norm() > 0.0 {
                    rel_v(&r.boom.h_rel(), &cb.h_rel_kgm2_s)
                } else {
                    r.boom.h_rel().norm()
                };
                // wound part: the hollow-cylinder idealisation against the real spiral
                let e_ws = (r.wound.first_moment() - cw.first_moment_kgm).norm();
                // relative to the whole body's inertia (the wound part alone tends to zero)
                let e_wi = (r.wound.inertia() - cw.inertia_kgm2).abs().max() / total.inertia_kgm2.abs().max();
                // totals
                let q_s = r.wound.first_moment() + r.boom.first_moment();
                let q_i = r.wound.inertia() + r.boom.inertia();
                let q_k = r.wound.h_rel() + r.boom.h_rel() + r.spin;
                let q_p = r.wound.momentum() + r.boom.momentum();
                let e_s = rel_v(&q_s, &total.first_moment_kgm);
                let e_i = rel_m(&q_i, &total.inertia_kgm2);
                let (e_k, e_p) = if total.h_rel_kgm2_s.norm() > 0.0 {
                    (rel_v(&q_k, &total.h_rel_kgm2_s), rel_v(&q_p, &total.first_moment_dot_kgm_s))
                } else {
                    assert!(total.first_moment_dot_kgm_s.norm() == 0.0);
                    (q_k.norm(), q_p.norm())
                };
                let e = [e_bs, e_bi, e_bk, e_ws, e_wi, e_s, e_i, e_k, e_p];
                if std::env::var("BOOM_VERBOSE").is_ok() {
                    eprintln!(
                        "{name} t={t:6.1} s={:.4} e={} |K|={:.3e} |Sdot|={:.3e} musr={:.3e}",
                        st.s.v,
                        e.iter().map(|x| format!("{x:.2e}")).collect::<Vec<_>>().join(" "),
                        total.h_rel_kgm2_s.norm(),
                        total.first_moment_dot_kgm_s.norm(),
                        r.mu_sdot_rl
                    );
                }
                for (k, x) in e.iter().enumerate() {
                    w[k] = w[k].max(*x);
                }
                assert!(e_bs < 1e-12 && e_bi < 1e-12 && e_bk < 1e-12, "{name} t = {t}: boom {e:?}");
                assert!(e_ws < 4e-3, "{name} t = {t}: wound |ΔS| = {e_ws}");
                assert!(e_wi < 4.5e-3, "{name} t = {t}: wound Θ {e_wi}");
                assert!(e_s < 3.5e-3 && e_i < 4.5e-3, "{name} t = {t}: totals {e:?}");
                assert!(e_k < 2.5e-2 && e_p < 1.4e-2, "{name} t = {t}: K_r {e_k:e}, Ṡ {e_p:e}");
            }
            eprintln!(
                "{name}: boom line+tip rel S {:.1e} Theta {:.1e} K {:.1e}; wound |dS| {:.2e} kg m, rel Theta {:.2e}; \
                 total rel S {:.2e} Theta {:.2e} K_r {:.2e}; Sdot vs sum m v {:.2e}",
                w[0], w[1], w[2], w[3], w[4], w[5], w[6], w[7], w[8]
            );
        }
    }

    /// The spiral momentum term, for a general drum axis. The real spiral turns with its outer end
    /// held at A, so its momentum has the steady part μṡ r_L n (which the closed-form Ṡ contains)
    /// plus a rotating imbalance. Over one drum revolution in the coast the mean of
    /// (Σ m v − Ṡ) must vanish, and the mean of (K_r by quadrature − closed form) must too once the
    /// closed form holds μṡ r_L D × n; without that term (or with the opposite sign) the mean
    /// would be ∓ that term. Also: the wound part's spin moment Σ m (p − D) × v against the hollow
    /// cylinder's m_w (r0² + r_L²)/2 ψ̇ a.
    #[test]
    fn spiral_momentum_term_has_no_steady_bias_over_a_revolution() {
        for (name, b) in cases() {
            let (dc, n, a) = (b.params.drum_center_m, b.normal(), b.axis());
            let period = 2.0 * PI / b.law.coordinate(70.0, b.total_turn_rad).d;
            for t_start in [40.0, 80.0] {
                let k = 32;
                let (mut dp, mut dk, mut term, mut musr, mut spin_err) =
                    (V3::zeros(), V3::zeros(), V3::zeros(), 0.0, 0.0f64);
                for i in 0..k {
                    let t = t_start + period * (i as f64 + 0.5) / k as f64;
                    let r = reference(&b, t);
                    let st = b.state(t);
                    let cf = b.mass_props(t);
                    let (cw, _) = b.parts_from_state(&st);
                    dp += (r.wound.momentum() + r.boom.momentum() - cf.first_moment_dot_kgm_s) / k as f64;
                    dk += (r.wound.h_rel() + r.boom.h_rel() + r.spin - cf.h_rel_kgm2_s) / k as f64;
                    term += dc.cross(&n) * (r.mu_sdot_rl / k as f64);
                    musr += r.mu_sdot_rl / k as f64;
                    // spin part about D: Σ m (p − D) × v against (m_w c_a) ψ̇ a
                    let about_d: V3 = r
                        .wound
                        .m
                        .iter()
                        .zip(r.wound.p.iter().zip(&r.wound.v))
                        .map(|(m, (p, v))| (p - dc).cross(v) * *m)
                        .sum();
                    let spin_cf = cw.h_rel_kgm2_s - r.spin - dc.cross(&n) * r.mu_sdot_rl;
                    spin_err = spin_err.max(rel_v(&about_d, &spin_cf));
                }
                let dk_perp = dk - a * a.dot(&dk);
                eprintln!(
                    "{name} rev from {t_start} s: |mean(sum m v - Sdot)| / mu sdot rL = {:.2e}; |mean dK_r| / |mu sdot rL D x n| = {:.2e} \
                     (perp to a {:.2e}); spin part rel {:.2e}; |term| = {:.3e}",
                    dp.norm() / musr,
                    dk.norm() / term.norm(),
                    dk_perp.norm() / term.norm(),
                    spin_err,
                    term.norm()
                );
                assert!(dp.norm() <= 0.03 * musr, "{name}: mean momentum bias {dp:?} vs μṡr_L = {musr}");
                assert!(dk.norm() <= 0.05 * term.norm(), "{name}: mean K_r bias {dk:?} vs term {term:?}");
                // the test discriminates: without the term the bias would be the term itself,
                // with the opposite sign twice the term
                assert!((dk + term).norm() > 0.9 * term.norm() && (dk + term * 2.0).norm() > 1.9 * term.norm());
            }
        }
    }

    /// Before the start the whole tape is on the drum and the boom has zero length; after the
    /// end the whole tape is the boom, r_L = r0; the mass is the same at every time.
    #[test]
    fn consistency_limits_before_start_after_end_and_mass_conservation() {
        for (name, b) in cases() {
            let p = b.params;
            let (dc, n, d) = (p.drum_center_m, b.normal(), b.direction());
            let (mu, l, m_tip) = (p.tape_linear_density_kg_m, p.length_m, p.tip_mass_kg);
            let r_a = b.spiral.kappa_m * b.spiral.phi_a_rad;
            for t in [-3.0, 0.0, 10.0] {
                let st = b.state(t);
                assert_eq!((st.s.v, st.s.d, st.s.dd), (0.0, 0.0, 0.0), "{name} t = {t}");
                assert_eq!(st.rl.v, r_a);
                let (cw, cb) = b.parts_from_state(&st);
                assert_eq!((cw.mass_kg, cb.mass_kg), (mu * l, m_tip));
                let g = b.geometry(t);
                assert_eq!(g.root_m, g.tip_m);
                assert!((g.root_m - (dc + n * r_a)).norm() < 1e-15);
                let mp = b.mass_props(t);
                assert!((mp.first_moment_kgm - (dc * (mu * l + m_tip) + n * (m_tip * r_a))).norm() < 1e-14);
                assert_eq!(mp.first_moment_dot_kgm_s, V3::zeros());
                assert_eq!(mp.h_rel_kgm2_s, V3::zeros());
                assert_eq!(mp.inertia_dot_kgm2_s, Matrix3::zeros());
                assert_eq!(b.coordinate(t), Jet::c(0.0));
                assert_eq!(b.progress(t), 0.0);
            }
            for t in [130.0, 140.0] {
                let st = b.state(t);
                assert!((st.s.v - l).abs() < 1e-12, "{name}: s(end) − L = {:e}", st.s.v - l);
                assert!((st.rl.v - p.drum_core_radius_m).abs() < 1e-15);
                let (cw, cb) = b.parts_from_state(&st);
                assert!(cw.mass_kg.abs() < 1e-12 && (cb.mass_kg - (mu * l + m_tip)).abs() < 1e-12);
                assert!((b.tip_position_m(t) - (dc + n * p.drum_core_radius_m + d * l)).norm() < 1e-12);
                assert!((b.deployed_length_m(t) - l).abs() < 1e-12);
                let mp = b.mass_props(t);
                assert_eq!(mp.h_rel_kgm2_s, V3::zeros());
                assert_eq!(mp.first_moment_dot_kgm_s, V3::zeros());
                assert_eq!(b.progress(t), 1.0);
            }
            for i in 0..300 {
                assert_eq!(b.mass_props(-5.0 + 0.5 * i as f64).mass_kg, mu * l + m_tip);
            }
            // the boom only grows, and the tip moves along d away from the drum
            let mut prev = -1.0;
            for i in 0..=130 {
                let s = b.deployed_length_m(i as f64);
                assert!(s >= prev);
                prev = s;
            }
        }
    }

    #[test]
    fn carried_body_interface() {
        let b = skewed();
        assert_eq!(crate::mass::KindName::kind(&b), "boom");
        assert_eq!(b.coordinate_name(), Some("length_m"));
        assert_eq!(b.law(), Some(&b.law));
        assert_eq!(b.motion_span_s(), (10.0, 130.0));
        assert_eq!(b.breakpoints_s(), vec![10.0, 30.0, 110.0, 130.0]);
        assert_eq!(b.static_after_s(), 130.0);
        assert!(!b.is_static());
        for t in [15.0, 70.0, 121.0] {
            assert_eq!(b.coordinate(t), b.state(t).s);
            assert_eq!(b.progress(t), b.law.progress(t).v);
            assert!((b.progress(t) - b.state(t).psi.v / b.total_turn_rad).abs() < 1e-14);
        }
        // (n, d, a) right-handed, d ⊥ a exactly enough
        let (a, d, n) = (b.axis(), b.direction(), b.normal());
        assert!((n.cross(&d) - a).norm() < 1e-15 && a.dot(&d).abs() < 1e-15);
    }

    #[test]
    fn rejects_non_physical_input() {
        let good = skewed().params;
        let law = skewed().law;
        let bad = |f: fn(&mut TapeBoomParams)| {
            let mut p = good;
            f(&mut p);
            TapeBoom::new(p, law.clone()).is_err()
        };
        assert!(bad(|p| p.boom_direction = p.drum_axis + V3::new(0.0, 0.0, 0.1)));
        assert!(bad(|p| p.drum_axis = V3::zeros()));
        assert!(bad(|p| p.tip_mass_kg = -1.0));
        assert!(bad(|p| p.length_m = 0.0));
        assert!(bad(|p| p.tape_thickness_m = f64::NAN));
        assert!(bad(|p| p.drum_center_m.x = f64::INFINITY));
        assert!(TapeBoom::new(good, law).is_ok());
    }

    /// With a = y, d = z (n = −x) the wound part (hollow cylinder, drum spin, spiral term) is the
    /// ring's drum tape: eq. 12's m_dl terms and eq. 23's drum terms with the spiral momentum
    /// μṡ r_L (0, −a_z, a_y) (docs/model.md; mass/kinds/ring.rs), values and derivatives.
    #[test]
    fn wound_part_reduces_to_the_ring_drum_tape_for_a_y_d_z() {
        let b = ring_like();
        let p = b.params;
        let (ax, ay, az) = (p.drum_center_m.x, p.drum_center_m.y, p.drum_center_m.z);
        let (mu, r0, bw, jd) = (p.tape_linear_density_kg_m, p.drum_core_radius_m, p.tape_width_m, p.drum_inertia_kgm2);
        assert_eq!(b.normal(), -V3::x());
        for t in [12.0, 20.0, 47.5, 90.0, 118.0] {
            let st = b.state(t);
            let (cw, _) = b.parts_from_state(&st);
            let md = Jet1 { v: mu * (p.length_m - st.s.v), d: -mu * st.s.d };
            let rl = Jet1::from(st.rl);
            let cyl_t = (rl * rl * 3.0 + (3.0 * r0 * r0 + bw * bw)) * (1.0 / 12.0);
            let cyl_a = (rl * rl + r0 * r0) * 0.5;
            let (ixx, iyy, izz) = (
                md * (cyl_t + (ay * ay + az * az)),
                md * (cyl_a + (ax * ax + az * az)),
                md * (cyl_t + (ax * ax + ay * ay)),
            );
            let (ixy, ixz, iyz) = (md * (-ax * ay), md * (-ax * az), md * (-ay * az));
            let m = |f: fn(&Jet1) -> f64| {
                Matrix3::new(f(&ixx), f(&ixy), f(&ixz), f(&ixy), f(&iyy), f(&iyz), f(&ixz), f(&iyz), f(&izz))
            };
            assert!(rel_m(&cw.inertia_kgm2, &m(|j| j.v)) < 1e-14, "t = {t}");
            assert!(rel_m(&cw.inertia_dot_kgm2_s, &m(|j| j.d)) < 1e-13, "t = {t}");
            let psid = Jet1 { v: st.psi.d, d: st.psi.dd };
            let spiral = Jet1 { v: mu * st.s.d, d: mu * st.s.dd } * rl; // μṡ r_L
            let ky = (md * cyl_a + jd) * psid - spiral * az;
            let kz = spiral * ay;
            assert!(rel_v(&cw.h_rel_kgm2_s, &V3::new(0.0, ky.v, kz.v)) < 1e-14, "t = {t}");
            assert!(rel_v(&cw.h_rel_dot_kgm2_s2, &V3::new(0.0, ky.d, kz.d)) < 1e-13, "t = {t}");
            assert!(rel_v(&cw.first_moment_kgm, &(p.drum_center_m * md.v)) < 1e-14);
        }
    }
}
