//! The streaming observer of the output rows: the derived columns of each row and the running
//! maxima the summary is made of.

use super::summary::FinalState;
use super::{RunOptions, MASSPROPS_COLUMNS};
use crate::dynamics::{AttitudeDynamics, STATE_DIM_IMPULSE};
use crate::error::CoreError;
use crate::mass::bodies::Bodies;
use crate::mass::{CarriedBody, MassPropsProvider, SystemProps};
use crate::math::{
    dcm_from_quat, dcm_row2, krylov_to_quat, quat_mul, quat_norm2, quat_normalized, quat_to_krylov, unwrap_angle,
};
use crate::scenario::{ScenarioSpec, TargetAt};
use crate::torque::{gravity_gradient_b, jacobi_integral, zenith_angle_deg};
use nalgebra::{Matrix3, Vector3};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;

/// The Jacobi integral ([`jacobi_integral`]) and its scale, the sum of its terms' magnitudes
/// (the reference for its relative drift).
fn jacobi(q: &[f64; 4], w: &Vector3<f64>, theta: &Matrix3<f64>, kr: &Vector3<f64>, rate: f64) -> (f64, f64) {
    let r = dcm_from_quat(q);
    let y = Vector3::new(r[(1, 0)], r[(1, 1)], r[(1, 2)]);
    let z = Vector3::new(r[(2, 0)], r[(2, 1)], r[(2, 2)]);
    let wr = w - rate * y;
    let scale = (0.5 * wr.dot(&(theta * wr))).abs()
        + (1.5 * rate * rate * z.dot(&(theta * z))).abs()
        + (0.5 * rate * rate * y.dot(&(theta * y))).abs()
        + (rate * y.dot(kr)).abs();
    (jacobi_integral(q, w, theta, kr, rate), scale)
}

/// Rotation angle [deg] between the attitude `q` and the target `qt` (both relative to O):
/// δ = q_t* ∘ q, angle = 2 atan2(|vec δ|, |scalar δ|), accurate near 0° and 180°.
pub(super) fn error_angle_deg(qt: &[f64; 4], q: &[f64; 4]) -> f64 {
    let d = quat_mul(&[qt[0], -qt[1], -qt[2], -qt[3]], q);
    let v = (d[1] * d[1] + d[2] * d[2] + d[3] * d[3]).sqrt();
    (2.0 * v.atan2(d[0].abs())).to_degrees()
}

/// The closing window of `output.target_window_s`: the largest attitude error from the target
/// over `[from_s, t_end]`, taken at every observed time there (rows and the integration's own
/// points between them, [`ScenarioSpec::observation_times`]).
pub(super) struct TargetWindow {
    pub(super) from_s: f64,
    pub(super) target_q: [f64; 4],
    pub(super) max_error_deg: f64,
    pub(super) samples: u64,
}

/// Streaming observer of the output rows: computes the derived columns and the summary.
pub(super) struct Observer {
    pub(super) model: AttitudeDynamics<Bodies>,
    pub(super) keep_rows: bool,
    pub(super) n_columns: usize,
    pub(super) data: Vec<f64>,
    pub(super) row: Vec<f64>,
    pub(super) prev_angles: Option<[f64; 3]>,
    pub(super) initial_angles: [f64; 3],
    pub(super) kn0: Option<Vector3<f64>>,
    pub(super) max_dkn: f64,
    pub(super) max_kn: f64,
    pub(super) max_imp: f64,
    pub(super) max_kr: f64,
    pub(super) max_w: f64,
    pub(super) max_qn: f64,
    pub(super) last: FinalState,
    pub(super) last_impulse: Vector3<f64>,
    pub(super) n_rows: u64,
    pub(super) body_peak_kr: Vec<f64>,
    pub(super) gg: Option<f64>,
    pub(super) zenith_axis: Vector3<f64>,
    pub(super) max_gg: f64,
    pub(super) jacobi_from_s: f64,
    pub(super) jacobi0: Option<f64>,
    pub(super) jacobi_scale: f64,
    pub(super) max_dj: f64,
    pub(super) jacobi_rows: u64,
    pub(super) zenith: Vec<(f64, f64)>,
    /// Attitude at the first row at or after `error_at_s` (NaN: not yet).
    pub(super) error_at_s: f64,
    pub(super) error_q: Option<(f64, [f64; 4])>,
    pub(super) cancel: Option<Arc<AtomicBool>>,
    pub(super) massprops: Option<Vec<f64>>,
    pub(super) progress: Option<Arc<AtomicU64>>,
    /// Whether the observed time at each call is an output row (empty: every call is one).
    pub(super) is_row: Vec<bool>,
    pub(super) calls: usize,
    pub(super) window: Option<TargetWindow>,
    /// |ω − ω_O| at the last row [rad/s], ω_O the orbital frame's rate in B.
    pub(super) final_rate_rel_orbital: f64,
}

impl Observer {
    /// The observer of a run of `spec` with `bodies`: rows of `n_columns` values, `n_times` of them.
    pub(super) fn new(
        spec: &ScenarioSpec,
        bodies: &Bodies,
        opts: &RunOptions,
        n_columns: usize,
        n_times: usize,
        is_row: Vec<bool>,
    ) -> Result<Self, CoreError> {
        let s = &spec.simulation;
        let gg = if spec.torque.gravity_gradient { Some(spec.orbit().rate_rad_s) } else { None };
        let static_after = bodies.static_after_s();
        // The Jacobi integral holds only for fixed geometry under gravity gradient alone.
        let jacobi_from_s = if gg.is_some() && spec.torque.constant_body_nm == [0.0; 3] {
            static_after.max(0.0)
        } else {
            f64::INFINITY
        };
        let n_values =
            if opts.keep_rows { n_columns } else { 0 } + if opts.massprops { MASSPROPS_COLUMNS.len() } else { 0 };
        if n_values > 0 {
            super::memory::check_fits(n_times, n_values, super::memory::available_bytes(), s.t_end_s, s.output_step_s)?;
        }
        let data = super::memory::reserve(if opts.keep_rows { n_times * n_columns } else { 0 }, "timeseries")?;
        let massprops = match opts.massprops {
            true => Some(super::memory::reserve(n_times * MASSPROPS_COLUMNS.len(), "mass properties")?),
            false => None,
        };
        Ok(Observer {
            model: AttitudeDynamics::new(spec.carrier(), bodies.clone(), spec.orbit(), s.norm_gain_per_s),
            keep_rows: opts.keep_rows,
            n_columns,
            data,
            row: Vec::with_capacity(n_columns),
            prev_angles: None,
            initial_angles: [0.0; 3],
            kn0: None,
            max_dkn: 0.0,
            max_kn: 0.0,
            max_imp: 0.0,
            max_kr: 0.0,
            max_w: 0.0,
            max_qn: 0.0,
            last: FinalState::default(),
            last_impulse: Vector3::zeros(),
            n_rows: 0,
            body_peak_kr: vec![0.0; bodies.items.len()],
            gg,
            zenith_axis: spec.zenith_axis_b()?,
            max_gg: 0.0,
            jacobi_from_s,
            jacobi0: None,
            jacobi_scale: 0.0,
            max_dj: 0.0,
            jacobi_rows: 0,
            zenith: vec![],
            error_at_s: if spec.output.target_at == TargetAt::DeploymentEnd {
                static_after.max(0.0)
            } else {
                s.t_end_s
            },
            error_q: None,
            cancel: opts.cancel.clone(),
            massprops,
            progress: opts.progress.clone(),
            is_row: if is_row.iter().all(|&r| r) { vec![] } else { is_row },
            calls: 0,
            window: match (spec.output.target_window_s, spec.output.target_krylov_deg) {
                (Some(w), Some(a)) => {
                    let a = a.map(f64::to_radians);
                    Some(TargetWindow {
                        from_s: s.t_end_s - w,
                        target_q: krylov_to_quat(a[0], a[1], a[2]),
                        max_error_deg: 0.0,
                        samples: 0,
                    })
                }
                _ => None,
            },
            final_rate_rel_orbital: f64::NAN,
        })
    }

    /// The relative drift of the Jacobi integral, judged only when the geometry is fixed over
    /// at least two output rows.
    pub(super) fn jacobi_rel_drift(&self) -> Option<f64> {
        if self.jacobi_rows >= 2 {
            self.jacobi0.map(|_| self.max_dj / self.jacobi_scale.max(1e-300))
        } else {
            None
        }
    }

    pub(super) fn observe(&mut self, t: f64, y: &[f64]) -> Result<(), CoreError> {
        if let Some(c) = &self.cancel {
            if c.load(Ordering::Relaxed) {
                return Err(CoreError::Cancelled);
            }
        }
        if let Some(p) = &self.progress {
            p.store(t.to_bits(), Ordering::Relaxed);
        }
        let q = [y[0], y[1], y[2], y[3]];
        let qn = quat_normalized(&q);
        if let Some(win) = &mut self.window {
            if t >= win.from_s {
                win.max_error_deg = win.max_error_deg.max(error_angle_deg(&win.target_q, &qn));
                win.samples += 1;
            }
        }
        let call = self.calls;
        self.calls += 1;
        if !self.is_row.is_empty() && !self.is_row[call] {
            return Ok(()); // a point of the integration inside the target window, not a row
        }
        let props = self.model.system_props(t)?;
        let raw = quat_to_krylov(&qn);
        let ang = match self.prev_angles {
            None => {
                self.initial_angles = raw;
                raw
            }
            Some(p) => [raw[0], unwrap_angle(p[1], raw[1]), unwrap_angle(p[2], raw[2])],
        };
        self.prev_angles = Some(ang);
        let kn = self.model.angular_momentum_n(t, y, &props);
        let impulse = if y.len() >= STATE_DIM_IMPULSE { self.model.impulse_n(t, y) } else { Vector3::zeros() };
        let kn0 = *self.kn0.get_or_insert(kn);
        let dkn = if y.len() >= STATE_DIM_IMPULSE { (kn - kn0 - impulse).norm() } else { (kn - kn0).norm() };
        let kr = props.kr_kgm2_s;
        let w = Vector3::new(y[4], y[5], y[6]);
        self.max_dkn = self.max_dkn.max(dkn);
        self.max_kn = self.max_kn.max(kn.norm());
        self.max_imp = self.max_imp.max(impulse.norm());
        self.max_kr = self.max_kr.max(kr.norm());
        self.max_w = self.max_w.max(w.norm());
        self.max_qn = self.max_qn.max((quat_norm2(&q).sqrt() - 1.0).abs());
        self.last_impulse = impulse;
        for i in 0..self.body_peak_kr.len() {
            let h = self.model.bodies.body_props(i, t).h_rel_kgm2_s.norm();
            self.body_peak_kr[i] = self.body_peak_kr[i].max(h);
        }
        if self.error_q.is_none() && t >= self.error_at_s {
            self.error_q = Some((t, qn));
        }
        let deg = ang.map(f64::to_degrees);
        self.last = FinalState { t_s: t, q, krylov_deg: deg, omega_rad_s: [w.x, w.y, w.z] };
        self.final_rate_rel_orbital = (w - self.model.orbit.rate_rad_s * dcm_row2(&qn)).norm();
        self.n_rows += 1;
        let mut gg_vals = None;
        if let Some(rate) = self.gg {
            let tg = gravity_gradient_b(&qn, &props.theta_kgm2, rate);
            self.max_gg = self.max_gg.max(tg.norm());
            let (j, scale) = jacobi(&qn, &w, &props.theta_kgm2, &props.kr_kgm2_s, rate);
            if t >= self.jacobi_from_s {
                let j0 = *self.jacobi0.get_or_insert(j);
                self.jacobi_scale = self.jacobi_scale.max(scale);
                self.max_dj = self.max_dj.max((j - j0).abs());
                self.jacobi_rows += 1;
            }
            let za = zenith_angle_deg(&qn, self.zenith_axis);
            self.zenith.push((t, za));
            gg_vals = Some((tg, j, za));
        }
        if self.keep_rows {
            self.push_row(t, &q, &deg, &w, &props, &kn, dkn, gg_vals);
        }
        self.push_massprops(t, &props);
        Ok(())
    }

    /// Append one output row (the column order of [`super::COLUMNS`], then the centre of mass,
    /// the bodies' columns and the gravity-gradient columns). A list of values, long by nature.
    #[allow(clippy::too_many_arguments)]
    fn push_row(
        &mut self,
        t: f64,
        q: &[f64; 4],
        deg: &[f64; 3],
        w: &Vector3<f64>,
        props: &SystemProps,
        kn: &Vector3<f64>,
        dkn: f64,
        gg_vals: Option<(Vector3<f64>, f64, f64)>,
    ) {
        let kr = props.kr_kgm2_s;
        let ds = self.model.bodies.deployment_state(t);
        let th = props.theta_kgm2;
        let rc = props.r_c_m;
        self.row.clear();
        self.row.extend_from_slice(&[
            t,
            q[0],
            q[1],
            q[2],
            q[3],
            deg[0],
            deg[1],
            deg[2],
            w.x,
            w.y,
            w.z,
            ds.psi_rad,
            ds.s_m,
            ds.rk_m,
            th[(0, 0)],
            th[(1, 1)],
            th[(2, 2)],
            th[(0, 1)],
            th[(0, 2)],
            th[(1, 2)],
            kr.x,
            kr.y,
            kr.z,
            kn.x,
            kn.y,
            kn.z,
            dkn,
            rc.x,
            rc.y,
            rc.z,
        ]);
        for b in &self.model.bodies.items {
            self.row.push(b.body.progress(t));
            if b.body.coordinate_name().is_some() {
                self.row.push(b.body.coordinate(t).v);
            }
            b.body.extra_values(t, &mut self.row);
        }
        if let Some((tg, j, za)) = gg_vals {
            self.row.extend_from_slice(&[tg.x, tg.y, tg.z, j, za]);
        }
        debug_assert_eq!(self.row.len(), self.n_columns);
        self.data.extend_from_slice(&self.row);
    }

    /// Append one row of the mass properties (`--massprops`), [`MASSPROPS_COLUMNS`] order.
    fn push_massprops(&mut self, t: f64, props: &SystemProps) {
        let kr = props.kr_kgm2_s;
        if let Some(mp) = &mut self.massprops {
            let (th, td, rc, kd) = (props.theta_kgm2, props.theta_dot_kgm2_s, props.r_c_m, props.kr_dot_kgm2_s2);
            mp.extend_from_slice(&[
                t,
                props.mass_kg,
                rc.x,
                rc.y,
                rc.z,
                th[(0, 0)],
                th[(1, 1)],
                th[(2, 2)],
                th[(0, 1)],
                th[(0, 2)],
                th[(1, 2)],
                td[(0, 0)],
                td[(1, 1)],
                td[(2, 2)],
                td[(0, 1)],
                td[(0, 2)],
                td[(1, 2)],
                kr.x,
                kr.y,
                kr.z,
                kd.x,
                kd.y,
                kd.z,
            ]);
        }
    }
}
