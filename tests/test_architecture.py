"""The architecture issue's promises at the Python boundary: Ctrl-C stops a run, the schema is the
core's, body keys reach --set and sweeps, every example runs, and a run says what it did."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest

import deploydyn as dd
from deploydyn import _core
from deploydyn.config import BODY_SCHEMA, SCHEMA, json_schema, schema_list

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"

_CHILD = textwrap.dedent(
    """
    import sys, time, deploydyn as dd
    sc = dd.Scenario.paper().with_changes({KIND})
    print("ready", flush=True)
    try:
        {CALL}
    except KeyboardInterrupt:
        print("interrupted", time.monotonic(), flush=True)
        sys.exit(7)
    print("finished", flush=True)
    """
)


@pytest.mark.parametrize(
    "call",
    ["dd.simulate(sc)", "dd.simulate_batch([sc, sc, sc, sc], threads=2)"],
    ids=["simulate", "simulate_batch"],
)
def test_ctrl_c_interrupts_a_run_in_the_api(call):
    """SIGINT 1.5 s into a run of about a minute: KeyboardInterrupt, no panic, clean exit.
    0.1 kept running (and could end in a PanicException). Measured: 0.012-0.016 s from the signal
    to the exception on the development machine; asserted below 1 s for a loaded CI host."""
    kind = '{"simulation.t_end_s": 20000.0, "simulation.output_step_s": 10.0}'
    code = _CHILD.replace("{KIND}", kind).replace("{CALL}", call)
    proc = subprocess.Popen(
        [sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(1.5)
        assert proc.poll() is None, "the run ended before the signal"
        t_sig = time.monotonic()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 7, (out, err)
    assert "Panic" not in err and "panicked" not in err, err
    words = out.split()
    assert words[0] == "interrupted", out
    lag = float(words[1]) - t_sig
    assert 0.0 <= lag < 1.0, f"KeyboardInterrupt {lag:.3f} s after SIGINT"


def test_python_schema_is_the_cores():
    core = json.loads(_core.schema_json())
    assert [k["path"] for k in core] == [k.path for k in schema_list()]
    # every top-level key of the paper scenario is in the schema and the other way round
    paper = json.loads(_core.paper_scenario_json())
    optional = {"output": {"target_krylov_deg", "target_window_s"}, "spacecraft": {"size_m"}}  # no default: absent unless given
    for table, keys in SCHEMA.items():
        assert set(keys) - optional.get(table, set()) == set(paper[table]), table
    assert {"name", "kind", "law.shape", "angle_deg", "length_m"} <= set(BODY_SCHEMA)


def test_config_py_holds_no_range_rule():
    """Bounds live in the core: config.py has no comparison against a numeric literal bound."""
    src = (ROOT / "python" / "deploydyn" / "config.py").read_text()
    for needle in ("winding", "_cross_checks", "_check_limits", "_TRIANGLE_RTOL", "_SYMMETRY_RTOL", "MAX_RK4_STEPS"):
        assert needle not in src, needle


def test_json_schema_accepts_every_example_and_rejects_a_typo():
    jsonschema = pytest.importorskip("jsonschema")
    schema = json_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    v = jsonschema.Draft202012Validator(schema)
    for p in sorted(EXAMPLES.glob("*.toml")):
        data = tomllib.loads(p.read_text())
        if "base" in data:  # a sweep file, not a scenario
            continue
        errors = list(v.iter_errors(data))
        assert not errors, (p.name, [e.message for e in errors])
    assert list(v.iter_errors({"spacecraft": {"mass_kgg": 1.0}}))
    assert list(v.iter_errors({"simulation": {"method": "euler"}}))


@pytest.mark.parametrize("name", ["gg_boom", "panels_then_ring", "table_truss", "gg_boom_capture"])
def test_every_example_runs_ok_without_warnings(name):
    sc = dd.Scenario.from_toml(EXAMPLES / f"{name}.toml")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = dd.simulate(sc)
    assert res.status == "ok", res.message
    assert res.summary["warnings"] == []
    assert res.summary["deployment_complete"] is True
    assert set(res.summary["bodies"]) == {b["name"] for b in sc.to_dict()["bodies"]}
    for b in sc.to_dict()["bodies"]:
        assert f"{b['name']}_progress" in res.columns
        assert res[f"{b['name']}_progress"][-1] == pytest.approx(1.0, abs=1e-12)


def test_cut_off_deployment_warns_and_says_so_in_the_summary(paper):
    sc = paper.with_changes({"deployment.duration_s": 400.0, "simulation.method": "dop853"})
    with pytest.warns(dd.DeploydynWarning, match="deployment: ends at 400.0 s.*cut off"):
        res = dd.simulate(sc)
    assert res.summary["deployment_complete"] is False
    assert res.summary["bodies"]["antenna"]["deployment_complete"] is False
    assert res["antenna_progress"][-1] < 1.0
    with pytest.warns(dd.DeploydynWarning, match="never deploys"):
        dd.simulate(paper.with_changes({"deployment.start_s": 400.0, "simulation.method": "dop853"}))


def test_deployment_without_antenna_is_an_error():
    with pytest.raises(dd.ConfigError) as info:
        dd.Scenario.from_toml_str("[deployment]\nstart_s = 0.0\nduration_s = 10.0\nramp_s = 2.0\n")
    assert info.value.key == "deployment"
    assert "without [antenna]" in str(info.value)


def test_torqued_run_is_ok_and_balances(paper):
    """0.1 flagged every torqued run inaccurate; the balance K_N(t) - K_N(0) - impulse holds."""
    sc = paper.with_changes(
        {
            "antenna": None,
            "simulation.method": "dop853",
            "simulation.t_end_s": 100.0,
            "torque.constant_body_nm": [0.0, 0.0, 0.01],
        }
    )
    res = dd.simulate(sc)
    assert res.status == "ok", res.message
    assert res.summary["max_dKN_kgm2_s"] < 1e-9
    kn = np.stack([res["KNx_kgm2_s"], res["KNy_kgm2_s"], res["KNz_kgm2_s"]], axis=1)
    assert np.linalg.norm(kn[-1] - kn[0]) > 0.9  # the torque did change K_N: 0.01 N m x 100 s = 1
    # |∫ m_N dt| <= M t = 1 (the body z axis turns with the orbital frame: slightly less)
    imp = np.linalg.norm(res.summary["impulse_N_kgm2_s"])
    assert 0.99 < imp <= 1.0 + 1e-12
    assert np.linalg.norm(kn[-1] - kn[0]) == pytest.approx(imp, rel=1e-9)


def test_set_reaches_body_keys_by_name(tmp_path):
    out = tmp_path / "o"
    proc = subprocess.run(
        [
            sys.executable, "-m", "deploydyn", "run", str(EXAMPLES / "panels_then_ring.toml"), "--out", str(out),
            "--set", "bodies.panel_px.angle_deg=80", "--set", "simulation.method=dop853",
            "--no-figures", "--no-report", "--no-aem", "--quiet",
        ],
        capture_output=True, text=True, env={**os.environ, "MPLBACKEND": "Agg"},
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    s = json.loads((out / "summary.json").read_text())
    assert s["bodies"]["panel_px"]["final_coordinate"] == pytest.approx(80.0, rel=1e-12)
    assert s["bodies"]["panel_mx"]["final_coordinate"] == pytest.approx(90.0, rel=1e-12)
    bad = subprocess.run(
        [sys.executable, "-m", "deploydyn", "run", str(EXAMPLES / "panels_then_ring.toml"), "--out", str(tmp_path / "b"),
         "--set", "bodies.panel_px.hinge_axis=[0,0,0]"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert bad.returncode == 2
    assert bad.stderr.startswith("deploydyn: error: bodies.panel_px.hinge_axis: ") and "zero length" in bad.stderr
    assert not (tmp_path / "b").exists()


def test_sweep_varies_a_body_key(tmp_path):
    base = dd.Scenario.from_toml(EXAMPLES / "panels_then_ring.toml").with_changes(
        {"simulation.method": "dop853", "simulation.rtol": 1e-9, "simulation.t_end_s": 400.0}
    )
    (tmp_path / "base.toml").write_text(base.to_toml())
    (tmp_path / "s.toml").write_text(
        'base = "base.toml"\n[sampling]\nmode = "grid"\n[vary]\n'
        '"bodies.panel_px.law.duration_s" = { values = [15.0, 20.0, 30.0] }\n'
    )
    from deploydyn.sweeps import load_sweep, run_sweep

    run_sweep(tmp_path / "s.toml", tmp_path / "out", quiet=True)
    df = load_sweep(tmp_path / "out")
    assert list(df["bodies.panel_px.law.duration_s"]) == [15.0, 20.0, 30.0]
    assert set(df["status"]) == {"ok"}
    # the panel's timing changes the peak body rate
    assert df["max_omega_rad_s"].nunique() == 3


def test_core_errors_are_structured_for_bodies():
    text = (EXAMPLES / "panels_then_ring.toml").read_text().replace('name = "panel_mx"', 'name = "panel_px"')
    with pytest.raises(dd.ConfigError) as info:
        dd.Scenario.from_toml_str(text)
    assert info.value.key == "bodies.panel_px.name" and "duplicates" in info.value.problem


def test_core_stub_summary_matches_the_cores_summary():
    """The summary is defined once (the core's Summary::to_json); the stub's TypedDict lists
    exactly its keys (gravity-gradient and target keys appear when they are on)."""
    import ast

    stub = ast.parse((ROOT / "python" / "deploydyn" / "_core.pyi").read_text())
    cls = next(n for n in stub.body if isinstance(n, ast.ClassDef) and n.name == "Summary")
    declared = {n.target.id for n in cls.body if isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name)}
    sc = dd.Scenario.paper().with_changes(
        {
            "simulation.method": "dop853",
            "torque.gravity_gradient": True,
            "output.target_krylov_deg": [0.0, 0.0, 0.0],
            "output.target_window_s": 50.0,
        }
    )
    got = set(_core.simulate(sc.to_json())["summary"])
    assert got == declared, (got - declared, declared - got)


def test_run_shows_progress_on_a_terminal_only(tmp_path):
    """A run longer than a second shows its progress on a terminal's stderr, never under
    --quiet or when stderr is not a terminal."""
    import pty

    args = [sys.executable, "-m", "deploydyn", "run", "--out", str(tmp_path / "a"), "--no-figures", "--no-report",
            "--no-aem", "--set", "simulation.step_s=4e-5", "--set", "simulation.output_step_s=1.0"]  # fmt: skip
    master, slave = pty.openpty()
    p = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=slave, stdin=subprocess.DEVNULL)
    os.close(slave)
    chunks = []
    while True:
        try:
            b = os.read(master, 4096)
        except OSError:
            break
        if not b:
            break
        chunks.append(b)
    p.wait()
    os.close(master)
    text = b"".join(chunks).decode(errors="replace")
    assert p.returncode == 0, text
    assert "deploydyn: [" in text and "% " in text and "of 300 s" in text
    q = subprocess.run([*args[:5], str(tmp_path / "b"), *args[6:]], capture_output=True, text=True)
    assert q.returncode == 0 and "deploydyn: [" not in q.stderr


def test_every_cli_option_has_help_text():
    import argparse

    from deploydyn.cli import _build_parser

    missing = []

    def walk(p: argparse.ArgumentParser, path: list[str]) -> None:
        for a in p._actions:
            if isinstance(a, argparse._SubParsersAction):
                for name, sp in a.choices.items():
                    walk(sp, [*path, name])
            elif not a.help and a.dest != "help":
                missing.append(" ".join([*path, *(a.option_strings or [a.dest])]))

    walk(_build_parser(), ["deploydyn"])
    assert missing == [], missing
