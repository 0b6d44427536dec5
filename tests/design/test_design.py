"""Programme design (issue 12): design files, expressions, optimisers, constraints, outputs,
the geometric phase, resume after SIGKILL. Small budgets and DOP853 rtol 1e-8..1e-10 keep the
whole file within about a minute on two cores."""

from __future__ import annotations

import json
import math
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import deploydyn as dd
import numpy as np
import pytest
from deploydyn.design import design
from deploydyn.design.expr import parse_expr
from deploydyn.design.spec import DesignSpec

ROOT = Path(__file__).resolve().parents[2]
EX = ROOT / "examples"
WO = math.sqrt(3.986004418e14 / (6378137.0 + 600e3) ** 3)
FASTSET = {"simulation.method": "dop853", "simulation.rtol": 1e-8, "simulation.atol": 1e-12}


def _known(budget: int = 200, method: str = "cmaes", **extra: object) -> dict:
    d = {
        "base": "paper",
        "set": {**FASTSET, "simulation.t_end_s": 900.0, "simulation.output_step_s": 0.5},
        "free": {"deployment.duration_s": {"bounds": [100.0, 900.0]}, "deployment.ramp_s": {"bounds": [5.0, 50.0]}},
        "objective": {"minimize": {"expr": "max_omega_rad_s + 1e-4 * deployment.duration_s"}},
        "optimizer": {"method": method, "budget": budget, "seed": 3},
    }
    d.update(extra)
    return d


def _seq_file(tmp: Path, budget: int = 150, extra: str = "") -> Path:
    text = (EX / "design_sequence.toml").read_text()
    text = text.replace('base = "panels_then_ring.toml"', f'base = "{EX / "panels_then_ring.toml"}"')
    text = text.replace("rtol\" = 1e-10", "rtol\" = 1e-9").replace("budget = 1200", f"budget = {budget}")
    p = tmp / "seq.toml"
    p.write_text(text + extra)
    return p


def _angle_deg(q1, q2) -> float:
    """Rotation angle between two attitudes (scalar-first quaternions), well conditioned near 0."""
    a, b = np.asarray(q1) / np.linalg.norm(q1), np.asarray(q2) / np.linalg.norm(q2)
    w = a[0] * b[0] + np.dot(a[1:], b[1:])
    v = a[0] * b[1:] - b[0] * a[1:] - np.cross(a[1:], b[1:])
    return math.degrees(2.0 * math.atan2(float(np.linalg.norm(v)), abs(float(w))))


# --------------------------------------------------------------------------------------------
# Expressions and design files
# --------------------------------------------------------------------------------------------
def test_expression_language() -> None:
    e = parse_expr("max_omega_rad_s + 1e-4 * bodies.antenna.law.duration_s")
    assert e.names() == ["max_omega_rad_s", "bodies.antenna.law.duration_s"]
    assert e.evaluate({"max_omega_rad_s": 0.1, "bodies.antenna.law.duration_s": 300.0}) == pytest.approx(0.13)
    assert parse_expr("-2 ** 2").evaluate({}) == -4.0
    assert parse_expr("2 ** -1 + max(1, 2, abs(-3)) / sqrt(4) + log(1) + min(4, 5)").evaluate({}) == 6.0
    assert parse_expr("final.krylov_deg[ 1 ]").names() == ["final.krylov_deg[1]"]
    assert math.isnan(parse_expr("sqrt(0 - 1)").evaluate({}))
    # 0 to a negative power is IEEE's infinity, not a ZeroDivisionError (B13)
    assert parse_expr("0 ** -1").evaluate({}) == math.inf
    assert parse_expr("max_omega_rad_s ** -1 * 0 ** -1").evaluate({"max_omega_rad_s": 0.5}) == math.inf
    assert parse_expr("-0 ** -3").evaluate({}) == -math.inf
    for bad in ("1 +", "foo(1)", "abs(1, 2)", "a ; b", "__import__('os')", "(1", "", "max"):
        with pytest.raises(dd.ConfigError, match="objective"):
            parse_expr(bad, "objective.minimize")


@pytest.mark.parametrize(
    "change, match",
    [
        ({"free": {"deployment.durration_s": {"bounds": [1.0, 2.0]}}}, "did you mean"),
        ({"free": {"deployment.duration_s": {"bounds": [2.0, 1.0]}}}, "lo < hi"),
        ({"free": {"deployment.ramp_shape": {"choices": ["septic", "quintic"]}}}, "not a value"),
        ({"free": {"initial.rate_rel_orbital_rad_s": {"bounds": [0.0, 1.0]}}}, "one component"),
        ({"objective": {"minimize": ["max_omega_rad_s", "turn_deg[0]"]}}, "nsga2"),
        ({"objective": {"minimize": "max_omega_rad_s", "at": "later"}}, "deployment_end"),
        ({"optimizer": {"method": "simplex"}}, "nelder-mead"),
        ({"optimizer": {"budget": 0}}, "budget"),
        ({"constraints": {"max_omega_rad_s": {"below": 1.0}}}, "max"),
        ({"robust": {"n": 5, "vary": {"initial.rate[0]": {"normal": [0.0, 1.0]}}}}, "robust.vary"),
        ({"extra": 1}, "not a design-file key"),
        ({"free": {"deployment.ramp_s": {"bounds": [200.0, 400.0]}}}, "centre of the bounds"),
        # B13 of the 0.2 robustness report (tracebacks before): an index past a vector's end in an
        # objective or a constraint, and a bound of 401 digits
        ({"objective": {"minimize": {"expr": "max_omega_rad_s + initial.krylov_angles_deg[7]"}}},
         r"initial.krylov_angles_deg\[7\].*indexes past the end of initial.krylov_angles_deg \(3 entries\)"),
        ({"constraints": {"initial.rate_rel_orbital_rad_s[3] + max_omega_rad_s": {"max": 1.0}}}, "indexes past the end"),
        ({"free": {"deployment.duration_s": {"bounds": [0, 10**400]}}}, "beyond the range of a double"),
    ],
)
def test_design_file_errors_are_one_line(change: dict, match: str) -> None:
    d = _known()
    d.update(change)
    with pytest.raises(dd.ConfigError, match=match) as ei:
        DesignSpec.from_dict(d)
    assert "\n" not in str(ei.value)


def test_unknown_metric_is_a_config_error_before_the_search() -> None:
    d = _known(budget=5)
    d["objective"] = {"minimize": {"expr": "max_omega_rad + 1"}}
    with pytest.raises(dd.ConfigError, match="max_omega_rad_s"):
        design(d)
    d["objective"] = {"minimize": "final_attitude_error_deg"}  # needs a target
    with pytest.raises(dd.ConfigError, match="target_krylov_deg"):
        design(d)


def test_choices_and_vector_keys_make_combinations() -> None:
    d = {
        "base": str(EX / "panels_then_ring.toml"),
        "set": {**FASTSET, "simulation.t_end_s": 500.0, "simulation.output_step_s": 1.0},
        "free": {
            "bodies.antenna.law.duration_s": {"bounds": [200.0, 400.0]},
            "bodies.antenna.law.ramp_s": {"bounds": [10.0, 60.0]},
            "bodies.antenna.law.knots": {"bounds": [0.2, 5.0], "n": 3},
            "bodies.antenna.law.shape": {"choices": ["septic", "spline"]},
        },
        "objective": {"minimize": "bodies.antenna.peak_Kr_kgm2_s"},
        "optimizer": {"method": "cmaes", "budget": 40, "seed": 1},
    }
    spec = DesignSpec.from_dict(d)
    combos = spec.combos()
    assert [c.choices for c in combos] == [{"bodies.antenna.law.shape": "septic"}, {"bodies.antenna.law.shape": "spline"}]
    assert [d.key for d in combos[0].dims] == ["bodies.antenna.law.duration_s", "bodies.antenna.law.ramp_s"]
    assert [(d.key, d.index) for d in combos[1].dims] == [("bodies.antenna.law.duration_s", None)] + [
        ("bodies.antenna.law.knots", j) for j in range(3)
    ]
    res = design(spec)
    assert res.evaluations == 40 and res.feasible
    assert {r.combo for r in res.records} == {0, 1}
    sc = res.best_scenario
    law = sc.get("bodies.antenna.law")
    assert law["shape"] == res.best["bodies.antenna.law.shape"]
    assert ("knots" in law) == (law["shape"] == "spline") and ("ramp_s" in law) == (law["shape"] == "septic")


# --------------------------------------------------------------------------------------------
# Physics: the geometric phase
# --------------------------------------------------------------------------------------------
def test_geometric_phase_ring_any_law_same_attitude() -> None:
    """K_N = 0: every law, duration and ramp of the ring ends in the same attitude."""
    base = dd.Scenario.paper().with_changes(
        {"simulation.method": "dop853", "simulation.rtol": 1e-12, "simulation.atol": 1e-14,
         "simulation.t_end_s": 700.0, "simulation.output_step_s": 5.0, "initial.rate_rel_orbital_rad_s": [0.0, -WO, 0.0]}
    )
    variants = [{}, {"deployment.duration_s": 600.0}, {"deployment.ramp_s": 10.0},
                {"deployment.ramp_shape": "cycloidal", "deployment.duration_s": 150.0, "deployment.start_s": 40.0}]
    ring = dd.Scenario.from_toml(EX / "panels_then_ring.toml")
    spline = ring.with_changes({
        "bodies": [b for b in ring.to_dict()["bodies"] if b["name"] == "antenna"],
        "simulation.method": "dop853", "simulation.rtol": 1e-12, "simulation.atol": 1e-14, "simulation.t_end_s": 700.0,
        "simulation.output_step_s": 5.0, "initial.rate_rel_orbital_rad_s": [0.0, -WO, 0.0],
    })
    spline_variants = [{}, {"bodies.antenna.law": {"shape": "spline", "start_s": 20.0, "duration_s": 400.0, "knots": [0.3, 4.0, 1.0, 0.2]}}]
    sums = dd.simulate_batch([base.with_changes(v) for v in variants] + [spline.with_changes(v) for v in spline_variants])
    assert all(s["status"] == "ok" and abs(sum(s["KN0_kgm2_s"])) < 1e-12 for s in sums)
    q0 = sums[0]["final"]["q"]
    for s in sums[1:]:
        assert _angle_deg(q0, s["final"]["q"]) < 1e-6
    # K_N != 0 (at rest in the orbital frame): timing adds a dynamic phase
    kn = dd.simulate_batch([base.with_changes({**v, "initial.rate_rel_orbital_rad_s": [0.0, 0.0, 0.0]}) for v in variants[:2]])
    assert _angle_deg(kn[0]["final"]["q"], kn[1]["final"]["q"]) > 1.0


def test_geometric_phase_two_body_order_matters() -> None:
    base = dd.Scenario.from_toml(EX / "panels_then_ring.toml").with_changes(
        {"simulation.method": "dop853", "simulation.rtol": 1e-12, "simulation.atol": 1e-14,
         "simulation.t_end_s": 800.0, "simulation.output_step_s": 5.0, "initial.rate_rel_orbital_rad_s": [0.0, -WO, 0.0]}
    )
    same_order = base.with_changes({"bodies.antenna.law.duration_s": 500.0, "bodies.antenna.law.ramp_s": 20.0,
                                    "bodies.panel_px.law.start_s": 25.0, "bodies.panel_mx.law.start_s": 25.0,
                                    "bodies.antenna.law.start_s": 80.0})
    ring_first = base.with_changes({"bodies.panel_px.law.start_s": 400.0, "bodies.panel_mx.law.start_s": 400.0,
                                    "bodies.antenna.law.start_s": 0.0})
    a, b, c = (s["final"]["q"] for s in dd.simulate_batch([base, same_order, ring_first]))
    assert _angle_deg(a, b) < 1e-6  # panels first, then the ring: timing does not matter
    assert _angle_deg(a, c) > 0.5  # ring first, then the panels: another attitude


# --------------------------------------------------------------------------------------------
# Optimisers
# --------------------------------------------------------------------------------------------
def test_known_optimum_against_a_grid() -> None:
    res = design(_known(budget=300))
    spec = DesignSpec.from_dict(_known())
    combo = spec.combos()[0]
    grid = [(u, v) for u in np.linspace(0, 1, 41) for v in np.linspace(0, 1, 6)]
    scs = [dd.Scenario.from_dict(combo.scenario_dict(combo.values(p))) for p in grid]
    vals = [s["max_omega_rad_s"] + 1e-4 * sc.get("deployment.duration_s") for s, sc in zip(dd.simulate_batch(scs), scs)]
    assert res.feasible
    assert res.best_objective <= min(vals) * 1.01
    assert res.best_objective < res.baseline["objective"]


@pytest.mark.parametrize("method", ["de", "nelder-mead"])
def test_other_optimisers_find_the_optimum(method: str) -> None:
    res = design(_known(budget=240, method=method, optimizer={"method": method, "budget": 240, "seed": 2, "popsize": 20}))
    ref = design(_known(budget=300))
    assert res.evaluations <= 240
    assert res.best_objective <= ref.best_objective * 1.02


def test_constraints_respected_and_infeasible_reported(tmp_path: Path) -> None:
    d = _known(budget=120)
    d["constraints"] = {"max_omega_rad_s": {"max": 0.07}, "deployment.duration_s": {"max": 700.0}}
    res = design(d)
    assert res.feasible and all(c["satisfied"] for c in res.constraints)
    assert res.best["deployment.duration_s"] <= 700.0
    assert res.best_record.constraints[0] <= 0.07
    d["constraints"] = {"max_omega_rad_s": {"max": 1e-5}}
    bad = design(d, out=tmp_path / "inf", compare=False, figures=False)
    assert not bad.feasible and "infeasible" in bad.message and "max_omega_rad_s" in bad.message
    assert not (tmp_path / "inf" / "best.toml").exists()
    j = json.loads((tmp_path / "inf" / "design.json").read_text())
    assert j["feasible"] is False and j["constraints"][0]["satisfied"] is False


def test_robust_statistic_over_dispersions() -> None:
    d = _known(budget=24)
    d["robust"] = {"n": 6, "statistic": "p95", "seed": 4,
                   "vary": {"initial.rate_rel_orbital_rad_s[0]": {"normal": [0.0, 0.005]}}}
    res = design(d)
    assert res.runs == 6 * 25  # the baseline and 24 candidates, 6 dispersions each
    # the p95 of the dispersed objective is at least the nominal one at the optimum
    sc = res.best_scenario
    nominal = dd.simulate(sc, warn=False).summary["max_omega_rad_s"] + 1e-4 * sc.get("deployment.duration_s")
    assert res.best_objective >= nominal - 1e-12


def test_pareto_front_nsga2(tmp_path: Path) -> None:
    d = _known(budget=120)
    d["objective"] = {"minimize": ["deployment.duration_s", "max_omega_rad_s"]}
    d["optimizer"] = {"method": "nsga2", "budget": 120, "seed": 1, "popsize": 20}
    res = design(d, out=tmp_path / "p", compare=False)
    assert len(res.pareto) >= 5
    F = np.array([p["objectives"] for p in res.pareto])
    assert np.all(np.diff(F[:, 0]) > 0) and np.all(np.diff(F[:, 1]) < 0)  # faster costs more rate
    rows = (tmp_path / "p" / "pareto.csv").read_text().splitlines()
    assert len(rows) == len(res.pareto) + 1 and (tmp_path / "p" / "pareto.png").exists()
    sc = dd.Scenario.from_toml(tmp_path / "p" / rows[1].split(",")[-1])
    assert sc.get("deployment.duration_s") == pytest.approx(F[0, 0])


# --------------------------------------------------------------------------------------------
# Outputs, rerun of best.toml, CLI, resume
# --------------------------------------------------------------------------------------------
def test_sequencing_outputs_and_best_toml_rerun(tmp_path: Path) -> None:
    out = tmp_path / "seq"
    res = design(_seq_file(tmp_path, budget=150), out=out, figures=True)
    assert res.feasible and res.best_objective < 0.5 * res.baseline["objective"]
    for name in ("design.json", "best.toml", "convergence.png", "design.sqlite", "compare/compare.png",
                 "compare/baseline/report.html", "compare/optimum/summary.json"):
        assert (out / name).exists(), name
    j = json.loads((out / "design.json").read_text())
    assert set(j) >= {"best", "best_objective", "constraints", "evaluations", "wall_s", "history"}
    assert j["evaluations"] == 150 and len(j["history"]) == 150
    rerun = dd.simulate(dd.Scenario.from_toml(out / "best.toml"), warn=False).summary
    assert abs(rerun["max_attitude_error_deg"] - j["best_objective"]) <= 1e-9
    assert all(c["satisfied"] for c in j["constraints"])


def _cli(*args: str, **kw: object) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "deploydyn.cli.design", *args], check=False, capture_output=True, text=True,
                          cwd=ROOT, timeout=300, **kw)


def test_cli_errors_and_changed_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('base = "paper"\n[free]\n"deployment.duration_s" = { bounds = [1.0] }\n[objective]\nminimize = "max_omega_rad_s"\n')
    r = _cli(str(bad), "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "bounds" in r.stderr
    assert not (tmp_path / "o").exists()
    f = tmp_path / "k.toml"
    text = (EX / "design_known_optimum.toml").read_text().replace("budget = 2000", "budget = 12").replace("1e-10", "1e-8")
    f.write_text(text)
    r = _cli(str(f), "--out", str(tmp_path / "k"), "--no-compare", "--no-figures")
    assert r.returncode == 0, r.stderr
    assert "best objective" in r.stdout and (tmp_path / "k" / "best.toml").exists()
    f.write_text(text.replace("seed = 1", "seed = 2"))
    r = _cli(str(f), "--out", str(tmp_path / "k"), "--no-compare", "--no-figures")
    assert r.returncode == 2 and "--restart" in r.stderr
    r = _cli(str(f), "--out", str(tmp_path / "k"), "--no-compare", "--no-figures", "--restart", "--quiet")
    assert r.returncode == 0 and r.stdout == ""


def test_resume_after_sigkill_repeats_nothing(tmp_path: Path) -> None:
    f = tmp_path / "k.toml"
    f.write_text((EX / "design_known_optimum.toml").read_text().replace("budget = 2000", "budget = 400")
                 .replace("1e-10", "1e-9"))
    ref = design(f, out=tmp_path / "ref", compare=False, figures=False)
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "deploydyn.cli.design", str(f), "--out", str(out), "--no-compare",
                             "--no-figures", "--quiet", "--threads", "1"], cwd=ROOT)
    db = out / "design.sqlite"
    deadline = time.time() + 120
    n_before = 0
    while time.time() < deadline and proc.poll() is None:
        if db.exists():
            try:
                with sqlite3.connect(db, timeout=1) as c:
                    n_before = c.execute("SELECT COUNT(*) FROM evals").fetchone()[0]
            except sqlite3.Error:
                n_before = 0
            if n_before >= 60:
                break
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL, "the design finished before it could be killed"
    with sqlite3.connect(db) as c:
        n_before = c.execute("SELECT COUNT(*) FROM evals").fetchone()[0]
    assert 0 < n_before < 401
    res = design(f, out=out, compare=False, figures=False)
    with sqlite3.connect(db) as c:
        n_after = c.execute("SELECT COUNT(*) FROM evals").fetchone()[0]
    assert res.simulations == n_after - n_before  # nothing in the ledger was simulated again
    assert res.best == ref.best and res.best_objective == ref.best_objective
    assert [h["objective"] for h in res.history] == [h["objective"] for h in ref.history]


def test_dask_local_gives_the_same_result() -> None:
    pytest.importorskip("dask.distributed")
    d = _known(budget=30)
    a = design(d)
    b = design(d, dask_local=2)
    assert a.best == b.best and a.best_objective == b.best_objective
