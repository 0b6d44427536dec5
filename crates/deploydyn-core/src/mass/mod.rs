//! Mass properties of the carrier and of the carried bodies of prescribed variable geometry,
//! and their aggregation about the moving system centre of mass C.
//!
//! Every carried body reports, about the carrier's centre of mass C1 and in B components, its
//! mass, first moment `Σ m r'`, inertia tensor, the angular momentum of its motion relative to B,
//! and their exact time derivatives taken in B ([`MassProps`]). [`SystemProps::aggregate`] sums
//! them once per evaluation time.

pub mod bodies;
pub mod csvtable;
pub mod ctx;
mod interp;
pub mod kinds;
pub mod law;
pub mod rigid;
pub mod sketch;
pub mod tape;

pub use kinds::{boom, hinge, ring, slide, table};
#[cfg(test)]
pub(crate) mod testutil;

use crate::error::CoreError;
use crate::math::Jet;
use nalgebra::{Matrix3, Vector3};

/// Mass properties of one carried body about C1, B components, SI units.
/// All derivatives are time derivatives taken in the carrier frame B.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassProps {
    /// Mass [kg] (constant: mass moves between parts of a body, never leaves it).
    pub mass_kg: f64,
    /// First moment `Σ m r'` about C1 [kg m].
    pub first_moment_kgm: Vector3<f64>,
    /// Its first time derivative [kg m/s]: the body's momentum relative to B.
    pub first_moment_dot_kgm_s: Vector3<f64>,
    /// Its second time derivative [kg m/s²].
    pub first_moment_ddot_kgm_s2: Vector3<f64>,
    /// Inertia tensor about C1 [kg m²] (off-diagonals are tensor entries, −Σ m x y).
    pub inertia_kgm2: Matrix3<f64>,
    /// Its time derivative [kg m²/s].
    pub inertia_dot_kgm2_s: Matrix3<f64>,
    /// Angular momentum of the motion relative to B, about C1 [kg m²/s] (`K_r^{C1}`).
    pub h_rel_kgm2_s: Vector3<f64>,
    /// Its time derivative [kg m²/s²].
    pub h_rel_dot_kgm2_s2: Vector3<f64>,
}

impl MassProps {
    /// A massless, motionless body.
    pub fn zero() -> Self {
        MassProps {
            mass_kg: 0.0,
            first_moment_kgm: Vector3::zeros(),
            first_moment_dot_kgm_s: Vector3::zeros(),
            first_moment_ddot_kgm_s2: Vector3::zeros(),
            inertia_kgm2: Matrix3::zeros(),
            inertia_dot_kgm2_s: Matrix3::zeros(),
            h_rel_kgm2_s: Vector3::zeros(),
            h_rel_dot_kgm2_s2: Vector3::zeros(),
        }
    }

    /// `self += o` component by component (the same sums as [`MassProps::add`], in place).
    #[inline]
    pub fn add_assign(&mut self, o: &MassProps) {
        self.mass_kg += o.mass_kg;
        self.first_moment_kgm += o.first_moment_kgm;
        self.first_moment_dot_kgm_s += o.first_moment_dot_kgm_s;
        self.first_moment_ddot_kgm_s2 += o.first_moment_ddot_kgm_s2;
        self.inertia_kgm2 += o.inertia_kgm2;
        self.inertia_dot_kgm2_s += o.inertia_dot_kgm2_s;
        self.h_rel_kgm2_s += o.h_rel_kgm2_s;
        self.h_rel_dot_kgm2_s2 += o.h_rel_dot_kgm2_s2;
    }

    /// Sum of two bodies' properties (all quantities are additive about the same point).
    pub fn add(&self, o: &MassProps) -> MassProps {
        MassProps {
            mass_kg: self.mass_kg + o.mass_kg,
            first_moment_kgm: self.first_moment_kgm + o.first_moment_kgm,
            first_moment_dot_kgm_s: self.first_moment_dot_kgm_s + o.first_moment_dot_kgm_s,
            first_moment_ddot_kgm_s2: self.first_moment_ddot_kgm_s2 + o.first_moment_ddot_kgm_s2,
            inertia_kgm2: self.inertia_kgm2 + o.inertia_kgm2,
            inertia_dot_kgm2_s: self.inertia_dot_kgm2_s + o.inertia_dot_kgm2_s,
            h_rel_kgm2_s: self.h_rel_kgm2_s + o.h_rel_kgm2_s,
            h_rel_dot_kgm2_s2: self.h_rel_dot_kgm2_s2 + o.h_rel_dot_kgm2_s2,
        }
    }
}

/// Anything with mass properties that are a prescribed function of time.
pub trait MassPropsProvider: Send + Sync {
    /// Mass properties at time `t_s` (a pure function of time).
    fn mass_props(&self, t_s: f64) -> MassProps;
    /// Times where the prescribed motion is less smooth; adaptive integrators step onto them.
    fn breakpoints_s(&self) -> Vec<f64> {
        Vec::new()
    }
    /// True when the properties do not depend on time (fixed geometry): the dynamics then
    /// evaluate them once (the hub-only fast path).
    fn is_static(&self) -> bool {
        false
    }
    /// From this time on the properties no longer change (every motion has ended); `+inf` when
    /// unknown. The dynamics evaluate them once after it.
    fn static_after_s(&self) -> f64 {
        if self.is_static() {
            f64::NEG_INFINITY
        } else {
            f64::INFINITY
        }
    }
    /// Ring quantities for the 0.1 columns `psi_rad, s_m, rk_m` (zeros for other bodies).
    fn deployment_state(&self, _t_s: f64) -> DeploymentState {
        DeploymentState::default()
    }
}

/// The ring quantities of the 0.1 output columns.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DeploymentState {
    /// Drum angle `psi_drum` [rad].
    pub psi_rad: f64,
    /// Tape length in the ring [m].
    pub s_m: f64,
    /// Ring radius [m].
    pub rk_m: f64,
}

/// The name of a carried body's kind. The built-in kinds get theirs from the one list in
/// [`kinds`] (the `kinds!` macro implements this trait); a custom provider names its own.
pub trait KindName {
    /// Kind name as in the scenario (one of [`kinds::KIND_NAMES`] for the built-in kinds).
    fn kind(&self) -> &'static str;
}

/// A carried body of the scenario: a [`MassPropsProvider`] that also reports its programme and
/// its natural coordinate for the output table.
pub trait CarriedBody: MassPropsProvider + KindName {
    /// Its deployment programme (`None` for a table body, whose motion is its table).
    fn law(&self) -> Option<&law::Law>;
    /// Progress `p(t)` from 0 to 1.
    fn progress(&self, t_s: f64) -> f64;
    /// Column suffix of the natural coordinate with its unit (`"psi_rad"`, `"angle_deg"`,
    /// `"distance_m"`, `"length_m"`), or `None`.
    fn coordinate_name(&self) -> Option<&'static str>;
    /// The natural coordinate and its first two time derivatives, in the column's unit.
    fn coordinate(&self, _t_s: f64) -> Jet {
        Jet::c(0.0)
    }
    /// Extra output columns for drawing the body (suffixes after `<name>_`, with units).
    fn extra_columns(&self) -> &'static [&'static str] {
        &[]
    }
    /// Values of [`CarriedBody::extra_columns`] at `t_s`, appended to `out`.
    fn extra_values(&self, _t_s: f64, _out: &mut Vec<f64>) {}
    /// The body's drawing at `t_s`: its parts in B about C1 ([`sketch::Primitive`]).
    fn sketch(&self, _t_s: f64) -> Vec<sketch::Primitive> {
        vec![]
    }
    /// Time the body's motion starts and ends [s].
    fn motion_span_s(&self) -> (f64, f64) {
        match self.law() {
            Some(l) => (l.start_s(), l.end_s()),
            None => (0.0, 0.0),
        }
    }
}

/// No carried bodies: the spacecraft is a rigid body of fixed geometry.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoBodies;

impl MassPropsProvider for NoBodies {
    fn mass_props(&self, _t_s: f64) -> MassProps {
        MassProps::zero()
    }
    fn is_static(&self) -> bool {
        true
    }
}

/// The carrier rigid body (bus plus drum, without tape), origin C1 at its centre of mass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Carrier {
    /// Mass [kg].
    pub mass_kg: f64,
    /// Inertia tensor about C1 in B [kg m²].
    pub inertia_kgm2: Matrix3<f64>,
}

/// Mass properties of the whole system about its centre of mass C, B components.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SystemProps {
    /// Total mass M [kg].
    pub mass_kg: f64,
    /// Position of C relative to C1 [m].
    pub r_c_m: Vector3<f64>,
    /// Velocity of C relative to B [m/s] (`d r_C / dt` in B).
    pub v_c_m_s: Vector3<f64>,
    /// Acceleration of C relative to B [m/s²].
    pub a_c_m_s2: Vector3<f64>,
    /// Inertia tensor about C1 (carrier + bodies) [kg m²].
    pub theta_c1_kgm2: Matrix3<f64>,
    /// Inertia tensor about C, `Θ^C` [kg m²].
    pub theta_kgm2: Matrix3<f64>,
    /// `dΘ^C/dt` in B [kg m²/s].
    pub theta_dot_kgm2_s: Matrix3<f64>,
    /// `(Θ^C)⁻¹` [1/(kg m²)].
    pub theta_inv: Matrix3<f64>,
    /// Relative angular momentum about C, `K_r^C` [kg m²/s].
    pub kr_kgm2_s: Vector3<f64>,
    /// `dK_r^C/dt` in B [kg m²/s²].
    pub kr_dot_kgm2_s2: Vector3<f64>,
}

impl SystemProps {
    /// Aggregate the carrier and the carried bodies' properties about the system centre of mass:
    ///
    /// * `M r_C = Σ m r'` (the carrier sits at C1), `v_C`, `a_C` its exact derivatives;
    /// * `Θ^C = Θ^{C1} − M (|r_C|² E − r_C r_Cᵀ)` (parallel axes);
    /// * `K_r^C = K_r^{C1} − M r_C × v_C` and `K̇_r^C = K̇_r^{C1} − M r_C × a_C`.
    pub fn aggregate(carrier: &Carrier, bodies: &MassProps, t_s: f64) -> Result<Self, CoreError> {
        let mut out = SystemProps::zero();
        out.aggregate_into(carrier, bodies, t_s)?;
        Ok(out)
    }

    /// All-zero properties (a placeholder for caches).
    pub fn zero() -> Self {
        SystemProps {
            mass_kg: 0.0,
            r_c_m: Vector3::zeros(),
            v_c_m_s: Vector3::zeros(),
            a_c_m_s2: Vector3::zeros(),
            theta_c1_kgm2: Matrix3::zeros(),
            theta_kgm2: Matrix3::zeros(),
            theta_dot_kgm2_s: Matrix3::zeros(),
            theta_inv: Matrix3::zeros(),
            kr_kgm2_s: Vector3::zeros(),
            kr_dot_kgm2_s2: Vector3::zeros(),
        }
    }

    /// [`SystemProps::aggregate`] writing in place (no copies in the integrator's loop).
    #[inline]
    pub fn aggregate_into(&mut self, carrier: &Carrier, bodies: &MassProps, t_s: f64) -> Result<(), CoreError> {
        let m = carrier.mass_kg + bodies.mass_kg;
        let inv_m = 1.0 / m;
        let r = bodies.first_moment_kgm * inv_m;
        let v = bodies.first_moment_dot_kgm_s * inv_m;
        let a = bodies.first_moment_ddot_kgm_s2 * inv_m;
        self.theta_c1_kgm2 = carrier.inertia_kgm2 + bodies.inertia_kgm2;
        // Θ^C = Θ^{C1} − M(|r|²E − r rᵀ): subtract M|r|² on the diagonal, add M r rᵀ.
        self.theta_kgm2 = self.theta_c1_kgm2 + (m * r) * r.transpose();
        self.theta_dot_kgm2_s = bodies.inertia_dot_kgm2_s + (m * v) * r.transpose() + (m * r) * v.transpose();
        let rr = m * r.dot(&r);
        let rv2 = 2.0 * m * r.dot(&v);
        for i in 0..3 {
            self.theta_kgm2[(i, i)] -= rr;
            self.theta_dot_kgm2_s[(i, i)] -= rv2;
        }
        self.kr_kgm2_s = bodies.h_rel_kgm2_s - m * r.cross(&v);
        self.kr_dot_kgm2_s2 = bodies.h_rel_dot_kgm2_s2 - m * r.cross(&a);
        self.mass_kg = m;
        self.r_c_m = r;
        self.v_c_m_s = v;
        self.a_c_m_s2 = a;
        // NaN anywhere in Θ makes the inverse fail; NaN in Θ̇ or K_r reaches the state, which
        // the integrators check after every step.
        self.theta_inv = spd_inverse(&self.theta_kgm2).ok_or(CoreError::SingularInertia { t_s })?;
        Ok(())
    }
}

/// Inverse of a symmetric 3×3 matrix by cofactors, or `None` unless it is positive definite
/// (Sylvester's criterion on the leading minors, relative to the matrix scale).
#[inline]
pub fn spd_inverse(m: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let (a, b, c) = (m[(0, 0)], m[(0, 1)], m[(0, 2)]);
    let (d, e, f) = (m[(1, 1)], m[(1, 2)], m[(2, 2)]);
    let c00 = d * f - e * e;
    let c01 = c * e - b * f;
    let c02 = b * e - c * d;
    let c11 = a * f - c * c;
    let c12 = b * c - a * e;
    let c22 = a * d - b * b;
    let det = a * c00 + b * c01 + c * c02;
    let scale = a.abs().max(d.abs()).max(f.abs());
    let tiny = 1e-13 * scale;
    if !(a > tiny && c22 > tiny * scale && det > tiny * scale * scale && det.is_finite()) {
        return None;
    }
    let k = 1.0 / det;
    Some(Matrix3::new(c00 * k, c01 * k, c02 * k, c01 * k, c11 * k, c12 * k, c02 * k, c12 * k, c22 * k))
}

/// A relative path against the scenario's directory.
pub fn resolve(base_dir: Option<&str>, file: &str) -> std::path::PathBuf {
    let p = std::path::Path::new(file);
    match base_dir {
        Some(d) if p.is_relative() => std::path::Path::new(d).join(p),
        _ => p.to_path_buf(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spd_inverse_inverts_and_rejects_indefinite() {
        let m = Matrix3::new(4.0, 0.3, -0.2, 0.3, 5.0, 0.1, -0.2, 0.1, 6.0);
        let inv = spd_inverse(&m).unwrap();
        assert!((inv * m - Matrix3::identity()).abs().max() < 1e-15);
        let bad = Matrix3::new(1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0);
        assert!(spd_inverse(&bad).is_none());
        assert!(spd_inverse(&Matrix3::zeros()).is_none());
        assert!(spd_inverse(&(m * f64::NAN)).is_none());
    }

    /// Two point masses on a rod: the aggregate about C must equal the direct sum about C.
    #[test]
    fn parallel_axis_matches_direct_sum_about_centre_of_mass() {
        let carrier = Carrier { mass_kg: 2.0, inertia_kgm2: Matrix3::from_diagonal(&Vector3::new(1.0, 2.0, 3.0)) };
        // body: point mass 0.5 kg at p = (1, 2, -1) moving with v = (0.3, 0, 0.1)
        let (mb, p, v) = (0.5, Vector3::new(1.0, 2.0, -1.0), Vector3::new(0.3, 0.0, 0.1));
        let e = Matrix3::identity();
        let body = MassProps {
            mass_kg: mb,
            first_moment_kgm: mb * p,
            first_moment_dot_kgm_s: mb * v,
            first_moment_ddot_kgm_s2: Vector3::zeros(),
            inertia_kgm2: mb * (p.dot(&p) * e - p * p.transpose()),
            inertia_dot_kgm2_s: mb * (2.0 * p.dot(&v) * e - v * p.transpose() - p * v.transpose()),
            h_rel_kgm2_s: mb * p.cross(&v),
            h_rel_dot_kgm2_s2: Vector3::zeros(),
        };
        let s = SystemProps::aggregate(&carrier, &body, 0.0).unwrap();
        let m = 2.5;
        let rc = mb * p / m;
        assert!((s.r_c_m - rc).norm() < 1e-15);
        // direct: carrier at 0 with velocity 0, body at p with velocity v, about C
        let (d0, d1) = (-rc, p - rc);
        let vc = mb * v / m;
        let (u0, u1) = (-vc, v - vc);
        let theta_direct = carrier.inertia_kgm2
            + 2.0 * (d0.dot(&d0) * e - d0 * d0.transpose())
            + mb * (d1.dot(&d1) * e - d1 * d1.transpose());
        let kr_direct = 2.0 * d0.cross(&u0) + mb * d1.cross(&u1);
        assert!((s.theta_kgm2 - theta_direct).abs().max() < 1e-14);
        assert!((s.kr_kgm2_s - kr_direct).norm() < 1e-15);
        assert!((s.theta_inv * s.theta_kgm2 - e).abs().max() < 1e-14);
    }
}
