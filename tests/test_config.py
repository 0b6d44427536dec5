"""Scenario schema and validation (issue 2 section 4, issue 5 "Input validation")."""

from __future__ import annotations

import json
import math
import pickle
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import deploydyn as dd
from deploydyn import _core
from deploydyn.config import (
    DEFAULT_MAX_ROWS,
    SCHEMA,
    output_rows,
    parse_set_value,
)


def outer_winding_radius_m(th: float, r0: float, length: float) -> float:
    """Independent reference (SciPy's brentq on eq. 9), not the core's Newton solve."""
    from scipy.optimize import brentq

    kappa = th / (2 * math.pi)

    def F(phi):
        return 0.5 * kappa * (phi * math.sqrt(1 + phi * phi) + math.asinh(phi))

    phi_b = r0 / kappa
    phi_a = brentq(lambda p: F(p) - F(phi_b) - length, phi_b, phi_b + length / kappa, xtol=1e-13, rtol=1e-15)
    return kappa * phi_a

# The contract of issue 2 section 4, verbatim: the built-in paper scenario.
CONTRACT_TOML = """
[spacecraft]
mass_kg = 55.0
inertia_kgm2 = [4.0, 4.0, 6.0]
[antenna]
tape_linear_density_kg_m = 0.148
tape_thickness_m = 0.002
tape_width_m = 0.05
ring_radius_m = 15.0
drum_core_radius_m = 0.2
drum_inertia_kgm2 = 0.01
drum_center_m = [1.0, 0.2, 0.2]
[deployment]
start_s = 0.0
duration_s = 300.0
ramp_s = 50.0
ramp_shape = "septic"
[orbit]
altitude_m = 600000.0
inclination_deg = 57.29577951308232
raan_deg = 0.0
arg_latitude_deg = 0.0
[initial]
krylov_angles_deg = [0.0, 0.0, 0.0]
rate_rel_orbital_rad_s = [0.0, 0.0, 0.0]
[simulation]
t_end_s = 300.0
method = "rk4"
step_s = 0.001
rtol = 1e-12
atol = 1e-14
output_step_s = 0.1
"""


# ---------------------------------------------------------------------------------------------
# The paper scenario and the key set
# ---------------------------------------------------------------------------------------------
def test_paper_scenario_has_the_contract_values(paper):
    contract = tomllib.loads(CONTRACT_TOML)
    d = paper.to_dict()
    for table, keys in contract.items():
        for key, value in keys.items():
            assert d[table][key] == value, f"{table}.{key}"


def test_contract_file_resolves_to_the_paper_scenario(paper):
    assert dd.Scenario.from_toml_str(CONTRACT_TOML) == paper


def test_paper_extras_have_their_documented_defaults(paper):
    d = paper.to_dict()
    assert d["spacecraft"]["name"] == "DEPLOYDYN_SC"
    assert d["spacecraft"]["id"] == "NONE"
    assert d["simulation"]["norm_gain_per_s"] == 1.0
    assert d["simulation"]["max_step_s"] == 10.0
    assert d["simulation"]["epoch_utc"] == "2026-01-01T00:00:00"
    assert d["simulation"]["accuracy_rel_threshold"] == 1e-6
    assert d["torque"]["constant_body_nm"] == [0.0, 0.0, 0.0]


def test_schema_and_core_know_the_same_keys(paper):
    """The Python schema and the Rust ScenarioSpec must not drift apart."""
    core = json.loads(_core.paper_scenario_json())
    assert set(core) == set(SCHEMA)
    optional = {"output": {"target_krylov_deg", "target_window_s"}, "spacecraft": {"size_m"}}  # no default: absent unless given
    for table, keys in SCHEMA.items():
        assert set(core[table]) == set(keys) - optional.get(table, set()), table
    assert set(paper.to_dict()) == set(SCHEMA) | {"bodies"}


def test_resolved_json_is_accepted_by_the_core(paper):
    _core.validate(paper.to_json())
    rigid = paper.with_changes({"antenna": None})
    _core.validate(rigid.to_json())


# ---------------------------------------------------------------------------------------------
# Round trips and changes
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "changes",
    [
        {},
        {"spacecraft.inertia_kgm2": [[4.0, 0.1, -0.2], [0.1, 4.5, 0.05], [-0.2, 0.05, 6.0]]},
        {"antenna": None},
        {"simulation.method": "dop853", "spacecraft.name": 'quote " and \\ backslash', "deployment.ramp_shape": "cycloidal"},
        {"initial.krylov_angles_deg": [10.0, -89.9, 1e-300], "orbit.raan_deg": -1234.5678901234567},
    ],
)
def test_toml_round_trip(paper, tmp_path, changes):
    sc = paper.with_changes(changes)
    path = tmp_path / "s.toml"
    path.write_text(sc.to_toml())
    back = dd.Scenario.from_toml(path)
    assert back == sc
    assert back.to_json() == sc.to_json()
    assert dd.Scenario.from_dict(json.loads(sc.to_json())) == sc


def test_with_changes_dotted_and_indexed_paths(paper):
    sc = paper.with_changes({"initial.rate_rel_orbital_rad_s[1]": 0.01, "simulation.method": "dop853"})
    assert sc.get("initial.rate_rel_orbital_rad_s") == [0.0, 0.01, 0.0]
    assert sc.get("simulation.method") == "dop853"
    assert paper.get("simulation.method") == "rk4"  # the original is unchanged
    sc2 = paper.with_changes({"spacecraft.inertia_kgm2[2]": 7})
    assert sc2.get("spacecraft.inertia_kgm2") == [4.0, 4.0, 7.0]


def test_missing_keys_are_filled_from_the_paper_scenario_but_not_the_antenna(paper):
    sc = dd.Scenario.from_dict({"simulation": {"method": "dop853"}})
    assert sc.rigid and sc.to_dict()["antenna"] is None
    assert sc.get("orbit.altitude_m") == paper.get("orbit.altitude_m")
    assert sc.get("simulation.step_s") == paper.get("simulation.step_s")
    partial = dd.Scenario.from_dict({"antenna": {"ring_radius_m": 10.0}})
    assert not partial.rigid
    assert partial.get("antenna.tape_thickness_m") == paper.get("antenna.tape_thickness_m")


def test_rigid_scenario_file_has_no_antenna_table(paper, tmp_path):
    sc = paper.with_changes({"antenna": None})
    text = sc.to_toml()
    assert "\n[antenna]\n" not in text
    p = tmp_path / "rigid.toml"
    p.write_text(text)
    assert dd.Scenario.from_toml(p).rigid
    # adding an antenna key back gives a ring antenna filled from the paper values
    back = sc.with_changes({"antenna.ring_radius_m": 12.0})
    assert not back.rigid and back.get("antenna.tape_width_m") == paper.get("antenna.tape_width_m")


def test_ints_are_accepted_for_floats_and_datetimes_for_the_epoch(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text("[spacecraft]\nmass_kg = 60\n[simulation]\nepoch_utc = 2026-03-01T12:00:00Z\n")
    sc = dd.Scenario.from_toml(p)
    assert sc.get("spacecraft.mass_kg") == 60.0 and isinstance(sc.get("spacecraft.mass_kg"), float)
    assert sc.get("simulation.epoch_utc").startswith("2026-03-01T12:00:00")


@pytest.mark.parametrize(
    ("text", "value"),
    [("10", 10), ("1e-3", 1e-3), ("dop853", "dop853"), ('"septic"', "septic"), ("[0, 0.1, 0]", [0, 0.1, 0]), ("true", True), ("nan", None)],
)
def test_set_values_parse_as_toml_or_bare_strings(text, value):
    got = parse_set_value(text)
    if value is None:
        assert math.isnan(got)
    else:
        assert got == value and type(got) is type(value)


# ---------------------------------------------------------------------------------------------
# Bad values: every rule of issue 5 names the key path, the value and what is allowed
# ---------------------------------------------------------------------------------------------
BAD = [
    # (changes, key in message, value text in message, text of the allowed part)
    ({"spacecraft.mass_kg": -1.0}, "spacecraft.mass_kg", "-1.0", ">= 1e-06"),
    ({"spacecraft.mass_kg": 0}, "spacecraft.mass_kg", "0", ">= 1e-06"),
    ({"spacecraft.mass_kg": "heavy"}, "spacecraft.mass_kg", "'heavy'", "number"),
    ({"spacecraft.mass_kg": True}, "spacecraft.mass_kg", "True", "number"),
    ({"spacecraft.mass_kg": math.inf}, "spacecraft.mass_kg", "inf", "finite"),
    ({"spacecraft.inertia_kgm2": [4.0, 4.0, -6.0]}, "spacecraft.inertia_kgm2[2]", "-6.0", "> 0"),
    ({"spacecraft.inertia_kgm2": [1.0, 1.0, 3.0]}, "spacecraft.inertia_kgm2", "[1.0, 1.0, 3.0]", "triangle"),
    ({"spacecraft.inertia_kgm2": [4.0, 4.0]}, "spacecraft.inertia_kgm2", "[4.0, 4.0]", "3"),
    # tensors are shown as the core received them (numbers as floats)
    ({"spacecraft.inertia_kgm2": [[4, 1, 0], [0, 4, 0], [0, 0, 6]]}, "spacecraft.inertia_kgm2", "[[4.0, 1.0, 0.0]", "symmetric"),
    ({"spacecraft.inertia_kgm2": [[4, 5, 0], [5, 4, 0], [0, 0, 6]]}, "spacecraft.inertia_kgm2", "[[4.0, 5.0, 0.0]", "positive-definite"),
    ({"spacecraft.name": 5}, "spacecraft.name", "5", "string"),
    ({"antenna.tape_linear_density_kg_m": 0.0}, "antenna.tape_linear_density_kg_m", "0.0", "> 0"),
    ({"antenna.tape_thickness_m": 0.0}, "antenna.tape_thickness_m", "0.0", "> 0"),
    ({"antenna.tape_thickness_m": 0.3}, "antenna.tape_thickness_m", "0.3", "drum_core_radius_m"),
    ({"antenna.ring_radius_m": 0.2}, "antenna.ring_radius_m", "0.2", "ring_radius_m >"),
    ({"antenna.tape_thickness_m": 1e-12}, "antenna.tape_thickness_m", "1e-12", "1e-09 x drum_core_radius_m"),
    ({"antenna.ring_radius_m": 1e306}, "antenna.ring_radius_m", "1e+306", "<= 100000"),
    ({"antenna.drum_center_m": [1.0, 0.2]}, "antenna.drum_center_m", "[1.0, 0.2]", "3 finite numbers"),
    ({"antenna.drum_center_m": [1.0, math.nan, 0.2]}, "antenna.drum_center_m[1]", "nan", "finite"),
    ({"antenna.drum_inertia_kgm2": -0.01}, "antenna.drum_inertia_kgm2", "-0.01", ">= 0"),
    ({"deployment.ramp_s": 0.0}, "deployment.ramp_s", "0.0", "> 0"),
    ({"deployment.ramp_s": 151.0}, "deployment.ramp_s", "151.0", "150.0"),
    ({"deployment.duration_s": -5.0}, "deployment.duration_s", "-5.0", "> 0"),
    ({"deployment.start_s": -1.0}, "deployment.start_s", "-1.0", ">= 0"),
    ({"deployment.ramp_shape": "cubic"}, "deployment.ramp_shape", "'cubic'", '"septic" | "cycloidal"'),
    ({"orbit.altitude_m": -100.0}, "orbit.altitude_m", "-100.0", "> 0"),
    ({"orbit.inclination_deg": 180.5}, "orbit.inclination_deg", "180.5", "<= 180"),
    ({"orbit.inclination_deg": -0.5}, "orbit.inclination_deg", "-0.5", ">= 0"),
    ({"initial.krylov_angles_deg": [0.0, 0.0]}, "initial.krylov_angles_deg", "[0.0, 0.0]", "3 finite numbers"),
    ({"initial.rate_rel_orbital_rad_s": "fast"}, "initial.rate_rel_orbital_rad_s", "'fast'", "3 finite numbers"),
    ({"simulation.t_end_s": 0.0}, "simulation.t_end_s", "0.0", "> 0"),
    ({"simulation.step_s": 0.0}, "simulation.step_s", "0.0", "> 0"),
    ({"simulation.step_s": 0.5}, "simulation.step_s", "0.5", "step_s <= 0.1"),
    ({"simulation.output_step_s": 400.0}, "simulation.output_step_s", "400.0", "output_step_s <= 300.0"),
    ({"simulation.rtol": 0.0}, "simulation.rtol", "0.0", "> 0"),
    ({"simulation.atol": -1e-9}, "simulation.atol", "-1e-09", "> 0"),
    ({"simulation.method": "euler"}, "simulation.method", "'euler'", '"rk4" | "dop853"'),
    ({"simulation.max_step_s": 0.0}, "simulation.max_step_s", "0.0", "> 0"),
    ({"simulation.norm_gain_per_s": -1.0}, "simulation.norm_gain_per_s", "-1.0", ">= 0"),
    ({"simulation.norm_gain_per_s": 2500.0}, "simulation.norm_gain_per_s", "2500.0", "k*h < 2"),
    ({"simulation.epoch_utc": "next tuesday"}, "simulation.epoch_utc", "'next tuesday'", "ISO 8601"),
    ({"simulation.accuracy_rel_threshold": 0.0}, "simulation.accuracy_rel_threshold", "0.0", "> 0"),
    ({"torque.constant_body_nm": [0, 0, "x"]}, "torque.constant_body_nm[2]", "'x'", "number"),
]


@pytest.mark.parametrize(("changes", "key", "value", "allowed"), BAD, ids=[b[1] + "=" + b[2] for b in BAD])
def test_bad_value_message_names_key_value_and_allowed(paper, changes, key, value, allowed):
    with pytest.raises(dd.ConfigError) as info:
        paper.with_changes(changes)
    err = info.value
    msg = str(err)
    assert err.key == key
    assert msg.startswith(f"{key}: {value}"), msg
    assert "; allowed: " in msg
    assert allowed in msg.split("; allowed: ", 1)[1] or allowed in msg, msg
    assert "\n" not in msg
    assert isinstance(err, ValueError)


def test_norm_gain_limit_applies_to_rk4_only(paper):
    paper.with_changes({"simulation.method": "dop853", "simulation.norm_gain_per_s": 2500.0})


@pytest.mark.parametrize(
    ("changes", "key", "suggestion"),
    [
        ({"spacecraft.mas_kg": 55.0}, "spacecraft.mas_kg", "mass_kg"),
        ({"simulation.metod": "rk4"}, "simulation.metod", "method"),
        ({"antena.ring_radius_m": 15.0}, "antena", "antenna"),
        ({"deployment.ramp_shape": "Septic"}, "deployment.ramp_shape", "septic"),
    ],
)
def test_unknown_keys_and_tables_suggest_the_nearest_name(paper, changes, key, suggestion):
    with pytest.raises(dd.ConfigError) as info:
        paper.with_changes(changes)
    assert info.value.key == key
    assert f"did you mean '{suggestion}'?" in str(info.value)


def test_non_finite_values_from_toml_are_refused(tmp_path):
    for text, key in [("[spacecraft]\nmass_kg = nan\n", "spacecraft.mass_kg"), ("[orbit]\naltitude_m = inf\n", "orbit.altitude_m")]:
        p = tmp_path / "bad.toml"
        p.write_text(text)
        with pytest.raises(dd.ConfigError, match="is not finite") as info:
            dd.Scenario.from_toml(p)
        assert info.value.key == key


def test_a_table_of_the_wrong_type_and_broken_files(tmp_path):
    with pytest.raises(dd.ConfigError, match=r"^spacecraft: 5 is an integer, expected a table"):
        dd.Scenario.from_dict({"spacecraft": 5})
    p = tmp_path / "broken.toml"
    p.write_text("[spacecraft\nmass_kg = 1\n")
    with pytest.raises(dd.ConfigError, match="invalid TOML"):
        dd.Scenario.from_toml(p)
    with pytest.raises(dd.ConfigError, match="not found"):
        dd.Scenario.from_toml(tmp_path / "missing.toml")


def test_config_error_is_picklable_and_wraps_core_messages():
    e = dd.ConfigError.from_message("antenna.ring_radius_m: 0.1 does not exceed it; allowed: > 0.2 m")
    assert e.key == "antenna.ring_radius_m"
    back = pickle.loads(pickle.dumps(e))
    assert str(back) == str(e) and back.key == e.key


# ---------------------------------------------------------------------------------------------
# Derived checks
# ---------------------------------------------------------------------------------------------
def test_outer_winding_radius_solves_the_spiral_equation(paper):
    a = paper.to_dict()["antenna"]
    th, r0, rk = a["tape_thickness_m"], a["drum_core_radius_m"], a["ring_radius_m"]
    L = 2 * math.pi * rk
    r_out = outer_winding_radius_m(th, r0, L)
    kappa = th / (2 * math.pi)

    def F(phi):
        return 0.5 * kappa * (phi * math.sqrt(1 + phi * phi) + math.asinh(phi))

    assert F(r_out / kappa) - F(r0 / kappa) == pytest.approx(L, rel=1e-12)
    # area conservation gives the same radius to O(thickness)
    assert r_out == pytest.approx(math.sqrt(r0**2 + L * th / math.pi), rel=1e-4)
    # and the core's phi_A agrees
    mp = _core.mass_props(paper.to_json(), 0.0)
    assert r_out == pytest.approx(mp["kappa"] * mp["phi_a"], rel=1e-12)


def test_ring_radius_check_is_at_the_outer_winding_radius(paper):
    r0, th = 0.2, 0.002
    # find the smallest admissible ring radius: R = r_out(2 pi R)
    lo, hi = r0, 1.0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if mid > outer_winding_radius_m(th, r0, 2 * math.pi * mid):
            hi = mid
        else:
            lo = mid
    paper.with_changes({"antenna.ring_radius_m": hi * (1 + 1e-9)})
    with pytest.raises(dd.ConfigError, match="outer winding radius"):
        paper.with_changes({"antenna.ring_radius_m": lo * (1 - 1e-9)})


def test_output_rows_matches_the_core(paper, paper_result):
    assert paper.n_rows == 3001 == len(paper_result)
    assert output_rows(300.0, 0.1) == 3001
    assert output_rows(10.0, 3.0) == 5  # 0, 3, 6, 9, 10


def test_row_limit_is_refused_with_the_numbers(paper):
    sc = paper.with_changes({"simulation.output_step_s": 1e-5, "simulation.step_s": 1e-5})
    with pytest.raises(dd.ConfigError) as info:
        sc.check_limits()
    msg = str(info.value)
    assert info.value.key == "simulation.output_step_s"
    assert "30000001" in msg and str(DEFAULT_MAX_ROWS) in msg
    sc.check_limits(max_rows=40_000_000)  # a raised limit lets it through
    with pytest.raises(dd.ConfigError, match="3001 output rows"):
        paper.check_limits(max_rows=3000)
    with pytest.raises(dd.ConfigError, match="more than the limit"):
        dd.simulate(paper, max_rows=10)


def test_rk4_step_limit_is_refused_with_the_numbers(paper):
    long = {"simulation.t_end_s": 1e6, "simulation.output_step_s": 1000.0, "simulation.step_s": 1e-4}
    with pytest.raises(dd.ConfigError) as info:
        paper.with_changes(long)
    assert info.value.key == "simulation.step_s"
    assert "1e+10 RK4 steps" in str(info.value) and "2e+09" in str(info.value)
    paper.with_changes({**long, "simulation.method": "dop853"}).check_limits()


# ---------------------------------------------------------------------------------------------
# Property: the Python checks are at least as strict as the core's, and never crash
# ---------------------------------------------------------------------------------------------
_numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-1e3, max_value=1e3),
    st.integers(min_value=-10, max_value=10),
    st.sampled_from([0.0, 1e-300, 1e300, -0.0, 0.5, 2.0]),
)
_values = st.one_of(
    _numbers,
    st.booleans(),
    st.text(max_size=6),
    st.lists(_numbers, min_size=0, max_size=4),
    st.lists(st.lists(_numbers, min_size=3, max_size=3), min_size=3, max_size=3),
    st.none(),
)
_paths = st.sampled_from([f"{t}.{k}" for t, keys in SCHEMA.items() for k in keys] + ["antenna", "spacecraft.bogus", "bogus.key"])


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(changes=st.dictionaries(_paths, _values, min_size=1, max_size=3))
def test_random_changes_give_a_valid_scenario_or_a_config_error(paper, changes):
    try:
        sc = paper.with_changes(changes)
    except dd.ConfigError as e:
        assert str(e) and "\n" not in str(e) and e.key
        return
    # whatever Python accepts the core accepts too
    _core.validate(sc.to_json())
    assert dd.Scenario.from_toml_str(sc.to_toml()) == sc


_log_floats = st.floats(min_value=-300, max_value=300).map(lambda e: 10.0**e)


@settings(max_examples=200, deadline=None)
@given(th=_log_floats, r0=_log_floats, rk=_log_floats)
def test_extreme_drum_geometry_is_either_refused_or_accepted_by_both(paper, th, r0, rk):
    try:
        sc = paper.with_changes(
            {"antenna.tape_thickness_m": th, "antenna.drum_core_radius_m": r0, "antenna.ring_radius_m": rk}
        )
    except dd.ConfigError as e:
        assert e.key.startswith("antenna.")
        return
    _core.validate(sc.to_json())


def test_a_scenario_is_checked_by_the_core_once(monkeypatch: pytest.MonkeyPatch) -> None:
    """Making a Scenario checks it in the core once; its warnings and the row-limit check reuse
    that (the core is asked again only for a row limit the scenario exceeds, for its message)."""
    from deploydyn import config

    calls: list[int] = []
    real = config._core.validate

    def counting(spec_json: str, max_rows: int) -> list[str]:
        calls.append(max_rows)
        return real(spec_json, max_rows)

    monkeypatch.setattr(config._core, "validate", counting)
    path = Path(__file__).resolve().parents[1] / "examples" / "panels_then_ring.toml"
    sc = dd.Scenario.from_toml(path)
    assert len(calls) == 1
    sc.check_limits()
    assert sc.warnings == [] and sc.warnings == []
    assert len(calls) == 1
    with pytest.raises(dd.ConfigError, match="more than the limit of 10 rows"):
        sc.check_limits(10)
    assert len(calls) == 2


def test_a_body_law_before_its_body_says_what_is_wrong(tmp_path: Path) -> None:
    """A ``[bodies.law]`` written before any ``[[bodies]]`` makes TOML's "Cannot overwrite a
    value" at the ``[[bodies]]`` line: the message says which table is out of place and why."""
    p = tmp_path / "law_first.toml"
    p.write_text('[bodies.law]\nshape = "septic"\n\n[[bodies]]\nname = "p"\nkind = "hinge"\n', encoding="utf-8")
    with pytest.raises(dd.ConfigError) as info:
        dd.Scenario.from_toml(p)
    text = str(info.value)
    assert "line 1 opens [bodies.law] before any [[bodies]] entry" in text, text
    assert "must follow the [[bodies]] entry it belongs to" in text, text
    with pytest.raises(dd.ConfigError, match="line 1 opens \\[bodies.law\\]"):
        dd.Scenario.from_toml_str(p.read_text(encoding="utf-8"))
    # another TOML error keeps the parser's words alone
    bad = tmp_path / "bad.toml"
    bad.write_text("[spacecraft\n", encoding="utf-8")
    with pytest.raises(dd.ConfigError) as info:
        dd.Scenario.from_toml(bad)
    assert "opens" not in str(info.value)


# ---------------------------------------------------------------------------------------------
# The carrier a scenario file leaves out (issue 20, section 2)
# ---------------------------------------------------------------------------------------------
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
#: The gg_boom example (deploying 10-130 s), coarse, without its [spacecraft] table (a 40 kg carrier).
_QUICK = {"simulation": "[simulation]\nt_end_s = 140.0\nstep_s = 0.01\noutput_step_s = 1.0\n"}


def _without_spacecraft(spacecraft: str = "") -> str:
    """examples/gg_boom.toml with its [spacecraft] table replaced by ``spacecraft`` (TOML text,
    "" for none) and a 140 s run at a 10 ms step."""
    out, skip = [], False
    for line in (EXAMPLES / "gg_boom.toml").read_text().splitlines():
        if line.startswith("["):
            skip = line.strip() in ("[spacecraft]", "[simulation]")
        if not skip:
            out.append(line)
    return spacecraft + "\n".join(out) + "\n" + _QUICK["simulation"]


def test_a_file_without_spacecraft_warns_naming_the_paper_values(tmp_path: Path) -> None:
    p = tmp_path / "nosc.toml"
    p.write_text(_without_spacecraft())
    sc = dd.Scenario.from_toml(p)
    (note,) = sc.input_warnings
    assert note == (
        "spacecraft: the scenario file has no [spacecraft] table, so the paper's carrier values are used "
        "(mass_kg = 55.0 kg, inertia_kgm2 = [4.0, 4.0, 6.0] kg m^2); give them in [spacecraft], "
        'or write from = "paper" in [spacecraft] to choose the paper\'s carrier'
    )
    assert sc.warnings[0] == note
    assert sc.get("spacecraft.mass_kg") == 55.0  # the values the note names are the ones used
    with pytest.warns(dd.DeploydynWarning) as seen:
        res = dd.simulate(sc)
    assert [str(w.message) for w in seen] == [note]
    assert res.summary["warnings"] == [note]
    # quiet, but still in the summary
    assert dd.simulate(sc, warn=False).summary["warnings"] == [note]
    # the same text as a string, and kept by --set-like changes and by pickling
    assert dd.Scenario.from_toml_str(p.read_text()).input_warnings == [note]
    assert sc.with_changes({"simulation.t_end_s": 10.0}).input_warnings == [note]
    assert pickle.loads(pickle.dumps(sc)).input_warnings == [note]


def test_a_partial_spacecraft_table_names_only_the_values_it_leaves_out() -> None:
    sc = dd.Scenario.from_toml_str(_without_spacecraft('[spacecraft]\nname = "BUS"\nmass_kg = 40.0\n'))
    (note,) = sc.input_warnings
    assert note.startswith("spacecraft.inertia_kgm2: the scenario file's [spacecraft] leaves out inertia_kgm2, ")
    assert "(inertia_kgm2 = [4.0, 4.0, 6.0] kg m^2)" in note and "mass_kg" not in note
    # giving the left-out key (a --set) makes the note go; another change keeps it
    assert sc.with_changes({"spacecraft.inertia_kgm2": [1.0, 1.0, 1.5]}).input_warnings == []
    assert sc.with_changes({"spacecraft.mass_kg": 41.0}).input_warnings == [note]
    none = dd.Scenario.from_toml_str(_without_spacecraft())
    assert "(inertia_kgm2 = [4.0, 4.0, 6.0] kg m^2)" in none.with_changes({"spacecraft.mass_kg": 41.0}).input_warnings[0]
    assert none.with_changes({"spacecraft.from": "paper"}).input_warnings == []
    assert none.with_changes({"spacecraft.mass_kg": 41.0, "spacecraft.inertia_kgm2": [1, 1, 1.5]}).input_warnings == []


@pytest.mark.parametrize(
    "table",
    ['[spacecraft]\nfrom = "paper"\n', '[spacecraft]\nfrom = "paper"\nmass_kg = 60.0\n',
     "[spacecraft]\nmass_kg = 40.0\ninertia_kgm2 = [1.8, 2.2, 1.4]\n"],
    ids=["from-paper", "from-paper-and-a-mass", "own-values"],
)  # fmt: skip
def test_an_explicit_carrier_does_not_warn(tmp_path: Path, table: str) -> None:
    sc = dd.Scenario.from_toml_str(_without_spacecraft(table))
    assert sc.input_warnings == [] and sc.warnings == []
    assert "from" not in sc.to_dict()["spacecraft"]  # Python's key: the core never sees it
    assert dd.Scenario.from_toml_str(sc.to_toml()) == sc  # to_toml writes the values themselves
    res = dd.simulate(sc)  # no DeploydynWarning (pytest's filterwarnings = error)
    assert res.summary["warnings"] == []
    if "mass_kg = 60.0" in table:
        assert sc.get("spacecraft.mass_kg") == 60.0 and sc.get("spacecraft.inertia_kgm2") == [4.0, 4.0, 6.0]


@pytest.mark.parametrize(
    ("value", "problem"),
    [('"papr"', "'papr' is not a known choice (did you mean 'paper'?)"), ("1", "1 is an integer, expected a string"),
     ('"file.toml"', "'file.toml' is not a known choice")],
)  # fmt: skip
def test_a_bad_carrier_choice_is_refused(value: str, problem: str) -> None:
    with pytest.raises(dd.ConfigError) as info:
        dd.Scenario.from_toml_str(_without_spacecraft(f"[spacecraft]\nfrom = {value}\n"))
    assert info.value.key == "spacecraft.from"
    assert str(info.value).startswith(f"spacecraft.from: {problem}; allowed: \"paper\"")


def test_dicts_the_paper_and_shipped_examples_do_not_warn() -> None:
    """The Python API's dicts are patches on the paper scenario (documented): no note; nor the
    built-in paper scenario, nor any shipped scenario (sweeps and designs: their base)."""
    assert dd.Scenario.paper().input_warnings == []
    assert dd.Scenario.from_dict({"simulation": {"t_end_s": 10.0}}).input_warnings == []
    from deploydyn.design.spec import DesignSpec
    from deploydyn.sweeps.spec import Sweep

    seen = 0
    for p in sorted(EXAMPLES.glob("*.toml")):
        text = p.read_text()
        if tomllib.loads(text).get("base") is None:
            assert dd.Scenario.from_toml(p).input_warnings == [], p.name
        elif "[free]" in text:
            assert DesignSpec.from_file(p).base.input_warnings == [], p.name
        else:
            assert Sweep.from_file(p).base.input_warnings == [], p.name
        seen += 1
    assert seen >= 9


def test_the_cli_prints_the_carrier_warning_and_writes_it_to_the_summary(tmp_path: Path) -> None:
    from conftest import run_cli

    p = tmp_path / "nosc.toml"
    p.write_text(_without_spacecraft())
    proc = run_cli("run", str(p), "--out", str(tmp_path / "out"), "--no-figures", "--no-report", "--quiet")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.splitlines()
    assert [ln for ln in lines if "spacecraft" in ln] == [
        "deploydyn: warning: spacecraft: the scenario file has no [spacecraft] table, so the paper's carrier "
        "values are used (mass_kg = 55.0 kg, inertia_kgm2 = [4.0, 4.0, 6.0] kg m^2); give them in [spacecraft], "
        'or write from = "paper" in [spacecraft] to choose the paper\'s carrier'
    ]
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["warnings"][0].startswith("spacecraft: the scenario file has no [spacecraft] table")
    # --set spacecraft.from=paper is the same choice; the paper scenario has no note
    proc = run_cli("run", str(p), "--out", str(tmp_path / "o2"), "--no-figures", "--no-report", "--quiet",
                   "--set", "spacecraft.from=paper")  # fmt: skip
    assert proc.returncode == 0 and "spacecraft" not in proc.stderr, proc.stderr
    assert json.loads((tmp_path / "o2" / "summary.json").read_text())["warnings"] == []
