"""The report with carried bodies (no browser): every body drawn from the run's own columns (no
call into the core), the view opening at the end of the deployment, the libration figure and the
gravity-gradient numbers, the bodies/warnings table, and a result without rows.

Small, fast variants of the examples: DOP853 rtol 1e-8, coarse output, short runs.
"""

from __future__ import annotations

import base64
import math
from pathlib import Path
from typing import Any

import deploydyn as dd
import numpy as np
import pytest
from deploydyn import _core
from deploydyn.plots import report
from drawn import ring_geometry
from deploydyn.results import Result

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
FASTER = {"simulation.method": "dop853", "simulation.rtol": 1e-8, "simulation.atol": 1e-12}

SLIDE_TOML = """
[spacecraft]
name = "SLIDER"
mass_kg = 30.0
inertia_kgm2 = [2.0, 2.5, 3.0]

[[bodies]]
name = "tray"
kind = "slide"
mass_kg = 1.5
inertia_kgm2 = [0.01, 0.01, 0.01]
cm_m = [0.2, 0.0, 0.1]
direction = [1.0, 0.0, 0.0]
distance_m = 0.6
size_m = [0.3, 0.2]

[bodies.law]
start_s = 5.0
duration_s = 20.0
ramp_s = 5.0

[simulation]
t_end_s = 40.0
method = "dop853"
rtol = 1e-8
output_step_s = 0.5
"""


def _boom_winding_radius(b: dict[str, Any], paid_out_m: float) -> float:
    """Outer winding radius r_L of a boom's drum with ``paid_out_m`` of its tape out, from the
    Archimedean spiral alone (independent of the core): rho = kappa phi, kappa = thickness/(2 pi),
    arc length F(phi) = (kappa/2)(phi sqrt(1 + phi^2) + asinh phi); the tape of length L wound from
    phi_B = r0/kappa ends at phi_A, F(phi_A) - F(phi_B) = L; with s paid out its outer end is at
    phi_e, F(phi_e) = F(phi_A) - s, and r_L = kappa phi_e."""
    from scipy.optimize import brentq

    kappa = b["tape_thickness_m"] / (2 * math.pi)
    big_l = b["length_m"]

    def f(phi: float) -> float:
        return 0.5 * kappa * (phi * math.sqrt(1 + phi * phi) + math.asinh(phi))

    phi_b = b["drum_core_radius_m"] / kappa
    phi_a = brentq(lambda p: f(p) - f(phi_b) - big_l, phi_b, phi_b + big_l / kappa, xtol=1e-14, rtol=1e-15)
    if paid_out_m >= big_l:
        return kappa * phi_b
    phi_e = brentq(lambda p: f(p) - (f(phi_a) - paid_out_m), phi_b, phi_a, xtol=1e-14, rtol=1e-15)
    return kappa * phi_e




def _run(name: str, **changes: Any) -> dd.Result:
    sc = dd.Scenario.from_toml(EXAMPLES / f"{name}.toml").with_changes({**FASTER, **changes})
    res = dd.simulate(sc)
    assert res.status in ("ok", "inaccurate"), res.message
    return res


@pytest.fixture(scope="module")
def panels() -> dd.Result:
    """panels_then_ring with drawing sizes for the two panels."""
    return _run(
        "panels_then_ring",
        **{
            "simulation.output_step_s": 1.0,
            "bodies.panel_px.size_m": [0.4, 0.5],
            "bodies.panel_mx.size_m": [0.4, 0.5],
        },
    )


@pytest.fixture(scope="module")
def boom() -> dd.Result:
    return _run("gg_boom", **{"simulation.output_step_s": 1.0})


@pytest.fixture(scope="module")
def boom_gg() -> dd.Result:
    """gg_boom_capture over two orbits."""
    return _run("gg_boom_capture", **{"simulation.t_end_s": 11640.0})


@pytest.fixture(scope="module")
def slide() -> dd.Result:
    res = dd.simulate(dd.Scenario.from_toml_str(SLIDE_TOML))
    assert res.status == "ok", res.message
    return res


def _decode(spec: dict[str, str]) -> np.ndarray:
    return np.frombuffer(base64.b64decode(spec["bdata"]), dtype=np.dtype(spec["dtype"]).newbyteorder("<"))


def _points(trace: dict[str, Any]) -> np.ndarray:
    return np.stack([_decode(trace[c]) for c in "xyz"], axis=1).astype(float)


def _trace_index(fig: dict[str, Any], scene: str, contains: str) -> int:
    for i, t in enumerate(fig["data"]):
        if t.get("scene") == scene and contains in str(t.get("name")):
            return i
    raise AssertionError(f"no trace named like {contains!r} in {scene}: {[t.get('name') for t in fig['data']]}")


def _in_body_axes(fig: dict[str, Any], geo: dict[str, Any], k: int, i_trace: int) -> np.ndarray:
    """Points of trace i (close-up scene: origin C1, O axes) of frame k back in B axes."""
    return _points(fig["frames"][k]["data"][i_trace]) @ geo["R"][k]


def _rot(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = axis / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


@pytest.fixture()
def no_mass_props(monkeypatch: pytest.MonkeyPatch) -> None:
    def refuse(*args: Any, **kwargs: Any) -> None:
        raise AssertionError("the report called _core.mass_props")

    monkeypatch.setattr(_core, "mass_props", refuse)


# --------------------------------------------------------------------------------------------
def test_report_builds_without_calling_mass_props(no_mass_props: None, panels: dd.Result, boom_gg: dd.Result) -> None:
    paper = dd.simulate(dd.Scenario.paper().with_changes({**FASTER, "simulation.output_step_s": 1.0}))
    for res in (panels, boom_gg, paper):
        html = report.report_html(res)
        assert 'id="view3d"' in html


def test_panels_and_ring_are_drawn(panels: dd.Result) -> None:
    html = report.report_html(panels)
    for name in ("panel_px (hinged panel)", "panel_mx (hinged panel)", "antenna ring (deployed tape)",
                 "antenna drum"):  # fmt: skip
        assert name in html, name
    fig = report._view3d(panels)
    geo = report.spacecraft_geometry(panels)
    last = len(geo["rows"]) - 1
    sc = panels.scenario.to_dict()
    for body in sc["bodies"][:2]:
        i = _trace_index(fig, "scene2", f"{body['name']} (hinged panel)")
        corners = _in_body_axes(fig, geo, last, i)
        hp, cm = np.asarray(body["hinge_point_m"]), np.asarray(body["cm_m"])
        expect = hp + _rot(np.asarray(body["hinge_axis"], float), math.radians(body["angle_deg"])) @ (cm - hp)
        np.testing.assert_allclose(corners.mean(axis=0), expect, atol=1e-5)  # the panel centre turned by 90 deg
        w, h = body["size_m"]
        edges = sorted(np.linalg.norm(np.roll(corners, -1, axis=0) - corners, axis=1))
        np.testing.assert_allclose(edges, sorted([w, w, h, h]), atol=1e-5)
        # the panel plane holds the hinge axis
        normal = np.cross(corners[1] - corners[0], corners[3] - corners[0])
        assert abs(np.dot(normal, body["hinge_axis"])) < 1e-5
    # the ring: radius and drum from the antenna_* columns
    i_ring = _trace_index(fig, "scene2", "antenna ring")
    ring = _in_body_axes(fig, geo, last, i_ring)
    radius = np.linalg.norm(ring - ring[:-1].mean(axis=0), axis=1)
    np.testing.assert_allclose(radius, panels["antenna_rk_m"][geo["rows"][last]], rtol=2e-3)
    ring_geo = ring_geometry(geo)
    np.testing.assert_allclose(ring_geo["r_L"], panels["antenna_rL_m"][geo["rows"]], rtol=1e-12)
    np.testing.assert_allclose(ring_geo["r_k"], panels["antenna_rk_m"][geo["rows"]], rtol=1e-12)
    assert ring_geo["r_L_spread"].max() < 1e-12  # the drum is a true cylinder
    # the whole-spacecraft scene is centred on C (the rC columns)
    np.testing.assert_allclose(geo["r_c"][-1], [panels[c][-1] for c in ("rCx_m", "rCy_m", "rCz_m")])


def test_boom_and_tip_are_drawn(boom: dd.Result) -> None:
    html = report.report_html(boom)
    assert "boom (boom)" in html and "boom tip mass" in html
    fig = report._view3d(boom)
    geo = report.spacecraft_geometry(boom)
    b = boom.scenario.to_dict()["bodies"][0]
    d_c, a, d = (np.asarray(b[k], float) for k in ("drum_center_m", "drum_axis", "boom_direction"))
    a, d = a / np.linalg.norm(a), d / np.linalg.norm(d)
    i_boom = _trace_index(fig, "scene2", "boom (boom)")
    i_tip = _trace_index(fig, "scene2", "tip mass")
    for k in (0, len(geo["rows"]) // 2, len(geo["rows"]) - 1):
        length = boom["boom_length_m"][geo["rows"][k]]
        # the tape leaves the drum at its current outer winding radius: A = D + r_L (d x a)
        root = d_c + _boom_winding_radius(b, length) * np.cross(d, a)
        line = _in_body_axes(fig, geo, k, i_boom)
        np.testing.assert_allclose(line, [root, root + length * d], atol=1e-5)
        np.testing.assert_allclose(_in_body_axes(fig, geo, k, i_tip)[0], root + length * d, atol=1e-5)
    assert abs(boom["boom_length_m"][-1] - 6.0) < 1e-9


def test_slide_box_moves_along_its_direction(slide: dd.Result) -> None:
    fig = report._view3d(slide)
    geo = report.spacecraft_geometry(slide)
    i = _trace_index(fig, "scene2", "tray (slide)")
    first = _in_body_axes(fig, geo, 0, i)
    last = _in_body_axes(fig, geo, len(geo["rows"]) - 1, i)
    np.testing.assert_allclose(first.mean(axis=0), [0.2, 0.0, 0.1], atol=1e-5)
    np.testing.assert_allclose(last.mean(axis=0), [0.8, 0.0, 0.1], atol=1e-5)
    extent = last.max(axis=0) - last.min(axis=0)
    np.testing.assert_allclose(extent, [0.3, 0.2, 0.2], atol=1e-5)


def test_table_body_is_a_marker_at_its_centre_of_mass() -> None:
    res = _run("table_truss", **{"simulation.method": "rk4", "simulation.step_s": 0.05, "simulation.output_step_s": 2.0})
    fig = report._view3d(res)
    geo = report.spacecraft_geometry(res)
    i = _trace_index(fig, "scene2", "truss (table body")
    # the truss (1 kg/m) pushed out along +x from P0 = (0.3, 0.05, 0.2): S/m moves out along x
    p0 = _in_body_axes(fig, geo, 0, i)[0]
    p1 = _in_body_axes(fig, geo, len(geo["rows"]) - 1, i)[0]
    assert p1[0] > p0[0] + 1.0
    np.testing.assert_allclose(p1[1:], p0[1:], atol=1e-4)
    assert not geo["notes"]


def test_a_table_body_without_its_file_is_noted() -> None:
    res = _run("table_truss", **{"simulation.method": "rk4", "simulation.step_s": 0.1, "simulation.t_end_s": 4.0})
    sc = res.scenario.to_dict()
    sc["bodies"][0]["file"] = "/nonexistent/table_truss.csv"

    class _Sc:
        def to_dict(self) -> dict[str, Any]:
            return sc

    moved = Result(res.columns, res.data, res.summary, _Sc())  # type: ignore[arg-type]
    geo = report.spacecraft_geometry(moved)
    assert geo["notes"] and "truss" in geo["notes"][0]
    assert "Not drawn: truss" in report.report_html(moved)


def test_view_opens_at_the_end_of_the_deployment(panels: dd.Result, boom_gg: dd.Result) -> None:
    for res in (panels, boom_gg):
        fig = report._view3d(res)
        geo = report.spacecraft_geometry(res)
        k = fig["layout"]["sliders"][0]["active"]
        end = max(b["end_s"] for b in res.summary["bodies"].values())
        assert geo["t"][k] >= end and (k == 0 or geo["t"][k - 1] < end)
        assert 0 < k < len(geo["rows"]) - 1  # frames spread over the whole run, not the deployment only
        # the initial data is that frame's
        for a, b in zip(fig["data"], fig["frames"][k]["data"], strict=True):
            assert a["x"] == b["x"]
        name = res.scenario.to_dict()["spacecraft"]["name"]
        assert name in fig["layout"]["annotations"][0]["text"]
        assert name in report.report_html(res).split("</title>")[0]


def test_gravity_gradient_numbers_and_libration_figure(boom_gg: dd.Result, boom: dd.Result) -> None:
    html = report.report_html(boom_gg)
    s = boom_gg.summary
    assert 'id="fig10"' in html and "Figure 10" in html
    assert "Jacobi integral" in html and "gravity gradient (N m)" in html
    assert f"<b>{s['libration']['state']}</b>" in html
    labels = [label for label, _ in report.headline_numbers(boom_gg)]
    assert any("libration" in x for x in labels) and any("Jacobi" in x for x in labels)
    _heading, fig = report._libration_figure(boom_gg)
    x = np.asarray(fig.data[0].x, dtype=float)
    w_o = math.sqrt(3.986004418e14 / (6378137.0 + 600000.0) ** 3)
    assert abs(x[-1] - boom_gg.t[-1] * w_o / (2 * math.pi)) < 1e-9 and 1.9 < x[-1] < 2.1
    assert len(fig.layout.shapes) == 2  # the two capture bands
    # one palette: the report's bands are the PNG's (captured green, inverted red)
    from deploydyn.plots import figures

    assert [(sh.fillcolor, sh.opacity) for sh in fig.layout.shapes] == [
        figures.LIBRATION_BANDS["captured"], figures.LIBRATION_BANDS["inverted"]]
    import matplotlib.colors as mcolors

    png = figures.fig_libration(boom_gg)
    spans = list(png.axes[0].patches)
    assert [mcolors.to_hex(p.get_facecolor()[:3]) for p in spans] == ["#2ca02c", "#d62728"]
    # gravity gradient off: no figure 10, no libration numbers
    off = report.report_html(boom)
    assert 'id="fig10"' not in off and "Jacobi integral" not in off


def test_bodies_and_warnings_table(panels: dd.Result) -> None:
    html = report.report_html(panels)
    section = html.split("Carried bodies and warnings</h2>")[1].split("<h2>")[0]
    for name, kind in (("panel_px", "hinge"), ("panel_mx", "hinge"), ("antenna", "ring")):
        assert f"<td><code>{name}</code></td><td>{kind}</td>" in section
    assert "peak |K<sub>r</sub>|" in section and "deployment complete" in section
    assert "<code>angle_deg</code>" in section and "<code>psi_rad</code>" in section
    assert "No warnings." in section
    # a cut-off deployment: the core's warning and "no" in the table
    with pytest.warns(dd.DeploydynWarning):
        cut = _run("panels_then_ring", **{"simulation.t_end_s": 100.0, "simulation.output_step_s": 1.0})
    assert cut.summary["warnings"]
    html = report.report_html(cut)
    section = html.split("Carried bodies and warnings</h2>")[1]
    assert "<h3>Warnings</h3>" in section and "<td><b>no</b></td>" in section


def test_zero_row_result_builds_a_report(tmp_path: Path, boom_gg: dd.Result, no_mass_props: None) -> None:
    summary = dict(boom_gg.summary, status="failed", message="the run failed at t = 0")
    empty = Result(boom_gg.columns, np.zeros((0, len(boom_gg.columns))), summary, boom_gg.scenario)
    path = tmp_path / report.REPORT_NAME
    report.write_report(empty, path)
    text = path.read_text(encoding="utf-8")
    assert "no rows" in text and "the run failed at t = 0" in text
    assert "window.deploydynPlots = 0" in text
    assert "Carried bodies and warnings" in text and "<h2>Scenario</h2>" in text
    # also with a bare summary (no bodies block, no scenario)
    bare = Result(dd.COLUMNS, np.zeros((0, len(dd.COLUMNS))), {"status": "failed"}, None)
    assert "no rows" in report.report_html(bare)


def test_the_drawing_code_knows_no_kind() -> None:
    """The report, the figures and the summary table draw what the core's sketch returns: no
    kind name appears as a string in their code (a new kind needs no change here)."""
    import ast

    from deploydyn import _core

    kinds = set(_core.KIND_TITLES)
    assert kinds == {"ring", "boom", "hinge", "slide", "table"}
    plots_dir = Path(report.__file__).parent
    for path in sorted(plots_dir.glob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        literals = {n.value for n in ast.walk(tree) if isinstance(n, ast.Constant) and isinstance(n.value, str)}
        assert not literals & kinds, (path.name, literals & kinds)


def test_the_scenario_table_of_a_multi_body_run_is_readable(panels: dd.Result, boom: dd.Result, boom_gg: dd.Result) -> None:
    """Issue 20, section 3: the report's scenario table renders each carried body as its own
    block of keys (law keys as ``law.<key>``, units and meanings from the schema), never a
    Python repr, and says "rigid body" only for a run that carries nothing; the two peak |K_r|
    figures name their point (all bodies about C; each body about C1)."""
    html_boom = report.report_html(boom)
    table = html_boom.split('<table class="scenario">')[1].split("</table>")[0]
    assert "rigid body with fixed geometry" not in table
    assert "[[bodies]] boom (boom)" in table
    assert "<code>law.duration_s</code>" in table and "<code>tip_mass_kg</code>" in table
    assert "True" not in table and "{'" not in table
    assert "peak |K<sub>r</sub>| of all bodies, about C" in html_boom
    assert "peak |K<sub>r</sub>| about C1" in html_boom
    rigid = dd.simulate(dd.Scenario.paper().with_changes({**FASTER, "antenna": None, "simulation.t_end_s": 20.0}))
    assert "[antenna] — none: rigid body with fixed geometry" in report.report_html(rigid)
    assert "[[bodies]] panel_px (hinge)" in report.report_html(panels)
    gg_table = report.report_html(boom_gg).split('<table class="scenario">')[1].split("</table>")[0]
    assert "True" not in gg_table and "<td class=num>true</td>" in gg_table


# ---------------------------------------------------------------------------------------------
# Animation frames: dense during the deployments, the caption's times (issue 20, section 3)
# ---------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def boom_gg_fine() -> dd.Result:
    """gg_boom_capture over two orbits with a 1 s output step (11 641 rows; boom out 10-130 s)."""
    return _run("gg_boom_capture", **{"simulation.t_end_s": 11640.0, "simulation.output_step_s": 1.0})


def _caption(res: dd.Result) -> str:
    text = report.report_html(res)
    a = text.index(f"{report.N_FRAMES} frames")
    return text[a : text.index("▶ Play animates", a)].strip()


def test_frames_are_dense_during_the_deployment_and_the_caption_gives_its_times(boom_gg_fine: dd.Result) -> None:
    res = boom_gg_fine
    geo = report.spacecraft_geometry(res)
    t, rows = geo["t"], geo["rows"]
    assert len(rows) == report.N_FRAMES and rows[0] == 0 and rows[-1] == len(res) - 1
    np.testing.assert_array_equal(t, res.t[rows])  # output rows, not interpolated times
    during = np.count_nonzero((t >= 10.0) & (t <= 130.0))
    assert during >= math.ceil(report.DENSE_SHARE * report.N_FRAMES) == 73
    inside = t[(t >= 10.0) & (t <= 130.0)]
    assert inside[0] == 10.0 and inside[-1] == 130.0 and np.diff(inside).max() <= 2.0
    after = t[t > 130.0]
    assert len(after) == report.N_FRAMES - during - 1  # the rest (and t = 0 before the start)
    assert np.diff(after).max() <= 1.2 * (11640.0 - 130.0) / len(after)  # spread evenly
    cap = _caption(res)
    assert cap.startswith(f"{report.N_FRAMES} frames: {during} during the deployment (boom 10–130 s), "
                          f"{report.N_FRAMES - during} over the rest of the run.")  # fmt: skip
    assert cap.endswith("The view opens at t = 130 s, the end of the deployment.")
    assert t[geo["open"]] == 130.0


def test_a_coarse_output_step_says_the_deployment_has_few_rows(boom_gg: dd.Result) -> None:
    """The shipped 60 s output step: 10-130 s holds the rows at 60 and 120 s only; both are
    frames, and the caption says so instead of claiming the deployment ended at a later frame."""
    geo = report.spacecraft_geometry(boom_gg)
    assert {60.0, 120.0} <= set(geo["t"].tolist()) and len(geo["rows"]) == report.N_FRAMES
    cap = _caption(boom_gg)
    assert "2 during the deployment (boom 10–130 s)" in cap
    assert "The deployment spans only 2 output rows (output_step_s = 60 s), all of them frames" in cap
    assert cap.endswith("The view opens at t = 180 s, the first frame after the end of the deployment (t = 130 s).")


def test_every_deployment_gets_its_frames(panels: dd.Result) -> None:
    """Two panels out at 10-30 s, the ring at 60-360 s of a 400 s run (1 s rows): the short
    panel deployment gets a fair share, not 20/320 of it."""
    geo = report.spacecraft_geometry(panels)
    t = geo["t"]
    assert len(t) == report.N_FRAMES
    in_panels = np.count_nonzero((t >= 10.0) & (t <= 30.0))
    in_ring = np.count_nonzero((t >= 60.0) & (t <= 360.0))
    assert in_panels == 21  # every row of 10-30 s: fewer rows than its share, the rest go to the ring
    assert in_ring >= 60 and in_panels + in_ring >= math.ceil(report.DENSE_SHARE * report.N_FRAMES)
    assert np.count_nonzero((t > 30.0) & (t < 60.0)) >= 1 and np.count_nonzero(t > 360.0) >= 1
    cap = _caption(panels)
    assert f"{in_panels + in_ring} during the deployment (panel_mx 10–30 s, panel_px 10–30 s, antenna 60–360 s)" in cap
    assert cap.endswith("The view opens at t = 360 s, the end of the deployment.")


def test_a_run_that_deploys_throughout_keeps_evenly_spread_frames() -> None:
    fast = dd.simulate(dd.Scenario.paper().with_changes({**FASTER, "simulation.t_end_s": 300.0, "simulation.output_step_s": 0.5}))
    rows = report.frame_rows(fast)
    np.testing.assert_array_equal(rows, np.unique(np.round(np.linspace(0, len(fast) - 1, report.N_FRAMES)).astype(int)))
    rigid = dd.simulate(dd.Scenario.paper().with_changes({**FASTER, "antenna": None, "simulation.output_step_s": 0.5}))
    np.testing.assert_array_equal(report.frame_rows(rigid), rows)
    assert "121 frames spread evenly over the run." in report.report_html(rigid)


# ---------------------------------------------------------------------------------------------
# A body drawn as a marker (a table body): its centre-of-mass track and inertia ellipsoid
# (issue 20, section 3)
# ---------------------------------------------------------------------------------------------
def _rotation(seed: int) -> np.ndarray:
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def test_inertia_ellipsoid_inverts_a_known_ellipsoids_inertia() -> None:
    m, semi = 3.0, np.array([1.2, 0.5, 0.2])
    # the uniform solid ellipsoid's inertia, checked here against a cloud of points inside it
    # (independent of the closed form I_1 = m (a_2^2 + a_3^2) / 5)
    rng = np.random.default_rng(1)
    p = rng.uniform(-1.0, 1.0, size=(400_000, 3))
    p = p[(p**2).sum(axis=1) <= 1.0] * semi
    cloud = m * (np.mean((p**2).sum(axis=1)) * np.eye(3) - (p.T @ p) / len(p))
    closed = m / 5.0 * np.diag([semi[1] ** 2 + semi[2] ** 2, semi[0] ** 2 + semi[2] ** 2, semi[0] ** 2 + semi[1] ** 2])
    np.testing.assert_allclose(cloud, closed, atol=0.01 * closed.max())
    rot = _rotation(7)
    got = report.inertia_ellipsoid(m, rot @ closed @ rot.T)
    assert got is not None
    s, axes = got
    np.testing.assert_allclose(np.sort(s), np.sort(semi), rtol=1e-12)
    # the same ellipsoid: its shape matrix A diag(s^2) A^T is R diag(semi^2) R^T
    np.testing.assert_allclose(axes @ np.diag(s**2) @ axes.T, rot @ np.diag(semi**2) @ rot.T, atol=1e-12)
    # a thin rod (no axial moment): a zero semi-axis and sqrt(5/12) L along it
    rod = report.inertia_ellipsoid(5.0, np.diag([0.0, 5.0 * 25.0 / 12.0, 5.0 * 25.0 / 12.0]))
    assert rod is not None
    np.testing.assert_allclose(np.sort(rod[0]), [0.0, 0.0, math.sqrt(5.0 / 12.0) * 5.0], atol=1e-12)
    # no solid has these: a moment above the sum of the others, a negative moment
    assert report.inertia_ellipsoid(1.0, np.diag([1.0, 0.2, 0.3])) is None
    assert report.inertia_ellipsoid(1.0, np.diag([-0.1, 0.2, 0.3])) is None


@pytest.fixture(scope="module")
def truss() -> dd.Result:
    return _run("table_truss", **{"simulation.method": "rk4", "simulation.step_s": 0.05, "simulation.output_step_s": 2.0})


def test_a_table_body_draws_its_track_and_inertia_ellipsoid(truss: dd.Result) -> None:
    """The 5 m truss (1 kg/m, out along +x from P0 = (0.3, 0.05, 0.2) m over 0-200 s): its centre
    of mass S/m over the run, and once out the ellipsoid of a 5 kg, 5 m thin rod."""
    geo = report.spacecraft_geometry(truss)
    assert not geo["notes"]
    parts = {p["name"]: p for p in geo["parts"] if p["body"] == "truss"}
    track = parts["truss centre-of-mass track S/m"]["pts"]
    ell = parts["truss inertia-equivalent ellipsoid"]["pts"]
    marker = parts["truss (table body, centre of mass S/m)"]["pts"]
    n = len(geo["t"])
    assert track.shape == (n, n, 3) and ell.shape[0] == n
    np.testing.assert_allclose(track[0], marker[:, 0, :], atol=1e-12)  # the track: S/m at every frame time
    np.testing.assert_array_equal(track[0], track[-1])  # the whole run in every frame
    np.testing.assert_allclose(track[0][0], [0.3, 0.05, 0.2], atol=1e-9)  # in the canister at t = 0
    k = int(np.nonzero(geo["t"] >= 200.0)[0][0])
    np.testing.assert_allclose(track[0][k], [2.8, 0.05, 0.2], atol=1e-6)  # P0 + L/2 e once out
    # at the end: a rod of 5 kg and 5 m along x, semi-axis sqrt(5/12) L; its width the drawing floor
    last = ell[-1]
    extent = last.max(axis=0) - last.min(axis=0)
    a = math.sqrt(5.0 / 12.0) * 5.0
    np.testing.assert_allclose(extent, [2 * a, 2 * report.ELLIPSOID_FLOOR * a, 2 * report.ELLIPSOID_FLOOR * a], rtol=1e-6)
    np.testing.assert_allclose(last.mean(axis=0), [2.8, 0.05, 0.2], atol=1e-6)
    np.testing.assert_allclose(ell[0], np.broadcast_to([0.3, 0.05, 0.2], ell[0].shape), atol=1e-9)  # a point at t = 0
    fig = report._view3d(truss)
    assert _trace_index(fig, "scene", "truss inertia-equivalent ellipsoid") >= 0
    assert _trace_index(fig, "scene", "truss centre-of-mass track") >= 0
    assert "inertia-equivalent ellipsoid" in report.report_html(truss)


def test_a_table_body_without_a_solids_inertia_gets_its_track_only(tmp_path: Path) -> None:
    """1 kg with S = (1, 0, 0) kg m but Θ^C1 = 0.01 E: about its own centre of mass (1 m out) the
    inertia is 0.01 - 1 < 0 across x. The core accepts it (carrier + table is positive definite);
    the report draws the track and says why there is no ellipsoid."""
    cols = "t_s,Sx_kgm,Sy_kgm,Sz_kgm,Jxx_kgm2,Jyy_kgm2,Jzz_kgm2,Jxy_kgm2,Jxz_kgm2,Jyz_kgm2,Krx_kgm2_s,Kry_kgm2_s,Krz_kgm2_s"
    rows = [f"{t},1.0,0,0,0.01,0.01,0.01,0,0,0,0,0,0" for t in (0.0, 5.0, 10.0)]
    (tmp_path / "odd.csv").write_text(cols + "\n" + "\n".join(rows) + "\n")
    (tmp_path / "s.toml").write_text(
        '[spacecraft]\nmass_kg = 20.0\ninertia_kgm2 = [2.0, 2.0, 2.0]\n[[bodies]]\nname = "odd"\nkind = "table"\n'
        'mass_kg = 1.0\nfile = "odd.csv"\n[simulation]\nt_end_s = 10.0\nmethod = "dop853"\noutput_step_s = 1.0\n'
    )
    res = dd.simulate(dd.Scenario.from_toml(tmp_path / "s.toml"))
    assert res.status == "ok", res.message
    geo = report.spacecraft_geometry(res)
    names = [p["name"] for p in geo["parts"]]
    assert "odd centre-of-mass track S/m" in names and not any("ellipsoid" in x for x in names)
    assert len(geo["notes"]) == 1 and geo["notes"][0].startswith("odd's inertia ellipsoid: ")
    assert geo["notes"][0].endswith("at t = 0 s; only its centre-of-mass track is drawn")
    assert "only its centre-of-mass track is drawn" in report.report_html(res)
