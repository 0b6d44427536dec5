"""Property: any generated scenario either runs to a result (status ok, inaccurate or failed)
or is refused with a one-line ConfigError. Never another exception, never a Rust panic (which
the binding would surface as RuntimeError), never a hang: every generated run is short
(t_end <= 20 s, at most 2e4 RK4 steps, DOP853 with a step floor), so each case is bounded.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import deploydyn as dd

_log = lambda lo, hi: st.floats(min_value=lo, max_value=hi).map(lambda e: 10.0**e)  # noqa: E731
_wild = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -1.0, 1e-300, 1e300, 1e-9]),
)


def _moments(draw):
    """Principal moments over 7 decades, mostly satisfying the triangle inequality."""
    a = draw(_log(-3, 4))
    b = a * draw(_log(-0.5, 0.5))
    c = abs(a - b) + (a + b - abs(a - b)) * draw(st.floats(0.0, 1.05))
    return [a, b, c]


@st.composite
def physical_changes(draw):
    """Scenario changes spanning many orders of magnitude, plus the occasional wild value."""
    ch = {
        "spacecraft.mass_kg": draw(_log(-2, 4)),
        "spacecraft.inertia_kgm2": _moments(draw),
        "antenna.tape_linear_density_kg_m": draw(_log(-4, 1)),
        "antenna.tape_thickness_m": draw(_log(-5, -1.5)),
        "antenna.ring_radius_m": draw(_log(-0.5, 2)),
        "antenna.drum_core_radius_m": draw(_log(-1.5, 0)),
        "antenna.drum_center_m": [draw(st.floats(-5, 5)) for _ in range(3)],
        "deployment.duration_s": (dur := draw(_log(-1, 2))),
        "deployment.ramp_s": dur * draw(st.floats(0.01, 0.55)),
        "deployment.ramp_shape": draw(st.sampled_from(["septic", "cycloidal"])),
        "initial.rate_rel_orbital_rad_s": [draw(st.floats(-2, 2)) for _ in range(3)],
        "initial.krylov_angles_deg": [draw(st.floats(-720, 720)) for _ in range(3)],
        "simulation.t_end_s": draw(st.floats(0.5, 20.0)),
        "simulation.output_step_s": draw(st.floats(0.05, 5.0)),
    }
    method = draw(st.sampled_from(["rk4", "dop853"]))
    ch["simulation.method"] = method
    if method == "rk4":
        ch["simulation.step_s"] = draw(st.sampled_from([1e-3, 1e-2, 0.05]))
    else:
        ch["simulation.rtol"] = draw(_log(-11, -4))
        ch["simulation.atol"] = draw(_log(-13, -6))
    if draw(st.booleans()):  # one wild value somewhere
        # (not the run length: a wild t_end_s would make a valid but long run)
        key = draw(st.sampled_from(sorted(k for k, v in ch.items() if isinstance(v, float) and k != "simulation.t_end_s")))
        ch[key] = draw(_wild)
    return ch


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(changes=physical_changes())
def test_generated_scenarios_run_or_are_refused_never_crash(changes):
    try:
        sc = dd.Scenario.paper().with_changes(changes)
    except dd.ConfigError as e:
        msg = str(e)
        assert msg and "\n" not in msg and e.key
        return
    try:
        res = dd.simulate(sc, warn=False)  # cut-off programmes are expected here; the summary keeps them
    except dd.ConfigError as e:  # limits (rows/steps) are checked at run time
        assert "\n" not in str(e)
        return
    assert res.status in ("ok", "inaccurate", "failed")
    n = len(res)
    if res.status == "failed":
        assert res.message and "\n" not in res.message
    else:
        assert n == math.ceil(sc.to_dict()["simulation"]["t_end_s"] / sc.to_dict()["simulation"]["output_step_s"] - 1e-9) + 1
        assert np.isfinite(res.data).all()
    assert res.data.shape == (n, len(res.columns)) and res.columns[:27] == list(dd.COLUMNS)


@settings(max_examples=60, deadline=None)
@given(
    json_text=st.one_of(
        st.text(max_size=40),
        st.sampled_from(['{"spacecraft": 1}', "[]", "null", '{"simulation": {"t_end_s": "x"}}']),
    )
)
def test_garbage_spec_json_never_panics_in_the_core(json_text):
    from deploydyn import _core

    try:
        _core.simulate(json_text)
    except ValueError as e:  # the core's refusal: one line
        assert "\n" not in str(e).strip()
    else:  # pragma: no cover - garbage is never a valid scenario
        raise AssertionError("garbage accepted")
