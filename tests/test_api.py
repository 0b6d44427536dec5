"""Python API: simulate, simulate_batch, Result, result files and figures (issue 2 sections 5-6)."""

from __future__ import annotations

import hashlib
import json
import math
import subprocess
import sys

import numpy as np
import pytest
from conftest import CONTRACT_HEADER, FAST, FAST_DOP853, debris

import deploydyn as dd
from deploydyn import _core
from deploydyn.io import OutputExistsError, write_results

MU_E = 3.986004418e14
R_E = 6378137.0


def _digest(res: dd.Result) -> str:
    return hashlib.sha256(np.ascontiguousarray(res.data).tobytes()).hexdigest()


# ---------------------------------------------------------------------------------------------
# The package surface
# ---------------------------------------------------------------------------------------------
def test_import_is_fast_and_does_not_import_matplotlib():
    # CPU time of the import (numpy included), not wall time: robust on a loaded CI machine.
    code = (
        "import sys, time; t = time.process_time(); import deploydyn; "
        "print(time.process_time() - t, 'matplotlib' in sys.modules)"
    )
    best = math.inf
    for _ in range(3):
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
        secs, mpl = out.stdout.split()
        assert mpl == "False"
        best = min(best, float(secs))
    assert best < 0.3, f"import deploydyn took {best:.3f} s"


def test_public_names_and_version():
    for name in ("Scenario", "simulate", "simulate_batch", "load_results", "ConfigError", "Result", "__version__"):
        assert hasattr(dd, name), name
    assert dd.__version__ == _core.version()
    assert list(_core.COLUMNS) == CONTRACT_HEADER.split(",")


# ---------------------------------------------------------------------------------------------
# The paper scenario through the API
# ---------------------------------------------------------------------------------------------
def test_paper_result_has_the_contract_columns_and_rows(paper_result):
    res = paper_result
    assert res.columns[:27] == CONTRACT_HEADER.split(",")
    extra = ["rCx_m", "rCy_m", "rCz_m", "antenna_progress", "antenna_psi_rad", "antenna_rk_m", "antenna_rL_m"]
    assert res.columns[27:] == extra
    assert res.data.shape == (3001, 34)
    assert res.t[0] == 0.0 and res.t[-1] == 300.0
    assert np.allclose(np.diff(res.t), 0.1, rtol=0, atol=1e-9)
    assert res.status == "ok" and res.success and res.message is None
    assert res.nfev == res.summary["rhs_evals"] == 4 * res.summary["steps"] == 1_200_000
    np.testing.assert_array_equal(res["wy_rad_s"], res.data[:, 9])
    assert not res.data.flags.writeable


def test_paper_result_summary_has_the_contract_fields(paper_result, paper):
    s = paper_result.summary
    for field in ("deploydyn_version", "scenario", "method", "steps", "rhs_evals", "engine_wall_s", "max_dKN_kgm2_s", "max_Kr_kgm2_s", "final"):
        assert field in s, field
    assert set(s["final"]) >= {"t_s", "q", "krylov_deg", "omega_rad_s"}
    assert s["method"] == "rk4" and s["steps"] == 300_000
    assert s["scenario"] == paper.to_dict()
    assert s["final"]["t_s"] == 300.0
    last = paper_result.data[-1]
    assert s["final"]["krylov_deg"] == list(last[5:8])
    assert s["final"]["omega_rad_s"] == list(last[8:11])
    assert s["max_dKN_kgm2_s"] == pytest.approx(float(paper_result["dKN_kgm2_s"].max()), rel=0, abs=0)
    assert 0 < s["engine_wall_s"] < 10


def test_paper_initial_rate_is_the_orbital_rate_and_momentum_is_conserved(paper_result):
    omega_o = math.sqrt(MU_E / (R_E + 600_000.0) ** 3)
    res = paper_result
    assert res["wy_rad_s"][0] == pytest.approx(omega_o, rel=1e-12)
    assert res["wx_rad_s"][0] == 0.0 and res["wz_rad_s"][0] == 0.0
    assert res.summary["max_dKN_kgm2_s"] <= 4e-10  # the paper's figure
    assert res.summary["max_Kr_kgm2_s"] > 20.0


def test_paper_deployment_columns_run_from_empty_to_the_full_ring(paper_result, paper):
    res = paper_result
    rk = paper.get("antenna.ring_radius_m")
    assert res["psi_rad"][0] == 0.0
    assert np.all(np.diff(res["psi_rad"]) >= 0)
    assert res["rk_m"][-1] == pytest.approx(rk, rel=1e-9)
    assert res["s_m"][-1] == pytest.approx(2 * math.pi * rk, rel=1e-9)
    jyy = res["Jyy_kgm2"]
    growth = {c: res[c][-1] / res[c][0] for c in ("Jxx_kgm2", "Jyy_kgm2", "Jzz_kgm2")}
    assert max(growth, key=growth.get) == "Jyy_kgm2" and jyy[-1] > 100 * jyy[0]


def test_dop853_paper_run_agrees_with_rk4(paper, paper_result):
    res = dd.simulate(paper.with_changes({"simulation.method": "dop853"}))
    assert res.status == "ok" and res.summary["method"] == "dop853"
    assert len(res) == 3001 and res.t[-1] == 300.0
    np.testing.assert_allclose(res.summary["final"]["krylov_deg"], paper_result.summary["final"]["krylov_deg"], rtol=0, atol=1e-5)
    assert res.summary["max_dKN_kgm2_s"] <= 4e-10


def test_result_column_access_and_errors(fast_result):
    assert "dKN_kgm2_s" in fast_result and "nope" not in fast_result
    with pytest.raises(KeyError, match="did you mean 'wy_rad_s'"):
        fast_result["wy_rads"]
    assert len(fast_result) == 41
    assert "Result(status='ok'" in repr(fast_result)


# ---------------------------------------------------------------------------------------------
# Inputs and errors
# ---------------------------------------------------------------------------------------------
def test_simulate_accepts_a_scenario_a_dict_and_a_path(fast, fast_result, tmp_path):
    p = tmp_path / "fast.toml"
    p.write_text(fast.to_toml())
    for arg in (fast.to_dict(), str(p), p):
        res = dd.simulate(arg)
        np.testing.assert_array_equal(res.data, fast_result.data)
    with pytest.raises(TypeError):
        dd.simulate(42)  # type: ignore[arg-type]


def test_invalid_scenario_raises_config_error_with_the_key(paper):
    d = paper.to_dict()
    d["antenna"]["tape_thickness_m"] = 0.5
    with pytest.raises(dd.ConfigError) as info:
        dd.simulate(d)
    assert info.value.key == "antenna.tape_thickness_m" and "0.5" in str(info.value)


def test_core_errors_arrive_as_config_errors_with_attributes(paper):
    """The binding builds ConfigError from the core's structured error (0.1 raised a bare
    ValueError whose text Python parsed): key, value, problem and allowed are attributes."""
    d = json.loads(paper.to_json())
    d["spacecraft"]["mass_kg"] = -1.0
    with pytest.raises(dd.ConfigError) as info:
        _core.simulate(json.dumps(d))
    e = info.value
    assert (e.key, e.value, e.problem) == ("spacecraft.mass_kg", "-1.0", "must be >= 1e-06")
    assert e.allowed.startswith("a finite number >= 1e-06")
    assert str(e) == f"spacecraft.mass_kg: -1.0 must be >= 1e-06; allowed: {e.allowed}"
    d = json.loads(paper.to_json())
    d["antenna"]["ring_radius_m"] = 0.1
    with pytest.raises(dd.ConfigError) as info:
        _core.validate(json.dumps(d))
    assert info.value.key == "antenna.ring_radius_m" and "outer winding radius" in info.value.problem


def test_rigid_body_run_has_fixed_geometry_and_conserves_momentum(paper):
    sc = paper.with_changes(
        {"antenna": None, **FAST, "simulation.t_end_s": 100.0, "initial.rate_rel_orbital_rad_s": [0.01, 0.02, -0.03]}
    )
    res = dd.simulate(sc)
    assert res.status == "ok" and len(res) == 201
    for c in ("psi_rad", "s_m", "rk_m", "Krx_kgm2_s", "Kry_kgm2_s", "Krz_kgm2_s"):
        assert np.all(res[c] == 0.0), c
    for c, j in zip(("Jxx_kgm2", "Jyy_kgm2", "Jzz_kgm2"), (4.0, 4.0, 6.0), strict=True):
        assert np.all(res[c] == pytest.approx(j, rel=1e-12)), c
    assert res.summary["max_dKN_kgm2_s"] < 1e-9


def test_a_collapsing_step_is_a_failed_run_with_the_rows_so_far(paper):
    sc = paper.with_changes({**FAST_DOP853, "simulation.rtol": 1e-300, "simulation.atol": 1e-300})
    res = dd.simulate(sc)
    assert res.status == "failed" and not res.success
    assert res.message and isinstance(res.summary.get("t_fail_s"), float)
    assert len(res) < sc.n_rows
    assert np.all(res.t <= res.summary["t_fail_s"])


def test_a_run_over_the_accuracy_threshold_is_flagged_inaccurate(fast):
    res = dd.simulate(fast.with_changes({"simulation.accuracy_rel_threshold": 1e-300}))
    if res.summary["max_dKN_kgm2_s"] == 0.0:  # pragma: no cover - exact conservation
        pytest.skip("momentum conserved exactly")
    assert res.status == "inaccurate" and res.success
    assert "accuracy_rel_threshold" in res.message


# ---------------------------------------------------------------------------------------------
# Batches and determinism
# ---------------------------------------------------------------------------------------------
def test_batch_keeps_order_and_reports_invalid_entries(fast):
    good = [fast.with_changes({"initial.rate_rel_orbital_rad_s[0]": w}) for w in (0.0, 0.01, 0.02)]
    bad = fast.to_dict()
    bad["spacecraft"]["mass_kg"] = -1.0
    out = dd.simulate_batch([good[0], bad, good[1], good[2]], threads=2)
    assert [s["index"] for s in out] == [0, 1, 2, 3]
    assert [s["status"] for s in out] == ["ok", "failed", "ok", "ok"]
    assert "spacecraft.mass_kg" in out[1]["message"] and "-1.0" in out[1]["message"]
    assert out[2]["scenario"]["initial"]["rate_rel_orbital_rad_s"][0] == 0.01
    assert all("data" not in s for s in out)
    single = dd.simulate(good[1])
    assert out[2]["final"] == single.summary["final"]


def test_batch_full_results_are_bit_identical_across_thread_counts(fast):
    scs = [fast.with_changes({"initial.krylov_angles_deg[2]": float(a)}) for a in range(4)]
    ref = [_digest(dd.simulate(s)) for s in scs]
    for threads in (1, 2, None):
        res = dd.simulate_batch(scs, threads=threads, full=True)
        assert all(isinstance(r, dd.Result) for r in res)
        assert [_digest(r) for r in res] == ref
    with pytest.raises(ValueError, match="threads"):
        dd.simulate_batch(scs, threads=-1)


def test_batch_full_with_an_invalid_entry_gives_an_empty_failed_result(fast):
    res = dd.simulate_batch([fast, {"spacecraft": {"mass_kg": "x"}}], full=True)
    assert res[0].success and not res[1].success
    assert len(res[1]) == 0 and "spacecraft.mass_kg" in res[1].message


# ---------------------------------------------------------------------------------------------
# Files: write, load, reject
# ---------------------------------------------------------------------------------------------
def test_to_csv_round_trips_every_bit(fast_result, tmp_path):
    p = tmp_path / "t.csv"
    fast_result.to_csv(p)
    lines = p.read_text().splitlines()
    assert lines[0].startswith(CONTRACT_HEADER + ",") and lines[0] == ",".join(fast_result.columns)
    assert len(lines) == 1 + len(fast_result)
    back = np.loadtxt(p, delimiter=",", skiprows=1)
    np.testing.assert_array_equal(back, fast_result.data)


def test_write_and_load_results_round_trip(fast_result, tmp_path):
    out = write_results(fast_result, tmp_path / "run", figures=False, aem=False, report=False)
    assert sorted(p.name for p in out.iterdir()) == ["summary.json", "timeseries.csv"]
    res = dd.load_results(out)
    np.testing.assert_array_equal(res.data, fast_result.data)
    assert res.summary == json.loads(json.dumps(fast_result.summary))
    assert res.scenario == fast_result.scenario
    assert debris(tmp_path) == []


def test_same_scenario_gives_identical_csv_bytes(fast, tmp_path):
    a = write_results(dd.simulate(fast), tmp_path / "a", figures=False)
    b = write_results(dd.simulate(fast), tmp_path / "b", figures=False)
    assert (a / "timeseries.csv").read_bytes() == (b / "timeseries.csv").read_bytes()


def test_existing_output_is_refused_unless_forced(fast_result, tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    with pytest.raises(OutputExistsError, match="not empty"):
        write_results(fast_result, out, figures=False)
    assert (out / "keep.txt").read_text() == "mine"
    with pytest.raises(OutputExistsError, match="not a deploydyn result directory"):
        write_results(fast_result, out, force=True, figures=False)
    assert (out / "keep.txt").read_text() == "mine"
    (out / "keep.txt").unlink()
    write_results(fast_result, out, figures=False)
    write_results(fast_result, out, force=True, figures=False)
    assert (out / "summary.json").exists()
    assert debris(tmp_path) == []


def test_a_failure_while_writing_leaves_nothing(fast_result, tmp_path, monkeypatch):
    import deploydyn.plots

    def boom(*a, **k):
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(deploydyn.plots, "write_figures", boom)
    with pytest.raises(RuntimeError, match="disk on fire"):
        write_results(fast_result, tmp_path / "run")
    assert list(tmp_path.iterdir()) == []


@pytest.fixture
def written(fast_result, tmp_path):
    return write_results(fast_result, tmp_path / "run", figures=False, aem=False, report=False)


def test_load_results_rejects_a_missing_directory_or_file(tmp_path, written):
    with pytest.raises(dd.ResultsError, match="does not exist"):
        dd.load_results(tmp_path / "nothing")
    (written / "timeseries.csv").unlink()
    with pytest.raises(dd.ResultsError, match=r"timeseries.csv: missing"):
        dd.load_results(written)
    (written / "summary.json").unlink()
    with pytest.raises(dd.ResultsError, match="no summary.json"):
        dd.load_results(written)


def test_load_results_rejects_a_truncated_csv(written):
    p = written / "timeseries.csv"
    data = p.read_bytes()
    p.write_bytes(data[: len(data) - 7])
    with pytest.raises(dd.ResultsError, match="truncated"):
        dd.load_results(written)
    lines = data.decode().splitlines(keepends=True)
    p.write_text("".join(lines[:-3]))  # whole lines missing
    with pytest.raises(dd.ResultsError, match="data rows"):
        dd.load_results(written)


def test_load_results_rejects_foreign_files(written):
    (written / "timeseries.csv").write_text("time,x,y\n0,1,2\n")
    with pytest.raises(dd.ResultsError, match="not a deploydyn time series"):
        dd.load_results(written)
    (written / "summary.json").write_text('{"hello": 1}\n')
    with pytest.raises(dd.ResultsError, match="not a deploydyn summary"):
        dd.load_results(written)
    (written / "summary.json").write_text('{"deploydyn_version": "0.1.0", "status": "ok", "sce')
    with pytest.raises(dd.ResultsError, match="truncated or not JSON"):
        dd.load_results(written)


# ---------------------------------------------------------------------------------------------
# Figures
# ---------------------------------------------------------------------------------------------
def test_figures_have_labelled_axes_and_log_scales(fast_result):
    from matplotlib.figure import Figure

    from deploydyn import plots

    for stem, make in plots.FIGURES.items():
        fig = make(fast_result)
        assert isinstance(fig, Figure), stem
        for ax in fig.axes:
            assert "[" in ax.get_ylabel() and ax.get_ylabel().endswith("]"), (stem, ax.get_ylabel())
        assert fig.axes[-1].get_xlabel() == "time t [s]"
    assert plots.fig_inertia(fast_result).axes[0].get_yscale() == "log"
    assert plots.fig_momentum_error(fast_result).axes[0].get_yscale() == "log"
    assert len(plots.fig_deployment(fast_result).axes) == 4
    # the object API only, no global state: checked in a fresh process (other libraries in this
    # one, e.g. cma, import pyplot themselves)
    code = (
        "import sys, deploydyn as dd\nfrom deploydyn import plots\n"
        "r = dd.simulate(dd.Scenario.paper(), method='dop853', rtol=1e-8)\n"
        "[make(r) for make in plots.FIGURES.values()]\nprint('matplotlib.pyplot' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == "False", out.stderr


def test_write_figures_writes_five_pngs(fast_result, tmp_path):
    from deploydyn.plots import write_figures

    paths = write_figures(fast_result, tmp_path)
    assert sorted(p.name for p in paths) == sorted(
        ["fig6_deployment.png", "fig7_inertia.png", "fig8_angles.png", "fig9_rates.png", "momentum_error.png"]
    )
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in paths)
    with pytest.raises(ValueError, match="format"):
        write_figures(fast_result, tmp_path, fmt="bmp")


# ---------------------------------------------------------------------------------------------
# The README matches the code
# ---------------------------------------------------------------------------------------------
def _readme() -> str:
    from pathlib import Path

    return (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")


def test_readme_quick_start_prints_what_the_readme_says(capsys):
    import re

    text = _readme()
    m = re.search(r"## Python quick start\n+```python\n(.*?)```\n+prints\n+```text\n(.*?)```", text, re.S)
    assert m, "quick start block not found"
    code, expected = m.group(1), m.group(2)
    assert len(code.strip().splitlines()) <= 10
    exec(compile(code, "README.md", "exec"), {})
    assert capsys.readouterr().out == expected


def test_readme_config_reference_lists_every_key():
    """The README's key table is the one generated from the core's schema, verbatim."""
    from deploydyn.config import SCHEMA, reference_markdown

    text = _readme()
    a = text.index("<!-- keys:begin")
    a = text.index("\n", a) + 1
    b = text.index("<!-- keys:end -->")
    assert text[a:b] == reference_markdown()
    for table, keys in SCHEMA.items():
        for key in keys:
            assert f"| `{table}.{key}` |" in text, f"{table}.{key}"


def test_core_stub_matches_the_extension_module():
    """Every public name of deploydyn._core is in _core.pyi and the other way round."""
    import ast
    from pathlib import Path

    stub = Path(_core.__file__).with_name("_core.pyi")
    tree = ast.parse(stub.read_text(encoding="utf-8"))
    funcs = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    consts = {n.target.id for n in tree.body if isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name)}
    public = {n for n in dir(_core) if not n.startswith("_")}
    assert funcs | consts == public
    for name in funcs:
        assert callable(getattr(_core, name)), name
