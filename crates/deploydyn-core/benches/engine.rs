//! Criterion micro-benchmarks: one mass-properties evaluation, one right-hand-side evaluation,
//! one RK4 step of the paper scenario; the same for a single hinged panel on a rigid carrier
//! (issue 10) and for the tape boom with the gravity-gradient torque (issue 11); the right-hand
//! sides also as the AVX2 build of the RK4 loop calls them (`*_avx2_*`, on a CPU with AVX2).
//! `cargo bench -p deploydyn-core`.
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use deploydyn_core::dynamics::{AttitudeDynamics, GravityGradientOnly, STATE_DIM_IMPULSE};
use deploydyn_core::integrate::rk4::rk4;
use deploydyn_core::integrate::OdeSystem;
use deploydyn_core::mass::bodies::Bodies;
use deploydyn_core::mass::{MassPropsProvider, SystemProps};
use deploydyn_core::math::krylov_to_quat;
use deploydyn_core::orbit::CircularOrbit;
use deploydyn_core::torque::TorqueTerm;
use deploydyn_core::ScenarioSpec;
use nalgebra::Vector3;

fn setup() -> AttitudeDynamics<deploydyn_core::mass::ring::RingAntenna> {
    let spec = ScenarioSpec::paper();
    let ring = spec.ring().unwrap().unwrap();
    let orbit = CircularOrbit::new(600e3, 0.0, 1.0, 0.0);
    AttitudeDynamics::new(spec.carrier(), ring, orbit, 1.0)
}

/// The paper scenario's carrier and orbit with `[antenna]` replaced by the given `[[bodies]]`
/// (JSON, the scenario file's schema), optionally with the gravity-gradient torque.
fn with_bodies(bodies: serde_json::Value, gravity_gradient: bool) -> AttitudeDynamics<Bodies> {
    let mut v: serde_json::Value = serde_json::from_str(&ScenarioSpec::paper().to_json()).unwrap();
    v["antenna"] = serde_json::Value::Null;
    v["deployment"] = serde_json::Value::Null;
    v["bodies"] = bodies;
    let spec = ScenarioSpec::from_json(&v.to_string()).unwrap();
    let mut sys = AttitudeDynamics::new(spec.carrier(), spec.bodies().unwrap(), spec.orbit(), 1.0);
    if gravity_gradient {
        sys.torques.push(TorqueTerm::GravityGradient { rate_rad_s: spec.orbit().rate_rad_s });
    }
    sys
}

/// One hinged panel (examples/panels_then_ring.toml's `panel_px`), opening over 10-30 s.
fn hinge_only() -> AttitudeDynamics<Bodies> {
    with_bodies(
        serde_json::json!([{
            "name": "panel_px", "kind": "hinge", "mass_kg": 2.0, "inertia_kgm2": [0.05, 0.02, 0.07],
            "cm_m": [0.3, 0.0, 0.25], "hinge_point_m": [0.25, 0.0, 0.25], "hinge_axis": [0.0, 1.0, 0.0],
            "angle_deg": 90.0,
            "law": {"shape": "septic", "start_s": 10.0, "duration_s": 20.0, "ramp_s": 5.0}
        }]),
        false,
    )
}

/// The tape boom of examples/gg_boom_capture.toml (extending over 10-130 s), gravity gradient on.
fn boom_gg() -> AttitudeDynamics<Bodies> {
    with_bodies(
        serde_json::json!([{
            "name": "boom", "kind": "boom", "tape_linear_density_kg_m": 0.148, "tape_thickness_m": 0.002,
            "tape_width_m": 0.05, "drum_core_radius_m": 0.05, "drum_inertia_kgm2": 0.001,
            "drum_center_m": [0.0, 0.0, 0.25], "drum_axis": [0.0, 1.0, 0.0],
            "boom_direction": [0.0, 0.0, 1.0], "length_m": 6.0, "tip_mass_kg": 1.0,
            "law": {"shape": "septic", "start_s": 10.0, "duration_s": 120.0, "ramp_s": 20.0}
        }]),
        true,
    )
}

fn benches(c: &mut Criterion) {
    let sys = setup();
    let mut t = 0.0;
    c.bench_function("mass_props_ring", |b| {
        b.iter(|| {
            t = (t + 0.37) % 300.0;
            black_box(sys.bodies.mass_props(black_box(t)))
        })
    });
    c.bench_function("mass_props_system_aggregate", |b| {
        b.iter(|| {
            t = (t + 0.37) % 300.0;
            let p = sys.bodies.mass_props(black_box(t));
            black_box(SystemProps::aggregate(&sys.carrier, &p, t).unwrap())
        })
    });
    let mut sys2 = setup();
    let y0 = sys2.initial_state(krylov_to_quat(0.0, 0.0, 0.0), Vector3::new(0.01, 0.0, 0.0));
    let mut dy = [0.0; 7];
    c.bench_function("rhs_distinct_times", |b| {
        b.iter(|| {
            t = (t + 0.37) % 300.0;
            sys2.rhs(black_box(t), black_box(&y0), &mut dy).unwrap();
            black_box(dy)
        })
    });
    c.bench_function("rhs_cached_time", |b| {
        b.iter(|| {
            sys2.rhs(black_box(100.0), black_box(&y0), &mut dy).unwrap();
            black_box(dy)
        })
    });
    let mut sys3 = setup();
    c.bench_function("rk4_step_paper", |b| {
        b.iter_custom(|iters| {
            let times = [0.0, iters as f64 * 0.001];
            let start = std::time::Instant::now();
            rk4(&mut sys3, y0, 0.001, &times, |_, y| {
                black_box(y);
                Ok(())
            })
            .unwrap();
            start.elapsed()
        })
    });
}

fn benches_bodies(c: &mut Criterion) {
    let y0 = hinge_only().initial_state(krylov_to_quat(0.0, 0.0, 0.0), Vector3::new(0.01, 0.0, 0.0));
    let mut dy = [0.0; 7];
    // times inside the panel's motion (10-30 s): every evaluation is a new geometry
    let mut t = 10.0;
    let hinge = hinge_only();
    c.bench_function("mass_props_hinge", |b| {
        b.iter(|| {
            t = 10.0 + (t - 10.0 + 0.37) % 20.0;
            black_box(hinge.bodies.mass_props(black_box(t)))
        })
    });
    let mut hinge = hinge_only();
    c.bench_function("rhs_hinge_only_distinct_times", |b| {
        b.iter(|| {
            t = 10.0 + (t - 10.0 + 0.37) % 20.0;
            hinge.rhs(black_box(t), black_box(&y0), &mut dy).unwrap();
            black_box(dy)
        })
    });
    // RK4 steps from t = 10 s: the panel moves for the first 20000 steps, then the geometry is fixed
    let mut hinge = hinge_only();
    c.bench_function("rk4_step_hinge_only", |b| {
        b.iter_custom(|iters| {
            let times = [10.0, 10.0 + iters as f64 * 0.001];
            let start = std::time::Instant::now();
            rk4(&mut hinge, y0, 0.001, &times, |_, y| {
                black_box(y);
                Ok(())
            })
            .unwrap();
            start.elapsed()
        })
    });
    // the paper's ring with the gravity-gradient torque and the impulse state (10 components)
    let mut ring_gg = setup();
    ring_gg.torques.push(TorqueTerm::GravityGradient { rate_rad_s: ring_gg.orbit.rate_rad_s });
    let yr = ring_gg.initial_state(krylov_to_quat(0.0, 0.0, 0.0), Vector3::new(0.01, 0.0, 0.0));
    let mut yr10 = [0.0; STATE_DIM_IMPULSE];
    yr10[..7].copy_from_slice(&yr);
    let mut dyr10 = [0.0; STATE_DIM_IMPULSE];
    let mut tr = 0.0;
    c.bench_function("rhs_paper_gg_distinct_times", |b| {
        b.iter(|| {
            tr = (tr + 0.37) % 300.0;
            OdeSystem::<STATE_DIM_IMPULSE>::rhs(&mut ring_gg, black_box(tr), black_box(&yr10), &mut dyr10).unwrap();
            black_box(dyr10)
        })
    });
    // the same as the RK4 loop calls them: gravity gradient alone takes its own right-hand side,
    // and on a CPU with AVX2 both the torque-free and that one run as AVX2 kernels
    let mut ring_gg_only = setup();
    ring_gg_only.torques.push(TorqueTerm::GravityGradient { rate_rad_s: ring_gg_only.orbit.rate_rad_s });
    let mut fast = GravityGradientOnly::new(&mut ring_gg_only).unwrap();
    c.bench_function("rhs_paper_gg_only_distinct_times", |b| {
        b.iter(|| {
            tr = (tr + 0.37) % 300.0;
            fast.rhs(black_box(tr), black_box(&yr10), &mut dyr10).unwrap();
            black_box(dyr10)
        })
    });
    #[cfg(target_arch = "x86_64")]
    if std::is_x86_feature_detected!("avx2") {
        c.bench_function("rhs_paper_gg_only_avx2_distinct_times", |b| {
            b.iter(|| {
                tr = (tr + 0.37) % 300.0;
                // SAFETY: AVX2 detected above.
                unsafe { fast.rhs_avx2(black_box(tr), black_box(&yr10), &mut dyr10) }.unwrap();
                black_box(dyr10)
            })
        });
        let mut free = setup();
        let mut dy7 = [0.0; 7];
        c.bench_function("rhs_avx2_distinct_times", |b| {
            b.iter(|| {
                tr = (tr + 0.37) % 300.0;
                // SAFETY: AVX2 detected above.
                unsafe { OdeSystem::<7>::rhs_avx2(&mut free, black_box(tr), black_box(&yr), &mut dy7) }.unwrap();
                black_box(dy7)
            })
        });
    }
    // the boom extends over 10-130 s
    let boom = boom_gg();
    c.bench_function("mass_props_boom", |b| {
        b.iter(|| {
            t = 10.0 + (t - 10.0 + 0.37) % 120.0;
            black_box(boom.bodies.mass_props(black_box(t)))
        })
    });
    let mut boom = boom_gg();
    let y7 = boom.initial_state(krylov_to_quat(0.0, 0.0, 0.0), Vector3::new(0.002, 0.002, 0.0));
    let mut y10 = [0.0; STATE_DIM_IMPULSE];
    y10[..7].copy_from_slice(&y7);
    let mut dy10 = [0.0; STATE_DIM_IMPULSE];
    c.bench_function("rhs_boom_gg_distinct_times", |b| {
        b.iter(|| {
            t = 10.0 + (t - 10.0 + 0.37) % 120.0;
            OdeSystem::<STATE_DIM_IMPULSE>::rhs(&mut boom, black_box(t), black_box(&y10), &mut dy10).unwrap();
            black_box(dy10)
        })
    });
}

criterion_group!(benches_group, benches, benches_bodies);
criterion_main!(benches_group);
