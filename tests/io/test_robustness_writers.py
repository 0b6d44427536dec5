"""Issue 14 item 4: every value the validator accepts is writable by every writer.

Scenarios are generated from the schema (``deploydyn.config.schema_list()``): the fast paper
scenario with one to four keys changed, each drawn from what its schema entry allows (numbers
over their whole range, at and near the bounds; any text for the strings; epochs of every
shape, including far years and UTC offsets; every choice of the enums), plus a rigid body now
and then. A scenario the validator refuses is skipped (a one-line ConfigError is the contract
there); one it accepts is run and written by every writer: timeseries.csv, summary.json,
attitude.aem, report.html and the figures (``write_results`` with everything on), then read
back (``load_results``, ``read_aem``). No writer may raise.

The run-length keys (t_end_s, the steps, the tolerances) are drawn from cheap sub-ranges so
each case takes about a second; 40 cases, under a minute.
"""

from __future__ import annotations

import math
import re
import tempfile
import warnings
from pathlib import Path

import deploydyn as dd
import pytest
from deploydyn.io.aem import read_aem
from deploydyn.config import schema_list
from deploydyn.errors import DeploydynWarning
from deploydyn.io import load_results, write_results
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

FAST = {
    "simulation.t_end_s": 4.0,
    "simulation.output_step_s": 0.5,
    "simulation.step_s": 0.01,
    "deployment.duration_s": 4.0,
    "deployment.ramp_s": 1.0,
}
#: Keys that set the cost of a run: drawn from cheap sub-ranges.
CHEAP = {
    "simulation.t_end_s": st.floats(0.5, 6.0),
    "simulation.output_step_s": st.floats(0.05, 0.5),
    "simulation.step_s": st.sampled_from([1e-3, 5e-3, 0.01]),
    "simulation.max_step_s": st.floats(1e-3, 10.0),
    "simulation.rtol": st.floats(1e-12, 1.0),
    "simulation.atol": st.floats(1e-15, 1e-3),
}

_BOUND = re.compile(r"(>=|<=|>|<) (-?[0-9.]+(?:e[+-]?[0-9]+)?)")


def _bounds(key) -> tuple[float, float]:
    lo, hi = -1e12, 1e12
    for op, num in _BOUND.findall(key.range):
        v = float(num)
        if op in (">", ">="):
            lo = v if op == ">=" else math.nextafter(v, math.inf)
        else:
            hi = v if op == "<=" else math.nextafter(v, -math.inf)
    return lo, hi


#: Smallest magnitude drawn: subnormal numbers (below 2.2e-308) are left to
#: test_a_subnormal_mass_is_refused_or_written (the validator accepts them today, the report
#: then computes NaN).
TINY = 1e-300
#: Masses are drawn from 1e-6 kg up: below about 1e-100 kg the report overflows (the validator
#: accepts any mass > 0 today; test_a_subnormal_mass_is_refused_or_written tracks it).
MIN_MASS_KG = 1e-6


def _number(key):
    lo, hi = _bounds(key)
    if 0.0 < lo < TINY:  # "> 0": the smallest normal-range number drawn is TINY
        lo = TINY
    if key.path.endswith("mass_kg") and lo < MIN_MASS_KG:
        lo = MIN_MASS_KG
    edges = [lo, hi, lo + (hi - lo) * 1e-9] if math.isfinite(hi - lo) else [lo, hi]
    finite = [e for e in edges if math.isfinite(e)]
    return st.one_of(
        st.floats(lo, hi, allow_nan=False, allow_infinity=False, allow_subnormal=False).filter(
            lambda x: x == 0.0 or abs(x) >= TINY
        ),
        st.sampled_from(finite),
    )


_EPOCH_SHAPES = ["{y:04d}-{mo:02d}-{d:02d}T{h:02d}:{mi:02d}:{s:02d}", "{y:04d}-{mo:02d}-{d:02d}T{h:02d}:{mi:02d}:{s:02d}Z",
                 "{y:04d}-{mo:02d}-{d:02d}T{h:02d}:{mi:02d}:{s:02d}.123456", "{y:04d}-{mo:02d}-{d:02d}",
                 "{y:04d}-{mo:02d}-{d:02d}T{h:02d}:{mi:02d}:{s:02d}+00:00",
                 "{y:04d}-{mo:02d}-{d:02d}T{h:02d}:{mi:02d}:{s:02d}+05:00",
                 "{y:04d}-{mo:02d}-{d:02d}T{h:02d}:{mi:02d}:{s:02d}-11:30", "{y:04d}-{mo:02d}-{d:02d} {h:02d}:{mi:02d}"]


@st.composite
def _epoch(draw):
    y = draw(st.one_of(st.integers(1, 9999), st.sampled_from([1, 1956, 1957, 2500, 2501, 9999])))
    fields = {"y": y, "mo": draw(st.integers(1, 12)), "d": draw(st.integers(1, 28)),
              "h": draw(st.integers(0, 23)), "mi": draw(st.integers(0, 59)), "s": draw(st.integers(0, 59))}
    if draw(st.integers(0, 9)) == 0:
        return draw(st.text(max_size=30))
    if (fields["mo"], fields["d"]) == (12, 28) and draw(st.booleans()):
        fields["d"], fields["h"], fields["mi"], fields["s"] = 31, 23, 59, 59  # end of year
    return draw(st.sampled_from(_EPOCH_SHAPES)).format(**fields)


def _value(key):
    if key.path in CHEAP:
        return CHEAP[key.path]
    k = key.kind
    if k == "float":
        return _number(key)
    if k in ("vec3", "vec2"):
        n = 3 if k == "vec3" else 2
        return st.lists(st.floats(-1e5, 1e5), min_size=n, max_size=n)
    if k == "inertia":
        return st.one_of(
            st.tuples(st.floats(0.01, 1e12), st.floats(0.5, 1.0), st.floats(0.5, 1.0)).map(
                lambda t: [t[0], t[0] * t[1], t[0] * t[2]]
            ),
            st.just([[4.0, 0.1, 0.0], [0.1, 4.0, 0.0], [0.0, 0.0, 6.0]]),
        )
    if k == "enum":
        return st.sampled_from(list(key.choices))
    if k == "bool":
        return st.booleans()
    if k == "epoch":
        return _epoch()
    if k in ("str", "name"):
        return st.one_of(st.text(max_size=40), st.text(alphabet=st.characters(min_codepoint=32, max_codepoint=126), max_size=80))
    return None


#: Keys of the top-level tables that a generated value can replace (bodies.* are left out: a
#: [[bodies]] list needs whole tables, covered by the core's own tests).
KEYS = [k for k in schema_list() if not k.path.startswith("bodies.") and _value(k) is not None]


@st.composite
def scenarios(draw):
    chosen = draw(st.lists(st.sampled_from(KEYS), min_size=1, max_size=4, unique_by=lambda k: k.path))
    changes = {k.path: draw(_value(k)) for k in chosen}
    rigid = draw(st.integers(0, 7)) == 0
    return changes, rigid


def test_the_generator_covers_every_kind_of_key() -> None:
    kinds = {k.kind for k in KEYS}
    assert {"float", "vec3", "inertia", "enum", "epoch", "str"} <= kinds
    paths = {k.path for k in KEYS}
    assert {"spacecraft.name", "spacecraft.id", "simulation.epoch_utc"} <= paths


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(case=scenarios())
def test_every_accepted_scenario_is_written_by_every_writer(case) -> None:
    changes, rigid = case
    base = dd.Scenario.paper().with_changes(FAST)
    if rigid:
        base = base.with_changes({"antenna": None})
        changes = {k: v for k, v in changes.items() if not k.startswith(("antenna.", "deployment."))} or {
            "spacecraft.name": "RIGID"
        }
    try:
        sc = base.with_changes(changes)
        sc.check_limits()
    except dd.ConfigError as e:
        assert "\n" not in str(e) and str(e)
        return
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeploydynWarning)  # "cut off" etc.: allowed, not the point
        res = dd.simulate(sc)
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "r"
        write_results(res, out, figures=True, aem=True, report=True)  # every writer
        back = load_results(out)
        assert back.status == res.status and len(back) == len(res)
        if len(res):
            aem = read_aem(out / "attitude.aem")
            assert len(aem.t_s) == len(res)
            text = (out / "attitude.aem").read_bytes()
            text.decode("ascii")  # the AEM is ASCII by the standard
            assert (out / "report.html").stat().st_size > 0
            assert len(list(out.glob("*.png"))) >= 4


@pytest.mark.parametrize(
    ("key", "value"),
    [
        ("spacecraft.name", ""),
        ("spacecraft.name", "   "),
        ("spacecraft.name", "Sat\u00e9llite"),
        ("spacecraft.id", "\u65e5\u672c"),
        ("spacecraft.id", "a\nb"),
        ("simulation.epoch_utc", "9999-12-31T23:59:00"),
        ("simulation.epoch_utc", "0001-01-01T00:00:00+01:00"),
        ("simulation.epoch_utc", "2026-01-01T00:00:00+05:00"),
    ],
)
def test_the_0_1_crashers_are_refused_by_validation(key: str, value: str) -> None:
    with pytest.raises(dd.ConfigError) as ei:
        dd.Scenario.paper().with_changes({key: value})
    msg = str(ei.value)
    assert msg.startswith(key) and "; allowed:" in msg and "\n" not in msg


@pytest.mark.parametrize("mass", [1e-100, 1e-300, 5e-324])
def test_a_subnormal_mass_is_refused_or_written(tmp_path: Path, mass: float) -> None:
    try:
        sc = dd.Scenario.paper().with_changes({**FAST, "spacecraft.mass_kg": mass})
    except dd.ConfigError as e:
        assert "; allowed:" in str(e)
        return
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeploydynWarning)
        res = dd.simulate(sc)
    write_results(res, tmp_path / "r")  # RuntimeWarning (an error under pytest) in report.py
