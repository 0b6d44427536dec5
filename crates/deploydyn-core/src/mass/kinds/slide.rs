//! A rigid body translated along a line (docs/model.md, "Carried bodies", slide).
//!
//! `q(t) = law.coordinate(t, distance)`, `c = c0 + q d` (d unit), `ċ = q̇ d`, `c̈ = q̈ d`; the body
//! does not turn, so its own inertia I is constant: `S = m c`, `Θ = I + m(|c|²E − ccᵀ)`,
//! `Θ̇ = m(2c·ċ E − ċcᵀ − cċᵀ)`, `K_r = m c × ċ = m q̇ c0 × d`, `K̇_r = m c × c̈ = m q̈ c0 × d`.

use super::BuildCtx;
use crate::error::CoreError;
use crate::keys::KeyType::*;
use crate::keys::{k, KeyDoc, MAX_LENGTH_M};
use crate::mass::law::{self, Law, LawSpec};
use crate::mass::rigid::{self, rigid_body_props, InertiaSpec, RigidBody};
use crate::mass::sketch::{self, Primitive, Role};
use crate::mass::{CarriedBody, MassProps, MassPropsProvider};
use crate::math::Jet;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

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
    /// Box size for drawing (along the direction, across it) [m].
    pub size_m: Option<[f64; 2]>,
}

impl Slide {
    /// A slide: `body` (stowed), direction (any non-zero finite vector, normalised here), total
    /// distance [m], law. The scenario's rules are checked by [`build`].
    pub fn new(body: RigidBody, direction: Vector3<f64>, distance_m: f64, law: Law) -> Self {
        Slide { body, direction: direction / direction.norm(), distance_m, law, size_m: None }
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
    /// A box (`size_m[0]` along the direction, `size_m[1]` across it both ways) centred on the
    /// moved centre of mass; without `size_m`, the centre of mass.
    fn sketch(&self, t_s: f64) -> Vec<Primitive> {
        let e = self.direction;
        let c = self.body.cm_m + self.travel(t_s).v * e;
        match self.size_m {
            Some([w, h]) => {
                let p = sketch::perpendicular(&e);
                let frame = [e, p, e.cross(&p)];
                vec![Primitive::mesh("(slide)", Role::Solid, true, sketch::cuboid(&c, &frame, [w, h, h]))]
            }
            None => vec![Primitive::new("(slide, centre of mass)", Role::Point, 8.0, true, vec![c])],
        }
    }
}

// ---- the scenario side: `kind = "slide"` --------------------------------------------------

/// What the kind is called in titles ("a sliding body deployment").
pub const TITLE: &str = "sliding body";

/// `kind = "slide"`: a rigid body translated along a line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlideSpec {
    /// Unique body name.
    pub name: String,
    /// Mass [kg].
    pub mass_kg: f64,
    /// Inertia about the body's own centre of mass, B axes [kg m²].
    pub inertia_kgm2: InertiaSpec,
    /// Centre of mass in B about C1, stowed pose [m].
    pub cm_m: [f64; 3],
    /// Direction of travel in B (normalised on input) [-].
    pub direction: [f64; 3],
    /// Total travel along `direction` [m].
    pub distance_m: f64,
    /// Box size for drawing [m].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size_m: Option<[f64; 2]>,
    /// Programme of the travel.
    pub law: LawSpec,
}

/// The slide's own keys.
const OWN_KEYS: &[KeyDoc] = &[
    k("bodies.*.direction", Vec3, "", "slide direction, unit vector in B (normalised on input)").req(),
    k("bodies.*.distance_m", Float, "m", "total travel along direction").ge(-MAX_LENGTH_M).le(MAX_LENGTH_M).req(),
];

/// The slide's schema rows.
pub const KEYS: &[&[KeyDoc]] = &[rigid::MASS_KEYS, rigid::RIGID_KEYS, OWN_KEYS, rigid::SIZE_KEYS, law::KEYS];

/// Check every rule of a slide and build it.
pub fn build(s: &SlideSpec, b: &BuildCtx) -> Result<Slide, CoreError> {
    let c = &b.ctx;
    let rb = rigid::rigid(c, s.mass_kg, &s.inertia_kgm2, &s.cm_m)?;
    let d = c.unit("direction", &s.direction)?;
    c.f("distance_m", s.distance_m)?;
    rigid::check_size(c, &s.size_m)?;
    let law = law::build_law(c, &s.law, b.base_dir)?;
    Ok(Slide { size_m: s.size_m, ..Slide::new(rb, d, s.distance_m, law) })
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
        let s =
            Slide::new(RigidBody { mass_kg: m, inertia_kgm2: i0, cm_m: c0 }, Vector3::new(0.2, -0.5, 1.0), 1.7, law);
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
        assert_eq!(crate::mass::KindName::kind(&s), "slide");
        assert_eq!(s.coordinate_name(), Some("distance_m"));
        assert!((s.coordinate(50.0).v - 1.7).abs() < 1e-15 && s.coordinate(0.0).v == 0.0);
        assert_eq!(s.static_after_s(), 41.0);
    }
}
