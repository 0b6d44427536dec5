"""[[bodies]] at the Python boundary: file paths resolve against the scenario file, table rows
that break the inertia are named, bad tables are one line with the file and the row."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

import deploydyn as dd

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_relative_table_paths_resolve_against_the_scenario_file(tmp_path, monkeypatch):
    d = tmp_path / "case"
    d.mkdir()
    shutil.copy(EXAMPLES / "table_truss.toml", d / "s.toml")
    shutil.copy(EXAMPLES / "table_truss.csv", d / "table_truss.csv")
    monkeypatch.chdir(tmp_path)  # not the scenario's folder
    sc = dd.Scenario.from_toml(d / "s.toml")
    body = sc.to_dict()["bodies"][0]
    assert Path(body["file"]) == (d / "table_truss.csv").resolve()
    assert dd.simulate(sc, method="dop853", t_end_s=250.0).status == "ok"


def test_a_table_law_from_a_relative_file(tmp_path):
    # a measured-like monotone profile over 20 s (t_s counts from the law's start_s = 10 s)
    t = np.linspace(0.0, 20.0, 2001)
    p = np.where(t < 20.0, 0.5 - 0.5 * np.cos(np.pi * t / 20.0), 1.0)
    rows = "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(t, p, strict=True))
    (tmp_path / "prog.csv").write_text("t_s,progress\n" + rows)
    text = (EXAMPLES / "panels_then_ring.toml").read_text()
    text = text.replace('shape = "septic"', 'shape = "table"\nfile = "prog.csv"', 1)
    # the first panel's law: drop its duration and ramp (they have no effect with a table)
    lines = text.splitlines()
    out, in_first_law, done = [], False, False
    for ln in lines:
        if ln.strip() == "[bodies.law]" and not done:
            in_first_law = True
        elif ln.startswith("[") and in_first_law:
            in_first_law, done = False, True
        if in_first_law and ln.split("=")[0].strip() in ("duration_s", "ramp_s"):
            continue
        out.append(ln)
    (tmp_path / "s.toml").write_text("\n".join(out) + "\n")
    sc = dd.Scenario.from_toml(tmp_path / "s.toml")
    res = dd.simulate(sc, method="dop853", rtol=1e-10)
    assert res.status == "ok", res.message
    first = sc.to_dict()["bodies"][0]["name"]
    assert res[f"{first}_progress"][-1] == pytest.approx(1.0, abs=1e-12)
    k = np.searchsorted(res.t, 30.0)  # 10 s start + 20 s of table
    assert res[f"{first}_progress"][k] == pytest.approx(1.0, abs=1e-12)
    k = np.searchsorted(res.t, 20.0)  # the table's middle: p = 0.5
    assert res[f"{first}_progress"][k] == pytest.approx(0.5, abs=1e-9)


def test_a_table_row_that_breaks_the_inertia_is_named(tmp_path):
    cols = "t_s,Sx_kgm,Sy_kgm,Sz_kgm,Jxx_kgm2,Jyy_kgm2,Jzz_kgm2,Jxy_kgm2,Jxz_kgm2,Jyz_kgm2,Krx_kgm2_s,Kry_kgm2_s,Krz_kgm2_s"
    rows = ["0,0,0,0,0,0,0,0,0,0,0,0,0", "1,0,0,0,0,0,0,0,0,0,0,0,0", "2,0,0,0,-10,0,0,0,0,0,0,0,0"]
    (tmp_path / "t.csv").write_text(cols + "\n" + "\n".join(rows) + "\n")
    (tmp_path / "s.toml").write_text('[[bodies]]\nname = "truss"\nkind = "table"\nmass_kg = 1.0\nfile = "t.csv"\n')
    with pytest.raises(dd.ConfigError) as info:
        dd.Scenario.from_toml(tmp_path / "s.toml")
    e = info.value
    assert e.key == "bodies.truss.file" and "row 4" in str(e) and "not positive definite" in str(e)


@pytest.mark.parametrize(
    ("body", "key", "fragment"),
    [
        ('kind = "hinge"\nmass_kg = 1.0\ninertia_kgm2 = [0.1, 0.1, 0.1]\ncm_m = [0.3, 0, 0]\nhinge_point_m = [0.2, 0, 0]\n'
         'hinge_axis = [0.0, 0.0, 0.0]\nangle_deg = 90.0\n[bodies.law]\nduration_s = 10.0\nramp_s = 2.0\n',
         "bodies.b.hinge_axis", "zero length"),
        ('kind = "boom"\ntape_linear_density_kg_m = 0.1\ntape_thickness_m = 0.001\ntape_width_m = 0.05\n'
         'drum_core_radius_m = 0.05\ndrum_inertia_kgm2 = 0.001\ndrum_center_m = [0, 0, 0.2]\ndrum_axis = [0, 1, 0]\n'
         'boom_direction = [0, 0.1, 1]\nlength_m = 3.0\n[bodies.law]\nduration_s = 10.0\nramp_s = 2.0\n',
         "bodies.b.boom_direction", "not perpendicular"),
        ('kind = "slide"\nmass_kg = 1.0\ninertia_kgm2 = [0.1, 0.1, 0.1]\ncm_m = [0, 0, 0]\ndirection = [1, 0, 0]\n'
         'distance_m = 1.0\n[bodies.law]\nduration_s = 10.0\nramp_s = 2.0\nknots = [1.0, 2.0]\n',
         "bodies.b.law.knots", "no effect"),
        ('kind = "hinge"\nmass_kg = 1.0\ninertia_kgm2 = [0.1, 0.1, 0.1]\ncm_m = [0.3, 0, 0]\nhinge_point_m = [0.2, 0, 0]\n'
         'hinge_axis = [0, 0, 1]\nangle_deg = 90.0\nangel_deg = 3.0\n[bodies.law]\nduration_s = 10.0\nramp_s = 2.0\n',
         "bodies.b.angel_deg", "did you mean 'angle_deg'"),
    ],
    ids=["zero-axis", "boom-not-perpendicular", "no-effect-key", "typo"],
)  # fmt: skip
def test_body_input_errors_name_the_body_key(body, key, fragment):
    with pytest.raises(dd.ConfigError) as info:
        dd.Scenario.from_toml_str('[[bodies]]\nname = "b"\n' + body)
    assert info.value.key == key, str(info.value)
    assert fragment in str(info.value)


def test_a_body_name_that_repeats_a_column_is_refused():
    """B5 (0.2 robustness report): a hinge named ``zenith`` under gravity gradient would write a
    second ``zenith_angle_deg`` (CSV unreadable by name, NetCDF losing it, Parquet unreadable)."""
    sc = dd.Scenario.from_toml(EXAMPLES / "panels_then_ring.toml")
    body = dict(sc.to_dict()["bodies"][0], name="zenith")
    with pytest.raises(dd.ConfigError, match=r"bodies\.zenith\.name: 'zenith' gives the column zenith_angle_deg"):
        dd.Scenario.from_dict({**sc.to_dict(), "bodies": [body], "torque": {"gravity_gradient": True}})
    ok = dd.Scenario.from_dict({**sc.to_dict(), "bodies": [body], "torque": {"gravity_gradient": False}})
    assert ok.to_dict()["bodies"][0]["name"] == "zenith"


@pytest.mark.parametrize("target", ["/etc/passwd", "/dev/zero", "fifo"])
def test_a_table_file_must_be_a_regular_file_and_is_never_echoed(tmp_path, target):
    """B10/B12 (0.2 robustness report): a table path may name any file; only regular files are
    read (a FIFO or /dev/zero is refused at once instead of hanging), and no content reaches
    the message."""
    import os

    if target == "fifo":
        target = str(tmp_path / "table.csv")
        os.mkfifo(target)
    elif not os.path.exists(target):
        pytest.skip(f"{target} does not exist here")
    sc = dd.Scenario.from_toml(EXAMPLES / "table_truss.toml")
    with pytest.raises(dd.ConfigError) as info:
        sc.with_changes({"bodies.truss.file": target})
    text = str(info.value)
    assert text.startswith("bodies.truss.file:"), text
    if target == "/etc/passwd":
        assert "unknown columns" in text and "root" not in text and "/bin/" not in text, text
    else:
        assert "is not a regular file" in text, text
