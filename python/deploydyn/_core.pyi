"""Type stubs of the PyO3 extension ``deploydyn._core`` (crates/deploydyn-py).

All quantities are SI; angles are radians unless a name says ``_deg``. Every function takes the
*resolved* scenario as JSON (``deploydyn.Scenario.to_json()``); a spec the core rejects raises
``ValueError("key.path: ...")``. Numerical failure is not an exception: ``summary["status"]`` is
``"failed"`` and ``data`` holds the rows computed up to the failure.
"""

from collections.abc import Sequence
from typing import Any, Literal, TypedDict

import numpy as np
import numpy.typing as npt

class FinalState(TypedDict):
    t_s: float
    q: list[float]  # [4] quaternion O->B, scalar first
    krylov_deg: list[float]  # [3] roll, pitch, yaw (unwrapped)
    omega_rad_s: list[float]  # [3] absolute angular velocity of B, B axes

class Summary(TypedDict, total=False):
    status: Literal["ok", "inaccurate", "failed"]
    message: str | None
    t_fail_s: float | None
    method: str
    steps: int
    rhs_evals: int
    rejected_steps: int
    engine_wall_s: float
    max_dKN_kgm2_s: float
    max_Kr_kgm2_s: float
    max_omega_rad_s: float
    final: FinalState
    turn_deg: list[float]  # [3] final minus initial unwrapped Krylov angles
    KN0_kgm2_s: list[float]  # [3] total angular momentum in N at t = 0
    max_quat_norm_err: float
    mass_props_evals: int
    n_rows: int

class SimOutput(TypedDict, total=False):
    columns: list[str]  # the 27 timeseries.csv column names, in order
    data: npt.NDArray[np.float64]  # (n_rows, 27), time-major
    summary: Summary

#: The 27 output column names, in order (the ``timeseries.csv`` header).
COLUMNS: list[str]

def version() -> str:
    """Version of the core (the Cargo workspace version)."""

def paper_scenario_json() -> str:
    """The built-in paper scenario, resolved (every table and key), as JSON."""

def validate(spec_json: str) -> None:
    """Core-level validation of a scenario; raises ``ValueError("key.path: ...")``."""

def simulate(spec_json: str) -> SimOutput:
    """Run one resolved scenario (the GIL is released during the integration)."""

def simulate_batch(spec_jsons: Sequence[str], threads: int = 0, full: bool = False) -> list[SimOutput]:
    """Run many scenarios on ``threads`` worker threads (0 = all cores); ``data`` only when ``full``.

    An invalid spec gives ``{"summary": {"status": "failed", "message": ...}}``.
    """

def mass_props(spec_json: str, t_s: float) -> dict[str, Any]:
    """System mass properties of a scenario at time ``t_s`` (inertia, K_r, r_C and derivatives)."""

def krylov_to_quat(roll: float, pitch: float, yaw: float) -> list[float]:
    """Quaternion O->B (scalar first) of the Krylov angles (radians): R = Ry(pitch) Rx(roll) Rz(yaw)."""

def quat_to_krylov(q: Sequence[float]) -> list[float]:
    """Krylov angles [roll, pitch, yaw] (radians) of a quaternion O->B (scalar first)."""

def inertial_attitude(
    spec_json: str, t_s: Sequence[float], q_ob: Sequence[Sequence[float]]
) -> npt.NDArray[np.float64]:
    """q_NB = q_NO ∘ Λ (n, 4), scalar first, unit, sign continuous, from the scenario's orbit."""
