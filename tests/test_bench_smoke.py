"""Smoke test of the benchmark suite: `benchmarks/run.py --smoke` runs every case on tiny sizes
and writes RESULTS.md and the work-precision plot. No timing is asserted (the machine is shared)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_benchmark_smoke_run_writes_results_and_plot(tmp_path: Path) -> None:
    r = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "run.py"), "--smoke", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=str(ROOT),
    )
    assert r.returncode == 0, f"stdout:\n{r.stdout[-3000:]}\nstderr:\n{r.stderr[-3000:]}"
    text = (tmp_path / "RESULTS.md").read_text(encoding="utf-8")
    for heading in (
        "## Machine",
        "## Targets",
        "| # | case | target | measured | met |",
        "## P1",
        "## Baseline",
        "## Work-precision",
        "| method | h or rtol | h_eff [s] | engine | RHS evaluations | max dKN [kg m²/s] | final-attitude error [rad] |",
        "## P4",
        "## P5",
        "## Criterion",
        "## Profile",
    ):
        assert heading in text, heading
    for target in ("P1", "P2", "P3", "P4", "P5", "P6", "P7"):
        assert f"| {target} |" in text, target
    assert "SMOKE MODE" in text
    assert "| CPU |" in text and "| rustc |" in text
    png = tmp_path / "work_precision.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (tmp_path / "results.json").stat().st_size > 0
