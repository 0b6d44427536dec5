"""B15 of the 0.2 robustness report: a scenario the row limit accepts but the memory does not.

5 000 001 rows in a process limited to 1.5 GB aborted with SIGABRT (a Rust allocation failure)
after the validation had accepted it. The core now estimates its output tables before it
allocates them and refuses the scenario in one line, exit 2, nothing written.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest

LIMIT_BYTES = 1500 * 2**20


def _limited() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (LIMIT_BYTES, LIMIT_BYTES))


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="address-space limits as Linux applies them")
@pytest.mark.parametrize(
    "grid",
    [
        ("500000", "0.1", "5000001"),  # the report's case: half the default --max-rows
        ("100000", "0.0125", "8000001"),  # near the default --max-rows
    ],
)
def test_an_output_grid_beyond_the_memory_is_refused_in_one_line(tmp_path: Path, grid: tuple[str, str, str]) -> None:
    t_end, step, rows = grid
    env = dict(os.environ, MPLBACKEND="Agg")
    out = tmp_path / "o"
    p = subprocess.run(
        [sys.executable, "-m", "deploydyn", "run", "--out", str(out), "--no-figures", "--no-report",
         "--set", f"simulation.t_end_s={t_end}", "--set", f"simulation.output_step_s={step}",
         "--set", 'simulation.method="dop853"'],
        capture_output=True, text=True, timeout=120, env=env, preexec_fn=_limited, stdin=subprocess.DEVNULL,
    )  # fmt: skip
    assert p.returncode == 2, p.stderr[-2000:]
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, p.stderr
    line = lines[0]
    assert line.startswith(f"deploydyn: error: simulation.output_step_s: {step} gives {rows} output rows"), line
    assert "this process can still allocate" in line and "; allowed: an output grid of at most" in line, line
    # what it says fits is below the limit (with the headroom) and above nothing
    fit = int(line.split("at most ")[1].split(" ")[0])
    assert 0 < fit < int(rows)
    assert not out.exists() and list(tmp_path.iterdir()) == []
