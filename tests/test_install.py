"""Install what you use: the bare package (numpy + tomli-w) runs the engine, the API and the CLI,
writes what it can, and names the extra for what it cannot."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def bare_python(tmp_path_factory) -> Path:
    """A venv with only numpy and tomli-w, and the built package on its path (a .pth to
    python/, where the compiled extension sits after ``make build``). Needs the package
    registry; skipped when pip cannot install."""
    d = tmp_path_factory.mktemp("bare")
    venv.EnvBuilder(with_pip=True).create(d)
    py = d / "bin" / "python"
    r = subprocess.run(
        [str(py), "-m", "pip", "install", "-q", "--disable-pip-version-check", "numpy>=1.26", "tomli-w>=1.0"],
        capture_output=True, text=True,
    )  # fmt: skip
    if r.returncode != 0:
        pytest.skip(f"pip could not install numpy/tomli-w: {r.stderr.strip().splitlines()[-1:]}")
    sp = subprocess.run([str(py), "-c", "import site; print(site.getsitepackages()[0])"], capture_output=True, text=True)
    Path(sp.stdout.strip(), "deploydyn_src.pth").write_text(str(ROOT / "python") + "\n")
    return py


def _run(py: Path, *args: str, **kw) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    return subprocess.run([str(py), *args], capture_output=True, text=True, env=env, **kw)


def test_bare_install_runs_simulate_and_imports_nothing_optional(bare_python):
    code = (
        "import sys, deploydyn as dd\n"
        "r = dd.simulate(dd.Scenario.paper().with_changes({'simulation.method': 'dop853'}))\n"
        "opt = sorted(m for m in sys.modules if m.split('.')[0] in "
        "('pandas','matplotlib','plotly','scipy','dask','pyarrow','xarray','SALib','czml3'))\n"
        "print(r.status, opt)\n"
    )
    r = _run(bare_python, "-c", code)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "ok []"


def test_bare_install_run_writes_what_it_can_and_says_what_it_skipped(bare_python, tmp_path):
    out = tmp_path / "o"
    r = _run(bare_python, "-m", "deploydyn", "run", "--out", str(out), "--set", "simulation.method=dop853", "--quiet")
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in out.iterdir()) == ["attitude.aem", "massprops.csv", "summary.json", "timeseries.csv"]
    assert "figures skipped" in r.stderr and "pip install 'deploydyn[plot]'" in r.stderr
    assert "report.html skipped" in r.stderr and "pip install 'deploydyn[report]'" in r.stderr
    assert json.loads((out / "summary.json").read_text())["status"] == "ok"
    r = _run(bare_python, "-m", "deploydyn", "run", "--out", str(tmp_path / "n"), "--no-figures", "--no-report", "--quiet")
    assert r.returncode == 0 and r.stderr == "", r.stderr


def test_bare_install_plot_gives_the_one_line_hint(bare_python, tmp_path):
    out = tmp_path / "o"
    assert _run(bare_python, "-m", "deploydyn", "run", "--out", str(out), "--no-figures", "--no-report").returncode == 0
    r = _run(bare_python, "-m", "deploydyn", "plot", str(out))
    assert r.returncode == 2
    assert r.stderr == "deploydyn: error: plot needs the 'plot' extra: pip install 'deploydyn[plot]'\n"
    r = _run(bare_python, "-m", "deploydyn", "report", str(out))
    assert r.returncode == 2
    assert r.stderr == "deploydyn: error: report needs the 'report' extra: pip install 'deploydyn[report]'\n"


def test_wheel_metadata_is_current():
    import importlib.metadata as md

    meta = md.metadata("deploydyn")
    assert meta.get("License-Expression") == "MIT"
    extras = set(meta.get_all("Provides-Extra") or [])
    assert {"plot", "report", "dask", "parquet", "analysis", "all"} <= extras
    reqs = [r for r in (meta.get_all("Requires-Dist") or []) if "extra ==" not in r]
    assert sorted(r.split(">")[0].strip() for r in reqs) == ["numpy", "tomli-w"]
    assert sys.version_info >= (3, 11)
