//! Second-order Taylor jets in time: a value with its first and second time derivatives.
//!
//! Arithmetic on jets applies the product and quotient rules exactly, so a closed-form mass
//! property written once in terms of jets yields its exact analytic first and second time
//! derivatives (forward-mode differentiation; no finite differences).

use std::ops::{Add, Mul, Neg, Sub};

/// `(f, df/dt, d²f/dt²)`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Jet {
    /// Value.
    pub v: f64,
    /// First time derivative.
    pub d: f64,
    /// Second time derivative.
    pub dd: f64,
}

impl Jet {
    /// A jet from value and derivatives.
    #[inline]
    pub const fn new(v: f64, d: f64, dd: f64) -> Self {
        Jet { v, d, dd }
    }
    /// A constant (zero derivatives).
    #[inline]
    pub const fn c(v: f64) -> Self {
        Jet { v, d: 0.0, dd: 0.0 }
    }
    /// `self²`.
    #[inline]
    pub fn sq(self) -> Self {
        self * self
    }
}

impl Add for Jet {
    type Output = Jet;
    #[inline]
    fn add(self, o: Jet) -> Jet {
        Jet::new(self.v + o.v, self.d + o.d, self.dd + o.dd)
    }
}
impl Sub for Jet {
    type Output = Jet;
    #[inline]
    fn sub(self, o: Jet) -> Jet {
        Jet::new(self.v - o.v, self.d - o.d, self.dd - o.dd)
    }
}
impl Neg for Jet {
    type Output = Jet;
    #[inline]
    fn neg(self) -> Jet {
        Jet::new(-self.v, -self.d, -self.dd)
    }
}
impl Mul for Jet {
    type Output = Jet;
    #[inline]
    fn mul(self, o: Jet) -> Jet {
        Jet::new(self.v * o.v, self.d * o.v + self.v * o.d, self.dd * o.v + 2.0 * self.d * o.d + self.v * o.dd)
    }
}
impl Mul<f64> for Jet {
    type Output = Jet;
    #[inline]
    fn mul(self, k: f64) -> Jet {
        Jet::new(self.v * k, self.d * k, self.dd * k)
    }
}
impl Mul<Jet> for f64 {
    type Output = Jet;
    #[inline]
    fn mul(self, j: Jet) -> Jet {
        j * self
    }
}
impl Add<f64> for Jet {
    type Output = Jet;
    #[inline]
    fn add(self, k: f64) -> Jet {
        Jet::new(self.v + k, self.d, self.dd)
    }
}

/// First-order jet `(f, df/dt)`, for quantities whose second derivative is not needed.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Jet1 {
    /// Value.
    pub v: f64,
    /// First time derivative.
    pub d: f64,
}

impl Jet1 {
    /// `self²`.
    #[inline]
    pub fn sq(self) -> Self {
        self * self
    }
}

impl From<Jet> for Jet1 {
    #[inline]
    fn from(j: Jet) -> Jet1 {
        Jet1 { v: j.v, d: j.d }
    }
}
impl Add for Jet1 {
    type Output = Jet1;
    #[inline]
    fn add(self, o: Jet1) -> Jet1 {
        Jet1 { v: self.v + o.v, d: self.d + o.d }
    }
}
impl Add<f64> for Jet1 {
    type Output = Jet1;
    #[inline]
    fn add(self, k: f64) -> Jet1 {
        Jet1 { v: self.v + k, d: self.d }
    }
}
impl Sub for Jet1 {
    type Output = Jet1;
    #[inline]
    fn sub(self, o: Jet1) -> Jet1 {
        Jet1 { v: self.v - o.v, d: self.d - o.d }
    }
}
impl Neg for Jet1 {
    type Output = Jet1;
    #[inline]
    fn neg(self) -> Jet1 {
        Jet1 { v: -self.v, d: -self.d }
    }
}
impl Mul for Jet1 {
    type Output = Jet1;
    #[inline]
    fn mul(self, o: Jet1) -> Jet1 {
        Jet1 { v: self.v * o.v, d: self.d * o.v + self.v * o.d }
    }
}
impl Mul<f64> for Jet1 {
    type Output = Jet1;
    #[inline]
    fn mul(self, k: f64) -> Jet1 {
        Jet1 { v: self.v * k, d: self.d * k }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn product_rule_matches_polynomial() {
        // f = t^2 + 1, g = 3t - 2 at t = 0.7; (fg)(t) = 3t^3 - 2t^2 + 3t - 2.
        let t = 0.7;
        let f = Jet::new(t * t + 1.0, 2.0 * t, 2.0);
        let g = Jet::new(3.0 * t - 2.0, 3.0, 0.0);
        let p = f * g;
        assert!((p.v - (3.0 * t * t * t - 2.0 * t * t + 3.0 * t - 2.0)).abs() < 1e-14);
        assert!((p.d - (9.0 * t * t - 4.0 * t + 3.0)).abs() < 1e-14);
        assert!((p.dd - (18.0 * t - 4.0)).abs() < 1e-14);
    }
}
