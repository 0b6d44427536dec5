//! The carried-body providers through the public API only: boxed as `dyn CarriedBody`, summed
//! and aggregated about the system centre of mass, against a direct sum over point masses
//! about C.

use deploydyn_core::mass::hinge::Hinge;
use deploydyn_core::mass::law::{Law, RampLaw, RampShape, SplineLaw};
use deploydyn_core::mass::rigid::RigidBody;
use deploydyn_core::mass::slide::Slide;
use deploydyn_core::mass::table::TableBody;
use deploydyn_core::mass::{CarriedBody, Carrier, MassProps, MassPropsProvider, SystemProps};
use nalgebra::{Matrix3, Rotation3, Unit, Vector3};

#[test]
fn hinge_slide_and_table_aggregate_like_point_masses_about_c() {
    let e = Matrix3::identity();
    // two point masses: one on a hinge arm, one on a slide; a third body is a table of the
    // slide's own properties (so it is a second copy of the slide point)
    let (m1, hp, arm, axis) =
        (1.5, Vector3::new(0.2, 0.1, -0.3), Vector3::new(0.0, 0.8, 0.2), Vector3::new(1.0, 0.0, 0.0));
    let hinge = Hinge::new(
        RigidBody { mass_kg: m1, inertia_kgm2: Matrix3::zeros(), cm_m: hp + arm },
        hp,
        axis,
        1.3,
        Law::Ramp(RampLaw { start_s: 0.0, duration_s: 20.0, ramp_s: 5.0, shape: RampShape::Cycloidal }),
    );
    let (m2, c2, d2) = (0.7, Vector3::new(-0.4, 0.3, 0.5), Vector3::new(0.0, 0.0, 1.0));
    let slide = Slide::new(
        RigidBody { mass_kg: m2, inertia_kgm2: Matrix3::zeros(), cm_m: c2 },
        d2,
        2.0,
        Law::Spline(SplineLaw::new(0.0, 20.0, vec![1.0, 2.0, 1.0], "bodies[1].law").unwrap()),
    );
    let times: Vec<f64> = (0..=4000).map(|i| i as f64 * 0.005).collect();
    let mut cols = vec![Vec::new(); 12];
    for &t in &times {
        let p = slide.mass_props(t);
        let (s, j, k) = (p.first_moment_kgm, p.inertia_kgm2, p.h_rel_kgm2_s);
        let row = [s.x, s.y, s.z, j[(0, 0)], j[(1, 1)], j[(2, 2)], j[(0, 1)], j[(0, 2)], j[(1, 2)], k.x, k.y, k.z];
        for (c, v) in cols.iter_mut().zip(row) {
            c.push(v);
        }
    }
    let table = TableBody::new(m2, times, cols, "bodies[2]", "in-memory").unwrap();
    let bodies: Vec<Box<dyn CarriedBody>> = vec![Box::new(hinge.clone()), Box::new(slide.clone()), Box::new(table)];
    let carrier = Carrier { mass_kg: 50.0, inertia_kgm2: Matrix3::from_diagonal(&Vector3::new(4.0, 5.0, 6.0)) };
    let mut worst = (0.0f64, 0.0f64);
    for i in 0..25 {
        let t = 0.37 + 0.79 * i as f64;
        let sum = bodies.iter().fold(MassProps::zero(), |acc, b| acc.add(&b.mass_props(t)));
        let sys = SystemProps::aggregate(&carrier, &sum, t).unwrap();
        // direct: carrier at C1 at rest, hinge point, slide point twice
        let th = hinge.law.coordinate(t, 1.3);
        let r = Rotation3::from_axis_angle(&Unit::new_normalize(axis), th.v);
        let p1 = hp + r * arm;
        let v1 = th.d * axis.cross(&(p1 - hp));
        let q = slide.law.coordinate(t, 2.0);
        let (p2, v2) = (c2 + q.v * d2, q.d * d2);
        let pts = [(50.0, Vector3::zeros(), Vector3::zeros()), (m1, p1, v1), (m2, p2, v2), (m2, p2, v2)];
        let mtot: f64 = pts.iter().map(|p| p.0).sum();
        let rc = pts.iter().map(|p| p.0 * p.1).sum::<Vector3<f64>>() / mtot;
        let vc = pts.iter().map(|p| p.0 * p.2).sum::<Vector3<f64>>() / mtot;
        let mut theta = carrier.inertia_kgm2;
        let mut kr = Vector3::zeros();
        for &(m, p, v) in &pts {
            let (x, u) = (p - rc, v - vc);
            theta += m * (x.dot(&x) * e - x * x.transpose());
            kr += m * x.cross(&u);
        }
        worst.0 = worst.0.max((sys.theta_kgm2 - theta).abs().max() / theta.abs().max());
        worst.1 = worst.1.max((sys.kr_kgm2_s - kr).norm() / kr.norm().max(1e-3));
    }
    println!("aggregate about C vs point masses: Θ^C rel {:.1e}, K_r^C rel {:.1e}", worst.0, worst.1);
    // the table copy is interpolated at 5 ms rows (cubic spline error), the rest is exact
    assert!(worst.0 < 1e-12 && worst.1 < 1e-10, "{worst:?}");
    assert_eq!(bodies.iter().map(|b| b.kind()).collect::<Vec<_>>(), vec!["hinge", "slide", "table"]);
}
