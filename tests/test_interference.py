"""Issue 20, section 4: a carrier with a size, and a body that swings into it is a warning.

`examples/panels_then_ring.toml` had its panels turn *into* the bus (+90 deg about +y maps +x to
-z). Its panels now hang against the side faces and open outwards; with `spacecraft.size_m`
given, the core warns, naming the body and the first output time, when a body's drawn shape
enters the box.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import deploydyn as dd

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.toml"))


def _is_scenario(p: Path) -> bool:
    text = p.read_text()
    return "[simulation]" in text and "[free]" not in text and "[vary]" not in text


@pytest.mark.parametrize("path", [p for p in EXAMPLES if _is_scenario(p)], ids=lambda p: p.name)
def test_no_shipped_example_enters_its_carrier(path: Path) -> None:
    sc = dd.Scenario.from_toml(path)
    assert not [w for w in sc.warnings if "carrier's box" in w], sc.warnings


def test_the_panels_open_outwards_with_their_centre_at_the_panel_centre() -> None:
    sc = dd.Scenario.from_toml(ROOT / "examples" / "panels_then_ring.toml")
    size = np.array(sc.to_dict()["spacecraft"]["size_m"])
    for body in sc.to_dict()["bodies"][:2]:
        hp, cm = np.array(body["hinge_point_m"]), np.array(body["cm_m"])
        e = np.array(body["hinge_axis"], dtype=float)
        across = body["size_m"][1]
        # the centre of mass is the panel's centre: half the panel's width from the hinge line
        assert np.linalg.norm(cm - hp) == pytest.approx(across / 2, abs=1e-12)
        # Rodrigues' rotation by the programme's full angle
        th = math.radians(body["angle_deg"])
        k = np.array([[0, -e[2], e[1]], [e[2], 0, -e[0]], [-e[1], e[0], 0]])
        r = np.eye(3) + math.sin(th) * k + (1 - math.cos(th)) * (k @ k)
        deployed = hp + r @ (cm - hp)
        # deployed outwards, beyond the side face, in the plane of the top face
        assert abs(deployed[0]) > size[0] / 2 + across / 2 - 1e-9
        assert deployed[2] == pytest.approx(size[2] / 2, abs=2e-3)
        # the stowed panel is outside the box too (against the side face)
        assert abs(cm[0]) > size[0] / 2


def test_a_panel_turning_into_the_carrier_warns_with_the_body_and_the_time() -> None:
    sc = dd.Scenario.from_toml(ROOT / "examples" / "panels_then_ring.toml")
    bad = sc.with_changes({"bodies.panel_px.hinge_axis": [0.0, 1.0, 0.0]})  # the old, inward turn
    warns = [w for w in bad.warnings if "carrier's box" in w]
    assert len(warns) == 1 and warns[0].startswith("bodies.panel_px: its drawn shape enters the carrier's box"), warns
    t_warn = float(warns[0].split(" at t = ")[1].split(" s")[0])
    # Independently: the panel's far edge (0.3 m from the hinge at x = 0.415 m) crosses the face
    # x = 0.4045 m when 0.3 sin(angle) > 0.415 - 0.4045 - 1e-6; the first output row past it.
    need_deg = math.degrees(math.asin((0.415 - 0.809 / 2 + 1e-6) / 0.3))
    with pytest.warns(dd.DeploydynWarning) as seen:
        res = dd.simulate(bad.with_changes({"simulation.t_end_s": 40.0, "simulation.step_s": 0.01}))
    assert any("carrier's box" in str(w.message) for w in seen)
    ang = res["panel_px_angle_deg"]
    first = float(res.t[np.argmax(ang > need_deg)])
    assert t_warn == pytest.approx(first, abs=1e-9), (t_warn, first, need_deg)
    # the warning reaches the run's summary
    assert any("carrier's box" in w for w in res.summary["warnings"])


def test_a_size_is_checked() -> None:
    sc = dd.Scenario.from_toml(ROOT / "examples" / "panels_then_ring.toml")
    with pytest.raises(dd.ConfigError, match=r"spacecraft.size_m\[1\]: -1.0 is not a box edge; allowed"):
        sc.with_changes({"spacecraft.size_m": [0.8, -1.0, 0.4]})


def test_the_report_draws_the_given_carrier_box() -> None:
    from deploydyn.plots import report

    sc = dd.Scenario.from_toml(ROOT / "examples" / "panels_then_ring.toml")
    res = dd.simulate(sc.with_changes({"simulation.step_s": 0.01, "simulation.output_step_s": 2.0}))
    geo = report.spacecraft_geometry(res)
    np.testing.assert_array_equal(geo["box_dims"], [0.809, 0.809, 0.467])
    # without a size: the uniform box with the carrier's moments (55/12 (b² + c²) = 4, ...)
    plain = dd.simulate(dd.Scenario.paper().with_changes({"simulation.t_end_s": 2.0}), warn=False)
    a, b, c = report.spacecraft_geometry(plain)["box_dims"]
    np.testing.assert_allclose([55 * (b * b + c * c) / 12, 55 * (a * a + c * c) / 12, 55 * (a * a + b * b) / 12], [4, 4, 6])
