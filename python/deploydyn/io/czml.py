"""CZML (Cesium Language) export of a run: the carrier's orbit and attitude, so the run plays in CesiumJS.

    from deploydyn.io import czml
    czml.write_czml(result, "out/deploydyn.czml")       # needs the 'export' extra (czml3)
    doc = czml.czml_document(result)                    # a czml3.Document

Conventions (see also ``docs/formats.md``)
-------------------------------------------
* ``position``: ``referenceFrame = INERTIAL``, Cartesian samples [m] of the circular orbit in N
  (``deploydyn.io.oem.orbit_states``: the core's O→N matrix, the same as the AEM's), seconds from
  the packet ``epoch`` = ``simulation.epoch_utc``, Lagrange interpolation of degree 5. CesiumJS
  takes INERTIAL as ICRF and turns it into its Earth-fixed frame at each time (ICRF→ITRF when
  the application has preloaded the ICRF data, else its TEME→pseudo-fixed rotation by GMST).
* ``orientation.unitQuaternion``: ``[X, Y, Z, W]`` (scalar last) of the rotation that takes a
  vector in the body axes B into CesiumJS's **Earth-fixed** axes F: CesiumJS draws an entity with
  the model matrix ``[Matrix3.fromQuaternion(q) | position]`` and ``position`` already in F
  (``Entity.computeModelMatrix``), so a CZML orientation has no INERTIAL option. We write
  ``q_FB = q_FN ∘ q_NB``: q_NB is the AEM's inertial attitude (``_core.inertial_attitude``,
  v_N = R(q_NB) v_B) and q_FN the Earth's rotation by the Greenwich mean sidereal angle θ
  (IAU 1982, UT1 taken as UTC; v_F = Rz(θ)ᵀ v_N), the same rotation CesiumJS applies to the
  INERTIAL positions when no ICRF data is loaded, so position and attitude stay consistent.
  Linear interpolation of the quaternion (CesiumJS interpolates rotations through their
  axis–angle differences), sign continuous from sample to sample.
* ``availability`` and the document clock span the run's first to last output time.
"""

from __future__ import annotations

import datetime as _dt
import math
import os
from decimal import ROUND_CEILING, ROUND_HALF_EVEN, Decimal
from typing import TYPE_CHECKING, Any

import numpy as np

from .._output import check_output_file, write_atomic
from .aem import (
    DEFAULT_EPOCH_UTC,
    DEFAULT_OBJECT_ID,
    DEFAULT_OBJECT_NAME,
    _utc_naive,
    _words,
    inertial_attitude,
)
from .oem import orbit_states, select_rows

if TYPE_CHECKING:  # pragma: no cover
    from ..results import Result

__all__ = ["CZML_NAME", "czml_document", "fixed_attitude", "gmst_rad", "write_czml"]

#: File name of the CZML document in a result directory.
CZML_NAME = "deploydyn.czml"
#: Endings of a CZML file that an export may replace (:func:`deploydyn._output.check_output_file`).
CZML_ENDINGS = (".czml", ".json")
_US = Decimal("0.000001")


# --------------------------------------------------------------------------------------------
# Earth rotation (only to express the inertial attitude in CesiumJS's Earth-fixed axes)
# --------------------------------------------------------------------------------------------
def gmst_rad(base: _dt.datetime, t_s: np.ndarray) -> np.ndarray:
    """Greenwich mean sidereal angle [rad] at ``base + t_s`` (UTC, taken as UT1), IAU 1982 model.

    GMST(0h UT1) = 24110.54841 s + 8640184.812866 s T + 0.093104 s T² − 6.2e-6 s T³ (T in Julian
    centuries from J2000.0 to 0h), advanced through the day at 1.002737909350795 + 5.9006e-11 T
    − 5.9e-15 T² sidereal seconds per second. Returned unwrapped (not reduced modulo 2π).
    """
    t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
    out = np.empty(t.shape)
    j2000 = _dt.datetime(2000, 1, 1, 12, 0, 0)
    for k, tk in enumerate(t.tolist()):
        d = base + _dt.timedelta(seconds=tk)
        midnight = d.replace(hour=0, minute=0, second=0, microsecond=0)
        sec = (d - midnight).total_seconds()
        big_t = ((midnight - j2000).total_seconds() / 86400.0) / 36525.0
        g0 = 24110.54841 + big_t * (
            8640184.812866 + big_t * (0.093104 - 6.2e-6 * big_t)
        )
        ratio = 1.002737909350795 + big_t * (5.9006e-11 - 5.9e-15 * big_t)
        out[k] = (g0 + ratio * sec) * (2.0 * math.pi / 86400.0)
    return out


def _quat_mul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product of (n, 4) scalar-first quaternions."""
    p0, p1, p2, p3 = p.T
    q0, q1, q2, q3 = q.T
    return np.stack(
        [
            p0 * q0 - p1 * q1 - p2 * q2 - p3 * q3,
            p0 * q1 + p1 * q0 + p2 * q3 - p3 * q2,
            p0 * q2 - p1 * q3 + p2 * q0 + p3 * q1,
            p0 * q3 + p1 * q2 - p2 * q1 + p3 * q0,
        ],
        axis=1,
    )


def _sign_continuous(q: np.ndarray) -> np.ndarray:
    q = np.array(q, dtype=np.float64)
    for i in range(1, q.shape[0]):
        if float(np.dot(q[i], q[i - 1])) < 0.0:
            q[i] = -q[i]
    return q


def fixed_attitude(
    result: Result, epoch_utc: str | _dt.datetime | None = None
) -> np.ndarray:
    """q_FB (n, 4), scalar first: body B → CesiumJS's Earth-fixed axes F (v_F = R(q_FB) v_B)."""
    base = _utc_naive(epoch_utc if epoch_utc is not None else _epoch_of(result))
    q_nb = np.asarray(inertial_attitude(result), dtype=np.float64)
    theta = gmst_rad(base, np.asarray(result.t, dtype=np.float64))
    q_fn = np.stack(
        [
            np.cos(theta / 2),
            np.zeros_like(theta),
            np.zeros_like(theta),
            -np.sin(theta / 2),
        ],
        axis=1,
    )
    q = _quat_mul(q_fn, q_nb)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return _sign_continuous(q)


# --------------------------------------------------------------------------------------------
# Document
# --------------------------------------------------------------------------------------------
def _epoch_of(result: Result) -> str:
    sc = result.scenario.to_dict() if result.scenario is not None else {}
    return str((sc.get("simulation") or {}).get("epoch_utc", DEFAULT_EPOCH_UTC))


def _iso(base: _dt.datetime, t_s: float, *, up: bool = False) -> str:
    """``base + t_s`` as ISO 8601 UTC with microseconds and a ``Z`` (rounded up when ``up``)."""
    total = (
        Decimal(base.microsecond) / Decimal(1_000_000) + Decimal(repr(float(t_s)))
    ).quantize(_US, rounding=ROUND_CEILING if up else ROUND_HALF_EVEN)
    whole = int(total.to_integral_value(rounding="ROUND_FLOOR"))
    us = int(((total - whole) / _US).to_integral_value())
    d = base.replace(microsecond=0) + _dt.timedelta(seconds=whole)
    return f"{d:%Y-%m-%dT%H:%M:%S}.{us:06d}Z"


def czml_document(
    result: Result,
    *,
    step_s: float = 0.0,
    epoch_utc: str | _dt.datetime | None = None,
    object_name: str | None = None,
    object_id: str | None = None,
) -> Any:
    """The run as a ``czml3.Document``: a document packet (clock) and one spacecraft packet.

    ``step_s`` thins the samples to one every ``step_s`` seconds (0, the default, keeps every
    output row; first and last always kept).
    """
    from .._extras import need

    need("czml3", "CZML export")
    from czml3 import Document, Packet
    from czml3.enums import (
        ClockRanges,
        ClockSteps,
        InterpolationAlgorithms,
        ReferenceFrames,
    )
    from czml3.properties import (
        Box,
        BoxDimensions,
        Clock,
        Color,
        Label,
        Material,
        Orientation,
        Path,
        Point,
        PolylineMaterial,
        Position,
        SolidColorMaterial,
    )
    from czml3.types import TimeInterval

    if result.scenario is None:
        raise ValueError("the result has no scenario: its orbit and epoch are unknown")
    if len(result) == 0:
        raise ValueError("write_czml: the result has no rows")
    if not (
        isinstance(step_s, (int, float)) and math.isfinite(step_s) and step_s >= 0.0
    ):
        raise ValueError(
            f"step_s: {step_s!r} must be a finite number >= 0 (0 keeps every output row)"
        )
    t_all = np.asarray(result.t, dtype=np.float64)
    if np.any(np.diff(t_all) <= 0.0):
        raise ValueError("write_czml: output times are not strictly increasing")
    sc = result.scenario.to_dict()
    craft = sc.get("spacecraft") or {}
    base = _utc_naive(epoch_utc if epoch_utc is not None else _epoch_of(result))
    name = (
        object_name
        if object_name is not None
        else str(craft.get("name", DEFAULT_OBJECT_NAME))
    )
    oid = (
        object_id if object_id is not None else str(craft.get("id", DEFAULT_OBJECT_ID))
    )

    rows = select_rows(t_all, float(step_s))
    t = t_all[rows]
    r_n, _v = orbit_states(result, t)
    q_fb = fixed_attitude(result, base)[rows]
    if not (np.all(np.isfinite(r_n)) and np.all(np.isfinite(q_fb))):
        raise ValueError("write_czml: non-finite position or attitude in the result")

    epoch = _iso(base, 0.0)
    start, stop = _iso(base, float(t[0])), _iso(base, float(t[-1]), up=True)
    pos: list[float] = []
    for ti, ri in zip(t.tolist(), r_n.tolist(), strict=True):
        pos += [ti, *ri]
    att: list[float] = []
    for ti, qi in zip(t.tolist(), q_fb.tolist(), strict=True):
        att += [ti, qi[1], qi[2], qi[3], qi[0]]  # [X, Y, Z, W]

    entity_id = name if oid in ("", DEFAULT_OBJECT_ID) else f"{name} ({oid})"
    from .._version import __version__

    doc = Packet(
        id="document",
        name=f"deploydyn {__version__}: {name}",
        version="1.0",
        clock=Clock(
            interval=TimeInterval(start=start, end=stop),
            currentTime=start,
            multiplier=10,
            range=ClockRanges.LOOP_STOP,
            step=ClockSteps.SYSTEM_CLOCK_MULTIPLIER,
        ),
    )
    craft_packet = Packet(
        id=entity_id,
        name=name,
        description=(
            f"Carrier body B of a deploydyn run {_words(result)}: position on the scenario's circular orbit "
            "(INERTIAL = the simulation's frame N, taken as EME2000), orientation body → Earth-fixed."
        ),
        availability=TimeInterval(start=start, end=stop),
        position=Position(
            referenceFrame=ReferenceFrames.INERTIAL,
            epoch=epoch,
            cartesian=pos,
            interpolationAlgorithm=InterpolationAlgorithms.LAGRANGE,
            interpolationDegree=min(5, max(1, t.size - 1)),
        ),
        orientation=Orientation(
            epoch=epoch,
            unitQuaternion=att,
            interpolationAlgorithm=InterpolationAlgorithms.LINEAR,
            interpolationDegree=1,
        ),
        point=Point(color=Color(rgba=[255, 200, 0, 255]), pixelSize=6),
        box=Box(
            dimensions=BoxDimensions(cartesian=[2.0, 2.0, 2.0]),
            material=Material(
                solidColor=SolidColorMaterial(color=Color(rgba=[200, 200, 220, 255]))
            ),
        ),
        label=Label(text=name, show=True),
        path=Path(
            show=True,
            width=1.5,
            leadTime=0,
            trailTime=float(t[-1] - t[0]),
            material=PolylineMaterial(
                solidColor=SolidColorMaterial(color=Color(rgba=[255, 200, 0, 160]))
            ),
        ),
    )
    return Document(packets=[doc, craft_packet])


def write_czml(
    result: Result,
    path: str | os.PathLike[str],
    *,
    step_s: float = 0.0,
    epoch_utc: str | _dt.datetime | None = None,
    object_name: str | None = None,
    object_id: str | None = None,
) -> int:
    """Write :func:`czml_document` to ``path`` (compact JSON); returns the number of samples."""
    doc = czml_document(
        result,
        step_s=step_s,
        epoch_utc=epoch_utc,
        object_name=object_name,
        object_id=object_id,
    )
    text = doc.dumps()
    p = check_output_file(path, CZML_ENDINGS, key="path")
    write_atomic(p, lambda tmp: tmp.write_text(text, encoding="utf-8", newline="\n"))
    return len(doc.packets[1].position.cartesian.values) // 4
