//! A rigid body translated along a line (MODEL-NOTES "Carried bodies", slide).
//!
//! `q(t) = law.coordinate(t, distance)`, `c = c0 + q d` (d unit), `ċ = q̇ d`, `c̈ = q̈ d`; the body
//! does not turn, so its own inertia I is constant: `S = m c`, `Θ = I + m(|c|²E − ccᵀ)`,
//! `Θ̇ = m(2c·ċ E − ċcᵀ − cċᵀ)`, `K_r = m c × ċ = m q̇ c0 × d`, `K̇_r = m c × c̈ = m q̈ c0 × d`.

use super::hinge::{rigid_body_props, RigidBody};
use super::law::Law;
use super::{CarriedBody, MassProps, MassPropsProvider};
use crate::error::CoreError;
use crate::math::Jet;
use nalgebra::{Matrix3, Vector3};

/// A rigid body translated by `law.coordinate(t, distance_m)` along a unit direction.
#[derive(Debug, Clone, PartialEq)]
pub struct Slide {
    /// The body in its stowed pose.
    pub body: RigidBody,
    /// Unit direction of travel in B [-].
    pub direction: Vector3<f64>,
    /// Total travel at the end of the programme [m] (any sign).
    pub distance_m: f64,
    /// Programme of the travel.
    pub law: Law,
}

impl Slide {
    /// Build a slide: `body` (stowed), direction (any non-zero vector, normalised here), total
    /// distance [m], law. Errors name keys under `key`.
    pub fn new(
        body: RigidBody,
        direction: Vector3<f64>,
        distance_m: f64,
        law: Law,
        key: &str,
    ) -> Result<Self, CoreError> {
        body.validate(key)?;
        let n = direction.norm();
        if !(n.is_finite() && n > 1e-12) {
            return Err(CoreError::config(
                format!("{key}.direction"),
                format!("{:?}", direction.as_slice()),
                "is not a usable direction",
                "a finite non-zero vector",
            ));
        }
        if !distance_m.is_finite() {
            return Err(CoreError::config(
                format!("{key}.distance_m"),
                distance_m,
                "is not finite",
                "a finite distance [m]",
            ));
        }
        Ok(Slide { body, direction: direction / n, distance_m, law })
    }

    /// Travel jet `(q [m], q̇ [m/s], q̈ [m/s²])` at `t_s`.
    #[inline]
    pub fn travel(&self, t_s: f64) -> Jet {
        self.law.coordinate(t_s, self.distance_m)
    }

    /// Mass properties for a given travel jet.
    pub fn props_at_travel(&self, q: Jet) -> MassProps {
        let d = self.direction;
        let c = self.body.cm_m + q.v * d;
        let z = Vector3::zeros();
        rigid_body_props(self.body.mass_kg, c, q.d * d, q.dd * d, self.body.inertia_kgm2, Matrix3::zeros(), z, z)
    }
}

impl MassPropsProvider for Slide {
    #[inline]
    fn mass_props(&self, t_s: f64) -> MassProps {
        self.props_at_travel(self.travel(t_s))
    }
    fn breakpoints_s(&self) -> Vec<f64> {
        self.law.breakpoints_s()
    }
    fn is_static(&self) -> bool {
        self.distance_m == 0.0
    }
    fn static_after_s(&self) -> f64 {
        if self.is_static() {
            f64::NEG_INFINITY
        } else {
            self.law.end_s()
        }
    }
}

impl CarriedBody for Slide {
    fn kind(&self) -> &'static str {
        "slide"
    }
    fn law(&self) -> Option<&Law> {
        Some(&self.law)
    }
    fn progress(&self, t_s: f64) -> f64 {
        self.law.progress(t_s).v
    }
    fn coordinate_name(&self) -> Option<&'static str> {
        Some("distance_m")
    }
    /// q [m], q̇ [m/s], q̈ [m/s²].
    fn coordinate(&self, t_s: f64) -> Jet {
        self.travel(t_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mass::law::SplineLaw;
    use crate::mass::testutil::{cloud, cloud_props, fmt_e, max_rel_diff, point_sum, worst_fd_errors};

    fn cloud_slide() -> (Slide, Vec<(f64, Vector3<f64>)>) {
        let pts = cloud();
        let (m, c0, i0) = cloud_props(&pts);
        let law = Law::Spline(SplineLaw::new(1.0, 40.0, vec![0.5, 1.0, 1.0, 0.3], "law").unwrap());
        let s = Slide::new(
            RigidBody { mass_kg: m, inertia_kgm2: i0, cm_m: c0 },
            Vector3::new(0.2, -0.5, 1.0),
            1.7,
            law,
            "s",
        )
        .unwrap();
        (s, pts)
    }

    fn times() -> Vec<f64> {
        // inside the motion and more than 4h away from the knots at 1 + 8k
        (0..25).map(|i| 1.3 + 1.6 * i as f64).filter(|t| ((t - 1.0) % 8.0).abs() > 0.01).collect()
    }

    #[test]
    fn derivatives_match_high_order_finite_differences() {
        let (s, _) = cloud_slide();
        let ts = times();
        assert!(ts.len() >= 20);
        let f = |t: f64| s.mass_props(t);
        let e = worst_fd_errors(&f, &ts, 1e-3);
        println!(
            "slide FD rel errors at {} times: S' {:.2e} S'' {:.2e} Θ' {:.2e} K' {:.2e}",
            ts.len(),
            e[0],
            e[1],
            e[2],
            e[3]
        );
        assert!(e.iter().all(|&x| x < 1e-7), "{e:?}");
    }

    #[test]
    fn matches_material_point_cloud() {
        let (s, pts) = cloud_slide();
        let mut worst = [0.0f64; 7];
        for i in 0..25 {
            let t = 0.5 + 1.7 * i as f64;
            let q = s.travel(t);
            let moved: Vec<_> =
                pts.iter().map(|&(m, p0)| (m, p0 + q.v * s.direction, q.d * s.direction, q.dd * s.direction)).collect();
            let direct = point_sum(&moved);
            let p = s.mass_props(t);
            let scale = [
                direct.first_moment_kgm.norm(),
                direct.first_moment_dot_kgm_s.norm().max(1e-3),
                direct.first_moment_ddot_kgm_s2.norm().max(1e-3),
                direct.inertia_kgm2.abs().max(),
                direct.inertia_dot_kgm2_s.abs().max().max(1e-3),
                direct.h_rel_kgm2_s.norm().max(1e-3),
                direct.h_rel_dot_kgm2_s2.norm().max(1e-3),
            ];
            for (w, d) in worst.iter_mut().zip(max_rel_diff(&p, &direct, &scale)) {
                *w = w.max(d);
            }
        }
        println!("slide vs point cloud rel (S,S',S'',Θ,Θ',K,K') {}", fmt_e(&worst));
        assert!(worst.iter().all(|&x| x < 1e-12), "{worst:?}");
        assert_eq!(s.kind(), "slide");
        assert_eq!(s.coordinate_name(), Some("distance_m"));
        assert!((s.coordinate(50.0).v - 1.7).abs() < 1e-15 && s.coordinate(0.0).v == 0.0);
        assert_eq!(s.static_after_s(), 41.0);
    }
}
