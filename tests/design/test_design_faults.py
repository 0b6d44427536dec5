"""Faults of ``deploydyn design`` (issue 20, section 6: B7-B9, B11, B13, B14, B17-B21 of the 0.2
robustness report): hostile design files and expressions, two designs on one directory, damaged
ledgers, I/O faults, the output set, interrupts and the baseline as a candidate.

The designs are small (a 10 s hinge panel, or the paper ring over 400 s at DOP853 rtol 1e-8), so
that the file runs in about a minute on two cores.
"""

from __future__ import annotations

import errno
import json
import os
import re
import signal
import socket
import sqlite3
import subprocess
import sys
import threading
import time
from pathlib import Path

from conftest import hinge_base_toml

import deploydyn as dd
import pytest
from deploydyn.design import design
from deploydyn.design import output as design_output
from deploydyn.design.expr import MAX_EXPR_DEPTH, parse_expr
from deploydyn.design.search import CMAES_1D_NOTE, LOCK_NAME, DesignInterrupted
from deploydyn.design.spec import DesignSpec
from deploydyn.sweeps.ledger import LedgerIOError, SweepLock

ROOT = Path(__file__).resolve().parents[2]
EX = ROOT / "examples"

HINGE = hinge_base_toml(
    """start_s = 1.0
duration_s = 4.0
ramp_s = 1.0""",
    """method = "dop853"
rtol = 1e-8
t_end_s = 10.0
output_step_s = 0.5""",
)


def _hinge(tmp: Path, budget: int = 6, objective: str = '"max_omega_rad_s"', extra: str = "",
           free: str | None = None) -> Path:
    """A design file on a one-panel hinge base (both files in ``tmp``)."""
    (tmp / "base.toml").write_text(HINGE)
    if free is None:
        free = '"bodies.panel.law.start_s" = { bounds = [0.0, 4.0] }\n"bodies.panel.law.duration_s" = { bounds = [2.0, 5.0] }\n'
    p = tmp / "d.toml"
    p.write_text(f'base = "base.toml"\n[free]\n{free}[objective]\nminimize = {objective}\n{extra}\n'
                 f"[optimizer]\nbudget = {budget}\n")
    return p


def _paper(budget: int = 6, **extra: object) -> dict:
    d = {
        "base": "paper",
        "set": {"simulation.t_end_s": 400.0, "simulation.method": "dop853", "simulation.rtol": 1e-8,
                "simulation.output_step_s": 1.0},
        "free": {"deployment.duration_s": {"bounds": [100.0, 300.0]}, "deployment.ramp_s": {"bounds": [10.0, 50.0]}},
        "objective": {"minimize": "max_omega_rad_s"},
        "optimizer": {"budget": budget, "seed": 3},
    }
    d.update(extra)
    return d


def _cli(*args: str, timeout: float = 300, **kw: object) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "deploydyn", "design", *map(str, args)], check=False,
                          capture_output=True, text=True, cwd=kw.pop("cwd", ROOT), timeout=timeout, **kw)


def _one_line(r: subprocess.CompletedProcess, code: int) -> str:
    assert r.returncode == code, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr and r.stderr.count("\n") == 1 and r.stderr.startswith("deploydyn: "), r.stderr
    return r.stderr


def _rows(db: Path) -> int:
    c = sqlite3.connect(db)
    try:
        return int(c.execute("SELECT COUNT(*) FROM evals").fetchone()[0])
    finally:
        c.close()


# --------------------------------------------------------------------------------------------
# B17: nesting and size limits; B21: ASCII digits
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "text, match",
    [
        ("(" * 199 + "max_omega_rad_s" + ")" * 199, "deeper than 100 levels"),
        ("+".join(["max_omega_rad_s"] * 500), "deeper than 100 levels"),  # a left-deep sum
        ("-" * 5000 + "max_omega_rad_s", "deeper than 100 levels"),
        ("-" * 100000 + "max_omega_rad_s", "at most 10000 characters"),
        ("abs(" * 1000 + "max_omega_rad_s" + ")" * 1000, "deeper than 100 levels"),
        ("1" + "**1" * 3000, "deeper than 100 levels"),
        ("max_omega_rad_s + " * 60000 + "1", "at most 10000 characters"),  # about 1 MB
    ],
)
def test_nested_or_huge_expressions_are_one_line_config_errors(text: str, match: str) -> None:
    with pytest.raises(dd.ConfigError, match=match) as ei:
        parse_expr(text, "objective.minimize")
    assert "\n" not in str(ei.value) and len(str(ei.value)) < 400
    d = _paper(objective={"minimize": {"expr": text}})
    with pytest.raises(dd.ConfigError, match=match):  # the Python API: ConfigError, never RecursionError
        DesignSpec.from_dict(d)


def test_expressions_within_the_limits_still_parse() -> None:
    n = MAX_EXPR_DEPTH - 1
    assert parse_expr("(" * n + "a" + ")" * n).evaluate({"a": 2.0}) == 2.0
    assert parse_expr("+".join(["a"] * 100)).evaluate({"a": 1.0}) == 100.0
    assert parse_expr("-" * 99 + "a").evaluate({"a": 1.0}) == -1.0


@pytest.mark.parametrize("digit", ["\u0661", "\u0663", "\uff11", "\u00b2"])
def test_expression_digits_are_ascii_only(digit: str) -> None:
    with pytest.raises(dd.ConfigError, match="unexpected"):
        parse_expr(f"max_omega_rad_s + {digit}", "objective.minimize")
    with pytest.raises(dd.ConfigError, match="unexpected"):
        parse_expr(f"max_omega_rad_s{digit}", "objective.minimize")


@pytest.mark.parametrize(
    "text",
    [
        "x = " + "[" * 100000 + "]" * 100000 + "\n",
        "x = " + "{ a = " * 3000 + "1" + " }" * 3000 + "\n",
        "x = " + "[" * 40 + "]" * 40 + "\n",
    ],
)
def test_deeply_nested_design_files_are_refused(tmp_path: Path, text: str) -> None:
    p = tmp_path / "deep.toml"
    p.write_text(text)
    with pytest.raises(dd.ConfigError, match="deeper than 32 levels"):
        DesignSpec.from_file(p)
    r = _cli(p, "--out", tmp_path / "o")
    assert "deeper than 32 levels" in _one_line(r, 2)
    assert not (tmp_path / "o").exists()


def test_deeply_nested_design_dict_is_refused() -> None:
    deep: dict = {}
    node = deep
    for _ in range(50000):
        node["a"] = {}
        node = node["a"]
    with pytest.raises(dd.ConfigError, match="deeper than 32 levels"):
        design({**_paper(), "set": deep})


# --------------------------------------------------------------------------------------------
# B20: the 16 MiB cap; B19: a FIFO design file
# --------------------------------------------------------------------------------------------
def test_design_file_over_16_mib_is_refused_not_cut(tmp_path: Path) -> None:
    good = _hinge(tmp_path).read_text()
    big = tmp_path / "big.toml"
    big.write_text(" " * (16 * 1024 * 1024 + 1) + "\n" + good)
    with pytest.raises(dd.ConfigError, match="larger than 16777216 bytes"):
        DesignSpec.from_file(big)
    exact = tmp_path / "exact.toml"  # at the cap the file is read whole (and is valid)
    exact.write_text(" " * (16 * 1024 * 1024 - len(good.encode()) - 1) + "\n" + good)
    assert exact.stat().st_size == 16 * 1024 * 1024
    assert DesignSpec.from_file(exact).budget == 6


def test_fifo_design_file_is_refused_at_once(tmp_path: Path) -> None:
    fifo = tmp_path / "d.toml"
    os.mkfifo(fifo)
    t0 = time.perf_counter()
    r = _cli(fifo, "--out", tmp_path / "o", timeout=60)
    assert "is not a regular file" in _one_line(r, 2)
    assert time.perf_counter() - t0 < 30  # no open() that waits for a writer (measured: 1.5 s, the start-up)
    assert not (tmp_path / "o").exists()


# --------------------------------------------------------------------------------------------
# B8, B13, B18: [robust] and the objective's names are checked before anything runs
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "vary, match",
    [
        # B8: a dispersion of a design variable would replace it in every run
        ({"deployment.duration_s": {"uniform": [100.0, 200.0]}}, r'is also the free key "deployment.duration_s"'),
        # B13: draws beyond double range (the sweep's checks)
        ({"spacecraft.mass_kg": {"normal": [1e308, 1e308]}}, "can draw values beyond double range"),
        ({"initial.rate_rel_orbital_rad_s[0]": {"uniform": [-1.7e308, 1.7e308]}}, "hi - lo overflows"),
        ({"spacecraft.mass_kg": {"uniform": [0, 10**400]}}, "not 2 finite numbers"),
        ({"spacecraft.mass_kg": {"normal": [1.0, 0.0]}}, "std > 0"),
        # B18: values the key cannot take
        ({"spacecraft.mass_kg": {"values": ["heavy", True]}}, r"values\[0\]: 'heavy' is a string, expected a finite number"),
        ({"spacecraft.mass_kg": {"values": [100.0, True]}}, r"values\[1\]: True is a boolean"),
        ({"spacecraft.mass_kg": {"values": [100.0, -1.0]}}, r"values\[1\]: spacecraft.mass_kg: -1.0 must be >= 1e-06"),
        ({"simulation.method": {"values": ["dop853", 3]}}, r"values\[1\]: 3 is an? integer, expected a string"),
        ({"simulation.method": {"values": ["dop853", "euler"]}}, r"values\[1\]: simulation.method: 'euler' is not a known choice"),
    ],
)
def test_robust_dispersions_are_checked_before_the_search(tmp_path: Path, vary: dict, match: str) -> None:
    d = _paper(robust={"n": 2, "vary": vary})
    with pytest.raises(dd.ConfigError, match=match) as ei:
        design(d, out=tmp_path / "o")
    assert "\n" not in str(ei.value) and str(ei.value).startswith("robust.vary.")
    assert not (tmp_path / "o").exists()


def test_robust_dispersion_of_a_free_vector_component_is_refused() -> None:
    d = {
        "base": str(EX / "panels_then_ring.toml"),
        "free": {"bodies.antenna.law.knots": {"bounds": [0.2, 5.0], "n": 3},
                 "bodies.antenna.law.shape": {"choices": ["spline"]}},
        "objective": {"minimize": "max_omega_rad_s"},
        "robust": {"n": 2, "vary": {"bodies.antenna.law.start_s": {"uniform": [0.0, 1.0]}}},
    }
    DesignSpec.from_dict(d)  # another law key of the same body may be dispersed
    d["free"]["initial.rate_rel_orbital_rad_s[1]"] = {"bounds": [-0.001, 0.001]}
    d["robust"]["vary"] = {"initial.rate_rel_orbital_rad_s[1]": {"normal": [0.0, 0.001]}}
    with pytest.raises(dd.ConfigError, match=r'is also the free key "initial.rate_rel_orbital_rad_s\[1\]"'):
        DesignSpec.from_dict(d)


@pytest.mark.parametrize(
    "objective, match",
    [
        ('"max_omega_rad_z"', "did you mean 'max_omega_rad_s'"),
        ('{ expr = "message" }', "'message' is null in the baseline's summary"),
        ('{ expr = "max_omega_rad_s + simulation.method" }', "'simulation.method' is a string"),
        ('{ expr = "initial.krylov_angles_deg" }', "'initial.krylov_angles_deg' is a vector of 3 values"),
        ('{ expr = "final.krylov_deg" }', r"'final.krylov_deg' is a vector of 3 values.*final.krylov_deg\[0\]"),
        ('{ expr = "status" }', "'status' is a string"),
        ('{ expr = "bodies.panel.kind" }', "'bodies.panel.kind' is a string"),
    ],
)
def test_bad_objective_names_leave_nothing_in_out(tmp_path: Path, objective: str, match: str) -> None:
    f = _hinge(tmp_path, objective=objective)
    out = tmp_path / "o"
    r = _cli(f, "--out", out, "--no-compare", "--no-figures")
    assert re.search(match, _one_line(r, 2)), r.stderr
    assert not out.exists()  # no design.sqlite, no lock, no directory
    out.mkdir()
    r = _cli(f, "--out", out, "--no-compare", "--no-figures")
    _one_line(r, 2)
    assert list(out.iterdir()) == []  # an existing directory is left empty


def test_fixed_typo_runs_on_the_same_out(tmp_path: Path) -> None:
    f = _hinge(tmp_path, objective='"max_omega_rad_z"')
    out = tmp_path / "o"
    _one_line(_cli(f, "--out", out, "--no-compare", "--no-figures"), 2)
    f.write_text(f.read_text().replace("max_omega_rad_z", "max_omega_rad_s"))
    r = _cli(f, "--out", out, "--no-compare", "--no-figures", "--quiet")
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in out.iterdir()) == ["best.toml", "design.json", "design.sqlite"]
    assert _rows(out / "design.sqlite") == 7  # the baseline and 6 candidates


def test_out_empty_is_refused(tmp_path: Path) -> None:
    f = _hinge(tmp_path)
    r = _cli(f, "--out", "", cwd=tmp_path)
    assert "--out: '' is empty" in _one_line(r, 2)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["base.toml", "d.toml"]
    with pytest.raises(dd.ConfigError, match="is empty"):
        design(f, out="")


# --------------------------------------------------------------------------------------------
# B11: one continuous free key under CMA-ES
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("objective", ['{ expr = "bodies.panel.law.start_s" }', '"max_omega_rad_s"'])
def test_one_free_key_under_cmaes(tmp_path: Path, objective: str) -> None:
    f = _hinge(tmp_path, budget=40, objective=objective,
               free='"bodies.panel.law.start_s" = { bounds = [0.0, 4.0] }\n')
    res = design(f, out=tmp_path / "o", compare=False, figures=False)
    assert res.evaluations == 40 and res.feasible
    assert res.notes[-1] == CMAES_1D_NOTE
    j = json.loads((tmp_path / "o" / "design.json").read_text())
    assert CMAES_1D_NOTE in j["notes"]
    assert all(set(r.values) == {"bodies.panel.law.start_s"} for r in res.records)  # no dummy in a candidate
    assert all(0.0 <= r.values["bodies.panel.law.start_s"] <= 4.0 for r in res.records)
    if "expr" in objective:  # minimise start_s itself: the lower bound
        assert res.best_objective < 0.05


# --------------------------------------------------------------------------------------------
# B20: the baseline is a candidate
# --------------------------------------------------------------------------------------------
def test_baseline_better_than_the_search_is_the_optimum(tmp_path: Path) -> None:
    # the paper's baseline (300 s, ramp 50 s) sits in the corner of the box that holds the optimum
    res = design(_paper(budget=6), out=tmp_path / "o", compare=False, figures=False)
    assert res.best_is_baseline and res.feasible
    assert res.best == {"deployment.duration_s": 300.0, "deployment.ramp_s": 50.0}
    assert res.best_objective == res.baseline["objective"]
    assert all(r.objective >= res.best_objective for r in res.records if r.feasible)
    assert "the baseline" in res.message and res.notes and "the optimum is the baseline" in res.notes[0]
    j = json.loads((tmp_path / "o" / "design.json").read_text())
    assert j["best_is_baseline"] is True and j["best_objective"] == res.baseline["objective"]
    rerun = dd.simulate(dd.Scenario.from_toml(tmp_path / "o" / "best.toml"), warn=False).summary
    assert rerun["max_omega_rad_s"] == res.best_objective


def test_baseline_outside_the_bounds_is_not_offered() -> None:
    d = _paper(budget=6)
    d["free"]["deployment.duration_s"] = {"bounds": [100.0, 200.0]}  # the base's 300 s is outside
    res = design(d)
    assert not res.best_is_baseline and res.notes == []
    assert 100.0 <= res.best["deployment.duration_s"] <= 200.0


# --------------------------------------------------------------------------------------------
# B7: one design per directory
# --------------------------------------------------------------------------------------------
def test_second_design_on_a_locked_directory_is_refused(tmp_path: Path) -> None:
    f = _hinge(tmp_path)
    out = tmp_path / "o"
    lock = SweepLock.acquire(out, name=LOCK_NAME, what="design")
    try:
        r = _cli(f, "--out", out, "--no-compare", "--no-figures")
        msg = _one_line(r, 2)
        assert "is in use by another deploydyn design (pid" in msg and "one design per directory" in msg
        with pytest.raises(dd.ConfigError, match="in use by another deploydyn design"):
            design(f, out=out)
    finally:
        lock.release()
    assert list(out.iterdir()) == []
    # a sweep's lock does not hold a design back (their files differ)
    slock = SweepLock.acquire(out)
    try:
        assert design(f, out=out, compare=False, figures=False).evaluations == 6
    finally:
        slock.release()


def test_two_concurrent_designs_on_one_out(tmp_path: Path) -> None:
    f = tmp_path / "k.toml"
    f.write_text((EX / "design_known_optimum.toml").read_text().replace("budget = 2000", "budget = 200")
                 .replace("1e-10", "1e-9"))
    out = tmp_path / "o"
    cmd = [sys.executable, "-m", "deploydyn", "design", str(f), "--out", str(out), "--no-compare", "--no-figures",
           "--quiet", "--threads", "1"]
    a = subprocess.Popen(cmd, cwd=ROOT, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while not (out / LOCK_NAME).exists() and time.time() < deadline and a.poll() is None:
        time.sleep(0.01)
    b = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    a_err = a.communicate(timeout=600)[1]
    assert a.returncode == 0, a_err
    assert "in use by another deploydyn design" in _one_line(b, 2)
    assert _rows(out / "design.sqlite") == 201
    assert json.loads((out / "design.json").read_text())["evaluations"] == 200
    assert not (out / LOCK_NAME).exists()
    assert not any(p.name.endswith(("-wal", "-shm")) for p in out.iterdir())


# --------------------------------------------------------------------------------------------
# B14: damaged ledgers and I/O faults
# --------------------------------------------------------------------------------------------
def _damage(out: Path, how: str) -> None:
    db = out / "design.sqlite"
    if how == "garbage":
        db.write_bytes(os.urandom(8192))
    elif how == "truncated":
        data = db.read_bytes()
        db.write_bytes(data[:3000])
    elif how == "directory":
        for p in out.glob("design.sqlite*"):
            p.unlink()
        (db).mkdir()
    elif how == "foreign":
        db.unlink()
        c = sqlite3.connect(db)
        c.execute("CREATE TABLE t (x)")
        c.commit()
        c.close()
    else:
        sql = {
            "vals": "UPDATE evals SET vals = '{bad' WHERE seq = 2",
            "baseline": "UPDATE meta SET value = '{bad' WHERE key = 'baseline_summary'",
            "combo": "UPDATE evals SET combo = 'abc' WHERE seq = 2",
            "combo_float": "UPDATE evals SET combo = 0.5 WHERE seq = 3",
        }[how]
        c = sqlite3.connect(db)
        c.execute(sql)
        c.commit()
        c.close()


@pytest.mark.parametrize(
    "how, match",
    [
        ("garbage", "is not a readable deploydyn design ledger (file is not a database)"),
        ("truncated", "is not a readable deploydyn design ledger"),
        ("directory", "design.sqlite: is not a file"),
        ("foreign", "is not a readable deploydyn design ledger (no such table: meta)"),
        ("vals", "is not a readable deploydyn design ledger"),
        ("baseline", "is not a readable deploydyn design ledger"),
        ("combo", "is not a readable deploydyn design ledger"),
        ("combo_float", "is not a readable deploydyn design ledger"),
    ],
)
def test_damaged_ledger_is_one_line_and_restart_recovers(tmp_path: Path, how: str, match: str) -> None:
    f = _hinge(tmp_path)
    out = tmp_path / "o"
    design(f, out=out, compare=False, figures=False)
    _damage(out, how)
    r = _cli(f, "--out", out, "--no-compare", "--no-figures")
    msg = _one_line(r, 2)
    assert match in msg and "--restart" in msg, msg
    assert not (out / "design.sqlite-wal").exists() and not (out / "design.sqlite-shm").exists()
    if how != "directory":
        r = _cli(f, "--out", out, "--no-compare", "--no-figures", "--restart", "--quiet")
        assert r.returncode == 0, r.stderr
        assert _rows(out / "design.sqlite") == 7


def test_ledger_io_faults_are_one_line(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    f = _hinge(tmp_path)
    r = _cli(f, "--out", "/proc/self", "--no-compare", "--no-figures")
    assert "/proc/self" in _one_line(r, 1) and "cannot" in r.stderr
    # a full disk while a batch is committed (sqlite's own error, as a tmpfs gives it)
    from deploydyn.design import search

    def full(self: object, records: object) -> None:
        with search._ledger_faults(tmp_path / "o" / "design.sqlite", "write the ledger"):
            raise sqlite3.OperationalError("database or disk is full")

    monkeypatch.setattr(search.Ledger, "put", full)
    with pytest.raises(LedgerIOError, match=r"o/design.sqlite: cannot write the ledger \(database or disk is full\)"):
        design(f, out=tmp_path / "o")
    assert not (tmp_path / "o").exists()  # the ledger made by this call held nothing: none is left, nor the lock


def test_out_is_a_file(tmp_path: Path) -> None:
    f = _hinge(tmp_path)
    (tmp_path / "file").write_text("x")
    assert "is not a directory" in _one_line(_cli(f, "--out", tmp_path / "file"), 2)


# --------------------------------------------------------------------------------------------
# B9: the outputs are one set
# --------------------------------------------------------------------------------------------
def _snapshot(out: Path) -> dict[str, bytes]:
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()
            and p.name != "design.sqlite"}


def test_restart_leaves_no_stale_outputs(tmp_path: Path) -> None:
    out = tmp_path / "o"
    d = _paper(budget=6)
    d["free"]["deployment.duration_s"] = {"bounds": [100.0, 200.0]}
    first = design(d, out=out, figures=False)
    assert first.feasible and (out / "compare" / "optimum" / "summary.json").exists()
    d["constraints"] = {"max_omega_rad_s": {"max": 1e-6}}  # now nothing is feasible
    again = design(d, out=out, restart=True, figures=False)
    assert not again.feasible
    names = sorted(p.name for p in out.iterdir())
    assert names == ["design.json", "design.sqlite"], names
    assert json.loads((out / "design.json").read_text())["feasible"] is False


def test_pareto_rerun_replaces_every_point(tmp_path: Path) -> None:
    out = tmp_path / "p"
    d = _paper(budget=24)
    d["objective"] = {"minimize": ["deployment.duration_s", "max_omega_rad_s"]}
    d["optimizer"] = {"method": "nsga2", "budget": 24, "seed": 1, "popsize": 8}
    res = design(d, out=out, compare=False, figures=False)
    for i in range(len(res.pareto), len(res.pareto) + 4):  # points of an earlier, longer front
        (out / "pareto" / f"point_{i:03d}.toml").write_text("stale")
    res = design(d, out=out, compare=False, figures=False)
    listed = [row.split(",")[-1] for row in (out / "pareto.csv").read_text().splitlines()[1:]]
    assert sorted(f"pareto/{p.name}" for p in (out / "pareto").iterdir()) == sorted(listed)
    assert len(listed) == len(res.pareto)


@pytest.mark.parametrize("where", ["compare_figure", "write_results", "_convergence"])
def test_disk_full_in_the_output_phase_keeps_the_previous_set(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                              where: str) -> None:
    out = tmp_path / "o"
    d = _paper(budget=6)
    d["free"]["deployment.duration_s"] = {"bounds": [100.0, 200.0]}
    design(d, out=out)
    before = _snapshot(out)
    assert "compare/compare.png" in before and "design.json" in before

    def full(*a: object, **k: object) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    if where == "write_results":
        import deploydyn.io.results_dir as rd

        monkeypatch.setattr(rd, "write_results", full)
    else:
        monkeypatch.setattr(design_output, where, full)
    with pytest.raises(OSError, match="No space left on device") as ei:
        design(d, out=out)
    shown = {"compare_figure": "compare", "write_results": "compare", "_convergence": "convergence.png"}[where]
    assert ei.value.filename == str(out / shown) and "previous outputs" in str(ei.value)
    assert _snapshot(out) == before  # the previous set, byte for byte
    assert not [p for p in out.iterdir() if p.name.startswith(".")]  # no staging, no lock


def test_stop_in_the_output_phase_keeps_the_previous_set(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "o"
    d = _paper(budget=6)
    d["free"]["deployment.duration_s"] = {"bounds": [100.0, 200.0]}
    design(d, out=out, figures=False)
    before = _snapshot(out)
    stop = threading.Event()
    real = design_output.compare_figure

    def stopping(*a: object, **k: object) -> None:
        stop.set()  # Ctrl-C while the compare figure is drawn
        real(*a, **k)

    monkeypatch.setattr(design_output, "compare_figure", stopping)
    with pytest.raises(DesignInterrupted) as ei:  # a rerun (resumed from the ledger) is stopped
        design(d, out=out, stop=stop)
    assert ei.value.outputs and ei.value.evaluations == 7
    assert _snapshot(out) == before
    assert not [p for p in out.iterdir() if p.name.startswith(".")]
    res = design(d, out=out, figures=False)  # the rerun writes the new set from the ledger
    assert res.simulations == 0 and json.loads((out / "design.json").read_text())["evaluations"] == 6
    assert _snapshot(out)["design.json"] != before["design.json"]  # a new set (its wall_s)


# --------------------------------------------------------------------------------------------
# B19: interrupts
# --------------------------------------------------------------------------------------------
def test_stop_during_a_batch_answers_at_once(tmp_path: Path) -> None:
    d = _paper(budget=6)
    d["set"] = {**d["set"], "simulation.t_end_s": 40000.0, "simulation.output_step_s": 100.0, "simulation.method": "rk4"}
    stop = threading.Event()
    timer = threading.Timer(1.0, stop.set)
    t0 = time.perf_counter()
    timer.start()
    with pytest.raises(DesignInterrupted) as ei:
        design(d, out=tmp_path / "o", threads=1, stop=stop)
    waited = time.perf_counter() - t0 - 1.0
    # the baseline run (about 14 s here) is abandoned: measured 0.05 s after the stop
    assert waited < 5.0
    assert ei.value.evaluations is None
    assert not (tmp_path / "o").exists()  # nothing was written: the ledger comes after the baseline


def test_sigint_in_the_cli_output_phase(tmp_path: Path) -> None:
    f = _hinge(tmp_path, budget=6)
    out = tmp_path / "o"
    proc = subprocess.Popen([sys.executable, "-m", "deploydyn", "design", str(f), "--out", str(out)], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        if out.is_dir() and any(p.name.startswith(".outputs.tmp-") for p in out.iterdir()):
            break
        time.sleep(0.005)
    proc.send_signal(signal.SIGINT)
    err = proc.communicate(timeout=60)[1]
    assert proc.returncode == 130, err
    assert "Traceback" not in err and err.count("\n") == 1
    if "outputs are complete" in err:  # the signal came while the set was put in place
        assert (out / "design.json").exists()
    else:
        assert "the outputs in" in err and not (out / "design.json").exists()
    assert not [p for p in out.iterdir() if p.name.startswith(".")]


def test_refused_scheduler_gives_up_at_once(tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    f = _hinge(tmp_path)
    t0 = time.perf_counter()
    r = _cli(f, "--out", tmp_path / "o", "--scheduler", "tcp://127.0.0.1:1", timeout=120)
    assert "cannot connect to 127.0.0.1 port 1 (connection refused)" in _one_line(r, 1)
    assert time.perf_counter() - t0 < 30  # measured: 3 s, the start-up and Dask's import
    assert not (tmp_path / "o").exists()


def test_silent_scheduler_is_interruptible(tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)  # accepts, never answers
    port = srv.getsockname()[1]
    try:
        f = _hinge(tmp_path)
        proc = subprocess.Popen([sys.executable, "-m", "deploydyn", "design", str(f), "--out", str(tmp_path / "o"),
                                 "--scheduler", f"tcp://127.0.0.1:{port}", "--quiet"], cwd=ROOT,
                                stderr=subprocess.PIPE, text=True)
        time.sleep(4.0)
        assert proc.poll() is None
        t0 = time.perf_counter()
        proc.send_signal(signal.SIGINT)
        err = proc.communicate(timeout=60)[1]
        assert time.perf_counter() - t0 < 5.0  # measured: 0.1 s
        assert proc.returncode == 130 and "design interrupted by SIGINT; nothing written" in err, err
        assert not (tmp_path / "o").exists()
    finally:
        srv.close()

