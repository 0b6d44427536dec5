"""CCSDS Attitude Ephemeris Message (AEM, ADM v2, CCSDS 504.0-B-2), KVN form: writer and reader.

    from deploydyn.io import aem
    aem.write_aem(result, "out/attitude.aem")          # epoch, name, id from the scenario
    data = aem.read_aem("out/attitude.aem")             # strict ADM v2 reader
    data.quaternions, data.angvel_deg_s, data.t_s

Frame convention (see also ``docs/formats.md``)
------------------------------------------------
* ``REF_FRAME_A = EME2000`` is the simulation's inertial frame **N** (X to the vernal equinox,
  Z to the pole; docs/model.md "Conventions"). The simulation does not model precession,
  nutation or the difference between EME2000 and the true-of-date frame: N is *taken as* EME2000.
* ``REF_FRAME_B = SC_BODY_1`` is the carrier body frame **B**.
* The quaternion is ``q_NB = q_NO ∘ Λ`` (Hamilton product, scalar first in code): ``q_NO`` is the
  quaternion of the O→N matrix ``dcm_no(t)`` (columns v̂, ĥ, r̂ of the circular orbit at
  ``u = u0 + ω_o t``), Λ the simulated O→B quaternion. It takes the N axes into the B axes:
  ``v_N = R(q_NB) v_B`` with ``R`` the matrix of docs/model.md ("Attitude in closed form"), equivalently ``v_B = A v_N`` with
  ``A = R(q_NB)ᵀ``, the attitude matrix of ADM v2 (Annex on quaternions:
  ``A = [[q1²−q2²−q3²+qc², 2(q1q2+q3qc), 2(q1q3−q2qc)], ...]``), i.e. "the rotation from
  REF_FRAME_A to REF_FRAME_B". In the file it is written **scalar last**: ``Q1 Q2 Q3 QC`` =
  ``(λ1, λ2, λ3, λ0)`` of ``q_NB``, normalised, with the sign chosen continuous from line to
  line (first line: QC ≥ 0).
* ``ATTITUDE_TYPE = QUATERNION/ANGVEL`` with ``ANGVEL_FRAME = SC_BODY_1``: the angular velocity of
  REF_FRAME_B relative to REF_FRAME_A (the absolute rate ω of B, the ``wx/wy/wz`` output columns),
  resolved in body axes, in deg/s.
* Epochs: ``simulation.epoch_utc`` maps t = 0; an output time t is written as epoch + t seconds of
  civil UTC (no leap second is assumed inside the span), with nanosecond resolution.
* ``INTERPOLATION_METHOD = HERMITE``, ``INTERPOLATION_DEGREE = 3``: every line carries the attitude
  and its rate, so a cubic Hermite interpolant uses both (value + first derivative at two nodes).
"""

from __future__ import annotations

import datetime as _dt
import math
import os
import re
from dataclasses import dataclass, field
from decimal import ROUND_HALF_EVEN, Decimal
from typing import TYPE_CHECKING, Any

import numpy as np

from .._output import check_output_file, write_atomic
from ..results import dcm_from_quat  # re-exported (deploydyn.io.aem.dcm_from_quat)

if TYPE_CHECKING:  # pragma: no cover
    from ..results import Result

__all__ = [
    "AEM_NAME",
    "AemData",
    "AemError",
    "AemSegment",
    "DEFAULT_EPOCH_UTC",
    "DEFAULT_OBJECT_ID",
    "DEFAULT_OBJECT_NAME",
    "dcm_from_quat",
    "format_epoch",
    "inertial_attitude",
    "parse_epoch",
    "read_aem",
    "write_aem",
]

#: File name of the AEM in a result directory.
AEM_NAME = "attitude.aem"
DEFAULT_EPOCH_UTC = "2026-01-01T00:00:00"
DEFAULT_OBJECT_NAME = "DEPLOYDYN_SC"
DEFAULT_OBJECT_ID = "NONE"
ORIGINATOR = "DEPLOYDYN"

#: Same constants as the core (crates/deploydyn-core/src/orbit.rs).

_NS = Decimal("0.000000001")


def inertial_attitude(result: Result) -> np.ndarray:
    """Inertial attitude ``q_NB = q_NO ∘ Λ`` (n, 4), scalar first, unit norm, sign continuous.

    Computed by the core (``deploydyn._core.inertial_attitude``: the orbit's O→N matrix, the
    same one the momentum check uses, composed with Λ from the ``q0..q3`` columns), so
    ``R(q_NB) = dcm_no(t) · R(Λ)`` and ``R(q_NB) H_B`` equals the ``KN`` columns.
    """
    from .. import _core

    if result.scenario is None:
        raise ValueError("the result has no scenario: the orbit (and so the inertial attitude) is unknown")
    t = np.asarray(result.t, dtype=np.float64)
    lam = np.stack([result[c] for c in ("q0", "q1", "q2", "q3")], axis=1)
    return _core.inertial_attitude(result.scenario.to_json(), t.tolist(), lam.tolist())


# --------------------------------------------------------------------------------------------
# Epochs
# --------------------------------------------------------------------------------------------
_EPOCH_RE = re.compile(
    r"^(?P<y>\d{4})-(?:(?P<mo>\d{2})-(?P<d>\d{2})|(?P<doy>\d{3}))"
    r"T(?P<h>\d{2}):(?P<mi>\d{2}):(?P<s>\d{2})(?P<f>\.\d*)?Z?$"
)


def _utc_naive(epoch_utc: str | _dt.datetime) -> _dt.datetime:
    if isinstance(epoch_utc, _dt.datetime):
        d = epoch_utc
    else:
        try:
            d = _dt.datetime.fromisoformat(str(epoch_utc).strip())
        except ValueError:
            raise ValueError(f"epoch_utc: {epoch_utc!r} is not an ISO 8601 date-time") from None
    if d.tzinfo is not None:
        d = d.astimezone(_dt.UTC).replace(tzinfo=None)
    return d


def format_epoch(base: _dt.datetime, t_s: float) -> str:
    """``base + t_s`` as ``YYYY-MM-DDThh:mm:ss.fffffffff`` (UTC, nanoseconds, exact decimal sum)."""
    total = (Decimal(base.microsecond) / Decimal(1_000_000) + Decimal(repr(float(t_s)))).quantize(
        _NS, rounding=ROUND_HALF_EVEN
    )
    whole = int(total.to_integral_value(rounding="ROUND_FLOOR"))
    frac = total - whole
    d = base.replace(microsecond=0) + _dt.timedelta(seconds=whole)
    ns = int((frac / _NS).to_integral_value())
    return f"{d:%Y-%m-%dT%H:%M:%S}.{ns:09d}"


def parse_epoch(text: str) -> tuple[_dt.datetime, Decimal]:
    """A CCSDS epoch (``YYYY-MM-DDThh:mm:ss[.f]`` or ``YYYY-DDDThh:mm:ss[.f]``, optional ``Z``)
    as (whole-second datetime, fraction of a second as an exact Decimal)."""
    m = _EPOCH_RE.match(text.strip())
    if not m:
        raise ValueError(f"{text!r} is not a CCSDS epoch (YYYY-MM-DDThh:mm:ss[.d] or YYYY-DDDThh:mm:ss[.d])")
    y = int(m["y"])
    try:
        if m["doy"] is not None:
            day = _dt.datetime(y, 1, 1) + _dt.timedelta(days=int(m["doy"]) - 1)
            if day.year != y or int(m["doy"]) < 1:
                raise ValueError("day of year out of range")
            base = day.replace(hour=int(m["h"]), minute=int(m["mi"]), second=int(m["s"]))
        else:
            base = _dt.datetime(y, int(m["mo"]), int(m["d"]), int(m["h"]), int(m["mi"]), int(m["s"]))
    except ValueError as e:
        raise ValueError(f"{text!r} is not a valid date-time ({e})") from None
    frac = Decimal(m["f"]) if m["f"] and len(m["f"]) > 1 else Decimal(0)
    return base, frac


def _seconds_between(a: tuple[_dt.datetime, Decimal], b: tuple[_dt.datetime, Decimal]) -> float:
    """``b − a`` in seconds (exact to the last written digit before the float conversion)."""
    whole = (b[0] - a[0]) // _dt.timedelta(seconds=1)
    return float(Decimal(int(whole)) + b[1] - a[1])


# --------------------------------------------------------------------------------------------
# Writer
# --------------------------------------------------------------------------------------------
def _num(x: float) -> str:
    """17 significant digits: every binary64 value round-trips exactly."""
    return f"{float(x):.16e}"


def _kvn_value(name: str, value: Any) -> str:
    text = " ".join(str(value).split())
    if not text:
        raise ValueError(f"{name}: must not be empty")
    return text


def write_aem(
    result: Result,
    path: str | os.PathLike[str],
    *,
    epoch_utc: str | _dt.datetime | None = None,
    object_name: str | None = None,
    object_id: str | None = None,
    creation_date: str | _dt.datetime | None = None,
) -> None:
    """Write the inertial attitude history of ``result`` as a CCSDS AEM v2 KVN file.

    One segment, ``ATTITUDE_TYPE = QUATERNION/ANGVEL``, one data line per output row:
    epoch, ``Q1 Q2 Q3 QC`` of ``q_NB`` (EME2000 → SC_BODY_1, scalar last, sign continuous), then
    ω in body axes [deg/s]. ``epoch_utc``, ``object_name`` and ``object_id`` default to the
    scenario's ``simulation.epoch_utc``, ``spacecraft.name``, ``spacecraft.id``;
    ``creation_date`` to now (UTC). See the module docstring for the frame convention.
    """
    sc = result.scenario.to_dict() if result.scenario is not None else {}
    sim = sc.get("simulation") or {}
    craft = sc.get("spacecraft") or {}
    epoch = epoch_utc if epoch_utc is not None else sim.get("epoch_utc", DEFAULT_EPOCH_UTC)
    name = object_name if object_name is not None else craft.get("name", DEFAULT_OBJECT_NAME)
    oid = object_id if object_id is not None else craft.get("id", DEFAULT_OBJECT_ID)
    base = _utc_naive(epoch)
    if creation_date is None:
        created = _dt.datetime.now(_dt.UTC).replace(tzinfo=None)
    else:
        created = _utc_naive(creation_date)
    if len(result) == 0:
        raise ValueError("write_aem: the result has no rows")

    t = np.asarray(result.t, dtype=np.float64)
    if np.any(np.diff(t) <= 0.0):
        raise ValueError("write_aem: output times are not strictly increasing")
    q = inertial_attitude(result)
    w_deg = np.degrees(np.stack([result[c] for c in ("wx_rad_s", "wy_rad_s", "wz_rad_s")], axis=1))
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(w_deg))):
        raise ValueError("write_aem: non-finite attitude or rate in the result")

    from .._version import __version__

    lines = [
        "CCSDS_AEM_VERS = 2.0",
        f"COMMENT deploydyn {__version__}: attitude of the carrier body {_words(result)}",
        "COMMENT Quaternion EME2000 -> SC_BODY_1 (v_B = A(q) v_EME2000), scalar last (Q1 Q2 Q3 QC);",
        "COMMENT EME2000 is taken as the simulation's inertial frame N (no precession/nutation).",
        "COMMENT Angular velocity of SC_BODY_1 relative to EME2000 in SC_BODY_1 axes [deg/s].",
        f"CREATION_DATE = {created:%Y-%m-%dT%H:%M:%S}.{created.microsecond // 1000:03d}",
        f"ORIGINATOR = {ORIGINATOR}",
        "",
        "META_START",
        f"OBJECT_NAME = {_kvn_value('object_name', name)}",
        f"OBJECT_ID = {_kvn_value('object_id', oid)}",
        "REF_FRAME_A = EME2000",
        "REF_FRAME_B = SC_BODY_1",
        "TIME_SYSTEM = UTC",
        f"START_TIME = {format_epoch(base, t[0])}",
        f"STOP_TIME = {format_epoch(base, t[-1])}",
        "ATTITUDE_TYPE = QUATERNION/ANGVEL",
        "ANGVEL_FRAME = SC_BODY_1",
        "INTERPOLATION_METHOD = HERMITE",
        "INTERPOLATION_DEGREE = 3",
        "META_STOP",
        "",
        "DATA_START",
    ]
    body = [
        " ".join((format_epoch(base, ti), *(_num(x) for x in (qi[1], qi[2], qi[3], qi[0], wi[0], wi[1], wi[2]))))
        for ti, qi, wi in zip(t.tolist(), q, w_deg, strict=True)
    ]
    text = "\n".join(lines + body + ["DATA_STOP", ""])
    p = check_output_file(path, (".aem",), key="path", own=True)  # the result directory's own file
    write_atomic(p, lambda tmp: tmp.write_text(text, encoding="ascii", newline="\n"))


# --------------------------------------------------------------------------------------------
# Reader
# --------------------------------------------------------------------------------------------
class AemError(ValueError):
    """A file that is not a valid CCSDS AEM v2 KVN message (``path:line: problem``)."""

    def __init__(self, path: str, line: int | None, problem: str) -> None:
        self.path = path
        self.line = line
        self.problem = problem
        where = f"{path}:{line}" if line else path
        super().__init__(f"{where}: {problem}")


#: Values per data line for each ADM v2 attitude type.
_TYPE_WIDTH = {
    "QUATERNION": 4,
    "QUATERNION/DERIVATIVE": 8,
    "QUATERNION/ANGVEL": 7,
    "EULER_ANGLE": 3,
    "EULER_ANGLE/DERIVATIVE": 6,
    "EULER_ANGLE/ANGVEL": 6,
    "SPIN": 4,
    "SPIN/NUTATION": 7,
    "SPIN/NUTATION_MOM": 7,
}
_HEADER_KEYS = ("CREATION_DATE", "ORIGINATOR", "MESSAGE_ID", "CLASSIFICATION")
_HEADER_REQUIRED = ("CREATION_DATE", "ORIGINATOR")
_META_KEYS = (
    "OBJECT_NAME",
    "OBJECT_ID",
    "CENTER_NAME",
    "REF_FRAME_A",
    "REF_FRAME_B",
    "TIME_SYSTEM",
    "START_TIME",
    "USEABLE_START_TIME",
    "USEABLE_STOP_TIME",
    "STOP_TIME",
    "ATTITUDE_TYPE",
    "EULER_ROT_SEQ",
    "ANGVEL_FRAME",
    "INTERPOLATION_METHOD",
    "INTERPOLATION_DEGREE",
)
_META_REQUIRED = (
    "OBJECT_NAME",
    "OBJECT_ID",
    "REF_FRAME_A",
    "REF_FRAME_B",
    "TIME_SYSTEM",
    "START_TIME",
    "STOP_TIME",
    "ATTITUDE_TYPE",
)
#: ADM v1 keywords that ADM v2 removed: a v2 file carrying one is rejected.
_V1_KEYS = {
    "QUATERNION_TYPE": "the quaternion order is fixed in ADM v2 (scalar last in AEM data lines)",
    "ATTITUDE_DIR": "the direction is REF_FRAME_A -> REF_FRAME_B in ADM v2",
    "RATE_FRAME": "ADM v2 uses ANGVEL_FRAME",
}
_KV_RE = re.compile(r"^([A-Z][A-Z0-9_]*)\s*=\s*(.*?)\s*$")


@dataclass
class AemSegment:
    """One metadata + data block."""

    metadata: dict[str, Any]
    epochs: list[str]
    t_s: np.ndarray  # seconds from START_TIME (exact decimal difference, then float)
    values: np.ndarray  # (n, width) as written
    comments: list[str] = field(default_factory=list)

    @property
    def datetimes(self) -> list[_dt.datetime]:
        """Epochs as naive datetimes (UTC per TIME_SYSTEM; truncated to microseconds)."""
        out = []
        for e in self.epochs:
            base, frac = parse_epoch(e)
            out.append(base + _dt.timedelta(microseconds=int(frac * 1_000_000)))
        return out

    @property
    def quaternions(self) -> np.ndarray | None:
        """(n, 4) ``Q1 Q2 Q3 QC`` (scalar last) for the QUATERNION* types, else None."""
        if str(self.metadata["ATTITUDE_TYPE"]).startswith("QUATERNION"):
            return self.values[:, 0:4]
        return None

    @property
    def angvel_deg_s(self) -> np.ndarray | None:
        """(n, 3) angular velocity [deg/s] in ANGVEL_FRAME for the */ANGVEL types, else None."""
        kind = str(self.metadata["ATTITUDE_TYPE"])
        if kind == "QUATERNION/ANGVEL":
            return self.values[:, 4:7]
        if kind == "EULER_ANGLE/ANGVEL":
            return self.values[:, 3:6]
        return None


@dataclass
class AemData:
    """A parsed AEM: header, segments; the shortcuts refer to the first segment."""

    header: dict[str, Any]
    segments: list[AemSegment]

    @property
    def metadata(self) -> dict[str, Any]:
        return self.segments[0].metadata

    @property
    def epochs(self) -> list[str]:
        return self.segments[0].epochs

    @property
    def t_s(self) -> np.ndarray:
        return self.segments[0].t_s

    @property
    def datetimes(self) -> list[_dt.datetime]:
        return self.segments[0].datetimes

    @property
    def quaternions(self) -> np.ndarray | None:
        return self.segments[0].quaternions

    @property
    def angvel_deg_s(self) -> np.ndarray | None:
        return self.segments[0].angvel_deg_s

    # short alias used in the tests and docs
    @property
    def angvel(self) -> np.ndarray | None:
        return self.angvel_deg_s


def _strip_comment_text(line: str) -> str:
    return line[len("COMMENT") :].strip()


def read_aem(path: str | os.PathLike[str]) -> AemData:
    """Read a CCSDS AEM **v2** KVN file strictly (raises :class:`AemError`).

    Checked: ``CCSDS_AEM_VERS = 2.0`` first; the mandatory header keys (CREATION_DATE, ORIGINATOR)
    and metadata keys (OBJECT_NAME, OBJECT_ID, REF_FRAME_A, REF_FRAME_B, TIME_SYSTEM, START_TIME,
    STOP_TIME, ATTITUDE_TYPE); ANGVEL_FRAME for */ANGVEL types and EULER_ROT_SEQ for Euler types;
    no ADM v1 keyword (QUATERNION_TYPE, ATTITUDE_DIR, RATE_FRAME), no unknown or repeated key;
    metadata keys in the standard's order; the number of values on each data line; epochs
    increasing and inside START_TIME..STOP_TIME; unit quaternions (|q| − 1 < 1e-9).
    """
    p = os.fspath(path)
    try:
        with open(p, encoding="utf-8") as fh:
            raw_lines = fh.read().splitlines()
    except UnicodeDecodeError as e:
        raise AemError(p, None, f"not a text file ({e})") from None
    except OSError as e:
        raise AemError(p, None, f"cannot be read ({e.strerror or e})") from None

    lines = [(i + 1, ln.strip()) for i, ln in enumerate(raw_lines)]
    lines = [(n, ln) for n, ln in lines if ln]
    if not lines:
        raise AemError(p, None, "empty file")

    pos = 0

    def err(n: int | None, msg: str) -> AemError:
        return AemError(p, n, msg)

    # -- version line
    n0, first = lines[0]
    m = _KV_RE.match(first)
    if not m or m.group(1) != "CCSDS_AEM_VERS":
        raise err(n0, f"the first line must be 'CCSDS_AEM_VERS = 2.0', found {first[:60]!r}")
    vers = m.group(2)
    if vers not in ("2.0", "2"):
        raise err(n0, f"CCSDS_AEM_VERS = {vers!r}: only ADM v2 (2.0) is accepted")
    header: dict[str, Any] = {"CCSDS_AEM_VERS": vers, "COMMENT": []}
    pos = 1

    # -- header
    seen_key = False
    while pos < len(lines) and lines[pos][1] != "META_START":
        n, ln = lines[pos]
        if ln.startswith("COMMENT"):
            if seen_key:
                raise err(n, "COMMENT lines are allowed only at the start of the header")
            header["COMMENT"].append(_strip_comment_text(ln))
            pos += 1
            continue
        m = _KV_RE.match(ln)
        if not m:
            raise err(n, f"expected 'KEY = value' in the header, found {ln[:60]!r}")
        key, value = m.group(1), m.group(2)
        if key in _V1_KEYS:
            raise err(n, f"{key} is an ADM v1 keyword, not allowed in a v2 file ({_V1_KEYS[key]})")
        if key not in _HEADER_KEYS:
            raise err(n, f"unknown header keyword {key}")
        if key in header:
            raise err(n, f"{key} given twice")
        if not value:
            raise err(n, f"{key} has no value")
        header[key] = value
        seen_key = True
        pos += 1
    for key in _HEADER_REQUIRED:
        if key not in header:
            raise err(None, f"mandatory header keyword {key} is missing")
    try:
        parse_epoch(header["CREATION_DATE"])
    except ValueError as e:
        raise err(None, f"CREATION_DATE: {e}") from None

    # -- segments
    segments: list[AemSegment] = []
    while pos < len(lines):
        n, ln = lines[pos]
        if ln != "META_START":
            raise err(n, f"expected META_START, found {ln[:60]!r}")
        meta_line = n
        pos += 1
        meta: dict[str, Any] = {"COMMENT": []}
        last_index = -1
        seen_key = False
        while True:
            if pos >= len(lines):
                raise err(None, "META_STOP missing at the end of the file")
            n, ln = lines[pos]
            pos += 1
            if ln == "META_STOP":
                break
            if ln.startswith("COMMENT"):
                if seen_key:
                    raise err(n, "COMMENT lines are allowed only at the start of the metadata")
                meta["COMMENT"].append(_strip_comment_text(ln))
                continue
            m = _KV_RE.match(ln)
            if not m:
                raise err(n, f"expected 'KEY = value' in the metadata, found {ln[:60]!r}")
            key, value = m.group(1), m.group(2)
            if key in _V1_KEYS:
                raise err(n, f"{key} is an ADM v1 keyword, not allowed in a v2 file ({_V1_KEYS[key]})")
            if key not in _META_KEYS:
                raise err(n, f"unknown metadata keyword {key}")
            if key in meta:
                raise err(n, f"{key} given twice")
            idx = _META_KEYS.index(key)
            if idx < last_index:
                raise err(n, f"{key} is out of order (ADM v2 metadata order: {', '.join(_META_KEYS)})")
            last_index = idx
            if not value:
                raise err(n, f"{key} has no value")
            meta[key] = value
            seen_key = True
        for key in _META_REQUIRED:
            if key not in meta:
                raise err(meta_line, f"mandatory metadata keyword {key} is missing")
        kind = meta["ATTITUDE_TYPE"]
        if kind not in _TYPE_WIDTH:
            raise err(meta_line, f"ATTITUDE_TYPE = {kind!r} is not an ADM v2 AEM type ({', '.join(_TYPE_WIDTH)})")
        if kind.endswith("/ANGVEL") and "ANGVEL_FRAME" not in meta:
            raise err(meta_line, f"ANGVEL_FRAME is mandatory for ATTITUDE_TYPE = {kind}")
        if kind.startswith("EULER_ANGLE") and "EULER_ROT_SEQ" not in meta:
            raise err(meta_line, f"EULER_ROT_SEQ is mandatory for ATTITUDE_TYPE = {kind}")
        if "INTERPOLATION_DEGREE" in meta:
            d = meta["INTERPOLATION_DEGREE"]
            if not re.fullmatch(r"\d+", d) or int(d) < 1:
                raise err(meta_line, f"INTERPOLATION_DEGREE = {d!r} must be a positive integer")
            meta["INTERPOLATION_DEGREE"] = int(d)
        times: dict[str, tuple[_dt.datetime, Decimal]] = {}
        for key in ("START_TIME", "STOP_TIME", "USEABLE_START_TIME", "USEABLE_STOP_TIME"):
            if key in meta:
                try:
                    times[key] = parse_epoch(meta[key])
                except ValueError as e:
                    raise err(meta_line, f"{key}: {e}") from None
        start, stop = times["START_TIME"], times["STOP_TIME"]
        if _seconds_between(start, stop) < 0:
            raise err(meta_line, "STOP_TIME is before START_TIME")

        # data block
        if pos >= len(lines) or lines[pos][1] != "DATA_START":
            raise err(lines[pos][0] if pos < len(lines) else None, "expected DATA_START after META_STOP")
        pos += 1
        width = _TYPE_WIDTH[kind]
        epochs: list[str] = []
        t_rel: list[float] = []
        rows: list[list[float]] = []
        comments: list[str] = []
        prev: float | None = None
        while True:
            if pos >= len(lines):
                raise err(None, "DATA_STOP missing at the end of the file")
            n, ln = lines[pos]
            pos += 1
            if ln == "DATA_STOP":
                break
            if ln.startswith("COMMENT"):
                if rows:
                    raise err(n, "COMMENT lines are allowed only at the start of the data")
                comments.append(_strip_comment_text(ln))
                continue
            parts = ln.split()
            if len(parts) != width + 1:
                raise err(n, f"{len(parts) - 1} values on a data line, ATTITUDE_TYPE = {kind} needs {width}")
            try:
                ep = parse_epoch(parts[0])
            except ValueError as e:
                raise err(n, str(e)) from None
            try:
                vals = [float(x) for x in parts[1:]]
            except ValueError:
                raise err(n, f"a value on the data line is not a number: {ln[:80]!r}") from None
            if not all(math.isfinite(v) for v in vals):
                raise err(n, "non-finite value on a data line")
            dt = _seconds_between(start, ep)
            if dt < 0 or _seconds_between(ep, stop) < 0:
                raise err(n, f"epoch {parts[0]} is outside START_TIME..STOP_TIME")
            if prev is not None and dt <= prev:
                raise err(n, f"epoch {parts[0]} does not increase")
            prev = dt
            if kind.startswith("QUATERNION"):
                norm = math.sqrt(sum(v * v for v in vals[:4]))
                if abs(norm - 1.0) > 1e-9:
                    raise err(n, f"quaternion norm {norm!r} is not 1")
            epochs.append(parts[0])
            t_rel.append(dt)
            rows.append(vals)
        if not rows:
            raise err(None, "a data block has no data lines")
        segments.append(
            AemSegment(
                metadata=meta,
                epochs=epochs,
                t_s=np.asarray(t_rel, dtype=np.float64),
                values=np.asarray(rows, dtype=np.float64).reshape(-1, width),
                comments=comments,
            )
        )
    if not segments:
        raise err(None, "no META_START: the file has no segment")
    return AemData(header=header, segments=segments)


def _words(result: Any) -> str:
    """What the run carries (``config.deployment_words``), for the file's comment."""
    from ..config import deployment_words

    sc = result.scenario.to_dict() if getattr(result, "scenario", None) is not None else {}
    return deployment_words(sc)
