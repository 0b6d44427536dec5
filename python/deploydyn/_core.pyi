"""Type stubs of the PyO3 extension ``deploydyn._core`` (crates/deploydyn-py).

All quantities are SI; angles are radians unless a name says ``_deg``. Every function takes the
*resolved* scenario as JSON (``deploydyn.Scenario.to_json()``); a spec the core rejects raises
``ValueError("key.path: ...")``. Numerical failure is not an exception: ``summary["status"]`` is
``"failed"`` and ``data`` holds the rows computed up to the failure.
"""

from collections.abc import Callable, Sequence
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
    impulse_N_kgm2_s: list[float]  # [3] external angular impulse integrated with the state
    deployment_complete: bool
    bodies: dict[str, dict[str, Any]]  # per body: kind, mass_kg, final_progress, peak_Kr_kgm2_s, ...
    warnings: list[str]
    max_gg_torque_nm: float  # gravity gradient on
    jacobi_rel_drift: float | None
    libration: dict[str, Any]  # max/min_zenith_angle_deg over the last orbit, state, window_start_s
    final_attitude_error_deg: float  # with output.target_krylov_deg
    attitude_error_t_s: float
    final_rate_rel_orbital_rad_s: float | None  # |omega - omega_O| at the last row (None: no row)
    max_attitude_error_deg: float  # with output.target_window_s: over [t_end - W, t_end]
    target_window_s: float
    target_window_samples: int

class SimOutput(TypedDict, total=False):
    columns: list[str]  # the run's column names: the 27 of 0.1, then r_C, body and torque columns
    data: npt.NDArray[np.float64]  # (n_rows, len(columns)), time-major
    massprops_columns: list[str]  # with massprops=True: t_s, mass_kg, rC, Θ^C, dΘ^C/dt, K_r^C, dK_r^C/dt
    massprops: npt.NDArray[np.float64]
    summary: Summary

#: The 27 base output column names of 0.1, in order (every run starts with them).
COLUMNS: list[str]
#: Each body kind's name in titles (``"ring"`` -> ``"ring antenna"``).
KIND_TITLES: dict[str, str]

def version() -> str:
    """Version of the core (the Cargo workspace version)."""

#: Default limit on the number of output rows of one run.
DEFAULT_MAX_ROWS: int

def schema_json() -> str:
    """The scenario schema: a JSON list of keys (path, kinds, type, unit, required, gt, ge, lt,
    le, choices, extra, doc, allowed, default)."""

def output_rows(t_end_s: float, output_step_s: float) -> int:
    """Number of output rows, t = 0, output_step_s, ..., t_end_s inclusive (ceil(t_end/step) + 1
    with a relative slack of 1e-9)."""

def paper_scenario_json() -> str:
    """The built-in paper scenario, resolved (every table and key), as JSON."""

def validate(spec_json: str, max_rows: int = ...) -> list[str]:
    """Every rule of the scenario (raises ``deploydyn.ConfigError`` with key, value, problem and
    allowed as attributes); returns the warnings."""

def simulate(
    spec_json: str, max_rows: int = ..., massprops: bool = False, progress: Callable[[float], Any] | None = None
) -> SimOutput:
    """Run one resolved scenario (the GIL is released; Ctrl-C raises KeyboardInterrupt)."""

def simulate_batch(
    spec_jsons: Sequence[str], threads: int = 0, full: bool = False, max_rows: int = ...
) -> list[SimOutput]:
    """Run many scenarios on ``threads`` worker threads (0 = all cores); ``data`` only when ``full``.

    An invalid spec gives ``{"summary": {"status": "failed", "message": ...}}``.
    """

def body_sketch(spec_json: str, times_s: list[float]) -> list[dict[str, Any]]:
    """Each carried body's drawing at the times: ``[{"name", "kind", "parts": [{"label", "role",
    "size", "near", "faces", "points" (len(times), n, 3) [m, B about C1]}]}]``."""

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
