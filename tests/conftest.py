"""Shared fixtures. The full paper run (RK4, h = 1 ms, 300 s) is done once per session."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import deploydyn as dd

CONTRACT_HEADER = (
    "t_s,q0,q1,q2,q3,roll_deg,pitch_deg,yaw_deg,wx_rad_s,wy_rad_s,wz_rad_s,psi_rad,s_m,rk_m,"
    "Jxx_kgm2,Jyy_kgm2,Jzz_kgm2,Jxy_kgm2,Jxz_kgm2,Jyz_kgm2,Krx_kgm2_s,Kry_kgm2_s,Krz_kgm2_s,"
    "KNx_kgm2_s,KNy_kgm2_s,KNz_kgm2_s,dKN_kgm2_s"
)

#: Fast variant for tests where the physics is not the point: a 20 s deployment, RK4 with
#: h = 10 ms (2000 steps, milliseconds of engine time).
FAST = {
    "simulation.t_end_s": 20.0,
    "simulation.output_step_s": 0.5,
    "simulation.step_s": 0.01,
    "deployment.duration_s": 20.0,
    "deployment.ramp_s": 5.0,
}
#: The same with DOP853.
FAST_DOP853 = {**FAST, "simulation.method": "dop853", "simulation.rtol": 1e-10, "simulation.atol": 1e-13}


@pytest.fixture(scope="session")
def paper() -> dd.Scenario:
    return dd.Scenario.paper()


@pytest.fixture(scope="session")
def fast(paper: dd.Scenario) -> dd.Scenario:
    return paper.with_changes(FAST)


@pytest.fixture(scope="session")
def paper_result(paper: dd.Scenario) -> dd.Result:
    """The built-in paper scenario exactly as `make demo` runs it."""
    return dd.simulate(paper)


@pytest.fixture(scope="session")
def fast_result(fast: dd.Scenario) -> dd.Result:
    return dd.simulate(fast)


def run_cli(*args: str, timeout: float = 120, cwd: str | os.PathLike[str] | None = None) -> subprocess.CompletedProcess:
    """Run the `deploydyn` command in a subprocess (``python -m deploydyn``)."""
    env = dict(os.environ)
    env.setdefault("MPLBACKEND", "Agg")
    return subprocess.run(
        [sys.executable, "-m", "deploydyn", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=cwd,
        env=env,
        stdin=subprocess.DEVNULL,
    )


def debris(parent: Path) -> list[str]:
    """Temporary directories left next to an output directory."""
    return sorted(p.name for p in parent.iterdir() if ".tmp-" in p.name or ".old-" in p.name)


#: The 2 kg panel hinged on the paper carrier that the design, message and integrity tests share
#: (`[[bodies]]` only: callers add the carrier, the law and the grid with :func:`hinge_base_toml`).
HINGE_PANEL_TOML = """\
[[bodies]]
name = "panel"
kind = "hinge"
mass_kg = 2.0
inertia_kgm2 = [0.05, 0.02, 0.07]
cm_m = [0.3, 0.0, 0.25]
hinge_point_m = [0.25, 0.0, 0.25]
hinge_axis = [0.0, 1.0, 0.0]
angle_deg = 90.0
"""


def hinge_base_toml(law: str, simulation: str, *, paper_carrier: bool = True) -> str:
    """A scenario file of :data:`HINGE_PANEL_TOML` with the ``[bodies.law]`` and ``[simulation]``
    lines given; ``paper_carrier`` writes ``[spacecraft] from = "paper"`` (the explicit choice)."""
    carrier = '[spacecraft]\nfrom = "paper"\n' if paper_carrier else ""
    return f"{carrier}{HINGE_PANEL_TOML}[bodies.law]\n{law.strip()}\n[simulation]\n{simulation.strip()}\n"
