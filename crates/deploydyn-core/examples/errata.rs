//! Effect of each erratum of the paper on the paper scenario: every variant wraps the corrected
//! ring deployer and changes exactly one formula back to what the paper (or its OCR) prints.
//! `cargo run --release -p deploydyn-core --example errata` prints the table used in docs/model.md.
use deploydyn_core::mass::bodies::{Bodies, Body, CustomBody, NamedBody};
use deploydyn_core::mass::law::Law;
use deploydyn_core::mass::ring::RingAntenna;
use deploydyn_core::mass::{CarriedBody, DeploymentState, KindName, MassProps, MassPropsProvider};
use deploydyn_core::scenario::Method;
use deploydyn_core::sim::{run_with, RunOptions};
use deploydyn_core::ScenarioSpec;
use std::sync::Arc;

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Variant {
    Corrected,
    /// Eq. 12 as printed: a_x instead of a_xr in the ring's parallel-axis term of Θ_zz.
    ThetaZzUsesAx,
    /// Eq. 12 as printed: no products of inertia of the tape still on the drum.
    NoDrumProducts,
    /// Eq. 12 read literally: products of inertia (+Σ m x y) used as tensor entries.
    ProductSignFlipped,
    /// Eq. 23 as printed: + sign of the z component of K_r.
    KrZSignPlus,
    /// Eq. 3 as OCR'd: the K̇_r term missing.
    NoKrDot,
    /// Eq. 23 as the paper prints it (docs/model.md, "Differences from the paper", row 13): without the moment of the wound spiral's steady momentum.
    NoSpiralMoment,
    /// v_C from the ring's material momentum m_kl(2ṙ_k − ṙ_L) instead of d/dt of the first moment.
    MaterialVc,
}

#[derive(Clone)]
struct Wrapped {
    ring: RingAntenna,
    v: Variant,
}

impl MassPropsProvider for Wrapped {
    fn mass_props(&self, t: f64) -> MassProps {
        let st = self.ring.state(t);
        let mut p = self.ring.props_from_state(&st);
        let d = self.ring.params.drum_center_m;
        let (mk, md, axr, rk, rl) = (st.m_ring, st.m_drum, st.axr, st.rk, st.rl);
        match self.v {
            Variant::Corrected => {}
            Variant::ThetaZzUsesAx => {
                let diff = mk.v * (axr.v * axr.v - d.x * d.x);
                let ddiff = mk.d * (axr.v * axr.v - d.x * d.x) + mk.v * 2.0 * axr.v * axr.d;
                p.inertia_kgm2[(2, 2)] -= diff;
                p.inertia_dot_kgm2_s[(2, 2)] -= ddiff;
            }
            Variant::NoDrumProducts => {
                for (i, j, a, b) in [(0, 1, d.x, d.y), (0, 2, d.x, d.z), (1, 2, d.y, d.z)] {
                    p.inertia_kgm2[(i, j)] += md.v * a * b;
                    p.inertia_kgm2[(j, i)] += md.v * a * b;
                    p.inertia_dot_kgm2_s[(i, j)] += md.d * a * b;
                    p.inertia_dot_kgm2_s[(j, i)] += md.d * a * b;
                }
            }
            Variant::ProductSignFlipped => {
                for (i, j) in [(0, 1), (0, 2), (1, 2)] {
                    for m in [&mut p.inertia_kgm2, &mut p.inertia_dot_kgm2_s] {
                        m[(i, j)] = -m[(i, j)];
                        m[(j, i)] = -m[(j, i)];
                    }
                }
            }
            Variant::KrZSignPlus => {
                // flip the printed ring term only, keep the spiral's moment
                let (sp, spd) = (mk.d * rl.v, mk.dd * rl.v + mk.d * rl.d);
                p.h_rel_kgm2_s.z = -p.h_rel_kgm2_s.z + 2.0 * d.y * sp;
                p.h_rel_dot_kgm2_s2.z = -p.h_rel_dot_kgm2_s2.z + 2.0 * d.y * spd;
            }
            Variant::NoSpiralMoment => {
                let (sp, spd) = (mk.d * rl.v, mk.dd * rl.v + mk.d * rl.d);
                p.h_rel_kgm2_s.y += d.z * sp;
                p.h_rel_kgm2_s.z -= d.y * sp;
                p.h_rel_dot_kgm2_s2.y += d.z * spd;
                p.h_rel_dot_kgm2_s2.z -= d.y * spd;
            }
            Variant::NoKrDot => {
                p.h_rel_dot_kgm2_s2 *= 0.0;
                p.first_moment_ddot_kgm_s2 *= 0.0;
            }
            Variant::MaterialVc => {
                p.first_moment_dot_kgm_s.x = mk.v * (2.0 * rk.d - rl.d);
                p.first_moment_ddot_kgm_s2.x = mk.d * (2.0 * rk.d - rl.d) + mk.v * (2.0 * rk.dd - rl.dd);
            }
        }
        p
    }
    fn breakpoints_s(&self) -> Vec<f64> {
        self.ring.breakpoints_s()
    }
    fn deployment_state(&self, t: f64) -> DeploymentState {
        self.ring.deployment_state(t)
    }
}

impl KindName for Wrapped {
    fn kind(&self) -> &'static str {
        "ring"
    }
}

impl CarriedBody for Wrapped {
    fn law(&self) -> Option<&Law> {
        self.ring.law()
    }
    fn progress(&self, t: f64) -> f64 {
        self.ring.progress(t)
    }
    fn coordinate_name(&self) -> Option<&'static str> {
        None
    }
}

fn bodies(ring: &RingAntenna, v: Variant) -> Bodies {
    let w = Wrapped { ring: ring.clone(), v };
    Bodies::new(vec![NamedBody { name: "antenna".into(), body: Body::Custom(CustomBody(Arc::new(w))) }])
}

fn main() {
    let mut spec = ScenarioSpec::paper();
    spec.simulation.method = Method::Dop853;
    spec.simulation.rtol = 1e-12;
    let ring = spec.ring().unwrap().unwrap();
    let opts = RunOptions { keep_rows: false, ..RunOptions::default() };
    let base = run_with(&spec, bodies(&ring, Variant::Corrected), &opts, vec![]).unwrap().summary;
    println!("| variant | final roll, pitch, yaw [deg] | change vs corrected [deg] | max dKN [kg m²/s] | max ‖K_r‖ |");
    println!("|---|---|---|---|---|");
    for v in [
        Variant::Corrected,
        Variant::ThetaZzUsesAx,
        Variant::NoDrumProducts,
        Variant::ProductSignFlipped,
        Variant::KrZSignPlus,
        Variant::NoKrDot,
        Variant::NoSpiralMoment,
        Variant::MaterialVc,
    ] {
        let s = run_with(&spec, bodies(&ring, v), &opts, vec![]).unwrap().summary;
        let a = s.final_state.krylov_deg;
        let b = base.final_state.krylov_deg;
        println!(
            "| {v:?} | {:.3}, {:.3}, {:.3} | {:+.3}, {:+.3}, {:+.3} | {:.2e} | {:.3} |",
            a[0],
            a[1],
            a[2],
            a[0] - b[0],
            a[1] - b[1],
            a[2] - b[2],
            s.max_dkn_kgm2_s,
            s.max_kr_kgm2_s
        );
    }
}
