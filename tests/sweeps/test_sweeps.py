"""Sweeps: sweep-file parsing and validation, sampling, local execution, the ledger, resume,
export, load_sweep and sweep-plot (the Dask executor is in test_sweep_dask.py)."""

from __future__ import annotations

import math
import os
import signal
import sqlite3
import subprocess
import sys
import threading
import time
from pathlib import Path

import deploydyn as dd
import numpy as np
import pandas as pd
import pytest
from conftest import run_cli
from deploydyn.sweeps.ledger import METRICS
from deploydyn.sweeps import (
    Sweep,
    SweepError,
    SweepInterrupted,
    load_sweep,
    load_timeseries,
    plot_sweep,
    run_sweep,
)

#: Fast base for runs: the paper scenario with DOP853 at rtol 1e-8 (about a millisecond a run).
#: t_end_s = 400 s: the issue's sweep varies the deployment duration up to 400 s, and every
#: deployment must end within the run (a cut-off one is a warning).
BASE_FAST = (
    dd.Scenario.paper()
    .with_changes({"simulation.method": "dop853", "simulation.rtol": 1e-8, "simulation.t_end_s": 400.0})
    .to_toml()
)
#: A slower base (RK4, h = 10 ms, 300 s: a few ms a run) for the interruption tests.
BASE_RK4 = dd.Scenario.paper().with_changes({"simulation.step_s": 0.01}).to_toml()

ISSUE_SWEEP = """\
base = "{base}"
[sampling]
mode = "random"
n = {n}
seed = 1
[vary]
"initial.rate_rel_orbital_rad_s[0]" = {{ uniform = [-0.05, 0.05] }}
"initial.rate_rel_orbital_rad_s[1]" = {{ normal = [0.0, 0.01] }}
"deployment.duration_s" = {{ values = [200.0, 300.0, 400.0] }}
[metrics]
timeseries_every_s = {every}
"""

GRID_SWEEP = """\
base = "base.toml"
[sampling]
mode = "grid"
[vary]
"deployment.duration_s" = { values = [200.0, 300.0, 400.0] }
"initial.rate_rel_orbital_rad_s[0]" = { values = [-0.02, 0.0, 0.02, 0.04] }
"""

PARAMS = ["initial.rate_rel_orbital_rad_s[0]", "initial.rate_rel_orbital_rad_s[1]", "deployment.duration_s"]


def write_sweep(tmp: Path, text: str, *, base: str = BASE_FAST, name: str = "sweep.toml") -> Path:
    (tmp / "base.toml").write_text(base)
    p = tmp / name
    p.write_text(text)
    return p


def issue_sweep(tmp: Path, n: int = 20, every: float = 0, base: str = BASE_FAST) -> Path:
    return write_sweep(tmp, ISSUE_SWEEP.format(base="base.toml", n=n, every=every), base=base)


def sweep_cli(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return run_cli(*args, timeout=timeout)


def ledger_rows(directory: Path) -> pd.DataFrame:
    return load_sweep(directory).set_index("run_id")


def same_results(a: pd.DataFrame, b: pd.DataFrame) -> None:
    """Bit-identical rows per run_id, except the engine's wall time."""
    cols = [c for c in a.columns if c != "engine_wall_s"]
    assert list(a.index) == list(b.index)
    pd.testing.assert_frame_equal(a[cols], b[cols], check_exact=True)


# --------------------------------------------------------------------------------------------
# Sampling
# --------------------------------------------------------------------------------------------
def test_random_sampling_is_seeded_and_reproducible(tmp_path: Path) -> None:
    a = Sweep.from_file(issue_sweep(tmp_path, n=50))
    b = Sweep.from_file(issue_sweep(tmp_path, n=50))
    assert a.keys == PARAMS
    assert a.n_runs == 50 and a.seed == 1
    sa, sb = a.sample(), b.sample()
    assert sa == sb and len(sa) == 50
    # run k does not depend on n, and a key's draws do not depend on the other keys
    longer = Sweep.from_file(issue_sweep(tmp_path, n=80)).sample()
    assert longer[:50] == sa
    text = ISSUE_SWEEP.format(base="base.toml", n=50, every=0).replace("seed = 1", "seed = 2")
    other = Sweep.from_toml_str(text, base_dir=tmp_path).sample()
    assert other != sa
    alone = Sweep.from_toml_str(
        'base = "paper"\n[sampling]\nmode = "random"\nn = 50\nseed = 1\n'
        '[vary]\n"initial.rate_rel_orbital_rad_s[1]" = { normal = [0.0, 0.01] }\n'
    ).sample()
    assert [r[0] for r in alone] == [r[1] for r in sa]
    # values are plain Python floats, from the allowed set
    assert all(isinstance(v, float) for r in sa for v in r)
    assert {r[2] for r in sa} <= {200.0, 300.0, 400.0}


def test_distribution_moments() -> None:
    n = 40_000
    sw = Sweep.from_toml_str(
        'base = "paper"\n[sampling]\nmode = "random"\n'
        f"n = {n}\nseed = 7\n"
        "[vary]\n"
        '"initial.rate_rel_orbital_rad_s[0]" = { uniform = [-0.05, 0.03] }\n'
        '"initial.rate_rel_orbital_rad_s[1]" = { normal = [0.002, 0.01] }\n'
        '"deployment.duration_s" = { values = [200.0, 300.0, 400.0] }\n'
        '"simulation.method" = { values = ["rk4", "dop853"] }\n'
    )
    cols = list(zip(*sw.sample(), strict=True))
    u = np.array(cols[0])
    assert u.min() >= -0.05 and u.max() < 0.03
    se_u = 0.08 / math.sqrt(12 * n)
    assert abs(u.mean() - (-0.01)) < 5 * se_u
    assert abs(u.std() - 0.08 / math.sqrt(12)) < 0.02 * 0.08 / math.sqrt(12)
    g = np.array(cols[1])
    assert abs(g.mean() - 0.002) < 5 * 0.01 / math.sqrt(n)
    assert abs(g.std() - 0.01) < 0.02 * 0.01
    assert abs(np.mean(np.abs(g - 0.002) < 0.01) - 0.6827) < 0.01  # normal, not just any shape
    v = np.array(cols[2])
    for x in (200.0, 300.0, 400.0):
        assert abs(np.mean(v == x) - 1 / 3) < 0.015
    m = list(cols[3])
    assert abs(m.count("rk4") / n - 0.5) < 0.015


def test_grid_is_the_cartesian_product(tmp_path: Path) -> None:
    text = GRID_SWEEP.replace("[vary]\n", '[vary]\n"simulation.method" = { values = ["rk4", "dop853"] }\n')
    sw = Sweep.from_file(write_sweep(tmp_path, text))
    rows = sw.sample()
    assert sw.mode == "grid" and sw.n_runs == len(rows) == 2 * 3 * 4
    assert len(set(rows)) == 24
    assert rows[0] == ("rk4", 200.0, -0.02) and rows[1] == ("rk4", 200.0, 0.0)  # last key fastest
    assert rows[-1] == ("dop853", 400.0, 0.04)


# --------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------
HEAD = 'base = "paper"\n[sampling]\nmode = "random"\nn = 10\n'
GHEAD = 'base = "paper"\n[sampling]\nmode = "grid"\n'
R0 = '"initial.rate_rel_orbital_rad_s[0]"'


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (
            HEAD + "[vary]\n" + R0 + " = { uniform = [0, 1] }\n[extra]\n",
            ["extra:", "not a sweep-file key", "allowed: base, sampling, vary, metrics"],
        ),
        (
            'base = "paper"\n[sampling]\nn = 3\n[vary]\n' + R0 + " = { uniform = [0, 1] }\n",
            ["sampling.mode:", '"random" | "grid"'],
        ),
        (
            'base = "paper"\n[sampling]\nmode = "latin"\nn = 3\n[vary]\n' + R0 + " = { uniform = [0, 1] }\n",
            ["sampling.mode: 'latin'", '"random" | "grid"'],
        ),
        (
            'base = "paper"\n[sampling]\nmode = "random"\n[vary]\n' + R0 + " = { uniform = [0, 1] }\n",
            ["sampling.n: is missing"],
        ),
        (
            'base = "paper"\n[sampling]\nmode = "random"\nn = 2.5\n[vary]\n'
            + R0
            + " = { uniform = [0, 1] }\n",
            ["sampling.n: 2.5", "an integer from 1"],
        ),
        (
            'base = "paper"\n[sampling]\nmode = "random"\nn = 3\nseed = -1\n[vary]\n'
            + R0
            + " = { uniform = [0, 1] }\n",
            ["sampling.seed: -1", "integer >= 0"],
        ),
        (
            GHEAD + "n = 4\n[vary]\n" + R0 + " = { values = [0.0, 0.01] }\n",
            ["sampling.n: 4", "only for random mode"],
        ),
        (
            GHEAD + "[vary]\n" + R0 + " = { uniform = [-0.05, 0.05] }\n",
            [
                'vary."initial.rate_rel_orbital_rad_s[0]".uniform:',
                "not allowed in grid mode",
                "allowed: { values = [v1, v2, ...] }",
            ],
        ),
        (
            GHEAD + "[vary]\n" + R0 + " = { normal = [0, 0.01] }\n",
            ["normal distribution, not allowed in grid mode"],
        ),
        (
            HEAD + "[vary]\n" + R0 + " = { uniform = [0.05, -0.05] }\n",
            ["uniform: [0.05, -0.05] needs lo < hi", "allowed: [lo, hi]"],
        ),
        (HEAD + "[vary]\n" + R0 + " = { normal = [0.0, 0.0] }\n", ["normal: [0.0, 0.0] needs std > 0"]),
        (HEAD + "[vary]\n" + R0 + " = { uniform = [0.0] }\n", ["uniform: [0.0] is not [lo, hi]"]),
        (HEAD + "[vary]\n" + R0 + " = { uniform = [0, 1], normal = [0, 1] }\n", ["exactly one distribution"]),
        (
            HEAD + "[vary]\n" + R0 + " = { gauss = [0, 1] }\n",
            ["gauss: [0, 1] is not a distribution", "uniform | normal | values"],
        ),
        (HEAD + "[vary]\n" + R0 + " = 0.01\n", ["is a float, expected a table"]),
        (
            HEAD + '[vary]\n"deployment.duraton_s" = { uniform = [100, 200] }\n',
            ["is not a scenario key (did you mean 'deployment.duration_s'?)"],
        ),
        (
            HEAD + '[vary]\n"initial.rate_rel_orbital_rad_s" = { uniform = [0, 1] }\n',
            ["is an array of 3 values", '"initial.rate_rel_orbital_rad_s[0]"'],
        ),
        (
            HEAD + '[vary]\n"initial.rate_rel_orbital_rad_s[3]" = { uniform = [0, 1] }\n',
            ["indexes past the end"],
        ),
        (HEAD + '[vary]\n"deployment" = { uniform = [0, 1] }\n', ["is not a key path", "table.key[i]"]),
        (
            HEAD + '[vary]\n"deployment.duration_s" = { values = ["long"] }\n',
            ["values[0]: 'long' is a string, expected a finite number"],
        ),
        (
            HEAD + '[vary]\n"simulation.method" = { uniform = [0, 1] }\n',
            ["uniform distribution for a string key", 'allowed: { values = ["a", "b", ...] }'],
        ),
        (HEAD + '[vary]\n"deployment.duration_s" = { values = [] }\n', ["is not a non-empty array"]),
        (HEAD + "[vary]\n", ["vary:", "missing or empty"]),
        (
            HEAD
            + "[vary]\n"
            + R0
            + ' = { uniform = [0, 1] }\n"initial.rate_rel_orbital_rad_s[ 0 ]" = { uniform = [0, 1] }\n',
            ["is the same key as"],
        ),
        (
            HEAD + "[vary]\n" + R0 + " = { uniform = [0, 1] }\n[metrics]\ntimeseries_every_s = -1\n",
            ["metrics.timeseries_every_s: -1", "allowed: 0 (summaries only)"],
        ),
        (
            HEAD + "[vary]\n" + R0 + ' = { uniform = [0, 1] }\n[metrics]\ntimeseries_columns = ["wy"]\n',
            ["metrics.timeseries_columns[0]: 'wy' is not an output column"],
        ),
        (
            'base = "nope.toml"\n[sampling]\nmode = "random"\nn = 3\n[vary]\n'
            + R0
            + " = { uniform = [0, 1] }\n",
            ['base = "nope.toml":', "scenario file not found"],
        ),
        (
            'base = 3\n[sampling]\nmode = "random"\nn = 3\n[vary]\n' + R0 + " = { uniform = [0, 1] }\n",
            ["base: 3 is an integer", '"paper" or a path'],
        ),
        ("base = \n", ["invalid TOML"]),
    ],
)
def test_sweep_file_errors_name_key_value_and_allowed(tmp_path: Path, text: str, expected: list[str]) -> None:
    with pytest.raises(SweepError) as ei:
        Sweep.from_toml_str(text, base_dir=tmp_path)
    msg = str(ei.value)
    assert "\n" not in msg
    for part in expected:
        assert part in msg, msg
    assert isinstance(ei.value, dd.ConfigError)


def test_rigid_base_refuses_antenna_keys(tmp_path: Path) -> None:
    rigid = dd.Scenario.paper().with_changes({"antenna": None})
    (tmp_path / "rigid.toml").write_text(rigid.to_toml())
    text = 'base = "rigid.toml"\n[sampling]\nmode = "grid"\n[vary]\n"antenna.ring_radius_m" = { values = [4.0] }\n'
    with pytest.raises(SweepError, match="rigid body"):
        Sweep.from_toml_str(text, base_dir=tmp_path)


def test_every_generated_scenario_is_validated_before_anything_runs(tmp_path: Path) -> None:
    text = HEAD.replace("n = 10", "n = 200") + '[vary]\n"spacecraft.mass_kg" = { normal = [5.0, 5.0] }\n'
    p = write_sweep(tmp_path, text)
    out = tmp_path / "out"
    r = sweep_cli("sweep", str(p), "--out", str(out))
    assert r.returncode == 2, r.stderr
    err = r.stderr.strip()
    assert len(err.splitlines()) == 1
    assert "spacecraft.mass_kg" in err and "must be >= 1e-06" in err and "generated scenarios are invalid" in err
    assert err.startswith("deploydyn: error: run ")
    assert r.stdout.startswith("sweep ")  # the plan came first
    assert not out.exists()  # nothing written


def test_cli_bad_options_exit_2(tmp_path: Path) -> None:
    p = issue_sweep(tmp_path)
    for args, part in [
        (["--chunk", "0"], "--chunk: 0 is not an integer >= 1"),
        (["--threads", "-1"], "--threads: -1"),
        (["--dask-local", "0"], "--dask-local: 0"),
        (["--scheduler", "tcp://a b"], "--scheduler"),
        (["--dask-local", "2", "--scheduler", "tcp://127.0.0.1:1"], "not allowed with argument"),
    ]:
        r = sweep_cli("sweep", str(p), "--out", str(tmp_path / "o"), *args)
        assert r.returncode == 2, (args, r.stderr)
        assert part in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    r = sweep_cli("sweep", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and "sweep file not found" in r.stderr
    assert not (tmp_path / "o").exists()


# --------------------------------------------------------------------------------------------
# Running locally, the ledger, resume
# --------------------------------------------------------------------------------------------
def test_local_sweep_ledger_and_resume(tmp_path: Path) -> None:
    p = issue_sweep(tmp_path, n=20)
    out = tmp_path / "out"
    r = sweep_cli("sweep", str(p), "--out", str(out), "--chunk", "6")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].startswith(f"sweep {p}: random sampling, 20 runs, seed 1")
    assert any("initial.rate_rel_orbital_rad_s[1]" in ln and "normal mean 0, std 0.01" in ln for ln in lines)
    assert "20 runs to run in 4 chunks of up to 6: local" in r.stdout
    assert "sweep: 20 of 20 runs" in lines[-1] and "20 ok" in lines[-1]

    con = sqlite3.connect(out / "sweep.sqlite")
    assert con.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    cols = [row[1] for row in con.execute("PRAGMA table_info(runs)")]
    assert cols == ["run_id", *PARAMS, *METRICS, "status", "error"]
    pk = [row[1] for row in con.execute("PRAGMA table_info(runs)") if row[5]]
    assert pk == ["run_id"]
    meta = dict(con.execute("SELECT key, value FROM meta"))
    con.close()
    assert meta["sweep_file"] == p.read_text()
    assert meta["deploydyn_version"] == dd.__version__
    assert (
        dd.Scenario.from_dict(__import__("json").loads(meta["base_scenario_json"])).get("simulation.rtol")
        == 1e-8
    )
    assert len(meta["sweep_sha256"]) == 64

    df = ledger_rows(out)
    assert list(df.index) == list(range(20))
    assert (df["status"] == "ok").all() and df["error"].isna().all()
    # the ledger's metrics are those of the run itself
    sw = Sweep.from_file(p)
    rid = 7
    res = dd.simulate(sw.scenario(sw.sample()[rid]))
    row = df.loc[rid]
    assert row["initial.rate_rel_orbital_rad_s[0]"] == sw.sample()[rid][0]
    s = res.summary
    assert row["final_roll_deg"] == s["final"]["krylov_deg"][0]
    assert row["final_yaw_deg"] == s["final"]["krylov_deg"][2]
    assert row["turn_y_deg"] == s["turn_deg"][1]
    assert row["max_dKN_kgm2_s"] == s["max_dKN_kgm2_s"]
    assert row["max_Kr_kgm2_s"] == s["max_Kr_kgm2_s"]
    assert row["max_omega_rad_s"] == s["max_omega_rad_s"]
    assert row["final_omega_rad_s"] == pytest.approx(np.linalg.norm(s["final"]["omega_rad_s"]), rel=1e-15)
    assert row["rhs_evals"] == s["rhs_evals"]

    # resume: nothing new runs
    r2 = sweep_cli("sweep", str(p), "--out", str(out))
    assert r2.returncode == 0, r2.stderr
    assert "resuming, 20 of 20 runs already done" in r2.stdout
    assert "this call ran 0" in r2.stdout and "nothing to run: all 20 runs are in the ledger" in r2.stdout
    same_results(ledger_rows(out), df)
    assert ledger_rows(out)["engine_wall_s"].equals(df["engine_wall_s"])  # untouched rows


def test_changed_sweep_file_refused_unless_restart(tmp_path: Path) -> None:
    p = issue_sweep(tmp_path, n=8)
    out = tmp_path / "out"
    assert run_sweep(p, out, quiet=True).ran == 8
    p.write_text(p.read_text().replace("n = 8", "n = 10"))
    r = sweep_cli("sweep", str(p), "--out", str(out))
    assert r.returncode == 2
    assert "different sweep file" in r.stderr and "--restart" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert len(load_sweep(out)) == 8  # untouched
    r = sweep_cli("sweep", str(p), "--out", str(out), "--restart")
    assert r.returncode == 0, r.stderr
    assert "existing ledger discarded (--restart)" in r.stdout
    assert list(load_sweep(out)["run_id"]) == list(range(10))
    # a changed base scenario is refused as well
    (tmp_path / "base.toml").write_text(BASE_FAST.replace("[simulation]\n", "[simulation]\nt_end_s = 200.0\n", 1).replace("t_end_s = 400.0", "# was 400"))
    with pytest.raises(SweepError, match="base scenario"):
        run_sweep(p, out, quiet=True)
    # a foreign file named sweep.sqlite is not taken for a ledger
    other = tmp_path / "other"
    other.mkdir()
    (other / "sweep.sqlite").write_text("not a database")
    with pytest.raises(SweepError, match="not a deploydyn sweep ledger"):
        run_sweep(p, other, quiet=True)


def test_interrupted_sweep_resumes_to_the_same_ledger(tmp_path: Path) -> None:
    p = issue_sweep(tmp_path, n=30)
    ref = run_sweep(p, tmp_path / "ref", quiet=True, chunk=7)
    assert ref.complete and ref.ran == 30
    stop = threading.Event()
    seen = []

    def after(added: int, in_ledger: int) -> None:
        seen.append(in_ledger)
        stop.set()

    with pytest.raises(SweepInterrupted) as ei:
        run_sweep(p, tmp_path / "out", quiet=True, chunk=7, stop=stop, on_chunk=after)
    assert ei.value.in_ledger == seen[-1] >= 7 and ei.value.in_ledger < 30
    assert len(load_sweep(tmp_path / "out")) == ei.value.in_ledger
    rep = run_sweep(p, tmp_path / "out", quiet=True, chunk=5)
    assert rep.skipped == ei.value.in_ledger and rep.ran == 30 - rep.skipped and rep.complete
    same_results(ledger_rows(tmp_path / "out"), ledger_rows(tmp_path / "ref"))


def test_failed_runs_are_recorded_and_the_sweep_goes_on(tmp_path: Path) -> None:
    text = (
        'base = "base.toml"\n[sampling]\nmode = "grid"\n[vary]\n'
        '"initial.rate_rel_orbital_rad_s[0]" = { values = [0.01, 1000.0, -0.01] }\n'
    )
    p = write_sweep(tmp_path, text, base="[simulation]\nstep_s = 0.01\nt_end_s = 20.0\n")
    r = sweep_cli("sweep", str(p), "--out", str(tmp_path / "out"))
    assert r.returncode == 0, r.stderr
    assert "1 runs failed" in r.stderr
    df = ledger_rows(tmp_path / "out")
    assert list(df["status"]) == ["ok", "failed", "ok"]
    assert "non-finite" in df.loc[1, "error"]
    assert pd.isna(df.loc[0, "error"])


def test_timeseries_are_stored_decimated(tmp_path: Path) -> None:
    p = issue_sweep(tmp_path, n=4, every=10)
    out = tmp_path / "out"
    run_sweep(p, out, quiet=True)
    files = sorted(x.name for x in (out / "timeseries").iterdir())
    assert files == [f"run_{i}.npz" for i in range(4)]
    ts = load_timeseries(out, 2)
    assert list(ts) == list(dd.COLUMNS)
    np.testing.assert_array_equal(ts["t_s"], np.arange(0.0, 400.0 + 1, 10.0))
    sw = Sweep.from_file(p)
    full = dd.simulate(sw.scenario(sw.sample()[2]))
    rows = np.searchsorted(full.t, ts["t_s"])
    np.testing.assert_array_equal(ts["wy_rad_s"], full["wy_rad_s"][rows])
    with pytest.raises(SweepError, match="no time series"):
        load_timeseries(out, 99)


# --------------------------------------------------------------------------------------------
# Export, load_sweep, plots
# --------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("small")
    run_sweep(issue_sweep(tmp, n=20), tmp / "out", quiet=True)
    return tmp / "out"


@pytest.fixture(scope="module")
def grid_sweep(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("grid")
    run_sweep(write_sweep(tmp, GRID_SWEEP), tmp / "out", quiet=True)
    return tmp / "out"


def test_load_sweep_dtypes(small_sweep: Path) -> None:
    df = load_sweep(small_sweep)
    assert list(df.columns) == ["run_id", *PARAMS, *METRICS, "status", "error"]
    assert df["run_id"].dtype == np.int64
    from deploydyn.sweeps.ledger import METRIC_DOCS

    for c in [*PARAMS, *(m for m in METRICS if METRIC_DOCS[m][0] == "REAL")]:
        assert df[c].dtype == np.float64, c
    for c in (m for m in METRICS if METRIC_DOCS[m][0] == "INTEGER"):
        assert str(df[c].dtype) == "Int64", c
    assert isinstance(df["status"].dtype, pd.StringDtype) and isinstance(df["error"].dtype, pd.StringDtype)
    assert df.attrs["mode"] == "random" and df.attrs["parameters"] == PARAMS
    assert len(df) == 20 and df["run_id"].is_monotonic_increasing


def test_load_sweep_string_parameter(tmp_path: Path) -> None:
    text = GRID_SWEEP.replace(
        '"initial.rate_rel_orbital_rad_s[0]" = { values = [-0.02, 0.0, 0.02, 0.04] }',
        '"simulation.method" = { values = ["rk4", "dop853"] }',
    )
    text = text.replace("[200.0, 300.0, 400.0]", "[20.0]")
    p = write_sweep(
        tmp_path,
        text,
        base=dd.Scenario.paper()
        .with_changes(
            {
                "simulation.step_s": 0.01,
                "simulation.t_end_s": 20.0,
                "simulation.output_step_s": 0.5,
                "deployment.ramp_s": 5.0,
                "deployment.duration_s": 20.0,
            }
        )
        .to_toml(),
    )
    run_sweep(p, tmp_path / "out", quiet=True)
    df = load_sweep(tmp_path / "out")
    assert list(df["simulation.method"]) == ["rk4", "dop853"]
    assert isinstance(df["simulation.method"].dtype, pd.StringDtype)


def test_export_csv_and_parquet_roundtrip(small_sweep: Path, tmp_path: Path) -> None:
    df = load_sweep(small_sweep)
    r = sweep_cli("sweep-export", str(small_sweep), "--format", "csv", "--output", str(tmp_path / "s.csv"))
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == str(tmp_path / "s.csv")
    # pandas >= 3 parses floats round-trip by default (and deprecates the option)
    opts = {"float_precision": "round_trip"} if int(pd.__version__.split(".")[0]) < 3 else {}
    back = pd.read_csv(tmp_path / "s.csv", **opts)
    assert list(back.columns) == list(df.columns)
    for c in df.columns:
        if c in ("status", "error"):
            text = lambda col: ["" if pd.isna(v) else str(v) for v in col]  # noqa: E731
            assert text(back[c]) == text(df[c])
        else:
            np.testing.assert_array_equal(back[c].to_numpy(dtype=float), df[c].to_numpy(dtype=float))
    r = sweep_cli("sweep-export", str(small_sweep), "--format", "parquet")
    assert r.returncode == 0, r.stderr
    target = small_sweep / "sweep.parquet"
    assert r.stdout.strip() == str(target)
    pd.testing.assert_frame_equal(pd.read_parquet(target), df, check_exact=True)
    r = sweep_cli("sweep-export", str(small_sweep), "--format", "xls")
    assert r.returncode == 2 and "invalid choice" in r.stderr
    r = sweep_cli("sweep-export", str(tmp_path), "--format", "csv")
    assert r.returncode == 2 and "no sweep ledger" in r.stderr


def test_sweep_plot_scatter_and_heatmap(small_sweep: Path, grid_sweep: Path, tmp_path: Path) -> None:
    png = b"\x89PNG\r\n\x1a\n"
    r = sweep_cli(
        "sweep-plot", str(small_sweep), "--x", "initial.rate_rel_orbital_rad_s[0]", "--y", "final_omega_rad_s"
    )
    assert r.returncode == 0, r.stderr
    out = Path(r.stdout.strip())
    assert out.parent == small_sweep and out.read_bytes()[:8] == png
    r = sweep_cli(
        "sweep-plot",
        str(small_sweep),
        "--x",
        "initial.rate_rel_orbital_rad_s[0]",
        "--y",
        "turn_y_deg",
        "--z",
        "deployment.duration_s",
        "--output",
        str(tmp_path / "c.png"),
    )
    assert r.returncode == 0, r.stderr and (tmp_path / "c.png").read_bytes()[:8] == png
    # a continuous colour (more than 8 values), through the Python API
    out = plot_sweep(small_sweep, "initial.rate_rel_orbital_rad_s[0]", "final_omega_rad_s", "max_omega_rad_s")
    assert out.name == "plot_final_omega_rad_s_vs_initial.rate_rel_orbital_rad_s_0_by_max_omega_rad_s.png"
    assert out.read_bytes()[:8] == png
    # two grid keys: a heatmap of --z
    r = sweep_cli(
        "sweep-plot",
        str(grid_sweep),
        "--x",
        "initial.rate_rel_orbital_rad_s[0]",
        "--y",
        "deployment.duration_s",
        "--z",
        "final_omega_rad_s",
        "--output",
        str(tmp_path / "h.png"),
    )
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "h.png").read_bytes()[:8] == png
    r = sweep_cli(
        "sweep-plot",
        str(grid_sweep),
        "--x",
        "initial.rate_rel_orbital_rad_s[0]",
        "--y",
        "deployment.duration_s",
    )
    assert r.returncode == 2 and "--z: is missing" in r.stderr and "heatmap" in r.stderr
    r = sweep_cli(
        "sweep-plot", str(small_sweep), "--x", "initial.rate_rel_orbital_rad_s[0]", "--y", "final_omega"
    )
    assert r.returncode == 2 and "--y: 'final_omega' is not a column of this sweep" in r.stderr
    assert "final_omega_rad_s" in r.stderr


def test_deploydyn_cli_has_the_sweep_commands() -> None:
    """The sweep commands are part of the ``deploydyn`` command (deploydyn.cli wires add_subcommands)."""
    r = subprocess.run(
        [sys.executable, "-m", "deploydyn", "sweep", "--help"], capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 0, r.stderr
    assert "--dask-local" in r.stdout and "--scheduler" in r.stdout and "--restart" in r.stdout


# --------------------------------------------------------------------------------------------
# SIGINT on the command line
# --------------------------------------------------------------------------------------------
def wait_for_rows(ledger: Path, proc: subprocess.Popen, minimum: int = 1, timeout: float = 60) -> int:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if proc.poll() is not None:
            raise AssertionError(f"the sweep ended before it was interrupted: {proc.communicate()}")
        if ledger.exists():
            try:
                con = sqlite3.connect(f"file:{ledger}?mode=ro", uri=True, timeout=5)
                try:
                    n = con.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
                finally:
                    con.close()
                if n >= minimum:
                    return int(n)
            except sqlite3.OperationalError:
                pass
        time.sleep(0.01)
    raise AssertionError("no chunk reached the ledger in time")


def interrupt_and_resume(tmp_path: Path, extra: list[str], before_sigint=None, after_exit=None) -> None:
    """Start the CLI sweep, SIGINT it once a chunk is in the ledger (exit 130), rerun it to the
    end and compare with an uninterrupted sweep. ``before_sigint(proc)`` runs just before the
    signal; its return value goes to ``after_exit(value)`` once the process has exited."""
    p = issue_sweep(tmp_path, n=160, base=BASE_RK4)
    out = tmp_path / "out"
    env = dict(os.environ, MPLBACKEND="Agg")
    cmd = [sys.executable, "-m", "deploydyn", "sweep", str(p), "--out", str(out), "--chunk", "4", *extra]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, stdin=subprocess.DEVNULL
    )
    try:
        wait_for_rows(out / "sweep.sqlite", proc)
        token = before_sigint(proc) if before_sigint is not None else None
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, stderr
    assert "sweep interrupted by SIGINT" in stderr and "rerun the same command to resume" in stderr
    assert "Traceback" not in stderr
    if after_exit is not None:
        after_exit(token)
    n_done = len(load_sweep(out))
    assert 4 <= n_done < 160 and n_done % 4 == 0  # whole chunks only
    r = sweep_cli("sweep", str(p), "--out", str(out), *extra)
    assert r.returncode == 0, r.stderr
    assert f"resuming, {n_done} of 160 runs already done" in r.stdout
    run_sweep(p, tmp_path / "ref", quiet=True)
    same_results(ledger_rows(out), ledger_rows(tmp_path / "ref"))


def test_sigint_local_sweep_then_resume(tmp_path: Path) -> None:
    interrupt_and_resume(tmp_path, ["--threads", "1"])
