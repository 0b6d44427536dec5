//! Circular orbit defining the orbital frame O in the inertial frame N.
//!
//! O: x along the orbital velocity, y along the orbit normal, z = x × y along the local vertical
//! (zenith). With RAAN Ω, inclination i and argument of latitude `u = u0 + ω_o t`:
//! `r̂ = (cosΩ cos u − sinΩ sin u cos i, sinΩ cos u + cosΩ sin u cos i, sin u sin i)`,
//! `ĥ = (sinΩ sin i, −cosΩ sin i, cos i)`, `v̂ = ĥ × r̂`; the O→N matrix has columns (v̂, ĥ, r̂).

use crate::error::CoreError;
use crate::math::{quat_from_dcm, quat_mul, quat_normalized, Quat};
use nalgebra::{Matrix3, Vector3};

/// Earth's gravitational parameter [m³/s²].
pub const MU_EARTH_M3_S2: f64 = 3.986004418e14;
/// Earth's equatorial radius [m].
pub const R_EARTH_M: f64 = 6378137.0;

/// A circular orbit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CircularOrbit {
    /// Orbital rate ω_o [rad/s].
    pub rate_rad_s: f64,
    /// RAAN Ω [rad].
    pub raan_rad: f64,
    /// Inclination i [rad].
    pub inclination_rad: f64,
    /// Argument of latitude at t = 0 [rad].
    pub arg_latitude0_rad: f64,
    sin_cos_raan: (f64, f64),
    sin_cos_inc: (f64, f64),
}

impl CircularOrbit {
    /// Orbit at `altitude_m` above the equatorial radius (angles in radians).
    pub fn new(altitude_m: f64, raan_rad: f64, inclination_rad: f64, arg_latitude0_rad: f64) -> Self {
        let r = R_EARTH_M + altitude_m;
        CircularOrbit {
            rate_rad_s: (MU_EARTH_M3_S2 / (r * r * r)).sqrt(),
            raan_rad,
            inclination_rad,
            arg_latitude0_rad,
            sin_cos_raan: raan_rad.sin_cos(),
            sin_cos_inc: inclination_rad.sin_cos(),
        }
    }

    /// O→N rotation matrix at `t_s`: `v_N = dcm_no v_O`.
    pub fn dcm_no(&self, t_s: f64) -> Matrix3<f64> {
        let (so, co) = self.sin_cos_raan;
        let (si, ci) = self.sin_cos_inc;
        let (su, cu) = (self.arg_latitude0_rad + self.rate_rad_s * t_s).sin_cos();
        let r = Vector3::new(co * cu - so * su * ci, so * cu + co * su * ci, su * si);
        let h = Vector3::new(so * si, -co * si, ci);
        let v = h.cross(&r);
        Matrix3::from_columns(&[v, h, r])
    }
}

/// Inertial attitude `q_NB = q_NO ∘ Λ` (scalar first, unit norm) at each `t_s[i]` from the
/// O→B quaternions `q_ob[i]`: `R(q_NB) = dcm_no(t) R(Λ)`, so `v_N = R(q_NB) v_B`. The sign is
/// made continuous (consecutive quaternions have a non-negative dot product; the first has a
/// non-negative scalar part), as attitude ephemerides expect.
pub fn inertial_attitude(orbit: &CircularOrbit, t_s: &[f64], q_ob: &[Quat]) -> Vec<Quat> {
    let mut out: Vec<Quat> = Vec::with_capacity(t_s.len());
    for (&t, q) in t_s.iter().zip(q_ob) {
        let mut q_nb = quat_normalized(&quat_mul(&quat_from_dcm(&orbit.dcm_no(t)), &quat_normalized(q)));
        let flip = match out.last() {
            None => q_nb[0] < 0.0,
            Some(p) => p.iter().zip(&q_nb).map(|(a, b)| a * b).sum::<f64>() < 0.0,
        };
        if flip {
            q_nb = q_nb.map(|x| -x);
        }
        out.push(q_nb);
    }
    out
}

/// Check `simulation.epoch_utc`: `YYYY-MM-DD[THH:MM[:SS[.fff]]]` with an optional `Z` or
/// `+00:00` (the epoch is UTC; other offsets are refused rather than silently reinterpreted),
/// a year from 1957 to 2500 (spaceflight; every writer, including the CCSDS day-of-year
/// format, can represent it), and a valid calendar date and time of day.
pub fn check_epoch(text: &str) -> Result<(), CoreError> {
    let allowed = "an ISO 8601 UTC date-time from 1957 to 2500, e.g. \"2026-01-01T00:00:00\" (no offset, Z or +00:00)";
    let bad =
        |problem: &str| Err(CoreError::config("simulation.epoch_utc", crate::error::fmt_str(text), problem, allowed));
    let mut t = text.trim();
    if t != text || t.is_empty() {
        return bad("is not an ISO 8601 date-time");
    }
    for suffix in ["Z", "+00:00", "+0000"] {
        if let Some(s) = t.strip_suffix(suffix) {
            t = s;
            break;
        }
    }
    let (date, time) = match t.split_once(['T', ' ']) {
        Some((d, tm)) => (d, Some(tm)),
        None => (t, None),
    };
    let num = |s: &str| -> Option<u32> {
        if !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit()) {
            s.parse().ok()
        } else {
            None
        }
    };
    let dp: Vec<&str> = date.split('-').collect();
    if dp.len() != 3 || dp[0].len() != 4 || dp[1].len() != 2 || dp[2].len() != 2 {
        return bad("is not an ISO 8601 date-time");
    }
    let (Some(y), Some(m), Some(d)) = (num(dp[0]), num(dp[1]), num(dp[2])) else {
        return bad("is not an ISO 8601 date-time");
    };
    if !(1957..=2500).contains(&y) {
        return bad("has a year outside 1957..2500");
    }
    let leap = (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
    let mdays = [31, if leap { 29 } else { 28 }, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31];
    if !(1..=12).contains(&m) || d < 1 || d > mdays[(m - 1) as usize] {
        return bad("is not a calendar date");
    }
    if let Some(tm) = time {
        if tm.contains(['+', '-']) {
            return bad("has a UTC offset other than Z or +00:00");
        }
        let (hms, frac) = match tm.split_once('.') {
            Some((a, f)) => (a, Some(f)),
            None => (tm, None),
        };
        if let Some(f) = frac {
            if num(f).is_none() && !f.is_empty() {
                return bad("is not an ISO 8601 date-time");
            }
        }
        let p: Vec<&str> = hms.split(':').collect();
        if !(2..=3).contains(&p.len()) || p.iter().any(|x| x.len() != 2) {
            return bad("is not an ISO 8601 date-time");
        }
        let v: Vec<Option<u32>> = p.iter().map(|x| num(x)).collect();
        if v.iter().any(|x| x.is_none()) {
            return bad("is not an ISO 8601 date-time");
        }
        let (h, mi, s) = (v[0].unwrap_or(0), v[1].unwrap_or(0), v.get(2).copied().flatten().unwrap_or(0));
        if h == 24 && mi == 0 && s == 0 {
            return bad("is the end of the day, which ISO 8601 writes as 24:00:00 (write the next day's 00:00:00)");
        }
        if h > 23 || mi > 59 {
            return bad("is not a time of day");
        }
        if s > 59 {
            return bad("is not a time of day (leap seconds are not supported)");
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::dcm_from_quat;

    /// `R(q_NB) = dcm_no R(Λ)` at every time and the sign never jumps.
    #[test]
    fn inertial_attitude_composes_orbit_and_body_attitude() {
        let o = CircularOrbit::new(600e3, 0.4, 1.0, 0.3);
        let t: Vec<f64> = (0..400).map(|k| k as f64 * 20.0).collect();
        let q: Vec<Quat> = t.iter().map(|&x| crate::math::krylov_to_quat(0.3, 0.002 * x, -0.1)).collect();
        let q_nb = inertial_attitude(&o, &t, &q);
        for i in 0..t.len() {
            let r = o.dcm_no(t[i]) * dcm_from_quat(&q[i]);
            assert!((dcm_from_quat(&q_nb[i]) - r).abs().max() < 1e-14);
            if i > 0 {
                let d: f64 = q_nb[i].iter().zip(&q_nb[i - 1]).map(|(a, b)| a * b).sum();
                assert!(d > 0.0);
            }
        }
        assert!(q_nb[0][0] >= 0.0);
    }

    /// The frame is orthonormal and right-handed, and turns about its y axis at ω_o.
    /// B21 of the 0.2 robustness report: 24:00:00 was refused as a leap second.
    #[test]
    fn end_of_day_and_bad_times_are_named() {
        let e = check_epoch("2026-01-01T24:00:00").unwrap_err().to_string();
        assert!(e.contains("end of the day") && e.contains("next day's 00:00:00"), "{e}");
        let e = check_epoch("2026-01-01T23:59:60").unwrap_err().to_string();
        assert!(e.contains("leap seconds"), "{e}");
        let e = check_epoch("2026-01-01T12:61:00").unwrap_err().to_string();
        assert!(e.contains("is not a time of day") && !e.contains("leap"), "{e}");
        assert!(check_epoch("2026-01-02T00:00:00").is_ok());
    }

    #[test]
    fn orbital_frame_turns_about_orbit_normal() {
        let o = CircularOrbit::new(600e3, 0.3, 1.0, 0.2);
        let (a, b) = (o.dcm_no(100.0), o.dcm_no(100.0 + 1e-3));
        assert!((a.transpose() * a - Matrix3::identity()).abs().max() < 1e-15);
        assert!((a.determinant() - 1.0).abs() < 1e-15);
        // dA/dt = A [ω_O]× with ω_O = (0, ω_o, 0) in O
        let dadt = (b - o.dcm_no(100.0 - 1e-3)) / 2e-3;
        let w = Matrix3::new(0.0, 0.0, o.rate_rad_s, 0.0, 0.0, 0.0, -o.rate_rad_s, 0.0, 0.0);
        assert!((dadt - a * w).abs().max() < 1e-10);
        // period of a 600 km orbit: 5801 s
        assert!((std::f64::consts::TAU / o.rate_rad_s - 5801.0).abs() < 2.0);
    }
}
