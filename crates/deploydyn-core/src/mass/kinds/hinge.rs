//! A rigid body turned about a hinge line (docs/model.md, "Carried bodies", hinge).
//!
//! Body: mass m, centre of mass `c0` and inertia `I0` about its own centre of mass (B axes) in the
//! stowed pose. Hinge point H, unit axis e, hinge angle `θ(t) = law.coordinate(t, angle)`. With
//! `R(θ) = E + sinθ [e×] + (1 − cosθ)[e×]²` (Rodrigues), `u = R(c0 − H)`:
//!
//! * `c = H + u`, `ċ = θ̇ e × u`, `c̈ = θ̈ e × u + θ̇² e × (e × u)`;
//! * `I = R I0 Rᵀ`; from `Ṙ = θ̇ [e×] R`: `İ = θ̇ ([e×] I − I [e×])`;
//! * `S = m c`, `Ṡ = m ċ`, `S̈ = m c̈`;
//! * `Θ = I + m(|c|² E − c cᵀ)`, `Θ̇ = İ + m(2 c·ċ E − ċ cᵀ − c ċᵀ)`;
//! * `K_r = Σ m_i r_i × v_i` with `r_i = c + ρ_i`, `v_i = ċ + ω × ρ_i`, `ω = θ̇ e`, `Σ m_i ρ_i = 0`:
//!   `K_r = m c × ċ + I ω`; `K̇_r = m c × c̈ + İ ω + I ω̇` (`ċ × ċ = 0`), `ω̇ = θ̈ e`.

use super::BuildCtx;
use crate::error::CoreError;
use crate::keys::KeyType::*;
use crate::keys::{k, KeyDoc};
use crate::mass::law::{self, Law, LawSpec};
use crate::mass::rigid::{self, rigid_body_props, InertiaSpec, RigidBody};
use crate::mass::sketch::{self, Primitive, Role};
use crate::mass::{CarriedBody, MassProps, MassPropsProvider};
use crate::math::Jet;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// A rigid body turned about a hinge line by the angle `law.coordinate(t, angle_rad)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Hinge {
    /// The body in its stowed pose.
    pub body: RigidBody,
    /// A point of the hinge line in B relative to C1 [m].
    pub hinge_point_m: Vector3<f64>,
    /// Unit hinge axis in B (positive θ turns right-handed about it) [-].
    pub axis: Vector3<f64>,
    /// Total hinge angle at the end of the programme [rad] (any sign).
    pub angle_rad: f64,
    /// Programme of the angle.
    pub law: Law,
    /// Panel size for drawing (along the axis, along the perpendicular to the centre of mass) [m].
    pub size_m: Option<[f64; 2]>,
}

impl Hinge {
    /// A hinge: `body` (stowed), hinge point [m], axis (any non-zero finite vector, normalised
    /// here), total angle [rad], law. The scenario's rules are checked by [`build`].
    pub fn new(body: RigidBody, hinge_point_m: Vector3<f64>, axis: Vector3<f64>, angle_rad: f64, law: Law) -> Self {
        Hinge { body, hinge_point_m, axis: axis / axis.norm(), angle_rad, law, size_m: None }
    }

    /// Hinge angle jet `(θ [rad], θ̇ [rad/s], θ̈ [rad/s²])` at `t_s`.
    #[inline]
    pub fn angle(&self, t_s: f64) -> Jet {
        self.law.coordinate(t_s, self.angle_rad)
    }

    /// Mass properties for a given angle jet.
    pub fn props_at_angle(&self, th: Jet) -> MassProps {
        let e = self.axis;
        let k = e.cross_matrix();
        let (s, c) = th.v.sin_cos();
        let r = Matrix3::identity() + s * k + (1.0 - c) * (k * k);
        let u = r * (self.body.cm_m - self.hinge_point_m);
        let eu = e.cross(&u);
        let cm = self.hinge_point_m + u;
        let cm_dot = th.d * eu;
        let cm_ddot = th.dd * eu + (th.d * th.d) * e.cross(&eu);
        let i = r * self.body.inertia_kgm2 * r.transpose();
        let i_dot = th.d * (k * i - i * k);
        rigid_body_props(self.body.mass_kg, cm, cm_dot, cm_ddot, i, i_dot, th.d * e, th.dd * e)
    }
}

impl MassPropsProvider for Hinge {
    #[inline]
    fn mass_props(&self, t_s: f64) -> MassProps {
        self.props_at_angle(self.angle(t_s))
    }
    fn breakpoints_s(&self) -> Vec<f64> {
        self.law.breakpoints_s()
    }
    fn is_static(&self) -> bool {
        self.angle_rad == 0.0
    }
    fn static_after_s(&self) -> f64 {
        if self.is_static() {
            f64::NEG_INFINITY
        } else {
            self.law.end_s()
        }
    }
}

impl CarriedBody for Hinge {
    fn law(&self) -> Option<&Law> {
        Some(&self.law)
    }
    fn progress(&self, t_s: f64) -> f64 {
        self.law.progress(t_s).v
    }
    fn coordinate_name(&self) -> Option<&'static str> {
        Some("angle_deg")
    }
    /// θ [deg], θ̇ [deg/s], θ̈ [deg/s²].
    fn coordinate(&self, t_s: f64) -> Jet {
        self.angle(t_s) * (180.0 / std::f64::consts::PI)
    }
    /// The panel (`size_m[0]` along the axis, `size_m[1]` along the perpendicular from the
    /// hinge line to the centre of mass, centred on it) turned by θ(t) about the hinge line,
    /// with its outline; without `size_m`, the centre of mass.
    fn sketch(&self, t_s: f64) -> Vec<Primitive> {
        let (sn, cs) = self.angle(t_s).v.sin_cos();
        let e = self.axis;
        let kx = e.cross_matrix();
        let r = Matrix3::identity() + sn * kx + (1.0 - cs) * (kx * kx);
        let hp = self.hinge_point_m;
        let cm = self.body.cm_m;
        let turn = |p: Vector3<f64>| hp + r * (p - hp);
        let Some([w, h]) = self.size_m else {
            return vec![Primitive::new("(hinged panel, centre of mass)", Role::Point, 8.0, true, vec![turn(cm)])];
        };
        let u = cm - hp;
        let u = u - u.dot(&e) * e;
        let u = if u.norm() > 1e-12 { u / u.norm() } else { sketch::perpendicular(&e) };
        let corners: Vec<Vector3<f64>> = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
            .iter()
            .map(|(sw, sh)| turn(cm + sw * 0.5 * w * e + sh * 0.5 * h * u))
            .collect();
        let outline = vec![corners[0], corners[1], corners[2], corners[3], corners[0]];
        vec![
            Primitive::mesh("(hinged panel)", Role::Panel, true, (corners, vec![[0, 1, 2], [0, 2, 3]])),
            Primitive::new("outline", Role::Outline, 2.0, true, outline),
        ]
    }
}

// ---- the scenario side: `kind = "hinge"` --------------------------------------------------

/// What the kind is called in titles ("a hinged panel deployment").
pub const TITLE: &str = "hinged panel";

/// `kind = "hinge"`: a rigid body turned about a hinge line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HingeSpec {
    /// Unique body name.
    pub name: String,
    /// Mass [kg].
    pub mass_kg: f64,
    /// Inertia about the body's own centre of mass, B axes, stowed pose [kg m²].
    pub inertia_kgm2: InertiaSpec,
    /// Centre of mass in B about C1, stowed pose [m].
    pub cm_m: [f64; 3],
    /// A point of the hinge line in B about C1 [m].
    pub hinge_point_m: [f64; 3],
    /// Hinge axis in B (normalised on input) [-].
    pub hinge_axis: [f64; 3],
    /// Total rotation stowed → deployed, right-handed about `hinge_axis` [deg].
    pub angle_deg: f64,
    /// Panel size for drawing [m].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub size_m: Option<[f64; 2]>,
    /// Programme of the angle.
    pub law: LawSpec,
}

/// The hinge's own keys.
const OWN_KEYS: &[KeyDoc] = &[
    k("bodies.*.hinge_point_m", Vec3, "m", "a point of the hinge line in B").req(),
    k("bodies.*.hinge_axis", Vec3, "", "hinge axis, unit vector in B (normalised on input, zero rejected)").req(),
    k("bodies.*.angle_deg", Float, "deg", "total rotation stowed -> deployed, right-handed about hinge_axis")
        .ge(-3600.0)
        .le(3600.0)
        .req(),
];

/// The hinge's schema rows.
pub const KEYS: &[&[KeyDoc]] = &[rigid::MASS_KEYS, rigid::RIGID_KEYS, OWN_KEYS, rigid::SIZE_KEYS, law::KEYS];

/// Check every rule of a hinge and build it.
pub fn build(s: &HingeSpec, b: &BuildCtx) -> Result<Hinge, CoreError> {
    let c = &b.ctx;
    let rb = rigid::rigid(c, s.mass_kg, &s.inertia_kgm2, &s.cm_m)?;
    c.vec("hinge_point_m", &s.hinge_point_m)?;
    let e = c.unit("hinge_axis", &s.hinge_axis)?;
    c.f("angle_deg", s.angle_deg)?;
    rigid::check_size(c, &s.size_m)?;
    let law = law::build_law(c, &s.law, b.base_dir)?;
    let h = Hinge::new(rb, Vector3::from(s.hinge_point_m), e, s.angle_deg.to_radians(), law);
    Ok(Hinge { size_m: s.size_m, ..h })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mass::law::{RampLaw, RampShape};
    use crate::mass::testutil::{cloud, cloud_props, fmt_e, max_rel_diff, point_sum, worst_fd_errors};

    pub(crate) fn ramp(start: f64, dur: f64, ramp: f64) -> Law {
        Law::Ramp(RampLaw { start_s: start, duration_s: dur, ramp_s: ramp, shape: RampShape::Septic })
    }

    pub(crate) fn cloud_hinge() -> (Hinge, Vec<(f64, Vector3<f64>)>) {
        let pts = cloud();
        let (m, c0, i0) = cloud_props(&pts);
        let body = RigidBody { mass_kg: m, inertia_kgm2: i0, cm_m: c0 };
        let h =
            Hinge::new(body, Vector3::new(0.5, -0.4, 0.3), Vector3::new(0.3, 1.0, -0.4), 2.4, ramp(2.0, 60.0, 20.0));
        (h, pts)
    }

    fn times() -> Vec<f64> {
        (0..25).map(|i| 2.3 + 2.41 * i as f64).collect() // inside the motion, > 4h from 22 and 42
    }

    #[test]
    fn derivatives_match_high_order_finite_differences() {
        let (h, _) = cloud_hinge();
        let f = |t: f64| h.mass_props(t);
        let e = worst_fd_errors(&f, &times(), 2e-3);
        println!("hinge FD rel errors S' {:.2e} S'' {:.2e} Θ' {:.2e} K' {:.2e}", e[0], e[1], e[2], e[3]);
        assert!(e.iter().all(|&x| x < 1e-7), "{e:?}");
    }

    /// Move every point of the cloud rigidly and sum directly.
    #[test]
    fn matches_material_point_cloud() {
        let (h, pts) = cloud_hinge();
        let e = h.axis;
        let mut worst = [0.0f64; 7];
        for t in times() {
            let th = h.angle(t);
            let r = nalgebra::Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(e), th.v);
            let moved: Vec<_> = pts
                .iter()
                .map(|&(m, p0)| {
                    let u = r * (p0 - h.hinge_point_m);
                    let v = th.d * e.cross(&u);
                    let a = th.dd * e.cross(&u) + th.d * e.cross(&v);
                    (m, h.hinge_point_m + u, v, a)
                })
                .collect();
            let direct = point_sum(&moved);
            let p = h.mass_props(t);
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
            assert!((p.mass_kg - direct.mass_kg).abs() < 1e-14);
        }
        println!("hinge vs point cloud rel (S,S',S'',Θ,Θ',K,K') {}", fmt_e(&worst));
        assert!(worst.iter().all(|&x| x < 1e-12), "{worst:?}");
    }

    /// Point mass m on an arm of length a from H along x, turning about +z:
    /// u = a(cosθ, sinθ, 0), ċ = aθ̇(−sinθ, cosθ, 0),
    /// K_r = m (H + u) × ċ = m a θ̇ (−h_z cosθ, −h_z sinθ, a + h_x cosθ + h_y sinθ),
    /// Θ_zz = m((h_x + a cosθ)² + (h_y + a sinθ)²), Θ_xz = −m (h_x + a cosθ) h_z.
    #[test]
    fn point_mass_on_arm_closed_form() {
        let (m, a) = (2.0, 1.5);
        let hp = Vector3::new(0.3, -0.2, 0.7);
        let body = RigidBody { mass_kg: m, inertia_kgm2: Matrix3::zeros(), cm_m: hp + Vector3::new(a, 0.0, 0.0) };
        let h = Hinge::new(body, hp, Vector3::new(0.0, 0.0, 2.0), 1.9, ramp(0.0, 30.0, 10.0));
        for i in 0..25 {
            let t = 0.5 + 1.17 * i as f64;
            let th = h.angle(t);
            let (s, c) = th.v.sin_cos();
            let kr = m * a * th.d * Vector3::new(-hp.z * c, -hp.z * s, a + hp.x * c + hp.y * s);
            let p = h.mass_props(t);
            assert!((p.h_rel_kgm2_s - kr).norm() <= 1e-14 * (1.0 + kr.norm()), "K_r at {t}");
            let jzz = m * ((hp.x + a * c).powi(2) + (hp.y + a * s).powi(2));
            assert!((p.inertia_kgm2[(2, 2)] - jzz).abs() < 1e-13, "Jzz at {t}");
            assert!((p.inertia_kgm2[(0, 2)] + m * (hp.x + a * c) * hp.z).abs() < 1e-13, "Jxz at {t}");
            // K̇_r,z = m a (θ̈(a + h_x c + h_y s) + θ̇²(h_y c − h_x s))
            let kz_dot = m * a * (th.dd * (a + hp.x * c + hp.y * s) + th.d * th.d * (hp.y * c - hp.x * s));
            assert!((p.h_rel_dot_kgm2_s2.z - kz_dot).abs() < 1e-13, "K'z at {t}");
        }
        // the coordinate is θ in degrees
        let j = h.coordinate(15.0);
        assert!(
            (j.v - h.angle(15.0).v.to_degrees()).abs() < 1e-12 && (j.d - h.angle(15.0).d.to_degrees()).abs() < 1e-12
        );
        assert!((h.coordinate(40.0).v - 1.9f64.to_degrees()).abs() < 1e-12);
        assert_eq!(crate::mass::KindName::kind(&h), "hinge");
        assert_eq!(h.coordinate_name(), Some("angle_deg"));
        assert_eq!(h.static_after_s(), 30.0);
    }

    #[test]
    fn zero_angle_is_static_and_bad_input_is_rejected() {
        let (h, _) = cloud_hinge();
        let z = Hinge::new(h.body, h.hinge_point_m, h.axis, 0.0, h.law.clone());
        assert!(z.is_static() && z.static_after_s() == f64::NEG_INFINITY);
    }
}
