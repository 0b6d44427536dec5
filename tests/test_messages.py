"""B21 of the 0.2 robustness report (Python side) and the carrier warning of sweep and design
bases: messages that say what they mean, API arguments that are checked, states that are
validated, figures without matplotlib warnings.

Each test failed on the build audited (messages ``is a integer``, ``' ' is empty``, a bare
OverflowError, a silent ``threads="2"``, ...) and passes now.
"""

from __future__ import annotations

import contextlib
import io
import pickle
from pathlib import Path
from typing import Any

import deploydyn as dd
import numpy as np
import pytest
from conftest import FAST, hinge_base_toml
from deploydyn._util import a_type, one_line, short_repr
from deploydyn.cli import main

HINGE = hinge_base_toml(
    """start_s = 0.2
duration_s = 1.0
ramp_s = 0.2""",
    """method = "dop853"
rtol = 1e-6
t_end_s = 2.0
output_step_s = 0.5""",
    paper_carrier=False,
)


def _cli(*args: str) -> tuple[int, str, str]:
    o, e = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(o), contextlib.redirect_stderr(e):
        code = main(list(args))
    return code, o.getvalue(), e.getvalue()


# --------------------------------------------------------------------------------------------
# "is an integer", "is an array", "is null"; numpy's booleans
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"spacecraft": {"name": 5}}, "spacecraft.name: 5 is an integer, expected a string; allowed: "),
        ({"simulation": {"method": [1]}}, "simulation.method: [1] is an array, expected a string; allowed: "),
        ({"simulation": {"method": None}}, "simulation.method: None is null, expected a string; allowed: "),
        ({"simulation": {"t_end_s": True}}, "simulation.t_end_s: True is a boolean, expected a number; allowed: "),
        ({"simulation": {"t_end_s": np.bool_(True)}}, "simulation.t_end_s: True is a boolean, expected a number; "),
        ({"simulation": {"t_end_s": np.array([1.0, 2.0])}}, "simulation.t_end_s: [1.0, 2.0] is an array, expected a number"),
        ({"torque": {"gravity_gradient": 1}}, "torque.gravity_gradient: 1 is an integer, expected a boolean; "),
        ({"simulation": 5}, "simulation: 5 is an integer, expected a table; allowed: a table of keys"),
        ({"bodies": 5}, "bodies: 5 is an integer, expected an array of tables"),
    ],
)
def test_type_names_take_their_article(change: dict, message: str) -> None:
    with pytest.raises(dd.ConfigError) as ei:
        dd.Scenario.from_dict(change)
    assert str(ei.value).startswith(message), str(ei.value)


def test_a_numpy_boolean_is_a_boolean() -> None:
    sc = dd.Scenario.from_dict({"torque": {"gravity_gradient": np.bool_(True)}})
    assert sc.get("torque.gravity_gradient") is True  # a Python bool: the JSON for the core
    assert [a_type(v) for v in (np.bool_(False), np.int64(3), np.float32(1.5), np.zeros(2), None, "x", {})] == [
        "a boolean", "an integer", "a float", "an array", "null", "a string", "a table"]


def test_design_and_sweep_files_take_the_article_too(tmp_path: Path) -> None:
    from deploydyn.design.spec import DesignSpec
    from deploydyn.sweeps.spec import Sweep

    with pytest.raises(dd.ConfigError, match=r"^base: 3 is an integer, expected a string"):
        DesignSpec.from_dict({"base": 3})
    with pytest.raises(dd.ConfigError, match=r'^base: 3 is an integer'):
        Sweep.from_toml_str("base = 3\n[sampling]\nmode = \"grid\"\n[vary]\n\"deployment.duration_s\" = { values = [1.0] }\n")
    with pytest.raises(dd.ConfigError, match=r"is a boolean key, which cannot have bounds"):
        DesignSpec.from_dict({"base": "paper", "free": {"torque.gravity_gradient": {"bounds": [0, 1]}},
                              "objective": {"minimize": "max_omega_rad_s"}})


# --------------------------------------------------------------------------------------------
# One line, with the value's blanks kept
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("name", "problem"), [("   ", "is empty"), ("a  \x01", "is not printable ASCII"),
                                              ("  x  \x02  ", "is not printable ASCII")])
def test_a_value_s_blanks_are_kept_in_the_message(name: str, problem: str) -> None:
    with pytest.raises(dd.ConfigError) as ei:
        dd.Scenario.from_dict({"spacecraft": {"name": name}})
    assert str(ei.value).startswith(f"spacecraft.name: {name!r} {problem}"), str(ei.value)
    assert "\n" not in str(ei.value)


def test_the_cli_keeps_the_blanks_of_a_quoted_value(tmp_path: Path) -> None:
    code, _, err = _cli("run", "--out", str(tmp_path / "o"), "--set", 'spacecraft.name="   "')
    assert code == 2
    assert err == "deploydyn: error: spacecraft.name: '   ' is empty; allowed: a non-empty ASCII string\n"
    assert not (tmp_path / "o").exists()


def test_line_breaks_are_still_folded() -> None:
    assert one_line("a\n   b\r\n\tc  d\u2028e ") == "a b c  d e"
    text = short_repr(np.arange(40.0).reshape(2, 20))  # numpy's repr breaks lines
    assert "\n" not in text and text.startswith("[[0.0, 1.0,")
    e = dd.ConfigError("k", message="k: first\n    second;  two blanks kept")
    assert str(e) == "k: first second;  two blanks kept"


# --------------------------------------------------------------------------------------------
# The zero-row message names the file of the format written
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("fmt", "table"), [("csv", "a header-only timeseries.csv"),
                                            ("parquet", "a timeseries.parquet of no rows"),
                                            ("netcdf", "a timeseries.nc of no rows")])  # fmt: skip
def test_the_zero_row_failure_names_the_file_written(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, fmt: str,
                                                     table: str) -> None:
    from deploydyn._extras import available
    from deploydyn.api import _summary
    from deploydyn.cli import run as run_cli_mod
    from deploydyn.results import Result

    if fmt == "parquet" and not available("pyarrow"):
        pytest.skip("needs the parquet extra")
    if fmt == "netcdf" and not (available("xarray") and available("h5netcdf")):
        pytest.skip("needs the data extra")

    def zero_rows(sc: Any, max_rows: int, show_progress: bool = False) -> Result:
        s = _summary({"status": "failed", "message": "output failed at t = 0 s: system inertia tensor is not positive "
                      "definite", "t_fail_s": 0.0, "n_rows": 0}, sc, 0, columns=list(dd.COLUMNS))
        return Result(dd.COLUMNS, np.zeros((0, len(dd.COLUMNS))), s, sc)

    monkeypatch.setattr(run_cli_mod, "_run_engine", zero_rows)
    out = tmp_path / "z"
    code, _, err = _cli("run", "--out", str(out), "--format", fmt, "--quiet", *sum((["--set", f"{k}={v}"] for k, v in FAST.items()), []))
    assert code == 1
    assert err.endswith(f"no row was computed: {out} holds summary.json (status failed) and {table}, no AEM, figures "
                        "or report\n"), err
    suffix = {"csv": ".csv", "parquet": ".parquet", "netcdf": ".nc"}[fmt]
    assert (out / f"timeseries{suffix}").is_file()


# --------------------------------------------------------------------------------------------
# API arguments: max_rows, threads
# --------------------------------------------------------------------------------------------
ROWS_ALLOWED = "allowed: an integer from 1 to 18446744073709551615 (default 10000000)"


@pytest.mark.parametrize(
    ("value", "problem"),
    [(-1, "-1 is less than 1"), (0, "0 is less than 1"), (10**30, f"{10**30} is more than 18446744073709551615"),
     ("5", "'5' is a string, expected an integer"), (2.5, "2.5 is a float, expected an integer"),
     (True, "True is a boolean, expected an integer"), (None, "None is null, expected an integer")],
)  # fmt: skip
def test_max_rows_is_checked(fast: dd.Scenario, value: Any, problem: str) -> None:
    for call in (lambda: dd.simulate(fast, max_rows=value), lambda: dd.simulate_batch([fast], max_rows=value),
                 lambda: fast.check_limits(value)):  # fmt: skip
        with pytest.raises(dd.ConfigError) as ei:
            call()
        assert str(ei.value) == f"max_rows: {problem}; {ROWS_ALLOWED}"


def test_a_numpy_integer_max_rows_is_taken(fast: dd.Scenario) -> None:
    assert len(dd.simulate(fast, max_rows=np.int64(41))) == 41
    with pytest.raises(dd.ConfigError, match="more than the limit of 40 rows"):
        dd.simulate(fast, max_rows=np.int32(40))


@pytest.mark.parametrize(
    ("value", "problem"),
    [(1.5, "1.5 is a float, expected an integer"), ("2", "'2' is a string, expected an integer"),
     (True, "True is a boolean, expected an integer"), (-1, "-1 is less than 0")],
)  # fmt: skip
def test_threads_is_checked(fast: dd.Scenario, value: Any, problem: str) -> None:
    with pytest.raises(dd.ConfigError) as ei:
        dd.simulate_batch([fast], threads=value)
    assert str(ei.value) == f"threads: {problem}; allowed: an integer >= 0 (0 or None: all cores)"
    from deploydyn.design import design

    with pytest.raises(dd.ConfigError) as ei:
        design({"base": "paper"}, threads=value)  # before the design file is read
    assert str(ei.value).startswith(f"threads: {problem}; ")


def test_the_cli_max_rows_beyond_the_core_is_one_line(tmp_path: Path) -> None:
    code, _, err = _cli("run", "--out", str(tmp_path / "o"), "--max-rows", str(10**30))
    assert code == 2
    assert err == f"deploydyn: error: --max-rows: {10**30} is more than 18446744073709551615; {ROWS_ALLOWED}\n"


# --------------------------------------------------------------------------------------------
# Pickled states are validated; strings that cannot be encoded are refused
# --------------------------------------------------------------------------------------------
def test_a_pickled_scenario_round_trips(tmp_path: Path) -> None:
    for sc in (dd.Scenario.paper(), dd.Scenario.from_toml_str(HINGE), dd.Scenario.paper().with_changes({"antenna": None})):
        back = pickle.loads(pickle.dumps(sc))
        assert back == sc and back.warnings == sc.warnings and back.input_warnings == sc.input_warnings


@pytest.mark.parametrize(
    ("state", "message"),
    [
        ({"d": {"spacecraft": {"mass_kg": -5.0}}}, "spacecraft.mass_kg: -5.0 must be >= 1e-06; allowed: "),
        ({"d": {"spacecraft": {"inertia_kgm2": None}}}, "spacecraft.inertia_kgm2: None is null, expected an array"),
        ({"d": {"simulation": {"method": "rk45"}}}, "simulation.method: 'rk45' is not a known choice"),
        ({"d": 5}, "scenario: {'d': 5} is not the state of a pickled Scenario; allowed: "),
        ("garbage", "scenario: 'garbage' is not the state of a pickled Scenario; allowed: "),
        ({"d": {}, "carrier": ["mass"]}, "scenario: {'d': {}, 'carrier': ['mass']} is not the state of a pickled"),
    ],
)
def test_an_unvalidated_state_is_refused(state: Any, message: str) -> None:
    sc = dd.Scenario.__new__(dd.Scenario)
    with pytest.raises(dd.ConfigError) as ei:
        sc.__setstate__(state)
    assert str(ei.value).startswith(message), str(ei.value)
    # a tampered pickle: the same error when it is loaded, not later in the core
    good = pickle.dumps(dd.Scenario.paper(), protocol=4)
    bad = good.replace(b"DEPLOYDYN_SC", b"DEPLOYDYN\x00SC")  # a name the core refuses
    assert bad != good
    with pytest.raises(dd.ConfigError, match=r"^spacecraft\.name: 'DEPLOYDYN\\x00SC' "):
        pickle.loads(bad)


@pytest.mark.parametrize(
    ("where", "change", "message"),
    [
        ("file", {"bodies": [{"name": "t", "kind": "table", "mass_kg": 1.0, "file": "/tmp/a\udc80.csv"}]},
         "bodies.t.file: '/tmp/a\\udc80.csv' holds the lone surrogate '\\udc80' at character 6 (a file name that is "
         "not UTF-8), which cannot be encoded; allowed: a path whose name is valid Unicode (rename the file)"),
        ("name", {"spacecraft": {"name": "a\udc80"}},
         "spacecraft.name: 'a\\udc80' holds the lone surrogate '\\udc80' at character 1 (text that is not UTF-8), "
         "which cannot be encoded; allowed: valid Unicode text"),
        ("body name", {"bodies": [{"name": "x\udcff", "kind": "table", "mass_kg": 1.0, "file": "t.csv"}]},
         "bodies[0].name: 'x\\udcff' holds the lone surrogate"),
    ],
)
def test_a_lone_surrogate_is_one_line(where: str, change: dict, message: str) -> None:
    with pytest.raises(dd.ConfigError) as ei:
        dd.Scenario.from_dict(change)
    assert str(ei.value).startswith(message), str(ei.value)
    assert "(as given)" not in str(ei.value)


# --------------------------------------------------------------------------------------------
# bodies.antenna.* on the [antenna] shorthand; an empty bodies array
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("key", "allowed"),
    [("bodies.antenna.law.duration_s", "deployment.duration_s (the shorthand's keys are antenna.* for the ring "
      "and deployment.* for its programme)"),
     ("bodies.antenna.ring_radius_m", "antenna.ring_radius_m (the shorthand's keys"),
     ("bodies.antenna.mass_kg", "the shorthand's keys are antenna.* for the ring and deployment.* for its programme")],
)  # fmt: skip
def test_a_body_key_of_the_antenna_shorthand_names_the_shorthand_s_keys(key: str, allowed: str) -> None:
    with pytest.raises(dd.ConfigError) as ei:
        dd.Scenario.paper().with_changes({key: 2.0})
    assert str(ei.value).startswith(
        f"{key}: the scenario's ring is the [antenna] shorthand, not a [[bodies]] entry named 'antenna'; "
        f"allowed: {allowed}"), str(ei.value)


def test_a_body_of_an_empty_bodies_array() -> None:
    with pytest.raises(dd.ConfigError) as ei:
        dd.Scenario.paper().with_changes({"bodies.panel.mass_kg": 2.0})
    assert str(ei.value) == ("bodies.panel.mass_kg: bodies has no element named 'panel' (it is empty); allowed: the "
                             "name of an element of bodies")
    # a scenario with a [[bodies]] ring named antenna takes the key itself
    sc = dd.Scenario.from_toml(Path(__file__).resolve().parents[1] / "examples" / "panels_then_ring.toml")
    assert sc.with_changes({"bodies.antenna.law.start_s": 1.0}).get("bodies.antenna.law.start_s") == 1.0


# --------------------------------------------------------------------------------------------
# Figure 6 of many bodies: no matplotlib warning (pytest turns warnings into errors)
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("n", [12, 13, 60])
def test_many_bodies_draw_without_a_layout_warning(tmp_path: Path, n: int) -> None:
    pytest.importorskip("matplotlib")
    from deploydyn.plots import figures

    bodies = [{"name": f"p{i}", "kind": "hinge", "mass_kg": 0.01, "inertia_kgm2": [1e-4, 1e-4, 1e-4],
               "cm_m": [0.3, 0.0, 0.25], "hinge_point_m": [0.25, 0.0, 0.25], "hinge_axis": [0.0, 1.0, 0.0],
               "angle_deg": 90.0, "law": {"start_s": 0.1, "duration_s": 0.5, "ramp_s": 0.1}} for i in range(n)]
    sc = dd.Scenario.from_dict({"bodies": bodies, "simulation": {"t_end_s": 1.0, "output_step_s": 0.1,
                                                                 "method": "dop853"}})  # fmt: skip
    res = dd.simulate(sc, warn=False)
    fig = figures.fig_deployment(res)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    if n <= figures.MAX_LEGEND_BODIES:
        assert labels == [f"p{i}" for i in range(n)]
    else:
        k = figures.MAX_LEGEND_BODIES - 1
        assert labels == [f"p{i}" for i in range(k)] + [f"… and {n - k} more bodies"]
    assert len(fig.axes[0].get_lines()) == n + (0 if n <= figures.MAX_LEGEND_BODIES else 1)
    paths = figures.write_figures(res, tmp_path / "f")  # draws: the layout warning would be raised here
    assert (tmp_path / "f" / "fig6_deployment.png") in paths


# --------------------------------------------------------------------------------------------
# The carrier warning of a sweep's or a design's base file
# --------------------------------------------------------------------------------------------
NO_TABLE = ("deploydyn: warning: base = \"base.toml\": spacecraft: the scenario file has no [spacecraft] table, so "
            "the paper's carrier values are used (mass_kg = 55.0 kg, inertia_kgm2 = [4.0, 4.0, 6.0] kg m^2); give "
            "them in [spacecraft], or write from = \"paper\" in [spacecraft] to choose the paper's carrier")


def _files(tmp: Path, spacecraft: str, vary: str = '"bodies.panel.law.duration_s"') -> tuple[Path, Path]:
    (tmp / "base.toml").write_text(spacecraft + HINGE)
    sweep = tmp / "sw.toml"
    sweep.write_text(f'base = "base.toml"\n[sampling]\nmode = "grid"\n[vary]\n{vary} = {{ values = [0.8, 1.0] }}\n')
    design = tmp / "d.toml"
    design.write_text(f'base = "base.toml"\n[free]\n{vary} = {{ bounds = [0.8, 1.2] }}\n[objective]\n'
                      'minimize = "max_omega_rad_s"\n[optimizer]\nmethod = "nelder-mead"\nbudget = 2\n')
    return sweep, design


def _warnings(err: str) -> list[str]:
    return [ln for ln in err.splitlines() if ln.startswith("deploydyn: warning: base")]


def test_a_sweep_and_a_design_on_a_base_without_spacecraft_warn_once(tmp_path: Path) -> None:
    sweep, design = _files(tmp_path, "")
    code, _, err = _cli("sweep", str(sweep), "--out", str(tmp_path / "s"), "--quiet")
    assert code == 0 and _warnings(err) == [NO_TABLE], err
    code, _, err = _cli("design", str(design), "--out", str(tmp_path / "d"), "--quiet", "--no-compare", "--no-figures")
    assert code == 0 and _warnings(err) == [NO_TABLE], err
    # a resume says it again, once
    code, _, err = _cli("sweep", str(sweep), "--out", str(tmp_path / "s"), "--quiet")
    assert code == 0 and _warnings(err) == [NO_TABLE], err


@pytest.mark.parametrize(
    ("spacecraft", "vary", "expected"),
    [
        ('[spacecraft]\nmass_kg = 40.0\n', '"bodies.panel.law.duration_s"', "spacecraft.inertia_kgm2: the scenario "
         "file's [spacecraft] leaves out inertia_kgm2, so the paper's carrier values are used (inertia_kgm2 = "
         "[4.0, 4.0, 6.0] kg m^2)"),
        ('[spacecraft]\nfrom = "paper"\n', '"bodies.panel.law.duration_s"', None),
        ('[spacecraft]\nmass_kg = 40.0\ninertia_kgm2 = [1.8, 2.2, 1.4]\n', '"bodies.panel.law.duration_s"', None),
        # the key left out is the one varied (free): chosen, not left out
        ('[spacecraft]\ninertia_kgm2 = [1.8, 2.2, 1.4]\n', '"spacecraft.mass_kg"', None),
    ],
    ids=["partial", "from-paper", "own-values", "varied"],
)
def test_the_base_warning_follows_the_run_s_rule(tmp_path: Path, spacecraft: str, vary: str, expected: str | None) -> None:
    if vary == '"spacecraft.mass_kg"':
        sweep, design = _files(tmp_path, spacecraft, vary)
        sweep.write_text(sweep.read_text().replace("[0.8, 1.0]", "[40.0, 50.0]"))
        design.write_text(design.read_text().replace("[0.8, 1.2]", "[40.0, 60.0]"))
    else:
        sweep, design = _files(tmp_path, spacecraft, vary)
    for args in (("sweep", str(sweep), "--out", str(tmp_path / "s"), "--quiet"),
                 ("design", str(design), "--out", str(tmp_path / "d"), "--quiet", "--no-compare", "--no-figures")):
        code, _, err = _cli(*args)
        assert code == 0, err
        got = _warnings(err)
        if expected is None:
            assert got == [], err
        else:
            assert len(got) == 1 and got[0].startswith(f'deploydyn: warning: base = "base.toml": {expected}'), err


def test_a_paper_base_does_not_warn(tmp_path: Path) -> None:
    sweep = tmp_path / "sw.toml"
    sweep.write_text('base = "paper"\n[sampling]\nmode = "grid"\n[vary]\n"simulation.t_end_s" = { values = [1.0] }\n')
    code, _, err = _cli("sweep", str(sweep), "--out", str(tmp_path / "s"), "--quiet")
    assert code == 0 and "warning: base" not in err, err


def test_bad_input_on_such_a_base_is_still_one_line(tmp_path: Path) -> None:
    """The warning comes once every input is checked: a refused design or sweep says one line."""
    sweep, design = _files(tmp_path, "")
    design.write_text(design.read_text().replace('"max_omega_rad_s"', '"max_omega_rad_z"'))
    code, _, err = _cli("design", str(design), "--out", str(tmp_path / "d"), "--quiet")
    assert code == 2 and err.count("\n") == 1 and err.startswith("deploydyn: error: objective.minimize: "), err
    sweep.write_text(sweep.read_text().replace("[0.8, 1.0]", "[0.8, -1.0]"))
    code, _, err = _cli("sweep", str(sweep), "--out", str(tmp_path / "s"), "--quiet")
    assert code == 2 and err.count("\n") == 1 and err.startswith("deploydyn: error: "), err
    assert not (tmp_path / "d").exists() and not (tmp_path / "s" / "sweep.sqlite").exists()
