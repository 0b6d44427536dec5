//! Criterion micro-benchmarks: one mass-properties evaluation, one right-hand-side evaluation,
//! one RK4 step of the paper scenario. `cargo bench -p deploydyn-core`.
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use deploydyn_core::dynamics::AttitudeDynamics;
use deploydyn_core::integrate::rk4::rk4;
use deploydyn_core::integrate::OdeSystem;
use deploydyn_core::mass::{MassPropsProvider, SystemProps};
use deploydyn_core::math::krylov_to_quat;
use deploydyn_core::orbit::CircularOrbit;
use deploydyn_core::ScenarioSpec;
use nalgebra::Vector3;

fn setup() -> AttitudeDynamics<deploydyn_core::mass::ring::RingAntenna> {
    let spec = ScenarioSpec::paper();
    let ring = spec.ring().unwrap().unwrap();
    let orbit = CircularOrbit::new(600e3, 0.0, 1.0, 0.0);
    AttitudeDynamics::new(spec.carrier(), ring, orbit, 1.0)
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

criterion_group!(benches_group, benches);
criterion_main!(benches_group);
