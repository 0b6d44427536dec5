//! Prescribed drum-angle programme `ψ(t)`: opening ramp, coast at constant speed, closing ramp.
//!
//! With total drum turn Ψ, duration T, ramp time τ and start t0, the coast speed is
//! `V = Ψ/(T − τ)`. On the opening ramp `u = (t − t0)/τ`: `ψ = V τ G(u)`, `ψ̇ = V g(u)`,
//! `ψ̈ = (V/τ) g'(u)`; on the coast `ψ = V τ/2 + V (t − t0 − τ)`; on the closing ramp
//! `w = (t0 + T − t)/τ`: `ψ = Ψ − V τ G(w)`, `ψ̇ = V g(w)`, `ψ̈ = −(V/τ) g'(w)`. Before t0, ψ = 0;
//! after t0 + T, ψ = Ψ. `g` rises from 0 to 1 with `G(1) = ∫₀¹ g = 1/2`, so ψ is continuous.

use crate::math::Jet;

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
}

/// Timing of the three-phase law (MODEL-NOTES "Deployment law").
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
        }
    }

    /// Time the motion ends (p = 1 from then on) [s].
    pub fn end_s(&self) -> f64 {
        match self {
            Law::Ramp(r) => r.start_s + r.duration_s,
        }
    }

    /// Times where the law is less smooth (adaptive integrators step onto them).
    pub fn breakpoints_s(&self) -> Vec<f64> {
        match self {
            Law::Ramp(r) => r.drum(1.0).breakpoints_s(),
        }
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
}
