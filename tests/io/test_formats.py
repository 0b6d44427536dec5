"""``deploydyn run --format csv|parquet|netcdf``, ``massprops.*`` and :func:`deploydyn.load_results`
reading each format back (issue 13, section 2)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import deploydyn as dd
import deploydyn.api
import numpy as np
import pytest
from conftest import FAST, debris
from deploydyn.cli import main
from deploydyn.errors import MissingExtraError
from deploydyn.io import DATA_FORMATS, ResultsError, load_results, write_results
from deploydyn.results import Result, split_unit

SUFFIX = {f: s for f, (s, _, _) in DATA_FORMATS.items()}
NEEDS = {"parquet": ("pyarrow",), "netcdf": ("xarray", "h5netcdf", "h5py")}
FORMATS = [
    pytest.param(
        f,
        marks=pytest.mark.skipif(
            not all(dd._extras.available(m) for m in NEEDS.get(f, ())), reason=f"{f}: its extra is not installed"
        ),
    )
    for f in DATA_FORMATS
]
#: The FAST scenario as --set options.
SETS = [a for k, v in FAST.items() for a in ("--set", f"{k}={v!r}")]


@pytest.fixture(scope="module")
def res() -> Result:
    return dd.simulate(dd.Scenario.paper().with_changes(FAST), massprops=True)


def bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def assert_same_bits(a: np.ndarray, b: np.ndarray) -> None:
    assert a.shape == b.shape
    np.testing.assert_array_equal(bits(a), bits(b))


def run(tmp_path: Path, *args: str) -> int:
    return main(["run", "--no-figures", "--no-report", "--quiet", *SETS, *args])


def awkward(res: Result, nan_payloads: bool) -> Result:
    """``res`` with every value column replaced by awkward binary64 values: random bit patterns
    (finite), +-0, +-inf, subnormals, the extremes and (``nan_payloads``) NaNs with a sign and a
    payload. The times stay those of the run, so the result still passes the checks."""
    rng = np.random.default_rng(13)

    def scramble(data: np.ndarray) -> np.ndarray:
        out = np.array(data)
        raw = rng.integers(0, 2**64, size=out[:, 1:].shape, dtype=np.uint64, endpoint=False).view(np.float64)
        raw[~np.isfinite(raw)] = 1.5
        special = [0.0, -0.0, np.inf, -np.inf, 5e-324, -5e-324, 2.2250738585072014e-308, 1.7976931348623157e308]
        if nan_payloads:
            special += [np.uint64(0x7FF0000000000001).view(np.float64), np.uint64(0xFFF8000000000ABC).view(np.float64)]
        flat = raw.reshape(-1)
        flat[: len(special)] = special
        out[:, 1:] = raw
        return out

    mcols, mdata = res.massprops
    return Result(res.columns, scramble(res.data), res.summary, res.scenario, massprops=(mcols, scramble(mdata)))


# --------------------------------------------------------------------------------------------
# run --format
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("fmt", FORMATS)
def test_run_writes_the_format_asked_and_load_results_reads_every_bit(tmp_path, monkeypatch, res, fmt):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "r"
    assert run(tmp_path, "--out", str(out), "--format", fmt) == 0
    sfx = SUFFIX[fmt]
    names = sorted(p.name for p in out.iterdir())
    assert f"timeseries{sfx}" in names and f"massprops{sfx}" in names and "summary.json" in names
    others = {f"{k}{s}" for s in SUFFIX.values() if s != sfx for k in ("timeseries", "massprops")}
    assert not others & set(names), names  # instead of timeseries.csv, not beside it
    back = load_results(out)
    assert back.columns == res.columns
    assert_same_bits(back.data, res.data)
    mcols, mdata = back.massprops
    assert mcols == res.massprops[0]
    assert_same_bits(mdata, res.massprops[1])
    assert debris(tmp_path) == []


def test_csv_stays_the_default_and_massprops_csv_is_the_mass_property_table(tmp_path, monkeypatch, res):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "r"
    assert run(tmp_path, "--out", str(out)) == 0
    assert (out / "timeseries.csv").is_file()
    text = (out / "massprops.csv").read_text(encoding="ascii")
    header = text.splitlines()[0].split(",")
    assert header == res.massprops[0]
    assert header[:5] == ["t_s", "mass_kg", "rCx_m", "rCy_m", "rCz_m"]
    values = np.loadtxt(out / "massprops.csv", delimiter=",", skiprows=1, ndmin=2)
    assert_same_bits(values, res.massprops[1])
    np.testing.assert_array_equal(values[:, 0], res.t)


def test_the_mass_property_columns_are_the_ones_docs_formats_md_lists(res):
    doc = (Path(__file__).resolve().parents[2] / "docs" / "formats.md").read_text(encoding="utf-8")
    section = doc[doc.index("## `massprops") :]
    for c in res.massprops[0]:
        assert f"`{c}`" in section, c


@pytest.mark.parametrize("fmt", FORMATS)
def test_write_results_round_trips_awkward_values_bit_for_bit(tmp_path, res, fmt):
    r = awkward(res, nan_payloads=fmt != "csv")  # CSV text has one NaN: 'nan'
    write_results(r, tmp_path / "a", figures=False, aem=False, report=False, data_format=fmt)
    back = load_results(tmp_path / "a")
    assert back.columns == r.columns
    assert_same_bits(back.data, r.data)
    assert back.massprops[0] == r.massprops[0]
    assert_same_bits(back.massprops[1], r.massprops[1])


@pytest.mark.parametrize("fmt", FORMATS)
def test_a_run_without_rows_round_trips(tmp_path, res, fmt):
    from deploydyn.api import _summary

    summary = _summary(
        {"status": "failed", "message": "failed at t = 0 s", "t_fail_s": 0.0, "n_rows": 0},
        res.scenario, 0, columns=list(dd.COLUMNS),
    )  # fmt: skip
    mcols = res.massprops[0]
    r = Result(dd.COLUMNS, np.zeros((0, len(dd.COLUMNS))), summary, res.scenario, massprops=(mcols, np.zeros((0, len(mcols)))))
    write_results(r, tmp_path / "z", figures=False, aem=False, report=False, data_format=fmt)
    back = load_results(tmp_path / "z")
    assert back.data.shape == (0, len(dd.COLUMNS)) and back.columns == list(dd.COLUMNS)
    assert back.massprops[0] == mcols and back.massprops[1].shape == (0, len(mcols))


def test_netcdf_variables_carry_units_and_the_run(tmp_path, res):
    xr = pytest.importorskip("xarray")
    pytest.importorskip("h5netcdf")
    pytest.importorskip("h5py")
    write_results(res, tmp_path / "n", figures=False, aem=False, report=False, data_format="netcdf")
    for kind, cols in (("timeseries", res.columns), ("massprops", res.massprops[0])):
        with xr.open_dataset(tmp_path / "n" / f"{kind}.nc", engine="h5netcdf") as ds:
            assert ds["time"].attrs["units"] == "s"
            assert sorted(ds.data_vars) == sorted(cols[1:])
            for c in cols[1:]:
                assert ds[c].attrs["units"] == split_unit(c)[1], c
                assert ds[c].dims == ("time",)
            assert json.loads(ds.attrs["deploydyn_columns"]) == list(cols)
            assert json.loads(ds.attrs["scenario_json"]) == res.scenario.to_dict()
    with xr.open_dataset(tmp_path / "n" / "timeseries.nc", engine="h5netcdf") as ds:
        assert ds["wx_rad_s"].attrs["units"] == "rad s-1" and ds["Jxx_kgm2"].attrs["units"] == "kg m2"
        assert "_FillValue" not in ds["wx_rad_s"].encoding  # no fill value masks a value of the run


def test_parquet_fields_carry_units(tmp_path, res):
    pq = pytest.importorskip("pyarrow.parquet")
    write_results(res, tmp_path / "p", figures=False, aem=False, report=False, data_format="parquet")
    schema = pq.read_schema(tmp_path / "p" / "timeseries.parquet")
    assert schema.names == res.columns
    assert {f.name: f.metadata[b"units"].decode() for f in schema} == {c: split_unit(c)[1] for c in res.columns}
    assert schema.metadata[b"deploydyn_table"] == b"timeseries"
    assert pq.read_schema(tmp_path / "p" / "massprops.parquet").names == res.massprops[0]


# --------------------------------------------------------------------------------------------
# a missing extra
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "fmt, hidden, extra",
    [("parquet", "pyarrow", "parquet"), ("netcdf", "xarray", "data"), ("netcdf", "h5netcdf", "data"), ("netcdf", "h5py", "data")],
)
def test_a_missing_extra_is_one_line_exit_2_before_the_run_and_writes_nothing(
    tmp_path, monkeypatch, capsys, fmt, hidden, extra
):
    monkeypatch.chdir(tmp_path)
    for name in list(sys.modules):
        if name == hidden or name.startswith(hidden + "."):
            monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, hidden, None)  # import fails as if it were not installed

    def no_run(*a, **k):
        raise AssertionError("the run started although the format cannot be written")

    monkeypatch.setattr(deploydyn.api, "simulate", no_run)
    out = tmp_path / "out" / "r"
    assert run(tmp_path, "--out", str(out), "--format", fmt) == 2
    err = capsys.readouterr().err
    assert err == f"deploydyn: error: --format {fmt} needs the '{extra}' extra: pip install 'deploydyn[{extra}]'\n"
    assert list(tmp_path.iterdir()) == []


def test_write_results_with_a_missing_extra_writes_nothing(tmp_path, monkeypatch, res):
    monkeypatch.setitem(sys.modules, "pyarrow", None)
    with pytest.raises(MissingExtraError, match=r"needs the 'parquet' extra: pip install 'deploydyn\[parquet\]'"):
        write_results(res, tmp_path / "p", figures=False, aem=False, report=False, data_format="parquet")
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(ValueError, match="allowed: \"csv\" | \"parquet\" | \"netcdf\""):
        write_results(res, tmp_path / "p", data_format="hdf5")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("fmt, hidden, extra", [("parquet", "pyarrow", "parquet"), ("netcdf", "h5netcdf", "data")])
def test_reading_a_format_without_its_extra_names_the_extra(tmp_path, monkeypatch, res, fmt, hidden, extra):
    pytest.importorskip(hidden)
    write_results(res, tmp_path / "r", figures=False, aem=False, report=False, data_format=fmt)
    monkeypatch.setitem(sys.modules, hidden, None)
    with pytest.raises(MissingExtraError) as e:
        load_results(tmp_path / "r")
    assert str(e.value) == f"reading timeseries{SUFFIX[fmt]} needs the '{extra}' extra: pip install 'deploydyn[{extra}]'"


# --------------------------------------------------------------------------------------------
# strictness
# --------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def written(tmp_path_factory, res) -> dict[str, Path]:
    base = tmp_path_factory.mktemp("formats")
    out = {}
    for fmt in DATA_FORMATS:
        if all(dd._extras.available(m) for m in NEEDS.get(fmt, ())):
            out[fmt] = write_results(res, base / fmt, figures=False, aem=False, report=False, data_format=fmt)
    return out


def copy_of(written: dict[str, Path], fmt: str, tmp_path: Path) -> Path:
    import shutil

    if fmt not in written:
        pytest.skip(f"{fmt}: its extra is not installed")
    return Path(shutil.copytree(written[fmt], tmp_path / fmt))


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("kind", ["timeseries", "massprops"])
@pytest.mark.parametrize("keep", [0.5, -1, 12])
def test_a_truncated_table_is_a_results_error(tmp_path, written, fmt, kind, keep):
    d = copy_of(written, fmt, tmp_path)
    f = d / f"{kind}{SUFFIX[fmt]}"
    raw = f.read_bytes()
    n = int(len(raw) * keep) if isinstance(keep, float) else (len(raw) + keep if keep < 0 else keep)
    f.write_bytes(raw[:n])
    with pytest.raises(ResultsError) as e:
        load_results(d)
    assert e.value.path == str(f) and "truncated" in e.value.problem, str(e.value)


@pytest.mark.parametrize("fmt", ["parquet", "netcdf"])
def test_a_foreign_table_is_a_results_error(tmp_path, written, fmt):
    d = copy_of(written, fmt, tmp_path)
    f = d / f"timeseries{SUFFIX[fmt]}"
    if fmt == "parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        pq.write_table(pa.table({"t_s": [0.0, 1.0], "x": [1.0, 2.0]}), f)
        what = "no deploydyn_table"
    else:
        import xarray as xr

        xr.Dataset({"x": ("time", [1.0, 2.0])}, coords={"time": [0.0, 1.0]}).to_netcdf(f, engine="h5netcdf")
        what = "no deploydyn_table"
    with pytest.raises(ResultsError, match=what):
        load_results(d)
    f.write_bytes(b"t_s,q0\n0.0,1.0\n")  # text under the format's name
    with pytest.raises(ResultsError, match="truncated or not a"):
        load_results(d)


def test_a_parquet_table_with_other_columns_is_a_results_error(tmp_path, written, res):
    d = copy_of(written, "parquet", tmp_path)
    import pyarrow.parquet as pq

    f = d / "timeseries.parquet"
    table = pq.read_table(f)
    pq.write_table(table.drop_columns(["wx_rad_s"]), f)
    with pytest.raises(ResultsError, match="differs from the expected 34 columns"):
        load_results(d)
    pq.write_table(table.slice(0, 10), f)  # rows lost, the file itself complete
    with pytest.raises(ResultsError, match="has 10 data rows"):
        load_results(d)


def test_tables_of_two_formats_are_mixed_files(tmp_path, written):
    d = copy_of(written, "parquet", tmp_path)
    (d / "timeseries.csv").write_text(",".join(dd.COLUMNS) + "\n")
    with pytest.raises(ResultsError, match="more than one format"):
        load_results(d)


def test_a_mass_property_table_of_another_run_is_mixed_files(tmp_path, written):
    d = copy_of(written, "csv", tmp_path)
    lines = (d / "massprops.csv").read_text().splitlines(keepends=True)
    (d / "massprops.csv").write_text("".join(lines[:-1]))
    with pytest.raises(ResultsError, match="massprops.csv: has 40 rows at other times"):
        load_results(d)
    (d / "massprops.csv").write_text("t_s,q0\n0.0,1.0\n")
    with pytest.raises(ResultsError, match="not a deploydyn mass-property table"):
        load_results(d)


def test_a_directory_with_only_a_mass_property_table_lacks_its_time_series(tmp_path, written):
    d = copy_of(written, "csv", tmp_path)
    (d / "timeseries.csv").unlink()
    with pytest.raises(ResultsError, match="timeseries.csv: missing"):
        load_results(d)
