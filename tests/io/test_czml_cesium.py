"""The CZML export plays in CesiumJS: headless chromium loads it into a Viewer's CzmlDataSource
(offline: no imagery, no terrain, every request outside the local server refused), the clock is
set to several times and the entity's position and orientation, as CesiumJS evaluates them, are
compared with the run.

CesiumJS comes from the npm registry (tests/io/cesium/package.json and its lock, ``cesium`` 1.145.0),
installed with ``npm ci`` into a cache directory outside git: ``$DEPLOYDYN_CESIUM_CACHE`` or
``/tmp/deploydyn-cesium-1.145.0``. The test skips, saying why, without npm, without network for
the first install, without Playwright or without /usr/bin/chromium."""

from __future__ import annotations

import functools
import http.server
import json
import os
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import deploydyn as dd
import numpy as np
import pytest
from conftest import run_cli
from deploydyn.io import aem, czml, oem

HERE = Path(__file__).parent / "cesium"
CESIUM_VERSION = "1.145.0"
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
]
#: Output every 0.05 s, CZML samples every 0.1 s: the odd rows are between two samples.
CASE = [
    "--set",
    'simulation.method="dop853"',
    "--set",
    "simulation.output_step_s=0.05",
    "--set",
    "orbit.raan_deg=40.0",
    "--set",
    "orbit.arg_latitude_deg=25.0",
    "--set",
    'simulation.epoch_utc="2026-03-20T23:58:00"',  # crosses midnight during the run
]
#: Output times probed: sample times (even rows) and times between samples (odd rows).
NODES = [0.0, 60.0, 120.0, 150.0, 299.9, 300.0]
BETWEEN = [0.05, 45.55, 150.05, 299.95]


def _cesium_dir() -> Path:
    cache = Path(
        os.environ.get(
            "DEPLOYDYN_CESIUM_CACHE", f"/tmp/deploydyn-cesium-{CESIUM_VERSION}"
        )
    )
    build = cache / "node_modules" / "cesium" / "Build" / "Cesium"
    if (build / "Cesium.js").is_file():
        return build
    npm = shutil.which("npm")
    if npm is None:
        pytest.skip(
            f"npm is not installed: CesiumJS {CESIUM_VERSION} cannot be fetched (and {build} is absent)"
        )
    cache.mkdir(parents=True, exist_ok=True)
    for name in ("package.json", "package-lock.json"):
        shutil.copy(HERE / name, cache / name)
    try:
        p = subprocess.run(
            [npm, "ci", "--no-audit", "--no-fund", "--ignore-scripts"],
            cwd=cache,
            capture_output=True,
            text=True,
            timeout=600,
            stdin=subprocess.DEVNULL,
            check=False,
        )
    except subprocess.TimeoutExpired:
        pytest.skip(f"npm ci of cesium {CESIUM_VERSION} timed out in {cache}")
    if p.returncode != 0 or not (build / "Cesium.js").is_file():
        tail = (p.stderr.strip().splitlines() or ["no output"])[-1]
        pytest.skip(
            f"npm could not install cesium {CESIUM_VERSION} into {cache}: {tail}"
        )
    return build


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format: str, *args: object) -> None:
        pass


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> dict:
    pytest.importorskip(
        "playwright.sync_api",
        reason="Playwright (the test requirement) is not installed",
    )
    if not os.path.exists(CHROMIUM):
        pytest.skip(f"{CHROMIUM} is absent (apt-get install chromium)")
    build = _cesium_dir()
    root = tmp_path_factory.mktemp("cesium_site")
    run_dir = root / "run"
    p = run_cli(
        "run",
        "--out",
        str(run_dir),
        "--no-figures",
        "--no-report",
        "--quiet",
        *CASE,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    res = dd.load_results(run_dir)
    assert len(res) == 6001
    n = czml.write_czml(res, root / "doc.czml", step_s=0.1)
    assert n == 3001
    (root / "cesium").symlink_to(build, target_is_directory=True)
    for name in ("harness.html", "harness.js"):
        shutil.copy(HERE / name, root / name)
    handler = functools.partial(_Quiet, directory=str(root))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield {
            "url": f"http://127.0.0.1:{server.server_address[1]}",
            "result": res,
            "root": root,
        }
    finally:
        server.shutdown()
        server.server_close()


def _open(site: dict, mode: str) -> tuple[dict, list[dict], list[str], list[str]]:
    from playwright.sync_api import sync_playwright

    res: dd.Result = site["result"]
    times = NODES + BETWEEN
    base = aem._utc_naive(res.scenario.to_dict()["simulation"]["epoch_utc"])
    probes = [{"id": "DEPLOYDYN_SC", "iso": czml._iso(base, t)} for t in times]
    refused: list[str] = []
    errors: list[str] = []
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 640, "height": 480})

            def route(r):  # offline: only the local server answers
                if r.request.url.startswith(site["url"] + "/"):
                    r.continue_()
                else:
                    refused.append(r.request.url)
                    r.abort()

            page.route("**/*", route)
            page.on(
                "console",
                lambda m: errors.append(m.text) if m.type == "error" else None,
            )
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.goto(f"{site['url']}/harness.html?czml=doc.czml&mode={mode}")
            page.wait_for_function(
                "window.__ready === true || window.__error !== undefined",
                timeout=120_000,
            )
            err = page.evaluate("window.__error")
            assert err is None, err
            info = page.evaluate("clockInfo()")
            out = page.evaluate("probes => probe(probes)", probes)
        finally:
            browser.close()
    return info, out, refused, errors


def _rot_angle(a: np.ndarray, b: np.ndarray) -> float:
    """Angle [rad] of the rotation aᵀb between two rotation matrices (from its skew part, which
    keeps its precision for small angles, unlike the arccos of the trace)."""
    d = a.T @ b
    s = 0.5 * np.array([d[2, 1] - d[1, 2], d[0, 2] - d[2, 0], d[1, 0] - d[0, 1]])
    return float(np.arctan2(np.linalg.norm(s), (np.trace(d) - 1.0) / 2.0))


def _check(site: dict, info: dict, out: list[dict]) -> dict:
    res: dd.Result = site["result"]
    times = NODES + BETWEEN
    rows = [round(t / 0.05) for t in times]
    assert np.allclose(res.t[rows], times, atol=1e-9)
    r_n, _ = oem.orbit_states(res, res.t[rows])
    q_nb = aem.inertial_attitude(res)[rows]
    w_b = np.stack([res[c] for c in ("wx_rad_s", "wy_rad_s", "wz_rad_s")], axis=1)[rows]
    worst = {
        "pos_inertial_m": 0.0,
        "pos_fixed_m": 0.0,
        "att_node_rad": 0.0,
        "att_between_rad": 0.0,
    }
    icrf: list[bool] = []
    for k, (t, o) in enumerate(zip(times, out, strict=True)):
        assert o["available"], f"entity not available at t = {t}"
        m_fn = (
            np.array(o["inertialToFixed"]).reshape(3, 3).T
        )  # column-major -> v_F = M v_N
        icrf.append(bool(o["icrfLoaded"]))
        # position: INERTIAL as written, and the Earth-fixed one CesiumJS draws
        worst["pos_inertial_m"] = max(
            worst["pos_inertial_m"], float(np.max(np.abs(np.array(o["posI"]) - r_n[k])))
        )
        worst["pos_fixed_m"] = max(
            worst["pos_fixed_m"],
            float(np.max(np.abs(np.array(o["posF"]) - m_fn @ r_n[k]))),
        )
        # orientation: CesiumJS's quaternion [x, y, z, w] taken back to N with CesiumJS's own matrix
        x, y, z, w = o["q"]
        r_fb = aem.dcm_from_quat(np.array([w, x, y, z]))
        ang = _rot_angle(m_fn.T @ r_fb, aem.dcm_from_quat(q_nb[k]))
        if t in NODES:
            worst["att_node_rad"] = max(worst["att_node_rad"], ang)
        else:
            # CesiumJS interpolates a rotation through its axis–angle difference to the window's
            # last sample, but Quaternion.computeAxis returns a zero axis when |w − 1| < 1e-6
            # (a difference below 2.8e-3 rad): between slow samples it shows the next sample.
            # So the bound is the rotation over one 0.1 s sample step, |ω| h (+ 1e-5 rad).
            worst["att_between_rad"] = max(worst["att_between_rad"], ang)
            frame = 7e-3 if o["icrfLoaded"] else 0.0  # the ICRF offset below
            assert ang < np.linalg.norm(w_b[k]) * 0.1 * 1.05 + 1e-5 + frame, (t, ang)
        if (
            o["model"] is not None
        ):  # what is drawn: [R(q) | position] in the Earth-fixed frame
            mm = np.array(o["model"]).reshape(4, 4).T
            np.testing.assert_allclose(mm[:3, :3], r_fb, rtol=0, atol=1e-12)
            np.testing.assert_allclose(mm[:3, 3], o["posF"], rtol=0, atol=1e-6)
    # tolerances: positions to a micrometre of 6978 km (Lagrange degree 5 through the written
    # samples); attitude at a sample to 1e-9 rad (17-digit numbers, and our IAU 1982 GMST against
    # CesiumJS's); between samples CesiumJS interpolates linearly over 0.1 s: 1e-5 rad
    assert len(set(icrf)) == 1, icrf  # one transformation for all probes
    worst["icrf_loaded"] = icrf[0]
    assert worst["pos_inertial_m"] < 1e-6, worst
    assert worst["pos_fixed_m"] < 1e-6, worst
    if icrf[0]:
        # CesiumJS has loaded its ICRF data (the Viewer does, rendering): INERTIAL -> Earth-fixed
        # is then ICRF -> ITRF with precession-nutation of date, while our orientation turns N
        # to Earth-fixed by GMST alone (N taken as EME2000, no precession): 0.37° in 2026
        assert worst["att_node_rad"] < 7e-3, worst
    else:
        # CesiumJS's TEME -> pseudo-fixed rotation: our IAU 1982 GMST matches it
        assert worst["att_node_rad"] < 1e-9, worst
    assert info["version"] == CESIUM_VERSION
    assert info["start"].startswith("2026-03-20T23:58:00") and info["stop"].startswith(
        "2026-03-21T00:03:00"
    )
    return worst


def test_czml_plays_in_a_cesium_viewer(site: dict) -> None:
    info, out, refused, errors = _open(site, "viewer")
    assert refused == [], f"requests outside the local server: {refused[:5]}"
    assert not [e for e in errors if "WebGL" not in e], errors
    worst = _check(site, info, out)
    assert [o["clockIso"][:19] for o in out[:2]] == [
        "2026-03-20T23:58:00",
        "2026-03-20T23:59:00",
    ]
    assert worst["icrf_loaded"]  # a Viewer loads CesiumJS's ICRF data from its Assets
    print(
        json.dumps({"mode": "viewer", "webgl2": info["webgl2"], **worst}),
        file=sys.stderr,
    )


def test_czml_loads_in_a_bare_czml_data_source(site: dict) -> None:
    info, out, refused, _errors = _open(site, "datasource")
    assert refused == []
    worst = _check(site, info, out)
    assert not worst["icrf_loaded"]
    print(json.dumps({"mode": "datasource", **worst}), file=sys.stderr)
