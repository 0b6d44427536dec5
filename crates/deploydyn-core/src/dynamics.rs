//! Equations of motion about the system centre of mass C and attitude kinematics relative to
//! the orbital frame.
//!
//! State `y = [λ0, λ1, λ2, λ3, ωx, ωy, ωz]`: Λ takes O into B (scalar first), ω is the absolute
//! angular velocity of B in B axes [rad/s].
//!
//! * Dynamics (paper eq. 3, corrected): `Θ^C ω̇ + Θ̇^C ω + ω × (Θ^C ω + K_r^C) + K̇_r^C = m^C`.
//! * Kinematics (eq. 4): `2Λ̇ = Λ ∘ ω̃ + k Λ (1 − |Λ|²)`, `ω̃ = ω − ω_O^B`,
//!   `ω_O^B = ω_o · (second row of R(Λ))` (eq. 5).

use crate::error::CoreError;
use crate::integrate::OdeSystem;
use crate::mass::{Carrier, MassPropsProvider, SystemProps};
use crate::math::{dcm_from_quat, dcm_row2, quat_normalized, Quat};
use crate::orbit::CircularOrbit;
use nalgebra::Vector3;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Dimension of the state vector.
pub const STATE_DIM: usize = 7;
/// Dimension of the state with the external angular impulse appended (in body axes, `P_B`,
/// kg m²/s; see the `OdeSystem<10>` impl): the momentum balance `K_N(t) = K_N(0) + ∫ m_N dt`
/// is then checked against the impulse integrated alongside the attitude (torqued runs).
pub const STATE_DIM_IMPULSE: usize = 10;

/// How often (in integration steps) the cancellation flag is read.
const CANCEL_CHECK_EVERY: u64 = 1024;

/// External torque about C in B axes [N m]; the hook for gravity gradient, control, etc.
pub trait TorqueModel: Send + Sync {
    /// Torque at time `t_s` for attitude `q_ob` (O→B) and body rate `omega_b`.
    fn torque_b_nm(&self, t_s: f64, q_ob: &Quat, omega_b: &Vector3<f64>, props: &SystemProps) -> Vector3<f64>;
}

/// One external torque about C. The built-in models are enum variants (no virtual call);
/// `Custom` takes any [`TorqueModel`].
pub enum TorqueTerm {
    /// A torque constant in body axes [N m].
    ConstantBody(Vector3<f64>),
    /// The gravity-gradient torque of the circular orbit, `3ω_o² ẑ × (Θ^C ẑ)` with the
    /// time-varying `Θ^C` ([`crate::torque`]).
    GravityGradient {
        /// Orbital rate ω_o [rad/s].
        rate_rad_s: f64,
    },
    /// A user model.
    Custom(Box<dyn TorqueModel>),
}

impl TorqueTerm {
    /// The torque in B [N m].
    #[inline]
    pub fn torque_b_nm(&self, t: f64, q: &Quat, w: &Vector3<f64>, p: &SystemProps) -> Vector3<f64> {
        match self {
            TorqueTerm::ConstantBody(m) => *m,
            TorqueTerm::GravityGradient { rate_rad_s } => {
                crate::torque::gravity_gradient_b(q, &p.theta_kgm2, *rate_rad_s)
            }
            TorqueTerm::Custom(m) => m.torque_b_nm(t, q, w, p),
        }
    }
}

/// Two-entry cache of the aggregated mass properties keyed by the exact stage time: RK4 asks
/// for t, t + h/2 (twice) and t + h, and the next step starts where this one ended, so each
/// distinct time is evaluated once.
#[derive(Debug, Clone, Copy)]
struct PropsCache {
    /// Times of the two slots; NaN marks an empty slot (NaN equals nothing).
    t: [f64; 2],
    p: [SystemProps; 2],
    oldest: usize,
    evals: u64,
    /// Fixed geometry: slot 0, once filled, serves every time.
    fixed: bool,
    /// From this time on the properties are constant: a slot filled at or after it serves every
    /// later time.
    static_after: f64,
}

/// The attitude equations of motion of a carrier with carried bodies `P`.
pub struct AttitudeDynamics<P: MassPropsProvider> {
    /// The carrier rigid body.
    pub carrier: Carrier,
    /// The carried bodies of prescribed variable geometry.
    pub bodies: P,
    /// The orbit defining O.
    pub orbit: CircularOrbit,
    /// Norm-correction gain k [1/s].
    pub norm_gain_per_s: f64,
    /// External torques about C (they add up; none = torque-free).
    pub torques: Vec<TorqueTerm>,
    /// Set from another thread to stop the run (checked every 1024 integration steps).
    pub cancel: Option<Arc<AtomicBool>>,
    /// Polls so far (one per integration step).
    polls: u64,
    cache: PropsCache,
}

impl<P: MassPropsProvider> AttitudeDynamics<P> {
    /// Assemble the equations of motion.
    pub fn new(carrier: Carrier, bodies: P, orbit: CircularOrbit, norm_gain_per_s: f64) -> Self {
        let fixed = bodies.is_static();
        let static_after = bodies.static_after_s();
        AttitudeDynamics {
            carrier,
            bodies,
            orbit,
            norm_gain_per_s,
            torques: Vec::new(),
            cancel: None,
            polls: 0,
            cache: PropsCache {
                t: [f64::NAN; 2],
                p: [SystemProps::zero(); 2],
                oldest: 0,
                evals: 0,
                fixed,
                static_after,
            },
        }
    }

    /// Aggregated system mass properties at `t_s` (uncached).
    pub fn system_props(&self, t_s: f64) -> Result<SystemProps, CoreError> {
        SystemProps::aggregate(&self.carrier, &self.bodies.mass_props(t_s), t_s)
    }

    /// Number of distinct mass-property evaluations so far.
    pub fn props_evals(&self) -> u64 {
        self.cache.evals
    }

    /// Index of the cache slot holding the properties at `t_s`, evaluating them on a miss.
    #[inline(always)]
    fn cached_slot(&mut self, t_s: f64) -> Result<usize, CoreError> {
        let c = &mut self.cache;
        if c.t[0] == t_s || (c.fixed && c.evals > 0) {
            return Ok(0);
        }
        if c.t[1] == t_s {
            return Ok(1);
        }
        if t_s >= c.static_after {
            if c.t[0] >= c.static_after {
                return Ok(0);
            }
            if c.t[1] >= c.static_after {
                return Ok(1);
            }
        }
        let slot = if c.fixed { 0 } else { c.oldest };
        c.t[slot] = f64::NAN;
        let body = self.bodies.mass_props(t_s);
        c.p[slot].aggregate_into(&self.carrier, &body, t_s)?;
        c.t[slot] = t_s;
        c.oldest = 1 - slot;
        c.evals += 1;
        Ok(slot)
    }

    /// Total angular momentum about C in N components [kg m²/s].
    pub fn angular_momentum_n(&self, t_s: f64, y: &[f64], props: &SystemProps) -> Vector3<f64> {
        let q = quat_normalized(&[y[0], y[1], y[2], y[3]]);
        let w = Vector3::new(y[4], y[5], y[6]);
        let h_b = props.theta_kgm2 * w + props.kr_kgm2_s;
        self.orbit.dcm_no(t_s) * (dcm_from_quat(&q) * h_b)
    }

    /// Initial state from Λ(0) and the rate relative to O in B axes.
    pub fn initial_state(&self, q_ob: Quat, rate_rel_b: Vector3<f64>) -> [f64; STATE_DIM] {
        let q = quat_normalized(&q_ob);
        let w = rate_rel_b + self.orbit.rate_rad_s * dcm_row2(&q);
        [q[0], q[1], q[2], q[3], w.x, w.y, w.z]
    }
}

/// `ω̇ = (Θ^C)⁻¹ (m − Θ̇^C ω − ω × (Θ^C ω + K_r^C) − K̇_r^C)`.
#[inline]
pub fn omega_dot(p: &SystemProps, w: &Vector3<f64>, torque: &Vector3<f64>) -> Vector3<f64> {
    let h = p.theta_kgm2 * w + p.kr_kgm2_s;
    let rhs = torque - p.theta_dot_kgm2_s * w - w.cross(&h) - p.kr_dot_kgm2_s2;
    p.theta_inv * rhs
}

impl<P: MassPropsProvider> AttitudeDynamics<P> {
    /// Sum of the external torques in B [N m].
    #[inline]
    pub fn torque_b_nm(&self, t: f64, q: &Quat, w: &Vector3<f64>, p: &SystemProps) -> Vector3<f64> {
        let mut m = Vector3::zeros();
        for tq in &self.torques {
            m += tq.torque_b_nm(t, q, w, p);
        }
        m
    }

    /// `Err(Cancelled)` when the cancellation flag is set (read every [`CANCEL_CHECK_EVERY`]
    /// calls: one per integration step).
    #[inline]
    fn poll_cancel(&mut self) -> Result<(), CoreError> {
        if let Some(flag) = &self.cancel {
            self.polls = self.polls.wrapping_add(1);
            if self.polls.is_multiple_of(CANCEL_CHECK_EVERY) && flag.load(Ordering::Relaxed) {
                return Err(CoreError::Cancelled);
            }
        }
        Ok(())
    }

    /// The attitude part of the right-hand side; returns the torque in B. Always inlined into
    /// both right-hand sides, so that it compiles into the AVX2 build of the RK4 loop
    /// (`sim::rk4_avx2`) as well as into the baseline one.
    #[inline(always)]
    fn attitude_rhs<const N: usize>(
        &mut self,
        t: f64,
        y: &[f64; N],
        dy: &mut [f64; N],
    ) -> Result<Vector3<f64>, CoreError> {
        let slot = self.cached_slot(t)?;
        let p = &self.cache.p[slot];
        let q: Quat = [y[0], y[1], y[2], y[3]];
        let w = Vector3::new(y[4], y[5], y[6]);
        let tq = if self.torques.is_empty() {
            Vector3::zeros()
        } else if let [TorqueTerm::GravityGradient { rate_rad_s }] = self.torques.as_slice() {
            // The common case, inlined: the zenith in B is the third row of R(Λ), written as the
            // quadratic form dcm_row2 uses for the second (|Λ| = 1 to round-off here).
            let (l0, l1, l2, l3) = (q[0], q[1], q[2], q[3]);
            let z = Vector3::new(
                2.0 * (l1 * l3 - l0 * l2),
                2.0 * (l2 * l3 + l0 * l1),
                l0 * l0 - l1 * l1 - l2 * l2 + l3 * l3,
            );
            (3.0 * rate_rad_s * rate_rad_s) * z.cross(&(p.theta_kgm2 * z))
        } else {
            self.torque_b_nm(t, &q, &w, p)
        };
        let wd = omega_dot(p, &w, &tq);
        let wo = self.orbit.rate_rad_s * dcm_row2(&q);
        let wr = w - wo;
        // Λ ∘ (0, ω̃)
        let (q0, qv) = (q[0], Vector3::new(q[1], q[2], q[3]));
        let prod_s = -qv.dot(&wr);
        let prod_v = q0 * wr + qv.cross(&wr);
        let corr = self.norm_gain_per_s * (1.0 - (q0 * q0 + qv.norm_squared()));
        dy[0] = 0.5 * (prod_s + corr * q0);
        dy[1] = 0.5 * (prod_v.x + corr * q[1]);
        dy[2] = 0.5 * (prod_v.y + corr * q[2]);
        dy[3] = 0.5 * (prod_v.z + corr * q[3]);
        dy[4] = wd.x;
        dy[5] = wd.y;
        dy[6] = wd.z;
        Ok(tq)
    }
}

impl<P: MassPropsProvider> OdeSystem<STATE_DIM> for AttitudeDynamics<P> {
    type Error = CoreError;

    #[inline(always)]
    fn rhs(&mut self, t: f64, y: &[f64; STATE_DIM], dy: &mut [f64; STATE_DIM]) -> Result<(), CoreError> {
        self.attitude_rhs(t, y, dy).map(|_| ())
    }

    /// Reads the cancellation flag every [`CANCEL_CHECK_EVERY`] steps.
    #[inline]
    fn poll(&mut self) -> Result<(), CoreError> {
        self.poll_cancel()
    }
}

/// With the external angular impulse carried in body axes: `P_B = C_BN ∫₀ᵗ m_N dt` obeys
/// `dP_B/dt = m_B − ω × P_B` (transport theorem), so the impulse in N is `C_NB(t) P_B(t)`
/// ([`impulse_n`]). No rotation is needed in the right-hand side (the torque is already in B):
/// the momentum balance costs a cross product per evaluation.
impl<P: MassPropsProvider> OdeSystem<STATE_DIM_IMPULSE> for AttitudeDynamics<P> {
    type Error = CoreError;

    #[inline(always)]
    fn rhs(
        &mut self,
        t: f64,
        y: &[f64; STATE_DIM_IMPULSE],
        dy: &mut [f64; STATE_DIM_IMPULSE],
    ) -> Result<(), CoreError> {
        let m_b = self.attitude_rhs(t, y, dy)?;
        let w = Vector3::new(y[4], y[5], y[6]);
        let p = Vector3::new(y[7], y[8], y[9]);
        let dp = m_b - w.cross(&p);
        dy[7] = dp.x;
        dy[8] = dp.y;
        dy[9] = dp.z;
        Ok(())
    }

    /// Reads the cancellation flag every [`CANCEL_CHECK_EVERY`] steps.
    #[inline]
    fn poll(&mut self) -> Result<(), CoreError> {
        self.poll_cancel()
    }
}

impl<P: MassPropsProvider> AttitudeDynamics<P> {
    /// The external angular impulse `∫₀ᵗ m_N dt` in N from the state with impulse (`P_B` in
    /// components 7..10): `C_NO(t) R(Λ) P_B`.
    pub fn impulse_n(&self, t_s: f64, y: &[f64]) -> Vector3<f64> {
        let q = quat_normalized(&[y[0], y[1], y[2], y[3]]);
        self.orbit.dcm_no(t_s) * (dcm_from_quat(&q) * Vector3::new(y[7], y[8], y[9]))
    }
}
