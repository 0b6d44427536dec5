//! Run the paper scenario and print its summary: `cargo run --release --example paper`.
use deploydyn_core::{run, ScenarioSpec};

fn main() {
    let mut spec = ScenarioSpec::paper();
    if let Some(m) = std::env::args().nth(1) {
        spec.simulation.method = if m == "dop853" {
            deploydyn_core::scenario::Method::Dop853
        } else {
            deploydyn_core::scenario::Method::Rk4
        };
    }
    if let Some(r) = std::env::args().nth(2) {
        spec.simulation.rtol = r.parse().unwrap();
    }
    let out = run(&spec, true).expect("paper scenario is valid");
    let s = &out.summary;
    println!("status           {}", s.status.as_str());
    println!("steps            {}  rhs evals {}  props evals {}", s.stats.steps, s.stats.rhs_evals, s.props_evals);
    println!("engine wall      {:.1} ms", s.engine_wall_s * 1e3);
    println!("max dKN          {:.3e} kg m^2/s", s.max_dkn_kgm2_s);
    println!("max |K_r|        {:.3} kg m^2/s", s.max_kr_kgm2_s);
    println!("max |omega|      {:.5} rad/s", s.max_omega_rad_s);
    println!("final Krylov deg {:?}", s.final_state.krylov_deg);
    println!("final omega      {:?}", s.final_state.omega_rad_s);
    println!("turn deg         {:?}", s.turn_deg);
}
