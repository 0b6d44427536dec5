"""Data where analysts want it: pandas and xarray views, the mass-property table, keyword
overrides, notebook reprs."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import deploydyn as dd


@pytest.fixture(scope="module")
def res():
    return dd.simulate(dd.Scenario.paper(), method="dop853", rtol=1e-10, massprops=True)


def test_keyword_overrides_are_validated_like_changes(paper):
    with pytest.warns(dd.DeploydynWarning, match="cut off"):
        r = dd.simulate(paper, method="dop853", t_end_s=50.0, output_step_s=1.0)
    assert r.summary["method"] == "dop853" and len(r) == 51
    assert r.scenario.to_dict()["simulation"]["t_end_s"] == 50.0
    with pytest.raises(dd.ConfigError, match="simulation.rtol"):
        dd.simulate(paper, method="dop853", rtol=-1.0)


def test_to_pandas_has_a_time_index_and_every_column(res):
    pytest.importorskip("pandas")
    df = res.to_pandas()
    assert df.index.name == "t_s" and len(df) == len(res)
    assert list(df.columns) == res.columns[1:]
    np.testing.assert_array_equal(df["wy_rad_s"].to_numpy(), res["wy_rad_s"])
    np.testing.assert_array_equal(df.index.to_numpy(), res.t)


def test_to_xarray_carries_units_and_the_run(res):
    pytest.importorskip("xarray")
    ds = res.to_xarray()
    assert ds["wx_rad_s"].attrs["units"] == "rad s-1"
    assert ds["Jyy_kgm2"].attrs["units"] == "kg m2"
    assert ds["pitch_deg"].attrs["units"] == "degree"
    assert ds["q0"].attrs["units"] == "1"
    assert ds.time.attrs["units"] == "s"
    np.testing.assert_array_equal(ds["Krz_kgm2_s"].to_numpy(), res["Krz_kgm2_s"])
    import json

    assert json.loads(ds.attrs["scenario_json"])["simulation"]["method"] == "dop853"
    assert json.loads(ds.attrs["summary_json"])["status"] == "ok"


def test_massprops_table_is_consistent_with_the_time_series(res):
    cols, mp = res.massprops
    assert cols[:5] == ["t_s", "mass_kg", "rCx_m", "rCy_m", "rCz_m"]
    c = {n: i for i, n in enumerate(cols)}
    np.testing.assert_array_equal(mp[:, 0], res.t)
    for name in ("Jxx_kgm2", "Jyy_kgm2", "Jxz_kgm2", "Krx_kgm2_s", "Kry_kgm2_s", "Krz_kgm2_s", "rCx_m"):
        np.testing.assert_array_equal(mp[:, c[name]], res[name])
    assert np.all(np.abs(mp[:, c["mass_kg"]] - mp[0, c["mass_kg"]]) == 0.0)
    # dΘ/dt and dK_r/dt against central differences of the table itself (0.1 s rows, inside
    # the coast where the law is smooth): relative 1e-5
    t = res.t
    inside = (t > 60.0) & (t < 240.0)
    for base in ("Jyy_kgm2", "Jxz_kgm2"):
        d = np.gradient(mp[:, c[base]], t)
        exact = mp[:, c[base.replace("_kgm2", "_dot_kgm2_s")]]
        assert np.max(np.abs(d - exact)[inside]) <= 1e-5 * np.max(np.abs(exact))
    d = np.gradient(mp[:, c["Kry_kgm2_s"]], t)
    exact = mp[:, c["Kry_dot_kgm2_s2"]]
    assert np.max(np.abs(d - exact)[inside]) <= 1e-4 * np.max(np.abs(exact))
    df = res.to_pandas(kind="massprops") if _has("pandas") else None
    if df is not None:
        assert list(df.columns) == cols[1:]
    with pytest.raises(ValueError, match="massprops"):
        dd.simulate(dd.Scenario.paper(), method="dop853", t_end_s=10.0, warn=False).to_pandas(kind="massprops")


def _has(m: str) -> bool:
    import importlib.util

    return importlib.util.find_spec(m) is not None


def test_reprs_for_notebooks(res, paper):
    h = res._repr_html_()
    assert h.startswith("<table>") and "antenna" in h and "ok" in h
    assert "DEPLOYDYN_SC" in paper._repr_html_()
    assert repr(paper) == "Scenario(antenna (ring), method='rk4', t_end_s=300.0)"


def test_pickled_state_is_a_copy(paper):
    state = paper.__getstate__()
    state["d"]["spacecraft"]["mass_kg"] = 1.0
    assert paper.to_dict()["spacecraft"]["mass_kg"] == 55.0
    assert pickle.loads(pickle.dumps(paper)) == paper
