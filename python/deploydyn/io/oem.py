"""CCSDS Orbit Ephemeris Message (OEM, ODM v2, CCSDS 502.0-B-2), KVN form: the orbit beside the AEM.

    from deploydyn.io import oem
    oem.write_oem(result, "out/orbit.oem")             # epoch, name, id from the scenario
    r_m, v_m_s = oem.orbit_states(result)              # (n, 3) position, velocity in N

The simulation flies a circular orbit (docs/model.md "Conventions", the orbit row): radius
``a = 6378137 m + orbit.altitude_m``, rate ``ω_o = sqrt(μ/a³)``, argument of latitude
``u = u0 + ω_o t``. Its directions are taken from the core, not recomputed here: with Λ = identity
``_core.inertial_attitude`` returns q_NO, the quaternion of the O→N matrix whose columns are
(v̂, ĥ, r̂), the same matrix the AEM quaternions are built from. So position ``a r̂`` and velocity
``a ω_o v̂`` are in exactly the frame of the AEM (``EME2000`` taken as the simulation's inertial
frame N, centred on the Earth).

The file: ``CCSDS_OEM_VERS = 2.0``, one segment, ``CENTER_NAME = EARTH``, ``REF_FRAME = EME2000``,
``TIME_SYSTEM = UTC``, epochs as in the AEM (``simulation.epoch_utc`` + t, nanoseconds), states in
km and km/s with 17 significant digits, ``INTERPOLATION = LAGRANGE`` of degree 7. The rows are the
run's output times thinned to one every ``step_s`` (default 10 s; 0 keeps every row), always
keeping the first and the last; on a circular orbit an 8-point Lagrange fit over 10 s nodes
reproduces the orbit to far below a millimetre.
"""

from __future__ import annotations

import datetime as _dt
import math
import os
from typing import Any, TYPE_CHECKING

import numpy as np

from .._output import check_output_file, write_atomic
from .aem import (
    DEFAULT_EPOCH_UTC,
    DEFAULT_OBJECT_ID,
    DEFAULT_OBJECT_NAME,
    ORIGINATOR,
    _utc_naive,
    format_epoch,
)

if TYPE_CHECKING:  # pragma: no cover
    from ..results import Result

__all__ = ["DEFAULT_STEP_S", "OEM_NAME", "orbit_states", "select_rows", "write_oem"]

#: File name of the OEM in a result directory.
OEM_NAME = "orbit.oem"
#: Endings of an OEM file that an export may replace (:func:`deploydyn._output.check_output_file`).
OEM_ENDINGS = (".oem", ".kvn", ".txt")
#: Default spacing of the OEM's states [s].
DEFAULT_STEP_S = 10.0
#: Same constants as the core (crates/deploydyn-core/src/orbit.rs).
MU_EARTH_M3_S2 = 3.986004418e14
R_EARTH_M = 6378137.0
LAGRANGE_DEGREE = 7


def _quat_columns(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """First, second and third columns of R(q) for (n, 4) scalar-first unit quaternions."""
    l0, l1, l2, l3 = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    c0 = np.stack(
        [1 - 2 * (l2 * l2 + l3 * l3), 2 * (l1 * l2 + l0 * l3), 2 * (l1 * l3 - l0 * l2)],
        axis=1,
    )
    c1 = np.stack(
        [2 * (l1 * l2 - l0 * l3), 1 - 2 * (l1 * l1 + l3 * l3), 2 * (l2 * l3 + l0 * l1)],
        axis=1,
    )
    c2 = np.stack(
        [2 * (l1 * l3 + l0 * l2), 2 * (l2 * l3 - l0 * l1), 1 - 2 * (l1 * l1 + l2 * l2)],
        axis=1,
    )
    return c0, c1, c2


def orbit_states(
    result: Result, t_s: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Position [m] and velocity [m/s] in N, each (n, 3), at ``t_s`` (default: the output times)."""
    from .. import _core

    if result.scenario is None:
        raise ValueError("the result has no scenario: its orbit is unknown")
    t = np.asarray(result.t if t_s is None else t_s, dtype=np.float64)
    orbit = result.scenario.to_dict()["orbit"]
    a = R_EARTH_M + float(orbit["altitude_m"])
    w = math.sqrt(MU_EARTH_M3_S2 / (a * a * a))
    ident = np.tile([1.0, 0.0, 0.0, 0.0], (t.size, 1))
    q_no = np.asarray(
        _core.inertial_attitude(result.scenario.to_json(), t.tolist(), ident.tolist())
    )
    vhat, _hhat, rhat = _quat_columns(q_no)
    return a * rhat, a * w * vhat


def select_rows(t: np.ndarray, step_s: float) -> np.ndarray:
    """Indices of the output times kept at a spacing of at least ``step_s`` (first and last kept)."""
    t = np.asarray(t, dtype=np.float64)
    if t.size == 0:
        return np.zeros(0, dtype=np.int64)
    if not step_s > 0.0:
        return np.arange(t.size)
    keep = [0]
    for i in range(1, t.size - 1):
        # the 1e-9 tolerance keeps 10.0 after 0.0 although the CSV may hold 9.999999999999998
        if t[i] - t[keep[-1]] >= step_s * (1.0 - 1e-9):
            keep.append(i)
    if t.size > 1:
        keep.append(t.size - 1)
    return np.asarray(keep, dtype=np.int64)


def _num(x: float) -> str:
    return f"{float(x):.16e}"


def _kvn_value(name: str, value: object) -> str:
    text = " ".join(str(value).split())
    if not text:
        raise ValueError(f"{name}: must not be empty")
    return text


def write_oem(
    result: Result,
    path: str | os.PathLike[str],
    *,
    step_s: float = DEFAULT_STEP_S,
    epoch_utc: str | _dt.datetime | None = None,
    object_name: str | None = None,
    object_id: str | None = None,
    creation_date: str | _dt.datetime | None = None,
) -> int:
    """Write the circular orbit of ``result`` as a CCSDS OEM v2 KVN file; returns the number of states.

    ``epoch_utc``, ``object_name`` and ``object_id`` default to the scenario's values (the same
    as in ``attitude.aem``); ``creation_date`` to now (UTC).
    """
    if not (
        isinstance(step_s, (int, float)) and math.isfinite(step_s) and step_s >= 0.0
    ):
        raise ValueError(
            f"step_s: {step_s!r} must be a finite number >= 0 (0 keeps every output row)"
        )
    sc = result.scenario.to_dict() if result.scenario is not None else {}
    sim = sc.get("simulation") or {}
    craft = sc.get("spacecraft") or {}
    epoch = (
        epoch_utc if epoch_utc is not None else sim.get("epoch_utc", DEFAULT_EPOCH_UTC)
    )
    name = (
        object_name
        if object_name is not None
        else craft.get("name", DEFAULT_OBJECT_NAME)
    )
    oid = object_id if object_id is not None else craft.get("id", DEFAULT_OBJECT_ID)
    base = _utc_naive(epoch)
    created = (
        _dt.datetime.now(_dt.UTC).replace(tzinfo=None)
        if creation_date is None
        else _utc_naive(creation_date)
    )
    if len(result) == 0:
        raise ValueError("write_oem: the result has no rows")
    t_all = np.asarray(result.t, dtype=np.float64)
    if np.any(np.diff(t_all) <= 0.0):
        raise ValueError("write_oem: output times are not strictly increasing")
    rows = select_rows(t_all, float(step_s))
    t = t_all[rows]
    r, v = orbit_states(result, t)
    r_km, v_km_s = r / 1000.0, v / 1000.0

    from .._version import __version__

    lines = [
        "CCSDS_OEM_VERS = 2.0",
        f"COMMENT deploydyn {__version__}: circular orbit of the carrier {_words(result)}",
        "COMMENT Companion of attitude.aem: same object, epoch and frame (EME2000 is taken as the",
        "COMMENT simulation's inertial frame N; no precession/nutation, no orbit perturbations).",
        f"CREATION_DATE = {created:%Y-%m-%dT%H:%M:%S}.{created.microsecond // 1000:03d}",
        f"ORIGINATOR = {ORIGINATOR}",
        "",
        "META_START",
        f"OBJECT_NAME = {_kvn_value('object_name', name)}",
        f"OBJECT_ID = {_kvn_value('object_id', oid)}",
        "CENTER_NAME = EARTH",
        "REF_FRAME = EME2000",
        "TIME_SYSTEM = UTC",
        f"START_TIME = {format_epoch(base, t[0])}",
        f"STOP_TIME = {format_epoch(base, t[-1])}",
    ]
    if t.size > 1:
        lines += [
            "INTERPOLATION = LAGRANGE",
            f"INTERPOLATION_DEGREE = {min(LAGRANGE_DEGREE, t.size - 1)}",
        ]
    lines += ["META_STOP", ""]
    body = [
        " ".join((format_epoch(base, ti), *(_num(x) for x in (*ri, *vi))))
        for ti, ri, vi in zip(t.tolist(), r_km.tolist(), v_km_s.tolist(), strict=True)
    ]
    text = "\n".join(lines + body + [""])
    p = check_output_file(path, OEM_ENDINGS, key="path")
    write_atomic(p, lambda tmp: tmp.write_text(text, encoding="ascii", newline="\n"))
    return int(t.size)


def _words(result: Any) -> str:
    """What the run carries (``config.deployment_words``), for the file's comment."""
    from ..config import deployment_words

    sc = result.scenario.to_dict() if getattr(result, "scenario", None) is not None else {}
    return deployment_words(sc)
