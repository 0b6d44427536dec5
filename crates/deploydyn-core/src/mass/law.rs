//! Programmes of the carried bodies, and the `[bodies.law]` keys and rules that build them.
//!
//! Prescribed drum-angle programme `ψ(t)`: opening ramp, coast at constant speed, closing ramp.
//!
//! With total drum turn Ψ, duration T, ramp time τ and start t0, the coast speed is
//! `V = Ψ/(T − τ)`. On the opening ramp `u = (t − t0)/τ`: `ψ = V τ G(u)`, `ψ̇ = V g(u)`,
//! `ψ̈ = (V/τ) g'(u)`; on the coast `ψ = V τ/2 + V (t − t0 − τ)`; on the closing ramp
//! `w = (t0 + T − t)/τ`: `ψ = Ψ − V τ G(w)`, `ψ̇ = V g(w)`, `ψ̈ = −(V/τ) g'(w)`. Before t0, ψ = 0;
//! after t0 + T, ψ = Ψ. `g` rises from 0 to 1 with `G(1) = ∫₀¹ g = 1/2`, so ψ is continuous.

use super::csvtable::read_csv_table;
use super::ctx::Ctx;
use super::interp::{
    clamped_spline_m, cubic_eval, cubic_range, hermite_eval, locate, monotone_slopes, quintic_eval, quintic_range,
};
use crate::error::{fmt_val, CoreError};
use crate::keys::KeyType::*;
use crate::keys::{k, DefaultValue, KeyDoc};
use crate::math::Jet;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Ramp shape `g(u)` on `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RampShape {
    /// `g = 35u⁴ − 84u⁵ + 70u⁶ − 20u⁷` (g, g', g'', g''' vanish at u = 0 and g', g'', g''' at 1).
    #[default]
    Septic,
    /// `g = u − sin(2πu)/(2π)`.
    Cycloidal,
}

impl RampShape {
    /// `(G(u), g(u), g'(u))` with `G = ∫₀ᵘ g`.
    #[inline]
    pub fn eval(self, u: f64) -> (f64, f64, f64) {
        match self {
            RampShape::Septic => {
                let u2 = u * u;
                let u3 = u2 * u;
                let u4 = u2 * u2;
                let big_g = u4 * u * (7.0 + u * (-14.0 + u * (10.0 - 2.5 * u)));
                let g = u4 * (35.0 + u * (-84.0 + u * (70.0 - 20.0 * u)));
                let om = 1.0 - u;
                let gp = 140.0 * u3 * om * om * om;
                (big_g, g, gp)
            }
            RampShape::Cycloidal => {
                let tp = std::f64::consts::TAU;
                let (s, c) = (tp * u).sin_cos();
                (0.5 * u * u - (1.0 - c) / (tp * tp), u - s / tp, 1.0 - c)
            }
        }
    }
}

/// The three-phase drum-angle law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DrumLaw {
    /// Start time t0 [s].
    pub start_s: f64,
    /// Duration T [s].
    pub duration_s: f64,
    /// Ramp time τ [s].
    pub ramp_s: f64,
    /// Total drum turn Ψ [rad].
    pub total_turn_rad: f64,
    /// Ramp shape.
    pub shape: RampShape,
}

impl DrumLaw {
    /// Coast speed `V = Ψ/(T − τ)` [rad/s].
    #[inline]
    pub fn coast_speed_rad_s(&self) -> f64 {
        self.total_turn_rad / (self.duration_s - self.ramp_s)
    }

    /// `ψ(t)` as a jet `(ψ, ψ̇, ψ̈)`.
    #[inline]
    pub fn psi(&self, t_s: f64) -> Jet {
        let (t0, big_t, tau) = (self.start_s, self.duration_s, self.ramp_s);
        let v = self.coast_speed_rad_s();
        let dt = t_s - t0;
        if dt <= 0.0 {
            Jet::c(0.0)
        } else if dt >= big_t {
            Jet::c(self.total_turn_rad)
        } else if dt < tau {
            let (gg, g, gp) = self.shape.eval(dt / tau);
            Jet::new(v * tau * gg, v * g, v / tau * gp)
        } else if dt <= big_t - tau {
            Jet::new(v * tau * 0.5 + v * (dt - tau), v, 0.0)
        } else {
            let (gg, g, gp) = self.shape.eval((big_t - dt) / tau);
            Jet::new(self.total_turn_rad - v * tau * gg, v * g, -v / tau * gp)
        }
    }

    /// Phase boundaries t0, t0 + τ, t0 + T − τ, t0 + T.
    pub fn breakpoints_s(&self) -> Vec<f64> {
        let t0 = self.start_s;
        vec![t0, t0 + self.ramp_s, t0 + self.duration_s - self.ramp_s, t0 + self.duration_s]
    }
}

/// A deployment programme: the natural coordinate of a body (drum angle, hinge angle, slide
/// distance) as a function of time, from 0 to its total `total` (Ψ, angle, distance). Progress is
/// `p(t) = coordinate(t, 1.0)`. Every body's law is one of these; it is the only place where a
/// body's timing lives.
#[derive(Debug, Clone, PartialEq)]
pub enum Law {
    /// The paper's three-phase law (opening ramp, coast, closing ramp).
    Ramp(RampLaw),
    /// Progress interpolated from user samples ([`TableLaw`]).
    Table(TableLaw),
    /// A designed speed profile through interior knots ([`SplineLaw`]).
    Spline(SplineLaw),
}

/// Timing of the three-phase law (docs/model.md, "Deployment law ψ(t)").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RampLaw {
    /// Start t0 [s].
    pub start_s: f64,
    /// Duration T [s].
    pub duration_s: f64,
    /// Ramp time τ [s].
    pub ramp_s: f64,
    /// Ramp shape.
    pub shape: RampShape,
}

impl RampLaw {
    /// The drum law with total turn `total` (the same arithmetic as [`DrumLaw::psi`]).
    #[inline]
    pub fn drum(&self, total: f64) -> DrumLaw {
        DrumLaw {
            start_s: self.start_s,
            duration_s: self.duration_s,
            ramp_s: self.ramp_s,
            total_turn_rad: total,
            shape: self.shape,
        }
    }
}

impl Law {
    /// The coordinate jet `(q, q̇, q̈)` at `t_s` for a total travel `total`: 0 before the start,
    /// `total` after the end.
    #[inline]
    pub fn coordinate(&self, t_s: f64, total: f64) -> Jet {
        match self {
            Law::Ramp(r) => r.drum(total).psi(t_s),
            Law::Table(l) => l.progress(t_s) * total,
            Law::Spline(l) => l.progress(t_s) * total,
        }
    }

    /// Progress `p(t)` from 0 to 1 with its derivatives.
    #[inline]
    pub fn progress(&self, t_s: f64) -> Jet {
        self.coordinate(t_s, 1.0)
    }

    /// Time the motion starts [s].
    pub fn start_s(&self) -> f64 {
        match self {
            Law::Ramp(r) => r.start_s,
            Law::Table(l) => l.start_s(),
            Law::Spline(l) => l.start_s(),
        }
    }

    /// Time the motion ends (p = 1 from then on) [s].
    pub fn end_s(&self) -> f64 {
        match self {
            Law::Ramp(r) => r.start_s + r.duration_s,
            Law::Table(l) => l.end_s(),
            Law::Spline(l) => l.end_s(),
        }
    }

    /// Times where the law is less smooth (adaptive integrators step onto them).
    pub fn breakpoints_s(&self) -> Vec<f64> {
        match self {
            Law::Ramp(r) => r.drum(1.0).breakpoints_s(),
            Law::Table(l) => l.breakpoints_s(),
            Law::Spline(l) => l.breakpoints_s(),
        }
    }

    /// A note on how the law is interpolated where it differs from what its key documents.
    pub fn note(&self) -> Option<&str> {
        match self {
            Law::Table(l) => l.note(),
            _ => None,
        }
    }
}

/// How a [`TableLaw`] interpolates between its samples.
#[derive(Debug, Clone, PartialEq)]
enum TableInterp {
    /// C² cubic spline with zero end slopes; `m` are its second derivatives at the samples.
    Cubic { m: Vec<f64> },
    /// Monotone cubic Hermite (Fritsch–Carlson, C¹); `slope` are its node slopes [1/s]. Used where
    /// the C² spline would leave the range of its samples; `note` says where and by how much.
    Monotone { slope: Vec<f64>, note: String },
    /// Quintic Hermite through the given progress, rate and acceleration.
    Quintic { rate: Vec<f64>, accel: Vec<f64> },
}

/// Progress `p(t)` interpolated from user samples `(t_i, p_i[, ṗ_i, p̈_i])`, with `t_i` measured
/// from the law's start `start_s`.
///
/// * With rate and acceleration columns: the quintic Hermite interpolant on every interval
///   (value, rate and acceleration match the samples, so p is C²).
/// * Without: the C² cubic spline through the progress samples with zero first derivative at
///   the first and the last sample (the complete, "clamped" spline; the law is a rest-to-rest
///   programme, and zero end slopes join the held values outside the table with a continuous
///   rate), provided that on every interval it stays within the two samples' range (checked
///   exactly, to [`PROGRESS_CLIP_TOL`]). Where it does not (a steep step between flat stretches
///   makes a spline ring: a monotone 4-sample table swung a hinge from −38° to 128°), the whole
///   table is interpolated by the monotone cubic Hermite of Fritsch and Carlson instead, which
///   never leaves its samples' range (C¹: p̈ jumps at the samples, which become breakpoints), and
///   the scenario check warns, naming the interval.
/// * With rates: the quintic must keep progress within `[0, 1]` (to [`PROGRESS_CLIP_TOL`]) on every
///   interval, or the table is refused naming the interval (the given rates cannot be changed).
/// * Before the first sample p is the first row's value (normally 0), after the last sample the
///   last row's value, both with zero rates.
///
/// Breakpoints are only the first and last sample times: inside the table p is C² in both modes
/// (only the third derivative jumps at samples, which a fixed-step RK4 does not notice), and a
/// table of 1e5 rows would otherwise force an adaptive integrator onto every sample.
#[derive(Debug, Clone, PartialEq)]
pub struct TableLaw {
    start_s: f64,
    t_s: Vec<f64>,
    p: Vec<f64>,
    interp: TableInterp,
}

/// Tolerance [-] within which progress outside `[0, 1]` is clipped instead of rejected.
pub const PROGRESS_CLIP_TOL: f64 = 1e-9;

/// CSV columns of a table law: required, then optional (both optional ones or neither).
pub const TABLE_LAW_COLUMNS: ([&str; 2], [&str; 2]) =
    (["t_s", "progress"], ["progress_rate_1_s", "progress_accel_1_s2"]);

impl TableLaw {
    /// Build from samples: `t_s` [s] from `start_s` [s], progress `p` [-] in `[0, 1]` (within
    /// [`PROGRESS_CLIP_TOL`], then clipped), optionally `(rate [1/s], accel [1/s²])`. Errors name
    /// `key`, `source` (the file or other origin) and the 1-based data row.
    pub fn new(
        start_s: f64,
        t_s: Vec<f64>,
        p: Vec<f64>,
        rate_accel: Option<(Vec<f64>, Vec<f64>)>,
        key: &str,
        source: &str,
    ) -> Result<Self, CoreError> {
        let rows: Vec<String> = (1..=t_s.len()).map(|i| format!("row {i}")).collect();
        Self::build(start_s, t_s, p, rate_accel, key, source, &rows)
    }

    /// Load from a CSV file with columns `t_s, progress` and optionally both
    /// `progress_rate_1_s, progress_accel_1_s2` (see [`super::csvtable::read_csv_columns`]);
    /// errors name the file and the 1-based line.
    pub fn from_csv(path: &Path, key: &str, start_s: f64) -> Result<Self, CoreError> {
        let (req, opt) = TABLE_LAW_COLUMNS;
        let tab = read_csv_table(path, key, &req, &opt)?;
        let file = path.display().to_string();
        let rate = tab.column(opt[0]).map(<[f64]>::to_vec);
        let accel = tab.column(opt[1]).map(<[f64]>::to_vec);
        let ra = match (rate, accel) {
            (Some(r), Some(a)) => Some((r, a)),
            (None, None) => None,
            _ => {
                return Err(CoreError::config(
                    key,
                    &file,
                    "gives only one of progress_rate_1_s and progress_accel_1_s2",
                    "both columns (quintic Hermite) or neither (cubic spline)",
                ))
            }
        };
        let rows: Vec<String> = tab.lines.iter().map(|l| format!("line {l}")).collect();
        let t = tab.column("t_s").unwrap_or_default().to_vec();
        let p = tab.column("progress").unwrap_or_default().to_vec();
        Self::build(start_s, t, p, ra, key, &file, &rows)
    }

    fn build(
        start_s: f64,
        t_s: Vec<f64>,
        mut p: Vec<f64>,
        rate_accel: Option<(Vec<f64>, Vec<f64>)>,
        key: &str,
        source: &str,
        rows: &[String],
    ) -> Result<Self, CoreError> {
        if !start_s.is_finite() {
            return Err(CoreError::config(key, start_s, "is not a finite start time", "a finite number of seconds"));
        }
        let n = t_s.len();
        if n < 2 || p.len() != n {
            return Err(CoreError::config(
                key,
                source,
                format!("has {n} time samples and {} progress samples", p.len()),
                "at least two rows, one progress per time",
            ));
        }
        let bad = |i: usize, what: &str, val: f64, allowed: &str| {
            CoreError::config(key, val, format!("{what} in {source} {}", rows[i]), allowed.to_string())
        };
        for i in 0..n {
            if !t_s[i].is_finite() {
                return Err(bad(i, "time is not finite", t_s[i], "finite t_s"));
            }
            if i > 0 && t_s[i] <= t_s[i - 1] {
                return Err(bad(i, "time does not increase", t_s[i], "strictly increasing t_s"));
            }
            if !p[i].is_finite() {
                return Err(bad(i, "progress is not finite", p[i], "finite progress in [0, 1]"));
            }
            if p[i] < -PROGRESS_CLIP_TOL || p[i] > 1.0 + PROGRESS_CLIP_TOL {
                return Err(bad(i, "progress is outside [0, 1]", p[i], "progress in [0, 1] (within 1e-9)"));
            }
            p[i] = p[i].clamp(0.0, 1.0);
        }
        let interp = match rate_accel {
            None => Self::cubic_or_monotone(&t_s, &p, rows)?,
            Some((rate, accel)) => {
                if rate.len() != n || accel.len() != n {
                    return Err(CoreError::config(
                        key,
                        source,
                        "rate or acceleration column length differs",
                        "one value per row",
                    ));
                }
                for i in 0..n {
                    if !rate[i].is_finite() {
                        return Err(bad(i, "progress rate is not finite", rate[i], "finite numbers"));
                    }
                    if !accel[i].is_finite() {
                        return Err(bad(i, "progress acceleration is not finite", accel[i], "finite numbers"));
                    }
                }
                for i in 0..n - 1 {
                    let (lo, hi) = quintic_range(&t_s, &p, &rate, &accel, i);
                    let worst = if lo.is_nan() || hi.is_nan() {
                        f64::NAN
                    } else if -lo > hi - 1.0 {
                        lo
                    } else {
                        hi
                    };
                    if !(lo >= -PROGRESS_CLIP_TOL && hi <= 1.0 + PROGRESS_CLIP_TOL) {
                        return Err(CoreError::config(
                            key,
                            fmt_val(worst),
                            format!(
                                "is the progress the quintic through the given rates reaches between {} and {} of {source}",
                                rows[i],
                                rows[i + 1]
                            ),
                            "rates and accelerations that keep progress in [0, 1], or no rate columns (monotone interpolation)",
                        ));
                    }
                }
                TableInterp::Quintic { rate, accel }
            }
        };
        Ok(TableLaw { start_s, t_s, p, interp })
    }

    /// The C² clamped spline if it stays within its samples' range on every interval, else the
    /// monotone cubic Hermite with a note naming the first interval where the spline left it.
    fn cubic_or_monotone(t_s: &[f64], p: &[f64], rows: &[String]) -> Result<TableInterp, CoreError> {
        let m = clamped_spline_m(t_s, p);
        for i in 0..t_s.len() - 1 {
            let (lo, hi) = cubic_range(t_s, p, &m, i);
            let (a, b) = (p[i].min(p[i + 1]), p[i].max(p[i + 1]));
            if lo >= a - PROGRESS_CLIP_TOL && hi <= b + PROGRESS_CLIP_TOL {
                continue;
            }
            let reach = if lo.is_nan() {
                "non-finite values".to_string()
            } else if a - lo > hi - b {
                format!("p = {}", fmt_val(lo))
            } else {
                format!("p = {}", fmt_val(hi))
            };
            let secant: Vec<f64> = (0..t_s.len() - 1).map(|j| (p[j + 1] - p[j]) / (t_s[j + 1] - t_s[j])).collect();
            let note = format!(
                "the C² spline through the table leaves its samples between {} and {} ({reach}): progress is \
                 the monotone cubic (Fritsch–Carlson, C¹: p̈ jumps at the samples) instead; denser samples near \
                 the steep change give the C² spline",
                rows[i],
                rows[i + 1]
            );
            return Ok(TableInterp::Monotone { slope: monotone_slopes(&secant), note });
        }
        Ok(TableInterp::Cubic { m })
    }

    /// Why the table is not interpolated as documented first, if it is not (one phrase).
    pub fn note(&self) -> Option<&str> {
        match &self.interp {
            TableInterp::Monotone { note, .. } => Some(note),
            _ => None,
        }
    }

    /// Progress jet `(p, ṗ [1/s], p̈ [1/s²])` at absolute time `t_s` [s].
    #[inline]
    pub fn progress(&self, t_s: f64) -> Jet {
        let x = t_s - self.start_s;
        let n = self.t_s.len();
        if x <= self.t_s[0] {
            return Jet::c(self.p[0]);
        }
        if x >= self.t_s[n - 1] {
            return Jet::c(self.p[n - 1]);
        }
        let i = locate(&self.t_s, x);
        match &self.interp {
            TableInterp::Cubic { m } => cubic_eval(&self.t_s, &self.p, m, i, x),
            TableInterp::Monotone { slope, .. } => hermite_eval(&self.t_s, &self.p, slope, i, x),
            TableInterp::Quintic { rate, accel } => quintic_eval(&self.t_s, &self.p, rate, accel, i, x),
        }
    }

    /// Absolute time of the first sample [s].
    pub fn start_s(&self) -> f64 {
        self.start_s + self.t_s[0]
    }

    /// Absolute time of the last sample [s].
    pub fn end_s(&self) -> f64 {
        self.start_s + self.t_s[self.t_s.len() - 1]
    }

    /// Times where the law is less smooth [s]: the first and last sample (inside, the C² spline
    /// and the quintic only jump in the third derivative), and every sample of the monotone cubic
    /// (C¹, p̈ jumps there).
    pub fn breakpoints_s(&self) -> Vec<f64> {
        match self.interp {
            TableInterp::Monotone { .. } => self.t_s.iter().map(|t| self.start_s + t).collect(),
            _ => vec![self.start_s(), self.end_s()],
        }
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// Never true (a table law has at least two samples).
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// True when the law interpolates given rates and accelerations (quintic Hermite).
    pub fn is_quintic(&self) -> bool {
        matches!(self.interp, TableInterp::Quintic { .. })
    }
}

/// A designed law: the progress speed `ṗ(t)` is a smooth non-negative curve through `n ≥ 2`
/// relative speeds (`knots`) at the equally spaced interior times `t0 + jT/(n+1)`, j = 1..n, with
/// zero speed and zero acceleration at `t0` and `t0 + T`, scaled so that p rises from 0 to 1
/// exactly over the duration T.
///
/// Construction: in `u = (t − t0)/T` the speed shape `v(u)` is the C¹ piecewise-cubic Hermite
/// interpolant of the nodes `(0, 0), (j/(n+1), knots[j−1]), (1, 0)`. End slopes are 0 (zero
/// acceleration). An interior slope is 0 where the neighbouring secants Δ differ in sign or one is
/// zero, otherwise the mean of the two secants limited in magnitude to `3 min(|Δ_left|, |Δ_right|)`
/// (Fritsch–Carlson 1980: with `0 ≤ m/Δ ≤ 3` at both ends of an interval the cubic is monotone
/// there). So v lies between its node values on every interval, and `v ≥ 0` everywhere since every
/// node value is ≥ 0. Then `p(u) = ∫₀ᵘ v / ∫₀¹ v` is integrated exactly (quartic per interval),
/// `ṗ = v/(I T)`, `p̈ = v'/(I T²)` with `I = ∫₀¹ v`. p is C², its third derivative jumps at knots.
#[derive(Debug, Clone, PartialEq)]
pub struct SplineLaw {
    start_s: f64,
    duration_s: f64,
    knots: Vec<f64>,
    /// Node values `v_j`, j = 0..n+1 (zeros at both ends).
    y: Vec<f64>,
    /// Node slopes `dv/du`.
    slope: Vec<f64>,
    /// `∫₀^{u_j} v du` at every node.
    cum: Vec<f64>,
}

impl SplineLaw {
    /// Build from the start `start_s` [s], duration `duration_s` [s] (> 0) and `knots` (n ≥ 2
    /// relative speeds [-], all finite and ≥ 0, not all 0). `key` names the scenario key in errors.
    pub fn new(start_s: f64, duration_s: f64, knots: Vec<f64>, key: &str) -> Result<Self, CoreError> {
        if !start_s.is_finite() {
            return Err(CoreError::config(format!("{key}.start_s"), start_s, "is not finite", "a finite time [s]"));
        }
        if !(duration_s.is_finite() && duration_s > 0.0) {
            return Err(CoreError::config(
                format!("{key}.duration_s"),
                duration_s,
                "is not a positive duration",
                "> 0 s",
            ));
        }
        if knots.len() < 2 {
            return Err(CoreError::config(format!("{key}.knots"), knots.len(), "knots given", "at least 2 knots"));
        }
        for (i, &k) in knots.iter().enumerate() {
            if !(k.is_finite() && k >= 0.0) {
                return Err(CoreError::config(
                    format!("{key}.knots[{i}]"),
                    k,
                    "is not a finite speed ≥ 0",
                    "finite values ≥ 0",
                ));
            }
        }
        if knots.iter().all(|&k| k == 0.0) {
            return Err(CoreError::config(format!("{key}.knots"), "all 0", "never move", "at least one knot > 0"));
        }
        let n1 = knots.len() + 1; // number of intervals
        let hu = 1.0 / n1 as f64;
        let mut y = Vec::with_capacity(n1 + 1);
        y.push(0.0);
        y.extend_from_slice(&knots);
        y.push(0.0);
        let secant: Vec<f64> = (0..n1).map(|j| (y[j + 1] - y[j]) / hu).collect();
        let slope = monotone_slopes(&secant);
        let mut cum = vec![0.0; n1 + 1];
        for j in 0..n1 {
            cum[j + 1] = cum[j] + hu * 0.5 * (y[j] + y[j + 1]) + hu * hu * (slope[j] - slope[j + 1]) / 12.0;
        }
        Ok(SplineLaw { start_s, duration_s, knots, y, slope, cum })
    }

    /// Start time [s].
    pub fn start_s(&self) -> f64 {
        self.start_s
    }

    /// End time `start + duration` [s].
    pub fn end_s(&self) -> f64 {
        self.start_s + self.duration_s
    }

    /// Duration [s].
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// The interior relative speeds as given [-].
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }

    /// Start, the interior knot times and the end [s] (p''' jumps at the knots).
    pub fn breakpoints_s(&self) -> Vec<f64> {
        let n1 = self.knots.len() + 1;
        (0..=n1).map(|j| self.start_s + self.duration_s * j as f64 / n1 as f64).collect()
    }

    /// Progress jet `(p, ṗ [1/s], p̈ [1/s²])` at `t_s` [s]: 0 before the start, 1 after the end.
    #[inline]
    pub fn progress(&self, t_s: f64) -> Jet {
        let u = (t_s - self.start_s) / self.duration_s;
        if u <= 0.0 {
            return Jet::c(0.0);
        }
        if u >= 1.0 {
            return Jet::c(1.0);
        }
        let n1 = self.knots.len() + 1;
        let hu = 1.0 / n1 as f64;
        let j = ((u * n1 as f64) as usize).min(n1 - 1);
        let s = (u - j as f64 * hu) / hu;
        let (y0, y1, m0, m1) = (self.y[j], self.y[j + 1], self.slope[j] * hu, self.slope[j + 1] * hu);
        let s2 = s * s;
        let s3 = s2 * s;
        let s4 = s2 * s2;
        let v =
            (2.0 * s3 - 3.0 * s2 + 1.0) * y0 + (s3 - 2.0 * s2 + s) * m0 + (3.0 * s2 - 2.0 * s3) * y1 + (s3 - s2) * m1;
        let dv_ds = (6.0 * s2 - 6.0 * s) * (y0 - y1) + (3.0 * s2 - 4.0 * s + 1.0) * m0 + (3.0 * s2 - 2.0 * s) * m1;
        let int = hu
            * ((0.5 * s4 - s3 + s) * y0
                + (0.25 * s4 - 2.0 * s3 / 3.0 + 0.5 * s2) * m0
                + (s3 - 0.5 * s4) * y1
                + (0.25 * s4 - s3 / 3.0) * m1);
        let total = self.cum[n1];
        let big_t = self.duration_s;
        Jet::new((self.cum[j] + int) / total, v / (total * big_t), dv_ds / (hu * total * big_t * big_t))
    }
}

// ---- the scenario side of a programme: `[bodies.law]` ------------------------------------

/// Shape of a body's programme.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LawShape {
    /// Three-phase law with septic ramps.
    #[default]
    Septic,
    /// Three-phase law with cycloidal ramps.
    Cycloidal,
    /// Progress from a CSV table.
    Table,
    /// Progress speed as a smooth curve through `knots`.
    Spline,
}

/// `[bodies.law]`: the programme, progress p(t) from 0 to 1.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LawSpec {
    /// Start [s] (table: the time origin of the table's `t_s`).
    #[serde(default)]
    pub start_s: f64,
    /// Duration [s] (septic, cycloidal, spline).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
    /// Ramp time [s] (septic, cycloidal).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ramp_s: Option<f64>,
    /// Shape.
    #[serde(default)]
    pub shape: LawShape,
    /// CSV file (table).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    /// Interior relative speeds (spline).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub knots: Option<Vec<f64>>,
}

/// Closed set of ramp shapes of the `[deployment]` shorthand.
pub const RAMP_SHAPES: &[&str] = &["septic", "cycloidal"];
/// Closed set of law shapes of `[[bodies]]`.
pub const LAW_SHAPES: &[&str] = &["septic", "cycloidal", "table", "spline"];

/// The `[bodies.law]` keys, shared by every kind with a programme.
pub const KEYS: &[KeyDoc] = &[
    k("bodies.*.law.start_s", Float, "s", "start time of the programme (default 0)")
        .ge(0.0)
        .default(DefaultValue::Float(0.0)),
    k("bodies.*.law.duration_s", Float, "s", "duration (septic, cycloidal, spline)").gt(0.0),
    k("bodies.*.law.ramp_s", Float, "s", "ramp time (septic, cycloidal)").gt(0.0).extra("<= duration_s/2"),
    k("bodies.*.law.shape", Enum, "", "programme shape (default septic)")
        .choices(LAW_SHAPES)
        .default(DefaultValue::Str("septic")),
    k(
        "bodies.*.law.file",
        Path,
        "",
        "shape = table: CSV t_s,progress[,progress_rate_1_s,progress_accel_1_s2], t_s from start_s",
    ),
    k("bodies.*.law.knots", FloatList, "", "shape = spline: n >= 2 interior relative speeds").ge(0.0),
];

/// Check a `[bodies.law]` (or the `[deployment]` shorthand, through its [`Ctx`]) and build the law.
/// Every rule of a programme is here; relative CSV paths resolve against `base_dir`.
pub fn build_law(c: &Ctx, l: &LawSpec, base_dir: Option<&str>) -> Result<Law, CoreError> {
    c.f("law.start_s", l.start_s)?;
    let no_effect = |key: &str, why: &str| {
        c.err(&format!("law.{key}"), "(given)", format!("has no effect with shape = \"{why}\""), "leave it out")
    };
    match l.shape {
        LawShape::Septic | LawShape::Cycloidal => {
            if l.file.is_some() {
                return Err(no_effect("file", shape_name(l.shape)));
            }
            if l.knots.is_some() {
                return Err(no_effect("knots", shape_name(l.shape)));
            }
            let duration = l
                .duration_s
                .ok_or_else(|| c.err("law.duration_s", "(missing)", "is required", c.allowed("law.duration_s")))?;
            let ramp =
                l.ramp_s.ok_or_else(|| c.err("law.ramp_s", "(missing)", "is required", c.allowed("law.ramp_s")))?;
            c.f("law.duration_s", duration)?;
            c.f("law.ramp_s", ramp)?;
            if !(ramp <= 0.5 * duration) {
                return Err(c.err(
                    "law.ramp_s",
                    fmt_val(ramp),
                    format!("exceeds half of {} ({})", c.rel("law.duration_s"), fmt_val(duration)),
                    format!("0 < ramp_s <= {} s", fmt_val(0.5 * duration)),
                ));
            }
            let shape = if l.shape == LawShape::Septic { RampShape::Septic } else { RampShape::Cycloidal };
            Ok(Law::Ramp(RampLaw { start_s: l.start_s, duration_s: duration, ramp_s: ramp, shape }))
        }
        LawShape::Table => {
            for (k, given) in
                [("duration_s", l.duration_s.is_some()), ("ramp_s", l.ramp_s.is_some()), ("knots", l.knots.is_some())]
            {
                if given {
                    return Err(no_effect(k, "table"));
                }
            }
            let file = l.file.as_deref().ok_or_else(|| {
                c.err("law.file", "(missing)", "is required with shape = \"table\"", c.allowed("law.file"))
            })?;
            let path = super::resolve(base_dir, file);
            Ok(Law::Table(TableLaw::from_csv(&path, &c.shown("law.file"), l.start_s)?))
        }
        LawShape::Spline => {
            for (k, given) in [("ramp_s", l.ramp_s.is_some()), ("file", l.file.is_some())] {
                if given {
                    return Err(no_effect(k, "spline"));
                }
            }
            let duration = l
                .duration_s
                .ok_or_else(|| c.err("law.duration_s", "(missing)", "is required", c.allowed("law.duration_s")))?;
            c.f("law.duration_s", duration)?;
            let knots = l.knots.clone().ok_or_else(|| {
                c.err("law.knots", "(missing)", "is required with shape = \"spline\"", c.allowed("law.knots"))
            })?;
            for (i, k) in knots.iter().enumerate() {
                c.row("law.knots").map_or(Ok(*k), |r| r.check_f64(&format!("{}[{i}]", c.shown("law.knots")), *k))?;
            }
            Ok(Law::Spline(SplineLaw::new(l.start_s, duration, knots, &c.shown("law"))?))
        }
    }
}

fn shape_name(s: LawShape) -> &'static str {
    match s {
        LawShape::Septic => "septic",
        LawShape::Cycloidal => "cycloidal",
        LawShape::Table => "table",
        LawShape::Spline => "spline",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law(shape: RampShape) -> DrumLaw {
        DrumLaw { start_s: 5.0, duration_s: 300.0, ramp_s: 50.0, total_turn_rad: 358.857, shape }
    }

    /// ψ is continuous and ends at Ψ; ψ̇ and ψ̈ agree with central differences of ψ and ψ̇.
    #[test]
    fn law_is_consistent_with_its_derivatives() {
        for shape in [RampShape::Septic, RampShape::Cycloidal] {
            let l = law(shape);
            assert_eq!(l.psi(0.0).v, 0.0);
            assert!((l.psi(305.0).v - 358.857).abs() < 1e-12);
            for bp in l.breakpoints_s() {
                let (a, b) = (l.psi(bp - 1e-9), l.psi(bp + 1e-9));
                assert!((a.v - b.v).abs() < 1e-7 && (a.d - b.d).abs() < 1e-7, "jump at {bp}");
            }
            let h = 1e-4;
            for i in 1..60 {
                let t = 5.0 + 5.03 * i as f64;
                let (p, pp, pm) = (l.psi(t), l.psi(t + h), l.psi(t - h));
                assert!(((pp.v - pm.v) / (2.0 * h) - p.d).abs() < 1e-6, "{shape:?} t={t}");
                assert!(((pp.d - pm.d) / (2.0 * h) - p.dd).abs() < 1e-6, "{shape:?} t={t}");
            }
        }
    }

    #[test]
    fn ramp_integral_is_one_half() {
        for shape in [RampShape::Septic, RampShape::Cycloidal] {
            let (gg, g, gp) = shape.eval(1.0);
            assert!((gg - 0.5).abs() < 1e-15 && (g - 1.0).abs() < 1e-15 && gp.abs() < 1e-12);
        }
    }

    fn septic() -> Law {
        Law::Ramp(RampLaw { start_s: 5.0, duration_s: 300.0, ramp_s: 50.0, shape: RampShape::Septic })
    }

    /// Sample the septic ramp law's own progress every 10 ms (from its start).
    fn sampled(with_rates: bool) -> TableLaw {
        let r = septic();
        let n = 30_000;
        let t: Vec<f64> = (0..=n).map(|i| i as f64 * 0.01).collect();
        let j: Vec<Jet> = t.iter().map(|&x| r.progress(5.0 + x)).collect();
        let p = j.iter().map(|x| x.v).collect();
        let ra = with_rates.then(|| (j.iter().map(|x| x.d).collect(), j.iter().map(|x| x.dd).collect()));
        TableLaw::new(5.0, t, p, ra, "law", "samples").unwrap()
    }

    /// Max |error| of (p, ṗ, p̈) of a law against the ramp on a dense off-sample grid.
    fn errors_vs_ramp(l: &Law) -> [f64; 3] {
        let r = septic();
        let mut e = [0.0f64; 3];
        for i in 0..=100_000 {
            let t = 0.0 + 315.0 * i as f64 / 100_000.0 + 1.234e-4;
            let (a, b) = (l.progress(t), r.progress(t));
            e[0] = e[0].max((a.v - b.v).abs());
            e[1] = e[1].max((a.d - b.d).abs());
            e[2] = e[2].max((a.dd - b.dd).abs());
        }
        e
    }

    #[test]
    fn table_law_reproduces_the_ramp_law() {
        let r = septic();
        // scales: max ṗ = 1/250 1/s, max |p̈| = (V/τ)·max g' = (1/250)/50·(140/64) 1/s²
        let (vmax, amax) = (1.0 / 250.0, 1.0 / 250.0 / 50.0 * 140.0 / 64.0);
        let q = Law::Table(sampled(true));
        let eq = errors_vs_ramp(&q);
        let c = Law::Table(sampled(false));
        let ec = errors_vs_ramp(&c);
        println!(
            "table law vs septic ramp, 10 ms samples: quintic |dp| {:.1e} |dp'| {:.1e} ({:.1e} rel) |dp''| {:.1e} ({:.1e} rel); \
             cubic |dp| {:.1e} |dp'| {:.1e} ({:.1e} rel) |dp''| {:.1e} ({:.1e} rel)",
            eq[0], eq[1], eq[1] / vmax, eq[2], eq[2] / amax, ec[0], ec[1], ec[1] / vmax, ec[2], ec[2] / amax
        );
        // p̈ is round-off limited in both: ulp(p)/h² ≈ 1e-16/1e-4 per unit coefficient.
        assert!(eq[0] < 1e-12 && eq[1] / vmax < 1e-9 && eq[2] / amax < 1e-6, "{eq:?}");
        assert!(ec[0] < 1e-10 && ec[1] / vmax < 1e-7 && ec[2] / amax < 1e-5, "{ec:?}");
        assert_eq!(q.start_s(), 5.0);
        assert_eq!(q.end_s(), 305.0);
        assert_eq!(q.breakpoints_s(), vec![5.0, 305.0]);
        assert_eq!(q.coordinate(400.0, 2.0), Jet::c(2.0));
        assert_eq!(q.coordinate(1.0, 2.0), Jet::c(0.0));
        assert!((q.coordinate(100.0, 3.0).d - 3.0 * r.progress(100.0).d).abs() < 1e-12);
    }

    #[test]
    fn table_law_validation() {
        let t = vec![0.0, 1.0, 2.0];
        let e =
            TableLaw::new(0.0, t.clone(), vec![0.0, 0.5, 1.0 + 2e-9], None, "bodies[1].law", "prog.csv").unwrap_err();
        let s = e.to_string();
        assert!(s.contains("outside [0, 1]") && s.contains("prog.csv row 3") && s.contains("bodies[1].law"), "{s}");
        let l = TableLaw::new(0.0, t.clone(), vec![-5e-10, 0.5, 1.0 + 5e-10], None, "k", "x").unwrap();
        assert_eq!(l.progress(-1.0).v, 0.0);
        assert_eq!(l.progress(3.0).v, 1.0);
        let s = TableLaw::new(0.0, vec![0.0, 1.0, 1.0], vec![0.0, 0.5, 1.0], None, "k", "x").unwrap_err().to_string();
        assert!(s.contains("does not increase") && s.contains("row 3"), "{s}");
        let s = TableLaw::new(0.0, t.clone(), vec![0.0, f64::NAN, 1.0], None, "k", "x").unwrap_err().to_string();
        assert!(s.contains("not finite") && s.contains("row 2"), "{s}");
        let ra = Some((vec![0.0, f64::INFINITY, 0.0], vec![0.0; 3]));
        let s = TableLaw::new(0.0, t, vec![0.0, 0.5, 1.0], ra, "k", "x").unwrap_err().to_string();
        assert!(s.contains("rate is not finite") && s.contains("row 2"), "{s}");
    }

    fn temp(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("deploydyn-law-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    #[test]
    fn table_law_from_csv_big_file_and_errors() {
        use std::fmt::Write as _;
        let r = septic();
        let n = 100_000;
        let mut text = String::from("t_s,progress,progress_accel_1_s2,progress_rate_1_s\n");
        for i in 0..n {
            let t = i as f64 * 300.0 / (n - 1) as f64;
            let j = r.progress(5.0 + t);
            let _ = writeln!(text, "{t},{},{},{}", j.v, j.dd, j.d);
        }
        let path = temp("big.csv");
        std::fs::write(&path, &text).unwrap();
        let t0 = std::time::Instant::now();
        let l = TableLaw::from_csv(&path, "law.file", 5.0).unwrap();
        println!("loaded {} rows in {:.3} s (this build profile)", l.len(), t0.elapsed().as_secs_f64());
        assert!(l.is_quintic() && l.len() == n);
        assert!((l.progress(123.4567).v - r.progress(123.4567).v).abs() < 1e-12);
        // a progress error names the file line
        let path = temp("bad.csv");
        std::fs::write(&path, "# header next\nt_s,progress\n0,0\n1,1.5\n").unwrap();
        let s = TableLaw::from_csv(&path, "law.file", 0.0).unwrap_err().to_string();
        assert!(s.contains("bad.csv line 4") && s.contains("outside"), "{s}");
        std::fs::write(&path, "t_s,progress,progress_rate_1_s\n0,0,0\n1,1,0\n").unwrap();
        let s = TableLaw::from_csv(&path, "law.file", 0.0).unwrap_err().to_string();
        assert!(s.contains("only one of"), "{s}");
    }

    #[test]
    fn spline_law_ends_sign_and_derivatives() {
        for knots in [vec![1.0, 1.0], vec![0.2, 3.0, 0.0, 0.0, 2.5, 0.1], vec![5.0, 0.0, 5.0, 0.01, 4.0]] {
            let sl = SplineLaw::new(10.0, 120.0, knots.clone(), "law").unwrap();
            let l = Law::Spline(sl.clone());
            for t in [10.0, 130.0] {
                let j = sl.progress(t);
                assert!(j.d == 0.0 && j.dd == 0.0);
            }
            assert_eq!(sl.progress(10.0).v, 0.0);
            assert!((sl.progress(130.0 - 1e-12).v - 1.0).abs() < 1e-12);
            // ṗ, p̈ → 0 at the ends (continuous with the held values)
            let (a, b) = (sl.progress(10.0 + 1e-6), sl.progress(130.0 - 1e-6));
            assert!(a.d.abs() < 1e-9 && b.d.abs() < 1e-9 && a.dd.abs() < 1e-6 && b.dd.abs() < 1e-6, "{a:?} {b:?}");
            let mut min_rate = f64::INFINITY;
            for i in 0..=200_000 {
                let j = sl.progress(10.0 + 120.0 * i as f64 / 200_000.0);
                min_rate = min_rate.min(j.d);
            }
            // derivatives against 8th-order differences away from the knots
            let h = 1e-3;
            let w = [(1.0, 4.0 / 5.0), (2.0, -1.0 / 5.0), (3.0, 4.0 / 105.0), (4.0, -1.0 / 280.0)];
            let (mut e1, mut e2, mut s1, mut s2) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
            let bps = l.breakpoints_s();
            for i in 0..25 {
                let t = 10.3 + 4.77 * i as f64;
                if bps.iter().any(|b| (b - t).abs() < 5.0 * h) {
                    continue;
                }
                let (mut d1, mut d2) = (0.0, 0.0);
                for &(k, c) in &w {
                    let (p, m) = (sl.progress(t + k * h), sl.progress(t - k * h));
                    d1 += (p.v - m.v) * c / h;
                    d2 += (p.d - m.d) * c / h;
                }
                let j = sl.progress(t);
                e1 = e1.max((d1 - j.d).abs());
                e2 = e2.max((d2 - j.dd).abs());
                s1 = s1.max(j.d.abs());
                s2 = s2.max(j.dd.abs());
            }
            println!("spline law {knots:?}: min ṗ {min_rate:.2e}, FD rel ṗ {:.1e} p̈ {:.1e}", e1 / s1, e2 / s2);
            assert!(min_rate >= 0.0);
            assert!(e1 / s1 < 1e-9 && e2 / s2 < 1e-7);
            assert_eq!(bps.len(), knots.len() + 2);
            assert_eq!(l.end_s(), 130.0);
        }
        assert!(SplineLaw::new(0.0, 10.0, vec![1.0], "law").is_err());
        assert!(SplineLaw::new(0.0, 10.0, vec![0.0, 0.0], "law").is_err());
        let e = SplineLaw::new(0.0, 10.0, vec![1.0, -0.1], "bodies[0].law").unwrap_err().to_string();
        assert!(e.contains("bodies[0].law.knots[1]"), "{e}");
        assert!(SplineLaw::new(0.0, 0.0, vec![1.0, 1.0], "law").is_err());
    }

    /// Progress over a dense grid of the table's span: (min p, max p, largest backward step).
    fn sweep_range(l: &TableLaw, t0: f64, t1: f64) -> (f64, f64, f64) {
        let (mut lo, mut hi, mut back, mut prev) = (f64::MAX, f64::MIN, 0.0f64, f64::NAN);
        for k in 0..=200_000 {
            let p = l.progress(t0 + (t1 - t0) * k as f64 / 200_000.0).v;
            lo = lo.min(p);
            hi = hi.max(p);
            if prev.is_finite() {
                back = back.max(prev - p);
            }
            prev = p;
        }
        (lo, hi, back)
    }

    /// B6 of the 0.2 robustness report: monotone samples whose C² spline rings (−0.42..1.42 for
    /// the mild table, −14.6..269 for the steep one) are interpolated monotonically, within
    /// [0, 1], with a note; the jet is the derivative of the value (finite differences).
    #[test]
    fn table_law_never_leaves_its_samples() {
        let mild = TableLaw::new(0.0, vec![0.0, 4.0, 5.0, 9.0], vec![0.0, 0.05, 0.95, 1.0], None, "k", "m").unwrap();
        let steep = TableLaw::new(0.0, vec![0.0, 1.0, 1.01, 19.0], vec![0.0, 0.0, 1.0, 1.0], None, "k", "s").unwrap();
        for (l, span) in [(&mild, 9.0), (&steep, 19.0)] {
            // the spline this replaces does leave [0, 1] (the test would pass vacuously otherwise)
            let m = clamped_spline_m(&l.t_s, &l.p);
            let spline_hi = (0..l.t_s.len() - 1).map(|i| cubic_range(&l.t_s, &l.p, &m, i).1).fold(0.0, f64::max);
            assert!(spline_hi > 1.4, "{spline_hi}");
            let note = l.note().expect("a note");
            assert!(note.contains("row 2 and row 3") || note.contains("row 1 and row 2"), "{note}");
            let (lo, hi, back) = sweep_range(l, -1.0, span + 1.0);
            assert!(lo >= 0.0 && hi <= 1.0 && back <= 1e-15, "{lo} {hi} {back}");
            assert!(l.breakpoints_s().len() == 4);
            for k in 1..400 {
                let t = span * k as f64 / 400.0 + 1e-3;
                let h = 1e-6;
                let (j, jp, jm) = (l.progress(t), l.progress(t + h), l.progress(t - h));
                let scale = 1.0 + j.d.abs();
                assert!((j.d - (jp.v - jm.v) / (2.0 * h)).abs() < 1e-6 * scale, "t {t}");
                assert!((j.dd - (jp.d - jm.d) / (2.0 * h)).abs() < 1e-4 * (1.0 + j.dd.abs()), "t {t}");
            }
        }
        // the designed ramp sampled densely keeps the C² spline, no note
        assert!(sampled(false).note().is_none() && sampled(false).breakpoints_s().len() == 2);
        // the monotone cubic reproduces a cubic Hermite exactly where its slopes are the cubic's
        let t = [0.0, 0.4, 1.0];
        let f = |x: f64| x * x * (3.0 - 2.0 * x);
        let y = [f(0.0), f(0.4), f(1.0)];
        let slope = [0.0, 6.0 * 0.4 - 6.0 * 0.16, 0.0];
        for k in 1..100 {
            let x = k as f64 / 100.0;
            let i = locate(&t, x);
            let j = hermite_eval(&t, &y, &slope, i, x);
            assert!((j.v - f(x)).abs() < 1e-15 && (j.d - (6.0 * x - 6.0 * x * x)).abs() < 1e-14, "{x}");
            assert!((j.dd - (6.0 - 12.0 * x)).abs() < 1e-13, "{x}");
        }
    }

    /// A quintic through given rates that leaves [0, 1] is refused naming the rows (a 6 m boom
    /// ran from −3.84 m to 8.98 m); a table spanning 1e300 s is refused, not NaN at t = 0.
    #[test]
    fn table_law_refuses_what_cannot_stay_in_range() {
        let ra = Some((vec![1.0, 1.0], vec![0.0, 0.0]));
        let e = TableLaw::new(0.0, vec![0.0, 10.0], vec![0.0, 1.0], ra, "bodies.boom.law", "q.csv").unwrap_err();
        let s = e.to_string();
        assert!(
            s.contains("bodies.boom.law") && s.contains("row 1 and row 2 of q.csv") && s.contains("allowed"),
            "{s}"
        );
        // the value named is the excursion the quintic reaches (found independently on a grid)
        let v: f64 = s.split(':').nth(1).unwrap().trim().split(' ').next().unwrap().parse().unwrap();
        let grid_max = (0..=10_000)
            .map(|k| quintic_eval(&[0.0, 10.0], &[0.0, 1.0], &[1.0, 1.0], &[0.0, 0.0], 0, k as f64 * 1e-3).v)
            .fold(f64::MIN, f64::max);
        assert!((v - grid_max).abs() < 1e-6 && v > 1.4, "{v} {grid_max}");
        let ok = Some((vec![0.0, 0.0], vec![0.0, 0.0]));
        assert!(TableLaw::new(0.0, vec![0.0, 10.0], vec![0.0, 1.0], ok, "k", "x").is_ok());
        let e = TableLaw::new(0.0, vec![0.0, 1.0, 1e300], vec![0.0, 0.5, 1.0], None, "k", "far.csv");
        match e {
            Err(e) => panic!("{e}"),
            Ok(l) => {
                assert!(l.note().unwrap().contains("non-finite"), "{:?}", l.note());
                let j = l.progress(0.5);
                assert!(j.v.is_finite() && j.d.is_finite() && j.dd.is_finite() && (0.0..=0.5).contains(&j.v));
            }
        }
    }
}
