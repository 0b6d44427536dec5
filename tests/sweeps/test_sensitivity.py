"""deploydyn sweep-sensitivity: Sobol' and Morris indices from a sweep ledger (SALib).

Analytic cases through the ledger-reading path without the engine (Ishigami, a linear
function), then the engine: without gravity gradient the RAAN changes only the orbit frame, so
the final Krylov angles relative to O do not depend on it (ST = 0) while the initial rate does.
"""

from __future__ import annotations

import csv
import json
import math
import sqlite3
from pathlib import Path

import numpy as np
import pytest

import deploydyn as dd
from deploydyn.cli import sweep as sweep_cli
from deploydyn.sweeps.ledger import METRICS, Ledger, read_meta
from deploydyn.sweeps.sensitivity import analyze_sweep, write_outputs
from deploydyn.sweeps.spec import Sweep
from deploydyn.sweeps import load_sweep, run_sweep
from deploydyn.sweeps.run import _meta_for

R = "initial.rate_rel_orbital_rad_s"


def fake_sweep(tmp: Path, text: str, f, *, fail: set[int] = frozenset(), drop: set[int] = frozenset()) -> Path:
    """A ledger as ``deploydyn sweep`` writes it, with ``final_roll_deg = f(values)`` and no
    other metric (no engine)."""
    p = tmp / "s.toml"
    p.write_text(text)
    sw = Sweep.from_file(p)
    out = tmp / "out"
    led = Ledger.create(out, {q.key: q.sql_type for q in sw.params}, _meta_for(sw))
    rows = []
    for rid, vals in enumerate(sw.sample()):
        if rid in drop:
            continue
        metrics = [None] * len(METRICS)
        status, err = "ok", None
        if rid in fail:
            status, err = "failed", "the core said no"
        else:
            metrics[METRICS.index("final_roll_deg")] = float(f(*vals))
            metrics[METRICS.index("rhs_evals")] = 7  # constant: skipped by default
            metrics[METRICS.index("engine_wall_s")] = 0.06 + 0.01 * (rid % 7)  # machine noise: skipped by default
        rows.append((rid, *vals, *metrics, status, err))
    led.add_chunk(rows)
    led.close()
    return out


ISHIGAMI = (
    'base = "paper"\n[sampling]\nmode = "saltelli"\nn = 1024\nseed = 4\n[vary]\n'
    + "".join(f'"{R}[{i}]" = {{ uniform = [-3.141592653589793, 3.141592653589793] }}\n' for i in range(3))
)


def ishigami(a: float, b: float, c: float) -> float:
    return math.sin(a) + 7.0 * math.sin(b) ** 2 + 0.1 * c**4 * math.sin(a)


def test_sobol_indices_of_the_ishigami_function(tmp_path: Path) -> None:
    out = fake_sweep(tmp_path, ISHIGAMI, ishigami)
    plan = json.loads(read_meta(out)["sample_plan"])
    assert plan["mode"] == "saltelli" and plan["n"] == 1024 and plan["n_runs"] == 1024 * 8
    res = analyze_sweep(out, "sobol")
    assert res.metrics == ["final_roll_deg"]  # the others have no value or are constant
    assert ("rhs_evals", "is constant over the plan (no variance to apportion)") in res.skipped
    assert [m for m, _ in res.skipped if m == "engine_wall_s"] and "engine_wall_s" not in res.metrics
    assert "engine_wall_s" in analyze_sweep(out, "sobol", ["engine_wall_s"]).metrics  # by name: analysed
    # analytic values (a = 7, b = 0.1): S1 = .3139, .4424, 0; ST = .5576, .4424, .2437
    s1 = [r["S1"] for r in res.rows]
    st = [r["ST"] for r in res.rows]
    for got, want in zip(s1 + st, [0.3139, 0.4424, 0.0, 0.5576, 0.4424, 0.2437], strict=True):
        assert abs(got - want) < 0.04, (s1, st)
    assert all(0 < r["S1_conf"] < 0.1 and 0 < r["ST_conf"] < 0.1 for r in res.rows)
    csv_path, png = write_outputs(out, res)
    with open(csv_path, newline="") as fh:
        table = list(csv.reader(fh))
    assert table[0] == ["metric", "key", "S1", "S1_conf", "ST", "ST_conf"]
    assert [r[1] for r in table[1:]] == [f"{R}[{i}]" for i in range(3)]
    assert png is not None and png.stat().st_size > 5000


def test_morris_effects_of_a_linear_function(tmp_path: Path) -> None:
    text = (
        'base = "paper"\n[sampling]\nmode = "morris"\nn = 10\nlevels = 4\nseed = 0\n[vary]\n'
        f'"{R}[0]" = {{ uniform = [0.0, 2.0] }}\n"{R}[1]" = {{ uniform = [0.0, 1.0] }}\n'
        f'"{R}[2]" = {{ normal = [0.0, 1.0] }}\n'
    )
    out = fake_sweep(tmp_path, text, lambda a, b, c: 3.0 * a + 0.1 * b)
    res = analyze_sweep(out, "morris", ["final_roll_deg"])
    got = {r["key"]: r for r in res.rows}
    # per unit of the key's probability: 3 * (2 - 0), 0.1 * (1 - 0), 0; linear: sigma = 0
    assert got[f"{R}[0]"]["mu_star"] == pytest.approx(6.0, rel=1e-9)
    assert got[f"{R}[1]"]["mu_star"] == pytest.approx(0.1, rel=1e-9)
    assert got[f"{R}[2]"]["mu_star"] == pytest.approx(0.0, abs=1e-12)
    assert all(abs(r["sigma"]) < 1e-9 for r in res.rows)
    csv_path, _ = write_outputs(out, res, plot=False)
    assert csv_path.read_text().splitlines()[0] == "metric,key,mu_star,mu_star_conf,sigma"


def cli(*args: str) -> tuple[int, str, str]:
    import contextlib
    import io

    o, e = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(o), contextlib.redirect_stderr(e):
        code = sweep_cli.main(list(args))
    return code, o.getvalue(), e.getvalue()


def test_errors_are_one_line_exit_2(tmp_path: Path) -> None:
    out = fake_sweep(tmp_path, ISHIGAMI.replace("n = 1024", "n = 8"), ishigami)
    code, _, err = cli("sweep-sensitivity", str(out), "--method", "morris")
    assert code == 2 and "is a saltelli sweep, not sampled for it" in err and err.count("\n") == 1
    code, _, err = cli("sweep-sensitivity", str(out), "--method", "sobol", "--metric", "final_rol_deg")
    assert code == 2 and "did you mean 'final_roll_deg'" in err and err.count("\n") == 1
    code, _, err = cli("sweep-sensitivity", str(out), "--method", "sobol", "--metric", "libration_state")
    assert code == 2 and "is a text metric" in err
    code, _, err = cli("sweep-sensitivity", str(out), "--method", "sobol", "--metric", "final_attitude_error_deg")
    assert code == 2 and "has no value in 64 of the 64 runs" in err and "output.target_krylov_deg" in err

    t2 = tmp_path / "failed"
    t2.mkdir()
    out2 = fake_sweep(t2, ISHIGAMI.replace("n = 1024", "n = 8"), ishigami, fail={5, 9})
    code, _, err = cli("sweep-sensitivity", str(out2), "--method", "sobol")
    assert code == 2 and "2 of the 64 runs of the plan failed (first: run 5: the core said no)" in err

    t3 = tmp_path / "short"
    t3.mkdir()
    out3 = fake_sweep(t3, ISHIGAMI.replace("n = 1024", "n = 8"), ishigami, drop={63})
    code, _, err = cli("sweep-sensitivity", str(out3), "--method", "sobol")
    assert code == 2 and "1 of the 64 runs of the saltelli plan are not in the ledger" in err

    t4 = tmp_path / "random"
    t4.mkdir()
    out4 = fake_sweep(t4, ISHIGAMI.replace('"saltelli"', '"sobol"').replace("n = 1024", "n = 8"), ishigami)
    code, _, err = cli("sweep-sensitivity", str(out4), "--method", "sobol")
    assert code == 2 and "is a sobol sweep, not sampled for it" in err and 'mode = "saltelli"' in err


def test_a_non_finite_metric_names_its_runs(tmp_path: Path) -> None:
    """B21 of the 0.2 robustness report: an inf metric said "has non-finite values; allowed: a
    metric that varies over the plan". It now names the runs and what is allowed."""
    def f(a: float, b: float, c: float) -> float:
        return math.inf if a > 2.5 else (-math.inf if a < -2.9 else ishigami(a, b, c))

    out = fake_sweep(tmp_path, ISHIGAMI.replace("n = 1024", "n = 8"), f)
    con = sqlite3.connect(out / "sweep.sqlite")
    bad = [(int(r), float(v)) for r, v in con.execute(
        'SELECT run_id, final_roll_deg FROM runs WHERE abs(final_roll_deg) > 1e308 ORDER BY run_id')]
    con.close()
    assert len(bad) >= 4
    named = ", ".join(f"run {r}: {v!r}" for r, v in bad[:3]) + ", ..."
    code, _, err = cli("sweep-sensitivity", str(out), "--method", "sobol", "--metric", "final_roll_deg")
    assert code == 2 and err.count("\n") == 1, err
    assert err == (f"deploydyn: error: --metric: 'final_roll_deg' is not finite in {len(bad)} of the 64 runs ({named}); "
                   "allowed: a metric with a finite value in every run of the plan (the ledger stores none but NULL: "
                   "rerun the sweep with --restart)\n")
    # without --metric it is skipped, saying why; a constant metric still says "varies"
    skipped = dict(analyze_sweep(out, "sobol").skipped)
    assert skipped["final_roll_deg"] == f"is not finite in {len(bad)} of 64 runs ({named})"
    with pytest.raises(dd.sweeps.SweepError, match=r"'rhs_evals' is constant over the plan .*; allowed: a metric "
                       "that varies over the plan$"):
        analyze_sweep(out, "sobol", ["rhs_evals"])


def test_tampered_values_are_refused(tmp_path: Path) -> None:
    out = fake_sweep(tmp_path, ISHIGAMI.replace("n = 1024", "n = 8"), ishigami)
    con = sqlite3.connect(out / "sweep.sqlite")
    with con:
        con.execute(f'UPDATE runs SET "{R}[1]" = 0.5 WHERE run_id = 3')
    con.close()
    with pytest.raises(dd.sweeps.SweepError, match=r"are not those of the regenerated saltelli plan"):
        analyze_sweep(out, "sobol")


def test_missing_salib_is_a_one_line_hint(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import sys

    out = fake_sweep(tmp_path, ISHIGAMI.replace("n = 1024", "n = 8"), ishigami)
    for m in ("SALib", "SALib.sample", "SALib.sample.sobol", "SALib.analyze", "SALib.analyze.sobol"):
        monkeypatch.setitem(sys.modules, m, None)
    code, _, err = cli("sweep-sensitivity", str(out), "--method", "sobol")
    assert code == 2
    assert err == "deploydyn: error: saltelli sampling needs the 'analysis' extra: pip install 'deploydyn[analysis]'\n"


# --------------------------------------------------------------------------------------------
# With the engine: the RAAN has no effect on the final attitude relative to O
# --------------------------------------------------------------------------------------------
def short_base(tmp: Path) -> Path:
    sc = dd.Scenario.paper().with_changes(
        {
            "deployment.duration_s": 20.0,
            "deployment.ramp_s": 5.0,
            "simulation.t_end_s": 25.0,
            "simulation.method": "dop853",
            "simulation.rtol": 1e-8,
            "simulation.atol": 1e-10,
            "simulation.output_step_s": 1.0,
        }
    )
    p = tmp / "base.toml"
    p.write_text(sc.to_toml())
    return p


def engine_sweep(tmp: Path, mode: str, n: int, extra: str = "") -> Path:
    short_base(tmp)
    p = tmp / f"{mode}.toml"
    p.write_text(
        f'base = "base.toml"\n[sampling]\nmode = "{mode}"\nn = {n}\nseed = 2\n{extra}\n[vary]\n'
        '"orbit.raan_deg" = { uniform = [0.0, 180.0] }\n'
        f'"{R}[0]" = {{ normal = [0.0, 0.01] }}\n'
    )
    return p


def test_sobol_on_the_engine_raan_has_no_effect(tmp_path: Path) -> None:
    p = engine_sweep(tmp_path, "saltelli", 32, "calc_second_order = false")
    out = tmp_path / "out"
    code, _, err = cli("sweep", str(p), "--out", str(out), "--quiet")
    assert code == 0, err
    assert sorted(x.name for x in out.iterdir()) == ["sweep.sqlite"]  # no -wal / -shm
    code, stdout, err = cli("sweep-sensitivity", str(out), "--method", "sobol")
    assert code == 0, err
    assert "final_attitude_error_deg skipped: no value in 128 of 128 runs" in err
    with open(out / "sensitivity.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["metric", "key", "S1", "S1_conf", "ST", "ST_conf"]
    got = {(r["metric"], r["key"]): r for r in rows}
    for m in ("final_roll_deg", "final_pitch_deg", "final_yaw_deg"):
        raan, rate = got[(m, "orbit.raan_deg")], got[(m, f"{R}[0]")]
        assert abs(float(raan["ST"])) < 1e-6 and abs(float(raan["S1"])) < 1e-6
        assert float(rate["ST"]) > 0.6 and float(rate["S1"]) > 0.6
    assert (out / "sensitivity.png").stat().st_size > 5000
    assert str(out / "sensitivity.csv") in stdout
    load_sweep(out)  # reading leaves no -wal / -shm either, and the ledger stays in WAL mode
    read_meta(out)
    assert sorted(x.name for x in out.iterdir()) == ["sensitivity.csv", "sensitivity.png", "sweep.sqlite"]
    con = sqlite3.connect(out / "sweep.sqlite")
    assert con.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    con.close()
    assert sorted(x.name for x in out.iterdir()) == ["sensitivity.csv", "sensitivity.png", "sweep.sqlite"]


def test_morris_on_the_engine(tmp_path: Path) -> None:
    p = engine_sweep(tmp_path, "morris", 6)
    out = tmp_path / "out"
    rep = run_sweep(p, out, quiet=True)
    assert rep.complete and sorted(x.name for x in out.iterdir()) == ["sweep.sqlite"]
    res = analyze_sweep(out, "morris", ["final_pitch_deg", "final_roll_deg"])
    assert res.metrics == ["final_pitch_deg", "final_roll_deg"]
    got = {(r["metric"], r["key"]): r for r in res.rows}
    for m in res.metrics:
        assert got[(m, "orbit.raan_deg")]["mu_star"] < 1e-6
        assert got[(m, f"{R}[0]")]["mu_star"] > 0.05  # degrees per unit of probability
    assert np.isfinite([r["mu_star_conf"] for r in res.rows]).all()
