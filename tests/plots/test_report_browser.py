"""The HTML report in a real browser: headless Debian chromium driven by Playwright.

The page is loaded from disk (file://). Required: zero console errors, zero network requests (only
file:// and data: URLs), a 3D view that draws the spacecraft (pixels that disappear when its
traces are hidden), a time slider that changes the picture, and working Play/Pause.

Chromium comes from Debian (``/usr/bin/chromium``, Playwright's own browser download does not
work here); when it is missing, ``tools/install_chromium.sh`` installs it with apt-get. The tests
skip only when chromium is absent *and* cannot be installed.

``docs/report.png`` (the README screenshot) is written when it is missing or when
``DEPLOYDYN_UPDATE_SCREENSHOT=1``.
"""

from __future__ import annotations

import io
import os
import shutil
import subprocess
from collections.abc import Iterator
from html.parser import HTMLParser
from pathlib import Path
from typing import Any

import deploydyn as dd
import numpy as np
import pytest
from deploydyn.plots import report
from drawn import ring_geometry

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = "/usr/bin/chromium"
INSTALLER = ROOT / "tools" / "install_chromium.sh"
SCREENSHOT = ROOT / "docs" / "report.png"
LAUNCH_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
]
VIEWPORT = {"width": 1400, "height": 1100}
READY_TIMEOUT_MS = 120_000




# --------------------------------------------------------------------------------------------
# Fixtures
# --------------------------------------------------------------------------------------------
@pytest.fixture(scope="session")
def chromium() -> str:
    """Path of Debian's chromium, installed with tools/install_chromium.sh when missing."""
    if not os.access(CHROMIUM, os.X_OK):
        try:
            proc = subprocess.run(
                ["bash", str(INSTALLER)], capture_output=True, text=True, timeout=900, stdin=subprocess.DEVNULL
            )
        except (OSError, subprocess.TimeoutExpired) as e:
            pytest.skip(f"{CHROMIUM} is missing and tools/install_chromium.sh could not run: {e}")
        if not os.access(CHROMIUM, os.X_OK):
            why = " ".join((proc.stderr or proc.stdout or "no output").split())[-400:]
            pytest.skip(f"{CHROMIUM} is missing and could not be installed (install_chromium.sh: {why})")
    return CHROMIUM


@pytest.fixture(scope="module")
def browser(chromium: str) -> Iterator[Any]:
    from playwright.sync_api import sync_playwright  # the test requirement `playwright`

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium, args=LAUNCH_ARGS, headless=True)
        try:
            yield b
        finally:
            b.close()


@pytest.fixture(scope="module")
def paper_dop853() -> dd.Result:
    res = dd.simulate(dd.Scenario.paper().with_changes({"simulation.method": "dop853"}))
    assert res.status == "ok"
    return res


@pytest.fixture(scope="module")
def report_file(paper_dop853: dd.Result, tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("report") / report.REPORT_NAME
    report.write_report(paper_dop853, path, wall_s=1.25)
    return path


@pytest.fixture(scope="module")
def rigid_report_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    sc = dd.Scenario.paper().with_changes(
        {
            "antenna": None,
            "simulation.method": "dop853",
            "simulation.t_end_s": 60.0,
            "initial.rate_rel_orbital_rad_s": [0.02, 0.05, -0.03],
        }
    )
    path = tmp_path_factory.mktemp("rigid") / report.REPORT_NAME
    report.write_report(dd.simulate(sc), path)
    return path


class Page:
    """A loaded report page with the console errors and the requests it produced."""

    def __init__(self, browser: Any, path: Path) -> None:
        self.errors: list[str] = []
        self.requests: list[str] = []
        self.page = browser.new_page(viewport=VIEWPORT)
        self.page.on("console", self._console)
        self.page.on("pageerror", lambda e: self.errors.append(f"page error: {e}"))
        self.page.on("requestfailed", lambda r: self.errors.append(f"request failed: {r.url[:120]}"))
        self.page.on("request", lambda r: self.requests.append(r.url))
        self.page.goto(path.as_uri(), wait_until="load")
        self.page.wait_for_function(
            "window.deploydynPlots > 0 && window.deploydynReady >= window.deploydynPlots", timeout=READY_TIMEOUT_MS
        )
        self.settle()

    def _console(self, msg: Any) -> None:
        if msg.type == "error":
            self.errors.append(f"console.error: {msg.text}")

    def settle(self) -> None:
        """Let WebGL paint: two animation frames and a short pause."""
        self.page.evaluate("new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
        self.page.wait_for_timeout(300)

    def view(self) -> np.ndarray:
        """RGB pixels of the 3D view (screenshot of its div)."""
        png = self.page.locator(f"#{report.VIEW3D_ID}").screenshot()
        return _decode_png(png)

    def animate_to(self, frame: str) -> None:
        self.page.evaluate(
            """([id, f]) => Plotly.animate(id, [f], {mode: 'immediate', frame: {duration: 0, redraw: true},
                                                   transition: {duration: 0}})""",
            [report.VIEW3D_ID, frame],
        )
        self.settle()

    def slider_active(self) -> int:
        return int(self.page.evaluate(f"document.getElementById('{report.VIEW3D_ID}')._fullLayout.sliders[0].active"))

    def close(self) -> None:
        self.page.close()


def _decode_png(png: bytes) -> np.ndarray:
    from PIL import Image  # pillow: a dependency of matplotlib

    with Image.open(io.BytesIO(png)) as im:
        return np.asarray(im.convert("RGB"), dtype=np.int16)


def _coloured(img: np.ndarray) -> int:
    """Saturated pixels: the ring, the drum and the body axes (grid, labels and bus are greyish)."""
    return int(np.count_nonzero(img.max(axis=2) - img.min(axis=2) > 90))


def _changed_pixels(a: np.ndarray, b: np.ndarray, tol: int = 24) -> int:
    assert a.shape == b.shape
    return int(np.count_nonzero(np.abs(a - b).max(axis=2) > tol))


def _non_background(img: np.ndarray) -> int:
    """Pixels that are neither white nor the light scene background."""
    bg = np.array([[255, 255, 255], [0xF7, 0xF9, 0xFB]], dtype=np.int16)
    d = np.abs(img[:, :, None, :] - bg[None, None, :, :]).max(axis=3).min(axis=2)
    return int(np.count_nonzero(d > 24))


@pytest.fixture(scope="module")
def page(browser: Any, report_file: Path) -> Iterator[Page]:
    """One loaded page shared by the tests of the paper report (loading takes seconds under
    swiftshader); each test puts the view into the state it needs."""
    p = Page(browser, report_file)
    try:
        yield p
    finally:
        p.close()


def _assert_offline_and_clean(p: Page, path: Path) -> None:
    foreign = [u for u in p.requests if not (u.startswith("file://") or u.startswith("data:"))]
    assert not foreign, f"network requests from the report: {foreign[:5]}"
    assert path.as_uri() in p.requests  # the listener works: it saw the page itself
    assert not p.errors, "\n".join(p.errors[:10])


# --------------------------------------------------------------------------------------------
# Tests
# --------------------------------------------------------------------------------------------
class _Links(HTMLParser):
    """Every URL-valued attribute of the page's own tags (the embedded plotly.js is script text)."""

    def __init__(self) -> None:
        super().__init__()
        self.urls: list[tuple[str, str, str]] = []
        self.styles: list[str] = []
        self._in_style = False

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self._in_style = tag == "style"
        for name, value in attrs:
            if name in ("src", "href", "srcset", "data", "poster", "action") and value is not None:
                self.urls.append((tag, name, value))

    def handle_endtag(self, tag: str) -> None:
        self._in_style = False

    def handle_data(self, data: str) -> None:
        if self._in_style:
            self.styles.append(data)


def test_report_file_is_self_contained_and_small(report_file: Path) -> None:
    size = report_file.stat().st_size
    assert size < 15 * 1024 * 1024, f"report is {size / 1e6:.1f} MB"
    text = report_file.read_text(encoding="utf-8")
    links = _Links()
    links.feed(text)
    external = [u for u in links.urls if not (u[2].startswith("data:") or u[2].startswith("#"))]
    assert not external, f"tags that load or link outside the file: {external[:5]}"
    css = "".join(links.styles)
    assert "@import" not in css and "url(" not in css
    assert "window.PlotlyConfig" in text and "Plotly.newPlot" in text  # plotly.js inline, plots drawn by it
    assert f'id="{report.VIEW3D_ID}"' in text


def test_page_loads_offline_without_console_errors(page: Page, report_file: Path) -> None:
    _assert_offline_and_clean(page, report_file)
    n_plots = page.page.evaluate("window.deploydynPlots")
    assert n_plots == 6  # 3D view + figures 6-9 + momentum error
    assert page.page.locator(".js-plotly-plot").count() == n_plots
    # the headline numbers and the scenario table are there
    body = page.page.inner_text("body")
    for text in ("Headline numbers", "turn about each axis", "max |ω|", "peak |K", "wall time", "ring_radius_m"):
        assert text in body, text
    # the view really is WebGL with the frames and the slider
    info = page.page.evaluate(
        f"""() => {{ const gd = document.getElementById('{report.VIEW3D_ID}');
                 return {{canvas: gd.querySelectorAll('canvas').length,
                         frames: gd._transitionData._frames.length,
                         steps: gd._fullLayout.sliders[0].steps.length,
                         buttons: gd._fullLayout.updatemenus[0].buttons.map(b => b.label)}}; }}"""
    )
    assert info["canvas"] >= 1
    assert info["frames"] >= 100 and info["steps"] == info["frames"]
    assert any("Play" in b for b in info["buttons"]) and any("Pause" in b for b in info["buttons"])


def test_3d_view_draws_the_spacecraft(page: Page) -> None:
    page.animate_to(f"f{report.N_FRAMES // 2}")  # the ring is well visible
    drawn = page.view()
    assert _non_background(drawn) > 5000
    assert _coloured(drawn) > 1000, "no ring, drum or body axes in the 3D view"
    # hide the spacecraft traces (keep the axes/grid): the pixels that vanish are the spacecraft
    page.page.evaluate(f"Plotly.restyle('{report.VIEW3D_ID}', {{visible: false}})")
    page.settle()
    hidden = page.view()
    page.page.evaluate(f"Plotly.restyle('{report.VIEW3D_ID}', {{visible: true}})")
    page.settle()
    assert _changed_pixels(drawn, hidden) > 2000, "the spacecraft traces draw (almost) nothing"
    assert not page.errors, "\n".join(page.errors[:10])


def test_slider_changes_the_picture(page: Page) -> None:
    page.animate_to("f0")
    before = page.view()
    assert page.slider_active() == 0
    page.page.evaluate(
        f"""() => {{ window.__ddAnimated = 0;
                 document.getElementById('{report.VIEW3D_ID}').on('plotly_animated',
                     () => {{ window.__ddAnimated += 1; }}); }}"""
    )
    rail = page.page.locator(f"#{report.VIEW3D_ID} .slider-rail-rect").first
    box = rail.bounding_box()
    assert box is not None and box["width"] > 100
    page.page.mouse.click(box["x"] + 0.8 * box["width"], box["y"] + box["height"] / 2)
    page.page.wait_for_function("window.__ddAnimated > 0", timeout=30_000)
    page.settle()
    active = page.slider_active()
    assert active > 0.6 * report.N_FRAMES, f"the slider moved to step {active} only"
    after = page.view()
    changed = _changed_pixels(before, after)
    assert changed > 3000, f"only {changed} pixels changed after moving the slider"
    # a later frame by the API changes it again (the ring keeps growing)
    page.animate_to(f"f{report.N_FRAMES - 1}")
    assert _changed_pixels(after, page.view()) > 1000
    assert not page.errors, "\n".join(page.errors[:10])


def test_play_and_pause(page: Page) -> None:
    page.animate_to("f0")
    play = page.page.locator(f"#{report.VIEW3D_ID} .updatemenu-button", has_text="Play")
    play.click()
    page.page.wait_for_function(
        f"document.getElementById('{report.VIEW3D_ID}')._fullLayout.sliders[0].active >= 3", timeout=60_000
    )
    page.page.locator(f"#{report.VIEW3D_ID} .updatemenu-button", has_text="Pause").click()
    page.page.wait_for_timeout(500)
    stopped = page.slider_active()
    page.page.wait_for_timeout(1000)
    assert page.slider_active() == stopped, "the animation did not pause"
    assert 3 <= stopped < report.N_FRAMES
    assert not page.errors, "\n".join(page.errors[:10])


def test_rigid_body_report_shows_the_bus(browser: Any, rigid_report_file: Path) -> None:
    p = Page(browser, rigid_report_file)
    try:
        _assert_offline_and_clean(p, rigid_report_file)
        assert p.page.evaluate("window.deploydynPlots") == 5  # no deployment figure
        first = p.view()
        assert _non_background(first) > 3000
        p.animate_to(f"f{report.N_FRAMES - 1}")  # tumbling: the bus turns
        assert _changed_pixels(first, p.view()) > 500
        assert not p.errors, "\n".join(p.errors[:10])
    finally:
        p.close()


@pytest.fixture(scope="module")
def bodies_report_files(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Reports of small variants of examples/panels_then_ring.toml (panels with drawing sizes) and
    examples/gg_boom_capture.toml (two orbits, gravity gradient: figure 10)."""
    fast = {"simulation.method": "dop853", "simulation.rtol": 1e-8, "simulation.atol": 1e-12}
    cases = {
        "panels_then_ring": {
            "simulation.output_step_s": 1.0, "bodies.panel_px.size_m": [0.4, 0.5], "bodies.panel_mx.size_m": [0.4, 0.5],
        },
        "gg_boom_capture": {"simulation.t_end_s": 11640.0},
    }  # fmt: skip
    out = {}
    for name, changes in cases.items():
        sc = dd.Scenario.from_toml(ROOT / "examples" / f"{name}.toml").with_changes({**fast, **changes})
        path = tmp_path_factory.mktemp(name) / report.REPORT_NAME
        report.write_report(dd.simulate(sc), path)
        out[name] = path
    return out


@pytest.mark.parametrize(("name", "n_plots"), [("panels_then_ring", 6), ("gg_boom_capture", 7)])
def test_carried_bodies_report_loads_and_draws(
    browser: Any, bodies_report_files: dict[str, Path], name: str, n_plots: int
) -> None:
    path = bodies_report_files[name]
    p = Page(browser, path)
    try:
        _assert_offline_and_clean(p, path)
        assert p.page.evaluate("window.deploydynPlots") == n_plots  # + figure 10 with gravity gradient
        body = p.page.inner_text("body")
        assert "Carried bodies and warnings" in body
        if name == "gg_boom_capture":
            assert "Figure 10" in body and "Jacobi integral" in body and "libration" in body
        opened = p.slider_active()
        assert 0 < opened < report.N_FRAMES - 1  # at the end of the deployment, not at t = 0
        drawn = p.view()
        assert _coloured(drawn) > 500
        p.animate_to("f0")
        assert _changed_pixels(drawn, p.view()) > 500  # stowed at t = 0
        assert not p.errors, "\n".join(p.errors[:10])
    finally:
        p.close()


def test_zero_row_report_loads_without_errors(browser: Any, paper_dop853: dd.Result, tmp_path: Path) -> None:
    empty = dd.Result(
        paper_dop853.columns, np.zeros((0, len(paper_dop853.columns))),
        dict(paper_dop853.summary, status="failed", message="failed at t = 0"), paper_dop853.scenario,
    )  # fmt: skip
    path = tmp_path / report.REPORT_NAME
    report.write_report(empty, path)
    page = browser.new_page(viewport=VIEWPORT)
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    try:
        page.goto(path.as_uri(), wait_until="load")
        assert page.evaluate("window.deploydynPlots") == 0
        assert "no rows" in page.inner_text("body")
        assert not errors, "\n".join(errors[:10])
    finally:
        page.close()


@pytest.mark.skipif(
    SCREENSHOT.exists() and os.environ.get("DEPLOYDYN_UPDATE_SCREENSHOT") != "1",
    reason="docs/report.png exists (set DEPLOYDYN_UPDATE_SCREENSHOT=1 to refresh it)",
)
def test_screenshot_for_the_docs(page: Page) -> None:
    """docs/report.png: the top of the report with the 3D view (DEPLOYDYN_UPDATE_SCREENSHOT=1 or missing)."""
    page.page.evaluate("window.scrollTo(0, 0)")
    page.animate_to(f"f{(report.N_FRAMES * 4) // 5}")
    png = page.page.screenshot(clip={"x": 0, "y": 0, "width": VIEWPORT["width"], "height": VIEWPORT["height"]})
    img = _decode_png(png)
    assert _non_background(img) > 20000
    SCREENSHOT.parent.mkdir(parents=True, exist_ok=True)
    tmp = SCREENSHOT.with_suffix(".png.tmp")
    tmp.write_bytes(png)
    shutil.move(tmp, SCREENSHOT)
    assert not page.errors, "\n".join(page.errors[:10])


# --------------------------------------------------------------------------------------------
# Geometry of the 3D view (no browser)
# --------------------------------------------------------------------------------------------
def test_view_geometry_follows_the_model(paper_dop853: dd.Result) -> None:
    geo = report.spacecraft_geometry(paper_dop853)
    assert len(geo["rows"]) >= 100 and geo["rows"][0] == 0 and geo["rows"][-1] == len(paper_dop853) - 1
    rg = ring_geometry(geo)
    np.testing.assert_allclose(rg["drum_center"], np.broadcast_to([1.0, 0.2, 0.2], rg["drum_center"].shape), atol=1e-12)
    d = rg["drum_center"][0]
    # outer winding radius: full drum at t = 0, bare core (r0) at the end; ring from one turn to R_k
    assert 0.3 < rg["r_L"][0] < 0.33 and abs(rg["r_L"][-1] - 0.2) < 1e-9
    assert abs(rg["r_k"][-1] - 15.0) < 1e-6 and rg["r_k"][0] < 0.5
    # the ring is tangent inside to the drum's outer layer at A = (a_x - r_L, a_y, a_z): its
    # centre is (a_x - r_L + r_k, a_y, a_z) in the x-z plane of the drum centre
    for k in (0, len(geo["rows"]) // 2, len(geo["rows"]) - 1):
        centre = np.array([d[0] - rg["r_L"][k] + rg["r_k"][k], d[1], d[2]])
        np.testing.assert_allclose(rg["ring_centre"][k], centre, atol=1e-9 * max(1.0, rg["r_k"][k]))
    # rotations are proper; the bus box has the carrier's principal moments
    r = geo["R"]
    assert np.allclose(np.einsum("nji,njk->nik", r, r), np.eye(3), atol=1e-9)
    a_, b_, c_ = geo["box_dims"]
    m = 55.0
    moments = [m * (b_**2 + c_**2) / 12, m * (a_**2 + c_**2) / 12, m * (a_**2 + b_**2) / 12]
    np.testing.assert_allclose(moments, [4, 4, 6])
    # the system centre of mass moves out with the ring
    assert np.linalg.norm(geo["r_c"][-1]) > np.linalg.norm(geo["r_c"][0])


def _decode(spec: dict[str, str]) -> np.ndarray:
    import base64

    return np.frombuffer(base64.b64decode(spec["bdata"]), dtype=np.dtype(spec["dtype"]).newbyteorder("<"))


def test_drawn_ring_touches_the_drum_and_turns_with_the_body(paper_dop853: dd.Result) -> None:
    """What the figure draws (decoded from the page data): in the close-up (origin C1, O axes) the
    ring passes through the drum's outer edge, and the drum centre is R(Λ) D."""
    fig = report._view3d(paper_dop853)
    geo = report.spacecraft_geometry(paper_dop853)
    rg = ring_geometry(geo)
    np.testing.assert_allclose(rg["r_L"], paper_dop853["antenna_rL_m"][geo["rows"]], rtol=1e-12)
    names = [t.get("name") for t in fig["data"]]
    scenes = [t.get("scene") for t in fig["data"]]
    i_drum = next(i for i, (n, s) in enumerate(zip(names, scenes, strict=True)) if s == "scene2" and "drum" in n)
    i_ring = next(i for i, (n, s) in enumerate(zip(names, scenes, strict=True)) if s == "scene2" and "ring" in n)
    assert len(fig["frames"]) == len(geo["rows"]) >= 100
    for k in (0, 40, 80, len(fig["frames"]) - 1):
        data = fig["frames"][k]["data"]
        drum = np.stack([_decode(data[i_drum][c]) for c in "xyz"], axis=1).astype(float)
        ring = np.stack([_decode(data[i_ring][c]) for c in "xyz"], axis=1).astype(float)
        centre = drum[-2:].mean(axis=0)  # the two cap centres
        np.testing.assert_allclose(centre, geo["R"][k] @ rg["drum_center"][k], atol=1e-5)
        gap = np.linalg.norm(ring - centre, axis=1).min()
        assert abs(gap - rg["r_L"][k]) < 1e-5, (k, gap, rg["r_L"][k])
        radius = np.linalg.norm(ring - ring[:-1].mean(axis=0), axis=1)  # last point closes the circle
        np.testing.assert_allclose(radius, rg["r_k"][k], rtol=2e-3)
