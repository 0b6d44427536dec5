"""Peer benchmark: a torque-free rigid hub in Basilisk (run inside benchmarks/.peers-venv).

Same physics as deploydyn's rigid-body run: hub mass 55 kg, inertia diag(4, 4, 6) kg m^2 about
its centre of mass, initial inertial rate (0.01, -0.01, 0.02) rad/s in body axes, no gravity,
no torques; Basilisk's RK4 integrator (svIntegratorRK4) with the dynamics task at h = 0.001 s,
so each task tick is one RK4 step; 300 s. Nothing is recorded (no message recorders).

Prints one JSON object: wall time of ExecuteSimulation (the integration), of the imports, of the
set-up, the total, and the final attitude (MRP sigma_BN) and rate omega_BN_B.

    benchmarks/.peers-venv/bin/python benchmarks/peers/basilisk_hub.py [--t-end 300] [--step 0.001]
"""

from __future__ import annotations

import argparse
import json
import time

T0 = time.perf_counter()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--t-end", type=float, default=300.0)
    ap.add_argument("--step", type=float, default=0.001)
    args = ap.parse_args()

    t_imp = time.perf_counter()
    import Basilisk
    from Basilisk.simulation import spacecraft, svIntegrators
    from Basilisk.utilities import SimulationBaseClass, macros

    t_setup = time.perf_counter()
    sim = SimulationBaseClass.SimBaseClass()
    proc = sim.CreateNewProcess("dynProcess")
    proc.addTask(sim.CreateNewTask("dynTask", macros.sec2nano(args.step)))

    sc = spacecraft.Spacecraft()
    sc.ModelTag = "hub"
    sc.hub.mHub = 55.0
    sc.hub.r_BcB_B = [[0.0], [0.0], [0.0]]
    sc.hub.IHubPntBc_B = [[4.0, 0.0, 0.0], [0.0, 4.0, 0.0], [0.0, 0.0, 6.0]]
    sc.hub.r_CN_NInit = [[0.0], [0.0], [0.0]]
    sc.hub.v_CN_NInit = [[0.0], [0.0], [0.0]]
    sc.hub.sigma_BNInit = [[0.0], [0.0], [0.0]]
    sc.hub.omega_BN_BInit = [[0.01], [-0.01], [0.02]]
    integrator = svIntegrators.svIntegratorRK4(sc)
    sc.setIntegrator(integrator)
    sim.AddModelToTask("dynTask", sc)
    sim.InitializeSimulation()
    sim.ConfigureStopTime(macros.sec2nano(args.t_end))

    t_run = time.perf_counter()
    sim.ExecuteSimulation()
    t_done = time.perf_counter()

    state = sc.scStateOutMsg.read()
    out = {
        "basilisk_version": getattr(Basilisk, "__version__", None),
        "t_end_s": args.t_end,
        "step_s": args.step,
        "integration_wall_s": t_done - t_run,
        "import_wall_s": t_setup - t_imp,
        "setup_wall_s": t_run - t_setup,
        "total_wall_s": t_done - T0,
        "sigma_BN": [float(x) for x in state.sigma_BN],
        "omega_BN_B": [float(x) for x in state.omega_BN_B],
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
