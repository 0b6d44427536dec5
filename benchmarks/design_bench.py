"""Design benchmark and evidence (issue 12, sections 4 and 5).

    .venv/bin/python benchmarks/design_bench.py                 # everything (about 2 minutes on 2 cores)
    .venv/bin/python benchmarks/design_bench.py --json out.json

1. Known optimum: examples/design_known_optimum.toml (paper ring, minimise
   max_omega_rad_s + 1e-4 * deployment.duration_s over duration and ramp, CMA-ES, budget 2000,
   DOP853 rtol 1e-10) against a 100 x 100 grid over the same box; wall time (target <= 30 s).
2. Robust variant: the same with [robust] n = 50 (p95 over initial-rate dispersions), 100
   candidates (target <= 60 s).
3. Overhead of the design over raw ``simulate_batch`` of the same scenarios (target <= 15 %).
4. Sequencing: examples/design_sequence.toml (panels_then_ring) baseline vs optimum, and the
   rerun of best.toml; the same without the initial-rate lever (timing only).
5. The geometric phase: K_N = 0 ring with different laws, K_N != 0, two-body order.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "python"))

import deploydyn as dd  # noqa: E402
from deploydyn.design import design  # noqa: E402
from deploydyn.design.spec import DesignSpec  # noqa: E402

EX = ROOT / "examples"
WO = math.sqrt(3.986004418e14 / (6378137.0 + 600e3) ** 3)


def angle_deg(q1, q2) -> float:
    a, b = np.asarray(q1) / np.linalg.norm(q1), np.asarray(q2) / np.linalg.norm(q2)
    w = a[0] * b[0] + np.dot(a[1:], b[1:])
    v = a[0] * b[1:] - b[0] * a[1:] - np.cross(a[1:], b[1:])
    return math.degrees(2.0 * math.atan2(float(np.linalg.norm(v)), abs(float(w))))


def known_optimum(out: dict, tmp: Path) -> None:
    spec = DesignSpec.from_file(EX / "design_known_optimum.toml")
    t0 = time.perf_counter()
    res = design(spec, out=tmp / "known", restart=True, compare=False, figures=False)
    wall = time.perf_counter() - t0
    combo = spec.combos()[0]
    grid = [(u, v) for u in np.linspace(0, 1, 100) for v in np.linspace(0, 1, 100)]
    scs = [dd.Scenario.from_dict(combo.scenario_dict(combo.values(p))) for p in grid]
    t1 = time.perf_counter()
    sums = dd.simulate_batch(scs)
    grid_wall = time.perf_counter() - t1
    vals = np.array([s["max_omega_rad_s"] + 1e-4 * sc.get("deployment.duration_s") for s, sc in zip(sums, scs)])
    k = int(np.argmin(vals))
    # raw simulate_batch of the same evaluations (the baseline and every candidate), one call
    ev_scs = [spec.base] + [dd.Scenario.from_dict(combo.scenario_dict(r.values)) for r in res.records]
    t2 = time.perf_counter()
    dd.simulate_batch(ev_scs)
    raw = time.perf_counter() - t2
    out["known_optimum"] = {
        "design_wall_s": wall, "design_reported_wall_s": res.wall_s, "simulate_wall_inside_s": res.sim_wall_s,
        "evaluations": res.evaluations, "best": res.best, "best_objective": res.best_objective,
        "baseline_objective": res.baseline["objective"],
        "grid_points": len(grid), "grid_wall_s": grid_wall, "grid_best": float(vals[k]),
        "grid_best_at": {"deployment.duration_s": scs[k].get("deployment.duration_s"),
                         "deployment.ramp_s": scs[k].get("deployment.ramp_s")},
        "design_vs_grid_rel": (res.best_objective - float(vals[k])) / float(vals[k]),
        "raw_simulate_batch_s": raw,
        "overhead_vs_raw_pct": 100.0 * (res.wall_s - raw) / raw,
        "overhead_vs_inside_pct": 100.0 * (res.wall_s - res.sim_wall_s) / res.sim_wall_s,
    }


def robust(out: dict, tmp: Path) -> None:
    text = (EX / "design_known_optimum.toml").read_text().replace("budget = 2000", "budget = 100")
    text = text.replace('base = "paper"', 'base = "paper"')
    text += ('\n[robust]\nn = 50\nstatistic = "p95"\nseed = 1\n[robust.vary]\n'
             '"initial.rate_rel_orbital_rad_s[0]" = { normal = [0.0, 0.005] }\n'
             '"initial.rate_rel_orbital_rad_s[1]" = { normal = [0.0, 0.005] }\n')
    p = tmp / "robust.toml"
    p.write_text(text)
    t0 = time.perf_counter()
    res = design(p, out=tmp / "robust", restart=True, compare=False, figures=False)
    wall = time.perf_counter() - t0
    out["robust"] = {"design_wall_s": wall, "evaluations": res.evaluations, "runs": res.runs,
                     "best": res.best, "best_objective_p95": res.best_objective,
                     "baseline_objective_p95": res.baseline["objective"],
                     "overhead_vs_inside_pct": 100.0 * (res.wall_s - res.sim_wall_s) / res.sim_wall_s}


def sequencing(out: dict, tmp: Path) -> None:
    t0 = time.perf_counter()
    res = design(EX / "design_sequence.toml", out=tmp / "seq", restart=True, compare=True, figures=True)
    wall = time.perf_counter() - t0
    rerun = dd.simulate(dd.Scenario.from_toml(tmp / "seq" / "best.toml"), warn=False).summary
    text = (EX / "design_sequence.toml").read_text()
    text = "\n".join(line for line in text.splitlines() if not line.startswith('"initial.rate_rel_orbital'))
    text = text.replace('base = "panels_then_ring.toml"', f'base = "{EX / "panels_then_ring.toml"}"')
    p = tmp / "timing_only.toml"
    p.write_text(text)
    t_only = design(p, out=None)
    out["sequencing"] = {
        "wall_s": wall, "evaluations": res.evaluations, "baseline_error_deg": res.baseline["objective"],
        "best_error_deg": res.best_objective, "best": res.best, "constraints": res.constraints,
        "best_toml_rerun_error_deg": rerun["max_attitude_error_deg"],
        "rerun_abs_diff": abs(rerun["max_attitude_error_deg"] - res.best_objective),
        "best_final_rate_rel_orbital_rad_s": rerun["final_rate_rel_orbital_rad_s"],
        "timing_only_best_error_deg": t_only.best_objective, "timing_only_best": t_only.best,
    }


def geometric_phase(out: dict) -> None:
    acc = {"simulation.method": "dop853", "simulation.rtol": 1e-12, "simulation.atol": 1e-14,
           "simulation.output_step_s": 5.0}
    base = dd.Scenario.paper().with_changes({**acc, "simulation.t_end_s": 700.0, "initial.rate_rel_orbital_rad_s": [0.0, -WO, 0.0]})
    variants = [{}, {"deployment.duration_s": 600.0}, {"deployment.ramp_s": 10.0},
                {"deployment.ramp_shape": "cycloidal", "deployment.duration_s": 150.0, "deployment.start_s": 40.0}]
    ring = dd.Scenario.from_toml(EX / "panels_then_ring.toml")
    only_ring = ring.with_changes({**acc, "bodies": [b for b in ring.to_dict()["bodies"] if b["name"] == "antenna"],
                                   "simulation.t_end_s": 700.0, "initial.rate_rel_orbital_rad_s": [0.0, -WO, 0.0]})
    spl = only_ring.with_changes({"bodies.antenna.law": {"shape": "spline", "start_s": 20.0, "duration_s": 400.0,
                                                         "knots": [0.3, 4.0, 1.0, 0.2]}})
    sums = dd.simulate_batch([base.with_changes(v) for v in variants] + [only_ring, spl])
    k0 = max(angle_deg(sums[0]["final"]["q"], s["final"]["q"]) for s in sums[1:])
    kn = dd.simulate_batch([base.with_changes({**v, "initial.rate_rel_orbital_rad_s": [0.0, 0.0, 0.0]}) for v in variants])
    kn_max = max(angle_deg(kn[0]["final"]["q"], s["final"]["q"]) for s in kn[1:])
    two = dd.Scenario.from_toml(EX / "panels_then_ring.toml").with_changes(
        {**acc, "simulation.t_end_s": 800.0, "initial.rate_rel_orbital_rad_s": [0.0, -WO, 0.0]})
    same = two.with_changes({"bodies.antenna.law.duration_s": 500.0, "bodies.antenna.law.ramp_s": 20.0,
                             "bodies.panel_px.law.start_s": 25.0, "bodies.panel_mx.law.start_s": 25.0,
                             "bodies.antenna.law.start_s": 80.0})
    ring_first = two.with_changes({"bodies.panel_px.law.start_s": 400.0, "bodies.panel_mx.law.start_s": 400.0,
                                   "bodies.antenna.law.start_s": 0.0})
    staggered = two.with_changes({"bodies.panel_px.law.start_s": 200.0})  # one panel during the ring
    a, b, c, d = (s["final"] for s in dd.simulate_batch([two, same, ring_first, staggered]))
    out["geometric_phase"] = {
        "ring_KN0_max_angle_between_laws_deg": k0,
        "ring_KN_nonzero_max_angle_between_laws_deg": kn_max,
        "two_body_same_order_angle_deg": angle_deg(a["q"], b["q"]),
        "two_body_ring_first_vs_panels_first_deg": angle_deg(a["q"], c["q"]),
        "two_body_panel_px_during_ring_vs_panels_first_deg": angle_deg(a["q"], d["q"]),
        "panels_first_krylov_deg": a["krylov_deg"], "ring_first_krylov_deg": c["krylov_deg"],
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=None, metavar="PATH")
    ap.add_argument("--skip", default="", help="comma list of parts to skip: known,robust,seq,phase")
    a = ap.parse_args()
    skip = set(filter(None, a.skip.split(",")))
    t = time.perf_counter()
    import cma  # noqa: F401
    import pymoo  # noqa: F401
    import scipy.optimize  # noqa: F401

    out: dict = {"machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                             "import_optimisers_s": time.perf_counter() - t}}
    with tempfile.TemporaryDirectory() as td:
        tmp = Path(td)
        if "phase" not in skip:
            geometric_phase(out)
        if "known" not in skip:
            known_optimum(out, tmp)
        if "robust" not in skip:
            robust(out, tmp)
        if "seq" not in skip:
            sequencing(out, tmp)
    text = json.dumps(out, indent=2, default=float)
    print(text)
    if a.json:
        Path(a.json).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
