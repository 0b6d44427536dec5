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
use crate::math::{dcm_from_quat, dcm_row2, dcm_row3, quat_normalized, Quat};
use crate::orbit::CircularOrbit;
use crate::torque::TorqueTerm;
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

/// The kinematics into `dy[0..4]`: `2Λ̇ = Λ ∘ (0, ω̃) + k Λ (1 − |Λ|²)` with
/// `ω̃ = ω − ω_o (second row of R(Λ))` (eqs. 4, 5).
#[inline(always)]
fn quat_rate(q: &Quat, w: &Vector3<f64>, orbit_rate_rad_s: f64, norm_gain_per_s: f64, dy: &mut [f64]) {
    let wr = w - orbit_rate_rad_s * dcm_row2(q);
    // Λ ∘ (0, ω̃)
    let (q0, qv) = (q[0], Vector3::new(q[1], q[2], q[3]));
    let prod_s = -qv.dot(&wr);
    let prod_v = q0 * wr + qv.cross(&wr);
    let corr = norm_gain_per_s * (1.0 - (q0 * q0 + qv.norm_squared()));
    dy[0] = 0.5 * (prod_s + corr * q0);
    dy[1] = 0.5 * (prod_v.x + corr * q[1]);
    dy[2] = 0.5 * (prod_v.y + corr * q[2]);
    dy[3] = 0.5 * (prod_v.z + corr * q[3]);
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
            // The common case, inlined: the zenith in B is the third row of R(Λ), not divided by
            // |Λ|² (|Λ| = 1 to round-off here).
            let z = dcm_row3(&q);
            (3.0 * rate_rad_s * rate_rad_s) * z.cross(&(p.theta_kgm2 * z))
        } else {
            self.torque_b_nm(t, &q, &w, p)
        };
        let wd = omega_dot(p, &w, &tq);
        quat_rate(&q, &w, self.orbit.rate_rad_s, self.norm_gain_per_s, dy);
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

    /// Torque-free: the same arithmetic with AVX2 intrinsics (`simd::free_rhs`).
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn rhs_avx2(&mut self, t: f64, y: &[f64; STATE_DIM], dy: &mut [f64; STATE_DIM]) -> Result<(), CoreError> {
        if !self.torques.is_empty() {
            return self.attitude_rhs(t, y, dy).map(|_| ());
        }
        let slot = self.cached_slot(t)?;
        let p = &self.cache.p[slot];
        // SAFETY: the caller guarantees AVX2 (the trait method's contract).
        unsafe { crate::simd::free_rhs(p, self.orbit.rate_rad_s, self.norm_gain_per_s, y, dy) };
        Ok(())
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

/// The torqued system when gravity gradient is the only torque (the common torqued case), with
/// the impulse in body axes as in the `OdeSystem<10>` impl of [`AttitudeDynamics`]: the same
/// IEEE operations in the same order (the results are bit-identical to the general path, test
/// `gravity_gradient_fast_path_is_bit_identical`), with `3ω_o²` computed once and no dispatch on
/// the torque list; on a CPU with AVX2 its `rhs_avx2` is the kernel `simd::gg_impulse_rhs`.
pub struct GravityGradientOnly<'a, P: MassPropsProvider> {
    sys: &'a mut AttitudeDynamics<P>,
    /// `3 ω_o²` [1/s²].
    k: f64,
}

impl<'a, P: MassPropsProvider> GravityGradientOnly<'a, P> {
    /// `Some` when the torque list is exactly one gravity-gradient term.
    pub fn new(sys: &'a mut AttitudeDynamics<P>) -> Option<Self> {
        match sys.torques.as_slice() {
            [TorqueTerm::GravityGradient { rate_rad_s }] => {
                let k = 3.0 * rate_rad_s * rate_rad_s;
                Some(GravityGradientOnly { sys, k })
            }
            _ => None,
        }
    }
}

impl<P: MassPropsProvider> OdeSystem<STATE_DIM_IMPULSE> for GravityGradientOnly<'_, P> {
    type Error = CoreError;

    #[inline(always)]
    fn rhs(
        &mut self,
        t: f64,
        y: &[f64; STATE_DIM_IMPULSE],
        dy: &mut [f64; STATE_DIM_IMPULSE],
    ) -> Result<(), CoreError> {
        let sys = &mut *self.sys;
        let slot = sys.cached_slot(t)?;
        let p = &sys.cache.p[slot];
        let q: Quat = [y[0], y[1], y[2], y[3]];
        let w = Vector3::new(y[4], y[5], y[6]);
        let z = dcm_row3(&q);
        let m = self.k * z.cross(&(p.theta_kgm2 * z));
        let wd = omega_dot(p, &w, &m);
        let dp = m - w.cross(&Vector3::new(y[7], y[8], y[9]));
        quat_rate(&q, &w, sys.orbit.rate_rad_s, sys.norm_gain_per_s, dy);
        dy[4] = wd.x;
        dy[5] = wd.y;
        dy[6] = wd.z;
        dy[7] = dp.x;
        dy[8] = dp.y;
        dy[9] = dp.z;
        Ok(())
    }

    /// The same arithmetic with AVX2 intrinsics (`simd::gg_impulse_rhs`).
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn rhs_avx2(
        &mut self,
        t: f64,
        y: &[f64; STATE_DIM_IMPULSE],
        dy: &mut [f64; STATE_DIM_IMPULSE],
    ) -> Result<(), CoreError> {
        let sys = &mut *self.sys;
        let slot = sys.cached_slot(t)?;
        let p = &sys.cache.p[slot];
        // SAFETY: the caller guarantees AVX2 (the trait method's contract).
        unsafe { crate::simd::gg_impulse_rhs(p, self.k, sys.orbit.rate_rad_s, sys.norm_gain_per_s, y, dy) };
        Ok(())
    }

    #[inline]
    fn poll(&mut self) -> Result<(), CoreError> {
        self.sys.poll_cancel()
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::ScenarioSpec;

    /// The gravity-gradient fast path against the general torqued right-hand side, and (on a CPU
    /// with AVX2) the AVX2 kernels against the portable code, bit for bit:
    /// the paper's ring at times through the ramp, the unwinding and the end, 200 states each
    /// (random attitudes, rates up to 0.5 rad/s, impulses up to 10 kg m²/s, quaternion norms off
    /// by up to 1e-3 so the norm correction acts). Tolerance: none.
    #[test]
    fn gravity_gradient_fast_path_is_bit_identical() {
        let spec = ScenarioSpec::paper();
        let orbit = spec.orbit();
        let make = || {
            let mut d = AttitudeDynamics::new(spec.carrier(), spec.bodies().unwrap(), orbit, 1.0);
            d.torques = vec![TorqueTerm::GravityGradient { rate_rad_s: orbit.rate_rad_s }];
            d
        };
        let (mut general, mut base) = (make(), make());
        let mut fast = GravityGradientOnly::new(&mut base).expect("one gravity-gradient term");
        let mut seed = 0x2545_f491_4f6c_dd1d_u64;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let mut free = AttitudeDynamics::new(spec.carrier(), spec.bodies().unwrap(), orbit, 1.0);
        let (mut compared, mut avx2_compared) = (0, 0);
        for t in [0.0, 0.7, 3.0, 150.0, 299.5, 400.0] {
            for _ in 0..200 {
                let mut y = [0.0; STATE_DIM_IMPULSE];
                let q = quat_normalized(&[rnd(), rnd(), rnd(), rnd()]);
                let scale = 1.0 + 1e-3 * rnd();
                for i in 0..4 {
                    y[i] = q[i] * scale;
                }
                for v in y.iter_mut().skip(4).take(3) {
                    *v = 0.5 * rnd();
                }
                for v in y.iter_mut().skip(7) {
                    *v = 10.0 * rnd();
                }
                let (mut a, mut b) = ([0.0; STATE_DIM_IMPULSE], [0.0; STATE_DIM_IMPULSE]);
                OdeSystem::<STATE_DIM_IMPULSE>::rhs(&mut general, t, &y, &mut a).unwrap();
                fast.rhs(t, &y, &mut b).unwrap();
                for i in 0..STATE_DIM_IMPULSE {
                    assert_eq!(a[i].to_bits(), b[i].to_bits(), "t = {t}, component {i}: {} vs {}", a[i], b[i]);
                }
                // The AVX2 kernels against the portable code: gravity gradient with the impulse,
                // and the torque-free right-hand side on the first seven components.
                #[cfg(target_arch = "x86_64")]
                if std::is_x86_feature_detected!("avx2") {
                    let mut c = [0.0; STATE_DIM_IMPULSE];
                    // SAFETY: AVX2 detected just above.
                    unsafe { fast.rhs_avx2(t, &y, &mut c) }.unwrap();
                    assert_eq!(a.map(f64::to_bits), c.map(f64::to_bits), "AVX2 gravity gradient, t = {t}");
                    let y7: [f64; STATE_DIM] = y[..STATE_DIM].try_into().unwrap();
                    let (mut d, mut e) = ([0.0; STATE_DIM], [0.0; STATE_DIM]);
                    OdeSystem::<STATE_DIM>::rhs(&mut free, t, &y7, &mut d).unwrap();
                    // SAFETY: as above.
                    unsafe { OdeSystem::<STATE_DIM>::rhs_avx2(&mut free, t, &y7, &mut e) }.unwrap();
                    assert_eq!(d.map(f64::to_bits), e.map(f64::to_bits), "AVX2 torque-free, t = {t}");
                    avx2_compared += 1;
                }
                compared += 1;
            }
        }
        assert_eq!(compared, 1200);
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            assert_eq!(avx2_compared, 1200);
        }
        let _ = avx2_compared;
        // Any other torque list takes the general path.
        let mut two = make();
        two.torques.push(TorqueTerm::ConstantBody(Vector3::new(0.0, 0.0, 1e-3)));
        assert!(GravityGradientOnly::new(&mut two).is_none());
    }
}
