"""CZML export without a browser: the document's structure, the frame convention and the CLI."""

from __future__ import annotations

import datetime as dt
import json
import math
import subprocess
import sys
from pathlib import Path

import deploydyn as dd
import numpy as np
import pytest
from deploydyn.io import aem, czml, oem

pytest.importorskip("czml3", reason="czml3 (the 'export' extra) is not installed")


@pytest.fixture(scope="module")
def result(fast: dd.Scenario) -> dd.Result:
    return dd.simulate(
        fast.with_changes(
            {"orbit.raan_deg": 30.0, "simulation.epoch_utc": "2026-06-01T12:00:00"}
        )
    )


def test_gmst_matches_the_textbook_example() -> None:
    # Vallado, Fundamentals of Astrodynamics, example 3-5: 1992-08-20 12:14:00 UT1 -> 152.578787810°
    theta = czml.gmst_rad(dt.datetime(1992, 8, 20, 12, 14, 0), np.array([0.0]))[0]
    assert math.degrees(theta) % 360.0 == pytest.approx(152.578787810, abs=1e-7)


def test_orientation_is_body_to_earth_fixed(result: dd.Result) -> None:
    base = dt.datetime(2026, 6, 1, 12, 0, 0)
    q_fb = czml.fixed_attitude(result)
    q_nb = aem.inertial_attitude(result)
    theta = czml.gmst_rad(base, result.t)
    for i in (0, len(result) // 2, len(result) - 1):
        c, s = math.cos(theta[i]), math.sin(theta[i])
        rz_t = np.array(
            [[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]
        )  # v_F = Rz(θ)ᵀ v_N
        np.testing.assert_allclose(
            aem.dcm_from_quat(q_fb[i]), rz_t @ aem.dcm_from_quat(q_nb[i]), atol=1e-14
        )
    assert np.all(np.sum(q_fb[1:] * q_fb[:-1], axis=1) > 0)  # sign continuous


def test_document_packets(result: dd.Result, tmp_path: Path) -> None:
    n = czml.write_czml(result, tmp_path / "a.czml")
    assert n == len(result) == 41
    doc = json.loads((tmp_path / "a.czml").read_text())
    assert [p["id"] for p in doc] == ["document", "DEPLOYDYN_SC"]
    assert doc[0]["version"] == "1.0"
    assert (
        doc[0]["clock"]["interval"]
        == "2026-06-01T12:00:00.000000Z/2026-06-01T12:00:20.000000Z"
    )
    sc = doc[1]
    assert sc["availability"] == doc[0]["clock"]["interval"]
    pos, ori = sc["position"], sc["orientation"]
    assert (
        pos["referenceFrame"] == "INERTIAL"
        and pos["epoch"] == ori["epoch"] == "2026-06-01T12:00:00.000000Z"
    )
    cart = np.array(pos["cartesian"]).reshape(-1, 4)
    r, _ = oem.orbit_states(result)
    np.testing.assert_array_equal(cart[:, 0], result.t)
    np.testing.assert_array_equal(cart[:, 1:], r)
    uq = np.array(ori["unitQuaternion"]).reshape(-1, 5)
    q = czml.fixed_attitude(result)
    np.testing.assert_array_equal(
        uq[:, 1:], np.concatenate([q[:, 1:], q[:, :1]], axis=1)
    )  # [X, Y, Z, W]
    assert czml.write_czml(result, tmp_path / "b.czml", step_s=2.0) == 11


def _export(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "deploydyn.cli.export", "export", *args],
        capture_output=True,
        text=True,
        timeout=120,
        stdin=subprocess.DEVNULL,
        check=False,
    )


def test_cli(result: dd.Result, tmp_path: Path) -> None:
    from deploydyn.io import write_results

    d = write_results(result, tmp_path / "run", figures=False, aem=True, report=False)
    p = _export(str(d), "--czml", "--oem")
    assert p.returncode == 0, p.stderr
    assert p.stdout.splitlines() == [
        f"{d / czml.CZML_NAME} (41 samples)",
        f"{d / oem.OEM_NAME} (3 states)",
    ]
    p = _export(
        str(d), "--czml", "--out", str(tmp_path / "x.czml"), "--step", "5", "--quiet"
    )
    assert p.returncode == 0 and p.stdout == "" and (tmp_path / "x.czml").is_file()
    for bad, msg in (
        ([str(d)], "choose --czml, --oem or both"),
        ([str(d), "--czml", "--oem", "--out", "f"], "--out names one file"),
        ([str(tmp_path / "none"), "--oem"], "does not exist"),
        ([str(d), "--oem", "--step", "nan"], "--step"),
    ):
        p = _export(*bad)
        assert p.returncode == 2, (bad, p.stderr)
        assert (
            len(p.stderr.splitlines()) == 1
            and p.stderr.startswith("deploydyn: error: ")
            and msg in p.stderr
        )


def test_the_description_names_what_the_run_carries(result: dd.Result, tmp_path: Path) -> None:
    """Issue 20, section 2: the CZML's carrier description names the run's bodies (not 'a ring
    antenna' for every run), as the AEM and OEM comments do."""
    p = tmp_path / "a.czml"
    czml.write_czml(result, p)
    craft = [pk for pk in json.loads(p.read_text()) if pk.get("id") != "document"][0]
    assert "while the ring antenna antenna deploys" in craft["description"], craft["description"]
    rigid = dd.simulate(dd.Scenario.paper().with_changes({"antenna": None, "simulation.t_end_s": 10.0}))
    czml.write_czml(rigid, tmp_path / "b.czml")
    craft = [pk for pk in json.loads((tmp_path / "b.czml").read_text()) if pk.get("id") != "document"][0]
    assert "with no carried body (fixed geometry)" in craft["description"]
