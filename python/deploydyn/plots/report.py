"""One self-contained interactive HTML report of a run (``DIR/report.html``).

    from deploydyn.plots import report
    report.write_report(result, "out/paper/report.html", wall_s=1.9)

The page works offline: plotly.js is embedded inline once, from the installed plotly wheel
(``plotly.offline.get_plotlyjs()``, the bundle ``include_plotlyjs=True`` writes); there are no CDN
links, fonts, MathJax or images to fetch. It holds the headline numbers (with the gravity-gradient
torque also its peak, the Jacobi drift and the libration block), an animated 3D view of the
spacecraft in the orbital frame O, interactive versions of the paper's figures 6–9, of the
momentum error and (gravity gradient on) of the libration figure 10, the carried bodies and the
run's warnings as a table, and the scenario as a table. A result without rows gives the page
without the view and the figures, saying "no rows".

The carried bodies are drawn from what the core says: ``_core.body_sketch(scenario, t)`` returns
each body's parts at the frame times (points and triangles in B about C1, from the kind's own
``sketch`` in ``crates/deploydyn-core/src/mass/kinds/``, with the same laws and splines as its
mass properties) and a role per part (drum, line, panel, solid, outline, point, diamond) that
says how to show it; nothing here knows a kind. The system centre of mass C comes from the
``rCx_m..rCz_m`` columns. A body the core cannot rebuild (a table whose CSV has moved) is noted
under the view.

The 3D view has two scenes with equal axes, both in O axes (x along the velocity, y the orbit
normal, z the zenith) and turning with the simulated attitude Λ (``p_O = R(Λ) p_B``):
the whole spacecraft to scale with its origin at C (a 15 m ring dominates once deployed: that is
the physics), and, with carried bodies, a close-up of the bus with its origin at the carrier
centre of mass C1. The bus is drawn as the box ``spacecraft.size_m`` when the scenario gives
it, else as the uniform box with the carrier's mass and principal moments of inertia. The frames are output rows, dense during the deployments (every body's
programme window from the summary) and sparse after (:func:`frame_rows`); the caption gives the
real times, and the view opens at the first frame at/after every body's end of deployment.
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._output import check_output_file, write_atomic
from ..config import deployment_title, scenario_bodies

if TYPE_CHECKING:  # pragma: no cover
    from ..results import Result

__all__ = ["REPORT_NAME", "N_FRAMES", "write_report", "report_html", "spacecraft_geometry", "scenario_bodies"]

#: File name of the report in a result directory.
REPORT_NAME = "report.html"
#: Number of animation frames of the 3D view (dense during the deployments, sparse after).
N_FRAMES = 121
#: Share of the frames spread over the deployments (at least; more when they take more of the run).
DENSE_SHARE = 0.6
#: Points per time-series trace at most (longer series are decimated).
MAX_POINTS = 1500
#: The element ids the browser test relies on.
VIEW3D_ID = "view3d"

_AXIS_COLORS = ("#d62728", "#2ca02c", "#1f77b4")  # body x, y, z
_BUS_COLOR = "#5b6b7c"
_DRUM_COLOR = "#9c7a1c"
#: Colours of the carried bodies, in scenario order (the first ring keeps the 0.1 orange).
_BODY_COLORS = ("#ff7f0e", "#9467bd", "#17becf", "#e377c2", "#8c564b", "#bcbd22", "#1f77b4", "#d62728")
_SERIES_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#17becf", "#e377c2", "#8c564b")
_PLOT_CONFIG = {"displaylogo": False, "responsive": True}


# --------------------------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------------------------
def _scenario_dict(result: Result) -> dict[str, Any]:
    return result.scenario.to_dict() if result.scenario is not None else {}


def _rigid(result: Result) -> bool:
    """True when the run carries no body (fixed geometry)."""
    return not scenario_bodies(_scenario_dict(result))


def _antenna_ring(result: Result) -> bool:
    """True when the run has the ring named ``antenna`` (the 0.1 s, ψ, r_k columns describe it):
    the core wrote its columns."""
    return "antenna_psi_rad" in result and "antenna_rk_m" in result


def _gravity_gradient(result: Result) -> bool:
    """True when the gravity-gradient torque is on and the zenith angle was written."""
    torque = _scenario_dict(result).get("torque") or {}
    return bool(torque.get("gravity_gradient")) and "zenith_angle_deg" in result


#: Gravitational parameter of the Earth [m^3/s^2] and its equatorial radius [m] (orbital rate of the time axis).
_MU_EARTH = 3.986004418e14
_R_EARTH = 6378137.0


def orbit_rate(result: Result) -> float | None:
    """ω_o of the circular orbit [rad/s], or None without an orbit altitude."""
    alt = (_scenario_dict(result).get("orbit") or {}).get("altitude_m")
    if not isinstance(alt, (int, float)):
        return None
    return math.sqrt(_MU_EARTH / (_R_EARTH + float(alt)) ** 3)


def _num(x: Any, spec: str = ".6g") -> str:
    if isinstance(x, bool) or x is None:
        return "–" if x is None else str(x)
    if isinstance(x, (int, float, np.floating, np.integer)):
        v = float(x)
        if not math.isfinite(v):
            return "–"
        return format(v, spec)
    return html.escape(str(x))


def _decimation(n: int, max_points: int = MAX_POINTS) -> np.ndarray:
    """Indices of at most ``max_points`` evenly strided rows, the last row always included."""
    if n <= max_points:
        return np.arange(n)
    step = math.ceil(n / max_points)
    idx = np.arange(0, n, step)
    if idx[-1] != n - 1:
        idx = np.append(idx, n - 1)
    return idx


def _envelope(t: np.ndarray, y: np.ndarray, max_points: int = MAX_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """Decimate an error series keeping its peaks: the maximum of each bin, at its own time."""
    n = len(y)
    if n <= max_points:
        return t, y
    step = math.ceil(n / max_points)
    nb = math.ceil(n / step)
    pad = nb * step - n
    yy = np.concatenate([y, np.full(pad, -np.inf)]).reshape(nb, step)
    arg = np.argmax(np.where(np.isnan(yy), -np.inf, yy), axis=1) + np.arange(nb) * step
    arg = np.minimum(arg, n - 1)
    return t[arg], y[arg]


def _bus_box_dims(sc: Mapping[str, Any]) -> np.ndarray:
    """Edge lengths (x, y, z) of the bus: ``spacecraft.size_m`` when given, else the uniform box
    with the carrier's mass and principal moments."""
    craft = sc.get("spacecraft") or {}
    if craft.get("size_m") is not None:
        return np.asarray(craft["size_m"], dtype=float)
    m = float(craft.get("mass_kg") or 1.0)
    inertia = np.asarray(craft.get("inertia_kgm2") or [1.0, 1.0, 1.0], dtype=float)
    j = np.diag(inertia) if inertia.shape == (3, 3) else inertia  # a full tensor: its diagonal
    jx, jy, jz = (float(v) for v in j)
    sq = 6.0 / m * np.array([jy + jz - jx, jx + jz - jy, jx + jy - jz])
    dims = np.sqrt(np.clip(sq, 0.0, None))
    floor = 0.15 * float(dims.max() or 1.0)
    return np.maximum(dims, floor)


def _box_mesh(dims: np.ndarray) -> tuple[np.ndarray, tuple[list[int], list[int], list[int]]]:
    hx, hy, hz = 0.5 * dims
    v = np.array(
        [[sx * hx, sy * hy, sz * hz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float
    )
    # vertex index = 4*ix + 2*iy + iz
    faces = [
        (0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5),  # x = -, x = +
        (0, 4, 5), (0, 5, 1), (2, 3, 7), (2, 7, 6),  # y = -, y = +
        (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3),  # z = -, z = +
    ]  # fmt: skip
    i, j, k = (list(c) for c in zip(*faces, strict=True))
    return v, (i, j, k)


def _axes_lines(length: float) -> list[np.ndarray]:
    return [np.array([[0.0, 0.0, 0.0], length * e]) for e in np.eye(3)]


def _frame_rows(n: int, n_frames: int = N_FRAMES) -> np.ndarray:
    """``n_frames`` rows spread evenly over ``n`` rows (the first and the last included)."""
    if n == 0:
        return np.zeros(0, dtype=int)
    return np.unique(np.round(np.linspace(0, n - 1, min(n, n_frames))).astype(int))


def deployment_windows(result: Result) -> list[tuple[str, float, float]]:
    """Every carried body's programme window ``(name, start_s, end_s)`` from the summary's
    ``bodies`` (the core's schedule), in time order; a window of zero length is left out."""
    out = []
    for name, b in (result.summary.get("bodies") or {}).items():
        if not isinstance(b, Mapping):
            continue
        a, e = b.get("start_s"), b.get("end_s")
        if isinstance(a, (int, float)) and isinstance(e, (int, float)) and math.isfinite(a) and math.isfinite(e) and e > a:
            out.append((str(name), float(a), float(e)))
    return sorted(out, key=lambda w: (w[1], w[2], w[0]))


def _union(windows: Sequence[tuple[str, float, float]], t0: float, t1: float) -> list[tuple[float, float]]:
    """The union of the windows within [t0, t1], as disjoint sorted intervals."""
    out: list[list[float]] = []
    for _, a, e in sorted(windows, key=lambda w: w[1]):
        a, e = max(a, t0), min(e, t1)
        if e <= a:
            continue
        if out and a <= out[-1][1]:
            out[-1][1] = max(out[-1][1], e)
        else:
            out.append([a, e])
    return [(a, e) for a, e in out]


def frame_rows(result: Result, n_frames: int = N_FRAMES) -> np.ndarray:
    """The result rows shown as animation frames: dense during the deployments, sparse after.

    At least :data:`DENSE_SHARE` of the frames (or the share of the run the deployments take,
    when larger) go to the union of every body's programme window (:func:`deployment_windows`),
    each of its disjoint spans from the row at/before its start to the first row at/after its
    end; a span gets half of them in equal parts and half in proportion to its length (a 20 s
    panel deployment before a 300 s ring is not left with a handful), spread evenly over its
    rows. The rest spread evenly over the other rows, the first and the last row included. A
    span with fewer output rows than its share gets every row it has (frames are output rows,
    never interpolated) and the frames it cannot use go to the other spans, then to the rest of
    the run. A run without a window gets evenly spread frames."""
    t = np.asarray(result.t, dtype=float)
    n = len(t)
    if n <= n_frames:
        return np.arange(n)
    spans = _union(deployment_windows(result), float(t[0]), float(t[-1]))
    if not spans:
        return _frame_rows(n, n_frames)
    inside = np.zeros(n, dtype=bool)
    span_rows = []
    for a, e in spans:
        lo = max(int(np.searchsorted(t, a, side="right")) - 1, 0)  # the row at/just before the start
        hi = min(int(np.searchsorted(t, e - 1e-9 * max(1.0, abs(e)), side="left")), n - 1)  # first at/after the end
        inside[lo : hi + 1] = True
        span_rows.append(np.arange(lo, hi + 1))
    lengths = np.array([e - a for a, e in spans])
    total = float(t[-1] - t[0])
    n_dense = min(max(math.ceil(DENSE_SHARE * n_frames), round(float(lengths.sum()) / total * n_frames)), n_frames)
    want = n_dense * (0.5 / len(spans) + 0.5 * lengths / lengths.sum())
    cap = np.array([len(r) for r in span_rows], dtype=float)
    alloc = np.minimum(want, cap)
    for _ in range(len(spans)):  # what a full span cannot use goes to the others, by their share
        spare = n_dense - alloc.sum()
        room = alloc < cap
        if spare < 0.5 or not room.any():
            break
        alloc = np.minimum(cap, alloc + spare * np.where(room, want, 0.0) / want[room].sum())
    picks = [r[_frame_rows(len(r), max(int(round(k)), 2))] for r, k in zip(span_rows, alloc, strict=True)]
    dense = np.unique(np.concatenate(picks))
    rest_rows = np.nonzero(~inside)[0]
    n_rest = n_frames - len(dense)
    rest = rest_rows[_frame_rows(len(rest_rows), n_rest)] if len(rest_rows) and n_rest > 0 else rest_rows[:0]
    rows = np.unique(np.concatenate([dense, rest, [0, n - 1]])).astype(int)
    if len(rows) < n_frames:  # spans that met or overlapped: top up with evenly spread rows
        unused = np.setdiff1d(np.arange(n), rows)
        rows = np.union1d(rows, unused[_frame_rows(len(unused), n_frames - len(rows))])
    return rows


# --------------------------------------------------------------------------------------------
# Carried bodies: the resolved list and the drawing geometry of each (read from the columns)
# --------------------------------------------------------------------------------------------
def _part(
    name: str, kind: str, pts: np.ndarray, style: dict[str, Any], *, body: str, near: bool, faces: Any = None
) -> dict[str, Any]:
    """One drawn element: ``pts`` (n_frames, m, 3) in B about C1; ``kind`` "mesh3d", "lines" or
    "markers"; ``near``: part of the close-up of the bus."""
    return {"name": name, "kind": kind, "pts": pts, "style": style, "body": body, "near": near, "faces": faces}


#: How each role of a drawn part is shown: (plotly trace kind, style; "body" = the body's colour).
_ROLE_STYLE: dict[str, tuple[str, dict[str, Any]]] = {
    "drum": ("mesh3d", {"color": _DRUM_COLOR}),
    "line": ("lines", {"color": "body", "width": "size"}),
    "panel": ("mesh3d", {"color": "body", "opacity": 0.9}),
    "solid": ("mesh3d", {"color": "body", "opacity": 0.9, "flatshading": True}),
    "outline": ("lines", {"color": "#333333", "width": "size", "same_legend": True}),
    "point": ("markers", {"color": "body", "size": "size"}),
    "diamond": ("markers", {"color": "body", "size": "size", "symbol": "diamond"}),
    # drawn here from the core's mass properties (see mass_drawing), not by a kind's sketch
    "track": ("lines", {"color": "body", "width": "size", "dash": "dot"}),
    "ellipsoid": ("mesh3d", {"color": "body", "opacity": 0.35, "flatshading": False}),
}
#: Roles of a sketch that shows a body as markers only: it gets its centre-of-mass track and
#: its inertia-equivalent ellipsoid as well (:func:`mass_drawing`).
_MARKER_ROLES = frozenset({"point", "diamond"})
#: Semi-axes of a drawn ellipsoid are at least this share of its largest (a thin rod or a flat
#: plate would otherwise be invisible).
ELLIPSOID_FLOOR = 0.02


def inertia_ellipsoid(mass_kg: float, inertia_cm: Any, scale: float = 0.0) -> tuple[np.ndarray, np.ndarray] | None:
    """The uniform solid ellipsoid with mass ``mass_kg`` and the inertia tensor ``inertia_cm``
    (about its own centre of mass): ``(semi_axes, axes)``, the columns of ``axes`` the principal
    directions. With semi-axes a_i, I_1 = m (a_2² + a_3²)/5 and so on, hence
    a_i² = 5/(2m) (I_j + I_k − I_i). None when the tensor is not positive semi-definite or
    breaks the triangle inequality (no ellipsoid has it) by more than 1e-9 of the tensor or of
    ``scale`` (the size of what it was computed from: round-off); a zero moment (a thin rod) gives
    a zero semi-axis."""
    inertia = np.asarray(inertia_cm, dtype=float)
    if mass_kg <= 0 or inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
        return None
    w, v = np.linalg.eigh(0.5 * (inertia + inertia.T))
    tol = 1e-9 * max(float(np.abs(w).max()), float(scale), 1e-300)
    a2 = 2.5 / mass_kg * (w.sum() - 2.0 * w)
    if w.min() < -tol or a2.min() < -2.5 / mass_kg * tol:
        return None
    return np.sqrt(np.clip(a2, 0.0, None)), v


def _unit_sphere(n_lat: int = 9, n_lon: int = 16) -> tuple[np.ndarray, list[list[int]]]:
    """Vertices (the two poles last) and triangles of a UV sphere of radius 1."""
    th = np.linspace(0.0, math.pi, n_lat + 2)[1:-1]
    ph = np.linspace(0.0, 2 * math.pi, n_lon, endpoint=False)
    ring = np.stack([np.outer(np.sin(th), np.cos(ph)), np.outer(np.sin(th), np.sin(ph)),
                     np.outer(np.cos(th), np.ones_like(ph))], axis=2).reshape(-1, 3)  # fmt: skip
    v = np.vstack([ring, [[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]])
    top, bottom = len(ring), len(ring) + 1
    faces: list[list[int]] = []
    for i in range(n_lat):
        for j in range(n_lon):
            a, b = i * n_lon + j, i * n_lon + (j + 1) % n_lon
            if i + 1 < n_lat:
                c, d = a + n_lon, b + n_lon
                faces += [[a, b, d], [a, d, c]]
            if i == 0:
                faces.append([top, b, a])
            if i == n_lat - 1:
                faces.append([bottom, a, b])
    return v, faces


def mass_drawing(spec_json: str, drawing: Mapping[str, Any], t: np.ndarray) -> tuple[list[dict[str, Any]], str | None]:
    """For a body its sketch shows as markers only (a table body): the track of its centre of mass
    S/m over the run and its inertia-equivalent ellipsoid (:func:`inertia_ellipsoid` of its
    inertia about its own centre of mass) at each frame time, from the core's mass properties
    (``_core.mass_props``), as parts in the sketch's format; and a note when the ellipsoid cannot
    be drawn (then only the track is)."""
    from .. import _core

    name = str(drawing["name"])
    centres, ellipsoids = [], []
    for tk in t:
        b = _core.mass_props(spec_json, float(tk))["bodies"][name]
        m = float(b["mass_kg"])
        c = np.asarray(b["first_moment_kgm"], dtype=float) / m
        theta = np.asarray(b["inertia_kgm2"], dtype=float)  # about C1
        centres.append(c)
        shift = m * (float(c @ c) * np.eye(3) - np.outer(c, c))  # parallel axes: C1 to the body's own CM
        ellipsoids.append(inertia_ellipsoid(m, theta - shift, scale=float(np.abs(theta).max())))
    track = np.asarray(centres)
    parts = [{"label": "centre-of-mass track S/m", "role": "track", "size": 3.0, "near": False, "faces": [],
              "points": np.broadcast_to(track, (len(t), *track.shape))}]  # fmt: skip
    bad = [float(tk) for tk, e in zip(t, ellipsoids, strict=True) if e is None]
    if bad:
        return parts, (
            f"{html.escape(name)}'s inertia ellipsoid: its inertia about its own centre of mass is not that of a "
            f"solid (not positive semi-definite, or a moment above the sum of the other two) at t = {_num(bad[0], 'g')} s; "
            "only its centre-of-mass track is drawn"
        )
    unit, faces = _unit_sphere()
    pts = np.empty((len(t), len(unit), 3))
    for k, (semi, axes) in enumerate(e for e in ellipsoids if e is not None):
        semi = np.maximum(semi, ELLIPSOID_FLOOR * float(semi.max()))
        pts[k] = track[k] + (unit * semi) @ axes.T
    parts.append({"label": "inertia-equivalent ellipsoid", "role": "ellipsoid", "size": 1.0, "near": False,
                  "faces": faces, "points": pts})  # fmt: skip
    return parts, None


def body_drawings(result: Result, t: np.ndarray) -> tuple[list[dict[str, Any]], str | None]:
    """Every carried body's parts at the times ``t`` from the core (``_core.body_sketch``), and a
    note when the core cannot rebuild the scenario's bodies (then nothing is drawn)."""
    from .. import _core
    from ..errors import ConfigError

    sc = _scenario_dict(result)
    if not sc:
        return [], None
    spec = json.dumps(sc, allow_nan=False)
    try:
        drawings = [dict(d) for d in _core.body_sketch(spec, [float(x) for x in t])]
    except ConfigError as e:
        key = str(getattr(e, "key", ""))
        parts = key.split(".")
        who = parts[1] if len(parts) > 2 and parts[0] == "bodies" else "the carried bodies"
        return [], f"{html.escape(who)}: {html.escape(str(e))}"
    notes = []
    for d in drawings:
        if d["parts"] and all(str(p["role"]) in _MARKER_ROLES for p in d["parts"]):
            extra, note = mass_drawing(spec, d, t)
            d["parts"] = [*extra, *d["parts"]]
            if note:
                notes.append(note)
    return drawings, "; ".join(notes) or None


def _parts_of(drawing: Mapping[str, Any], color: str) -> list[dict[str, Any]]:
    """The drawn elements of one body (see :func:`_part`) from its core drawing."""
    name = str(drawing["name"])
    label = html.escape(name)
    out = []
    for p in drawing["parts"]:
        kind, style = _ROLE_STYLE[str(p["role"])]
        st = {k: (color if v == "body" else float(p["size"]) if v == "size" else v) for k, v in style.items()}
        faces = tuple(list(c) for c in zip(*p["faces"], strict=True)) if p["faces"] else None
        pts = np.asarray(p["points"], dtype=float)
        out.append(_part(f"{label} {p['label']}", kind, pts, st, body=name, near=bool(p["near"]), faces=faces))
    return out


def _open_frame(result: Result, t: np.ndarray) -> int:
    """The frame the view opens at: the first at/after every body's end of deployment (the last
    frame when the run stopped before; the first for a rigid body)."""
    if len(t) == 0:
        return 0
    bodies = result.summary.get("bodies") or {}
    raw = [b.get("end_s") for b in bodies.values() if isinstance(b, Mapping)]
    ends = [float(e) for e in raw if isinstance(e, (int, float)) and math.isfinite(float(e))]
    if not ends:
        return 0
    later = np.nonzero(t >= max(ends) - 1e-9)[0]
    return int(later[0]) if len(later) else len(t) - 1


def spacecraft_geometry(result: Result, n_frames: int = N_FRAMES) -> dict[str, Any]:
    """Body-frame geometry and attitude at the animation frames: the attitude and the centre of
    mass from the result's columns, the carried bodies from the core's sketch of each kind
    (:func:`body_drawings`).

    Returns a dict with ``rows`` (result row of each frame), ``t``, ``R`` (n, 3, 3) = R(Λ),
    ``box_dims``, ``r_c`` (n, 3) system centre of mass in B about C1 (the ``rCx_m..rCz_m``
    columns; zero when absent), ``parts`` (the drawn elements of the carried bodies, points in B
    about C1, see :func:`_part`), ``notes`` (bodies not drawn, and why), ``open`` (index of the
    frame the view opens at) and ``name`` (the spacecraft's).
    """
    from ..results import dcm_from_quat

    sc = _scenario_dict(result)
    rows = frame_rows(result, n_frames)
    t = np.asarray(result.t, dtype=float)[rows]
    lam = np.stack([np.asarray(result[c])[rows] for c in ("q0", "q1", "q2", "q3")], axis=1)
    lam = lam / np.linalg.norm(lam, axis=1, keepdims=True)
    if all(c in result for c in ("rCx_m", "rCy_m", "rCz_m")):
        r_c = np.stack([np.asarray(result[c], dtype=float)[rows] for c in ("rCx_m", "rCy_m", "rCz_m")], axis=1)
    else:
        r_c = np.zeros((len(rows), 3))
    geo: dict[str, Any] = {
        "rows": rows,
        "t": t,
        "R": dcm_from_quat(lam),
        "box_dims": _bus_box_dims(sc),
        "r_c": r_c,
        "parts": [],
        "notes": [],
        "open": _open_frame(result, t),
        "name": str((sc.get("spacecraft") or {}).get("name") or ""),
    }
    drawings, note = body_drawings(result, t)
    for i, drawing in enumerate(drawings):
        geo["parts"] += _parts_of(drawing, _BODY_COLORS[i % len(_BODY_COLORS)])
    if note:
        geo["notes"].append(note)
    return geo


# --------------------------------------------------------------------------------------------
# 3D view
# --------------------------------------------------------------------------------------------
def _b64(a: np.ndarray, dtype: str = "f4") -> dict[str, str]:
    """A plotly.js typed-array spec (``{"dtype", "bdata"}``, little-endian): compact and exact
    to the chosen precision (float32 is ample for drawing metres)."""
    arr = np.ascontiguousarray(np.asarray(a, dtype=np.dtype(dtype).newbyteorder("<")))
    return {"dtype": dtype, "bdata": base64.b64encode(arr.tobytes()).decode("ascii")}


def _xyz(r: np.ndarray, pts: np.ndarray, origin: np.ndarray | None = None) -> dict[str, Any]:
    p = (pts if origin is None else pts - origin) @ r.T
    return {"x": _b64(p[:, 0]), "y": _b64(p[:, 1]), "z": _b64(p[:, 2])}


def _view3d(result: Result, geo: dict[str, Any] | None = None) -> dict[str, Any]:
    """The animated 3D figure as a plotly figure dict (built directly: fast and compact);
    ``geo``: the :func:`spacecraft_geometry` of ``result`` when the caller has it."""
    if geo is None:
        geo = spacecraft_geometry(result)
    rows = geo["rows"]
    n = len(rows)
    dims = geo["box_dims"]
    box_v, box_f = _box_mesh(dims)
    bus_half = float(np.linalg.norm(dims) / 2)
    parts = geo["parts"]
    two_scenes = bool(parts)

    # scene sizes: whole spacecraft (origin C) and close-up (origin C1)
    if parts:
        rc = geo["r_c"]
        far = max(float(np.linalg.norm(p["pts"] - rc[:, None, :], axis=2).max()) for p in parts)
        full_half = 1.08 * max(far, bus_half + float(np.linalg.norm(rc, axis=1).max()), 1.0)
        near = [float(np.linalg.norm(p["pts"], axis=2).max()) for p in parts if p["near"]]
        close_half = 1.15 * max([bus_half, *near]) + 0.1
    else:
        full_half = 1.9 * bus_half
        close_half = full_half
    full_axis = max(0.25 * full_half, 1.5 * bus_half)
    close_axis = 0.8 * close_half

    def traces_at(k: int, scene: str, origin: np.ndarray | None, axis_len: float, first: bool) -> list[dict[str, Any]]:
        """The traces of frame k in one scene; ``first``: with the constant attributes too."""
        r = geo["R"][k]
        out: list[dict[str, Any]] = []
        legend = first and scene == "scene"

        def add(kind: str, pts: np.ndarray, style: dict[str, Any]) -> None:
            t: dict[str, Any] = {"type": kind, **_xyz(r, pts, origin)}
            if first:
                t.update(style, scene=scene, showlegend=legend, hoverinfo="name")
            out.append(t)

        add("mesh3d", box_v, {"i": box_f[0], "j": box_f[1], "k": box_f[2], "color": _BUS_COLOR,
                              "flatshading": True, "name": "bus", "legendgroup": "bus"})
        for axis, (pts, color, label) in enumerate(zip(_axes_lines(axis_len), _AXIS_COLORS, "xyz", strict=True)):
            add("scatter3d", pts, {"mode": "lines+text", "text": ["", f"{label}<sub>B</sub>"],
                                   "textfont": {"color": color, "size": 13}, "line": {"color": color, "width": 6},
                                   "name": f"body {label} axis", "legendgroup": f"axis{axis}"})
        group_no = -1
        for p in parts:
            st = p["style"]
            same = bool(st.get("same_legend"))  # drawn with the part before it: one legend entry
            group_no += 0 if same else 1
            group = {"name": p["name"], "legendgroup": f"p{group_no}"}
            if same and first:
                group["showlegend"] = False
            if p["kind"] == "mesh3d":
                fi, fj, fk = p["faces"]
                style = {"i": fi, "j": fj, "k": fk, "flatshading": True, **st, **group}
            elif p["kind"] == "lines":
                line = {"color": st["color"], "width": st["width"], **({"dash": st["dash"]} if "dash" in st else {})}
                style = {"mode": "lines", "line": line, **group}
            else:
                style = {"mode": "markers", "marker": {"color": st["color"], "size": st["size"],
                                                       "symbol": st.get("symbol", "circle")}, **group}
            add("mesh3d" if p["kind"] == "mesh3d" else "scatter3d", p["pts"][k], style)
            if same and first:
                out[-1]["showlegend"] = False
        return out  # fmt: skip

    def all_traces(k: int, first: bool) -> list[dict[str, Any]]:
        full = traces_at(k, "scene", geo["r_c"][k], full_axis, first)
        return full + traces_at(k, "scene2", None, close_axis, first) if two_scenes else full

    k_open = int(geo["open"]) if n else 0
    data = all_traces(k_open, True)
    n_traces = len(data)
    frames = [{"name": f"f{k}", "data": all_traces(k, False), "traces": list(range(n_traces))} for k in range(n)]

    def scene_layout(half: float, domain_x: list[float]) -> dict[str, Any]:
        ax = {"range": [-half, half], "autorange": False, "zeroline": False, "showspikes": False,
              "backgroundcolor": "#f7f9fb", "showbackground": True, "gridcolor": "#dfe5ec"}  # fmt: skip
        return {
            "xaxis": {**ax, "title": {"text": "x<sub>O</sub> velocity [m]"}},
            "yaxis": {**ax, "title": {"text": "y<sub>O</sub> orbit normal [m]"}},
            "zaxis": {**ax, "title": {"text": "z<sub>O</sub> zenith [m]"}},
            "aspectmode": "cube",
            # looking mostly along -y_O (the orbit normal): the pitch motion turns in the picture plane
            "camera": {"eye": {"x": 0.7, "y": -1.36, "z": 0.58}, "up": {"x": 0, "y": 0, "z": 1}},
            "domain": {"x": domain_x, "y": [0.17, 0.93]},
        }

    anim = {"mode": "immediate", "frame": {"duration": 0, "redraw": True}, "transition": {"duration": 0}}
    steps = [
        {"method": "animate", "label": f"{geo['t'][k]:.1f}", "args": [[f"f{k}"], anim]} for k in range(len(rows))
    ]
    title_font = {"size": 13, "color": "#1d2733"}
    craft = f"<b>{html.escape(geo['name'])}</b> · " if geo["name"] else ""
    layout = {
        "height": 700,
        "margin": {"l": 0, "r": 0, "t": 10, "b": 0},
        "paper_bgcolor": "#ffffff",
        "font": {"family": "system-ui, DejaVu Sans, sans-serif", "color": "#2a3f5f"},
        "scene": scene_layout(full_half, [0.0, 0.58] if two_scenes else [0.0, 1.0]),
        "legend": {"orientation": "h", "x": 0.0, "y": 0.10, "yanchor": "bottom", "font": {"size": 12}},
        "annotations": [
            {"text": f"{craft}<b>whole spacecraft to scale</b> · origin C (system centre of mass)" if two_scenes
             else f"{craft}<b>rigid body</b> (no carried body) · origin C", "x": 0.01, "y": 0.995,
             "xanchor": "left", "yanchor": "top", "xref": "paper", "yref": "paper", "showarrow": False,
             "font": title_font},
        ] + ([
            {"text": "<b>close-up of the bus</b> · origin C1", "x": 0.61, "y": 0.995, "xanchor": "left",
             "yanchor": "top", "xref": "paper", "yref": "paper", "showarrow": False, "font": title_font},
        ] if two_scenes else []),
        "updatemenus": [
            {
                "type": "buttons", "direction": "left", "x": 0.0, "y": 0.0, "xanchor": "left", "yanchor": "bottom",
                "pad": {"r": 8, "t": 0, "b": 6, "l": 6}, "showactive": False,
                "buttons": [
                    {"label": "▶ Play", "method": "animate",
                     "args": [None, {"frame": {"duration": 80, "redraw": True}, "fromcurrent": True,
                                     "transition": {"duration": 0}, "mode": "immediate"}]},
                    {"label": "❚❚ Pause", "method": "animate",
                     "args": [[None], {"frame": {"duration": 0, "redraw": False}, "mode": "immediate",
                                       "transition": {"duration": 0}}]},
                ],
            }
        ],
        "sliders": [
            {
                "active": k_open, "x": 0.17, "len": 0.82, "y": 0.0, "yanchor": "bottom", "pad": {"t": 0, "b": 6},
                "currentvalue": {"prefix": "t = ", "suffix": " s", "visible": True, "xanchor": "left"},
                "transition": {"duration": 0}, "steps": steps,
            }
        ],
    }  # fmt: skip
    if two_scenes:
        layout["scene2"] = scene_layout(close_half, [0.6, 1.0])
    return {"data": data, "layout": layout, "frames": frames}


# --------------------------------------------------------------------------------------------
# Time-series figures
# --------------------------------------------------------------------------------------------
def _series_figure(
    result: Result,
    panels: Sequence[Sequence[tuple[str, Any]]],
    ylabels: Sequence[str],
    *,
    log_panels: Sequence[int] = (),
    height_per_panel: int = 230,
) -> Any:
    """Stacked panels sharing t; each panel a list of (trace name, values). A log panel drops
    values <= 0 and is decimated by its bin maxima (the peaks of an error stay visible)."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    t = np.asarray(result.t, dtype=float)
    idx = _decimation(len(t))
    fig = make_subplots(rows=len(panels), cols=1, shared_xaxes=True, vertical_spacing=0.06)
    for row, series in enumerate(panels, start=1):
        log = row - 1 in log_panels
        for s_i, (name, values) in enumerate(series):
            y = np.asarray(values, dtype=float)
            if log:
                tx, yy = _envelope(t, np.where(y > 0, y, np.nan))
            else:
                tx, yy = t[idx], y[idx]
            fig.add_trace(
                go.Scatter(
                    x=tx, y=yy, mode="lines", name=name, line={"color": _SERIES_COLORS[s_i % len(_SERIES_COLORS)], "width": 1.6},
                    legendgroup=f"r{row}", showlegend=len(series) > 1,
                ),
                row=row, col=1,
            )  # fmt: skip
        if log:
            fig.update_yaxes(title_text=ylabels[row - 1], row=row, col=1, type="log", exponentformat="power")
        else:
            fig.update_yaxes(title_text=ylabels[row - 1], row=row, col=1)
    fig.update_xaxes(title_text="t [s]", row=len(panels), col=1)
    fig.update_layout(
        template="plotly_white",
        height=60 + height_per_panel * len(panels),
        margin={"l": 80, "r": 20, "t": 30, "b": 45},
        # top left: clear of plotly's toolbar, which sits top right
        legend={"orientation": "h", "y": 1.02, "yanchor": "bottom", "x": 0.0, "xanchor": "left"},
        hovermode="x unified",
    )
    return fig


def _figures(result: Result) -> list[tuple[str, str, Any]]:
    """(div id, heading html, figure) of the paper's figures 6–9 and the momentum error."""
    r = result
    out: list[tuple[str, str, Any]] = []
    bodies = scenario_bodies(_scenario_dict(r))
    if bodies:
        progress = [(html.escape(str(b["name"])), r[f"{b['name']}_progress"]) for b in bodies
                    if f"{b['name']}_progress" in r]  # fmt: skip
        panels: list[list[tuple[str, Any]]] = [progress] if progress else []
        labels = ["progress [0–1]"] if progress else []
        heading = "Figure 6 — deployment: progress of every carried body"
        if _antenna_ring(r):
            psi = r["antenna_psi_rad"] if "antenna_psi_rad" in r else r["psi_rad"]
            rk = r["antenna_rk_m"] if "antenna_rk_m" in r else r["rk_m"]
            panels += [[("s", r["s_m"])], [("ψ", psi)], [("r<sub>k</sub>", rk)]]
            labels += ["s [m]", "ψ [rad]", "r<sub>k</sub> [m]"]
            heading += "; ring <code>antenna</code>: tape length s, drum angle ψ, ring radius r<sub>k</sub>"
        if panels:
            fig6 = _series_figure(r, panels, labels, height_per_panel=190)
            if progress:  # the progress panel always names its lines, even with one body
                for tr in fig6.data:
                    if tr.legendgroup == "r1":
                        tr.showlegend = True
            out.append(("fig6", heading, fig6))
    fig7 = _series_figure(
        r,
        [[("Θ<sub>xx</sub>", r["Jxx_kgm2"]), ("Θ<sub>yy</sub>", r["Jyy_kgm2"]), ("Θ<sub>zz</sub>", r["Jzz_kgm2"])]],
        ["Θ [kg m²] (log scale)"],
        log_panels=(0,),
        height_per_panel=360,
    )
    heading7 = "Figure 7 — diagonal of the inertia tensor Θ<sup>C</sup> about the system centre of mass C"
    out.append(("fig7", heading7, fig7))
    fig8 = _series_figure(
        r,
        [[("roll φ", r["roll_deg"]), ("pitch ϑ", r["pitch_deg"]), ("yaw", r["yaw_deg"])]],
        ["angle [deg]"],
        height_per_panel=360,
    )
    out.append(("fig8", "Figure 8 — Krylov angles of B relative to O (unwrapped)", fig8))
    fig9 = _series_figure(
        r,
        [[("ω<sub>x</sub>", r["wx_rad_s"])], [("ω<sub>y</sub>", r["wy_rad_s"])], [("ω<sub>z</sub>", r["wz_rad_s"])]],
        ["ω<sub>x</sub> [rad/s]", "ω<sub>y</sub> [rad/s]", "ω<sub>z</sub> [rad/s]"],
        height_per_panel=170,
    )
    out.append(("fig9", "Figure 9 — absolute rate of B: angular velocity ω of B relative to N, in B axes", fig9))
    kr = np.linalg.norm(np.stack([r["Krx_kgm2_s"], r["Kry_kgm2_s"], r["Krz_kgm2_s"]], axis=1), axis=1)
    fig_k = _series_figure(
        r,
        [[("|ΔK<sub>N</sub>|", r["dKN_kgm2_s"])], [("|K<sub>r</sub>|", kr)]],
        ["|K<sub>N</sub>(t) − K<sub>N</sub>(0) − ∫m<sub>N</sub>dt| [kg m²/s]", "|K<sub>r</sub>| [kg m²/s]"],
        log_panels=(0,),
        height_per_panel=220,
    )
    heading = (
        "Momentum check — balance error |K<sub>N</sub>(t) − K<sub>N</sub>(0) − ∫m<sub>N</sub>dt| (log scale; the "
        "drift of K<sub>N</sub> without torques) and |K<sub>r</sub>| of the moving parts"
    )
    out.append(("figK", heading, fig_k))
    if _gravity_gradient(r):
        out.append(("fig10", *_libration_figure(r)))
    return out


def _libration_figure(result: Result) -> tuple[str, Any]:
    """Figure 10: zenith angle of ``output.zenith_axis`` against time in orbits, capture bands shaded."""
    import plotly.graph_objects as go

    sc = _scenario_dict(result)
    out_cfg = sc.get("output") or {}
    axis = html.escape(str(out_cfg.get("zenith_axis", "+z")))
    cap = float(out_cfg.get("capture_deg") or 30.0)
    w_o = orbit_rate(result)
    t = np.asarray(result.t, dtype=float)
    x = t * w_o / (2.0 * math.pi) if w_o else t
    idx = _decimation(len(t))
    fig = go.Figure(
        go.Scatter(x=x[idx], y=np.asarray(result["zenith_angle_deg"], dtype=float)[idx], mode="lines",
                   name=f"zenith angle of {axis}", line={"color": _SERIES_COLORS[0], "width": 1.4})
    )  # fmt: skip
    from .figures import LIBRATION_BANDS

    for lo, hi, band, what in ((0.0, cap, "captured", "captured (zenith)"), (180.0 - cap, 180.0, "inverted", "inverted (nadir)")):
        color, opacity = LIBRATION_BANDS[band]
        fig.add_hrect(y0=lo, y1=hi, fillcolor=color, opacity=opacity, line_width=0,
                      annotation_text=what, annotation_position="top left")  # fmt: skip
    lib = result.summary.get("libration") or {}
    state = lib.get("state")
    fig.update_yaxes(title_text=f"zenith angle of {axis} [deg]", range=[0, 180], dtick=30)
    fig.update_xaxes(title_text="t [orbits]" if w_o else "t [s]")
    fig.update_layout(template="plotly_white", height=380, margin={"l": 80, "r": 20, "t": 30, "b": 45},
                      showlegend=False, hovermode="x unified")  # fmt: skip
    heading = (
        f"Figure 10 — libration: zenith angle of body axis {axis}, capture band {_num(cap, 'g')}° shaded"
        + (f"; last orbit: <b>{html.escape(str(state))}</b>" if state else "")
    )
    return heading, fig


# --------------------------------------------------------------------------------------------
# Tables
# --------------------------------------------------------------------------------------------
def _value_text(v: Any) -> str:
    """A value as the scenario file writes it (TOML: ``true``, numbers, arrays)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value_text(x) for x in v) + "]"
    if isinstance(v, float):
        return _num(v, ".10g")
    return html.escape(str(v))


def _scenario_table(result: Result) -> str:
    sc = _scenario_dict(result)
    if not sc:
        return "<p>The result carries no scenario.</p>"
    from ..config import BODY_SCHEMA, SCHEMA
    rows: list[str] = []

    def key_row(key: str, value: Any, spec: Any) -> None:
        unit = html.escape(spec.unit) if spec is not None else ""
        doc = html.escape(spec.doc) if spec is not None else ""
        rows.append(
            f"<tr><td><code>{html.escape(key)}</code></td><td class=num>{_value_text(value)}</td>"
            f"<td>{unit}</td><td>{doc}</td></tr>"
        )

    carried = scenario_bodies(sc)
    for table, body in sc.items():
        if table == "bodies":
            for b in body or []:
                if not isinstance(b, Mapping):
                    continue
                head = f"[[bodies]] {html.escape(str(b.get('name')))} ({html.escape(str(b.get('kind')))})"
                rows.append(f'<tr class="tbl"><th colspan="4">{head}</th></tr>')
                for key, value in b.items():
                    if key in ("name", "kind"):
                        continue
                    if isinstance(value, Mapping):  # [bodies.law]: its keys as law.<key>
                        for k2, v2 in value.items():
                            key_row(f"{key}.{k2}", v2, BODY_SCHEMA.get(f"{key}.{k2}"))
                    else:
                        key_row(key, value, BODY_SCHEMA.get(key))
            continue
        if body is None:
            if table == "antenna":
                note = "none: rigid body with fixed geometry" if not carried else "none (the carried bodies are the [[bodies]] below)"
            else:
                note = "none"
            rows.append(f'<tr class="tbl"><th colspan="4">[{html.escape(table)}] — {note}</th></tr>')
            continue
        rows.append(f'<tr class="tbl"><th colspan="4">[{html.escape(table)}]</th></tr>')
        if not isinstance(body, Mapping):
            rows.append(f"<tr><td></td><td>{_value_text(body)}</td><td></td><td></td></tr>")
            continue
        for key, value in body.items():
            key_row(key, value, SCHEMA.get(table, {}).get(key))
    return (
        '<table class="scenario"><thead><tr><th>key</th><th>value</th><th>unit</th><th>meaning</th></tr></thead>'
        "<tbody>" + "".join(rows) + "</tbody></table>"
    )


def headline_numbers(result: Result, wall_s: float | None = None) -> list[tuple[str, str]]:
    """(label, html value) pairs of the headline table."""
    s = result.summary
    final = s.get("final") or {}
    kry = final.get("krylov_deg") or [None] * 3
    turn = s.get("turn_deg") or [None] * 3
    q = final.get("q") or [None] * 4
    w_final = final.get("omega_rad_s") or [None] * 3
    kn0 = s.get("KN0_kgm2_s")
    kn0_norm = float(np.linalg.norm(kn0)) if kn0 else None
    if wall_s is None:
        wall_s = s.get("wall_s")

    def triple(v: Sequence[Any], spec: str) -> str:
        return " &nbsp; ".join(f"{n}&nbsp;{_num(x, spec)}" for n, x in zip(("x", "y", "z"), v, strict=False))

    wmax: list[float | None] = (
        [float(np.max(np.abs(result[c]))) for c in ("wx_rad_s", "wy_rad_s", "wz_rad_s")]
        if len(result)
        else [None, None, None]
    )
    dkn = s.get("max_dKN_kgm2_s")
    rel = f" ({_num(dkn / kn0_norm, '.2g')} of |K<sub>N</sub>(0)|)" if dkn is not None and kn0_norm else ""
    sim = (_scenario_dict(result).get("simulation") or {})
    method = str(s.get("method") or sim.get("method", "")).upper()
    if sim.get("method") == "rk4":
        method += f", h = {_num(sim.get('step_s'), 'g')} s"
    elif sim:
        method += f", rtol = {_num(sim.get('rtol'), 'g')}"
    status = html.escape(str(s.get("status", "?")))
    if s.get("message"):
        status += f" — {html.escape(str(s['message']))}"
    t_end = float(result.t[-1]) if len(result) else None
    rows_text = f"{len(result)} output rows" if len(result) else "<b>no rows</b>"
    items = [
        ("status", status),
        (
            "integrator",
            f"{html.escape(method)}; {s.get('steps', '–')} steps, {s.get('rhs_evals', '–')} RHS evaluations",
        ),
        ("simulated time", f"{_num(t_end, 'g')} s, {rows_text}"),
        (
            "final attitude (Krylov, deg)",
            " &nbsp; ".join(f"{n}&nbsp;{_num(v, '.4f')}" for n, v in zip(("roll", "pitch", "yaw"), kry, strict=False)),
        ),
        ("final quaternion Λ (O→B)", " ".join(_num(x, ".6f") for x in q)),
        ("turn about each axis (deg)", triple(turn, ".3f")),
        ("max |ω| (rad/s)", f"{_num(s.get('max_omega_rad_s'), '.5g')} &nbsp; (components: {triple(wmax, '.4g')})"),
        ("final ω (rad/s)", triple(w_final, ".3g")),
        ("max dK<sub>N</sub> (kg m²/s)", f"{_num(dkn, '.3g')}{rel}"),
        ("peak |K<sub>r</sub>| of all bodies, about C (kg m²/s)", _num(s.get("max_Kr_kgm2_s"), ".4g")),
        (
            "wall time",
            f"engine {_num(s.get('engine_wall_s'), '.3g')} s"
            + (f", whole run {_num(wall_s, '.3g')} s" if wall_s is not None else ""),
        ),
    ]
    if "deployment_complete" in s and scenario_bodies(_scenario_dict(result)):
        items.append(("deployment complete", "yes" if s["deployment_complete"] else "<b>no</b>"))
    if s.get("max_gg_torque_nm") is not None:
        items.append(("max |T<sub>g</sub>| gravity gradient (N m)", _num(s["max_gg_torque_nm"], ".4g")))
    if s.get("jacobi_rel_drift") is not None:
        items.append(("Jacobi integral, relative drift", _num(s["jacobi_rel_drift"], ".3g")))
    lib = s.get("libration")
    if isinstance(lib, Mapping):
        items.append(
            (
                "libration (last orbit)",
                (
                    f"<b>{html.escape(str(lib.get('state', '?')))}</b>; zenith angle "
                    f"{_num(lib.get('min_zenith_angle_deg'), '.3f')}–{_num(lib.get('max_zenith_angle_deg'), '.3f')}°"
                    f" from t = {_num(lib.get('window_start_s'), '.6g')} s"
                ),
            )
        )
    warnings = s.get("warnings") or []
    if warnings:
        items.append(("warnings", f"<b>{len(warnings)}</b> (listed below the carried bodies)"))
    return items


def _bodies_table(result: Result) -> str:
    """The carried bodies (kind, mass, final coordinate, peak |K_r|, deployment complete) and the
    run's warnings, from the summary."""
    s = result.summary
    bodies = s.get("bodies") or {}
    parts: list[str] = []
    if bodies:
        rows = []
        for name, b in bodies.items():
            if not isinstance(b, Mapping):
                continue
            coord = b.get("coordinate")
            final = (
                f"{_num(b.get('final_coordinate'), '.6g')} <code>{html.escape(str(coord))}</code>" if coord else "–"
            )
            done = b.get("deployment_complete")
            rows.append(
                f"<tr><td><code>{html.escape(str(name))}</code></td><td>{html.escape(str(b.get('kind', '?')))}</td>"
                f"<td class=num>{_num(b.get('mass_kg'), '.6g')}</td><td class=num>{final}</td>"
                f"<td class=num>{_num(b.get('final_progress'), '.6g')}</td>"
                f"<td class=num>{_num(b.get('peak_Kr_kgm2_s'), '.4g')}</td>"
                f"<td class=num>{_num(b.get('start_s'), 'g')} – {_num(b.get('end_s'), 'g')}</td>"
                f"<td>{'–' if done is None else ('yes' if done else '<b>no</b>')}</td></tr>"
            )
        parts.append(
            '<table class="scenario bodies"><thead><tr><th>body</th><th>kind</th><th>mass [kg]</th>'
            "<th>final coordinate</th><th>final progress</th><th>peak |K<sub>r</sub>| about C1 [kg m²/s]</th>"
            "<th>programme [s]</th><th>deployment complete</th></tr></thead><tbody>" + "".join(rows) + "</tbody></table>"
        )
    elif scenario_bodies(_scenario_dict(result)):
        parts.append("<p>The summary has no per-body block.</p>")
    else:
        parts.append("<p>No carried body: a rigid body with fixed geometry.</p>")
    warnings = s.get("warnings") or []
    if warnings:
        items = "".join(f"<li>{html.escape(str(w))}</li>" for w in warnings)
        parts.append(f'<h3>Warnings</h3><ul class="warnings">{items}</ul>')
    else:
        parts.append('<p class="note">No warnings.</p>')
    return "".join(parts)


_CSS = """
:root { --fg:#1d2733; --muted:#5d6b7a; --line:#dde3ea; --bg:#ffffff; --accent:#1f5f9e; }
* { box-sizing: border-box; }
body { margin: 0; font: 14px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif;
       color: var(--fg); background: var(--bg); }
header { padding: 14px 24px 8px; border-bottom: 1px solid var(--line); }
header h1 { margin: 0; font-size: 21px; font-weight: 600; }
header p { margin: 2px 0 0; color: var(--muted); }
main { padding: 10px 24px 40px; }
.cards { display: grid; grid-template-columns: repeat(auto-fill, minmax(300px, 1fr)); gap: 6px 10px; }
.card { border: 1px solid var(--line); border-radius: 6px; padding: 5px 9px; }
.card .label { color: var(--muted); font-size: 12px; }
.card .value { font-variant-numeric: tabular-nums; }
.view { border: 1px solid var(--line); border-radius: 6px; }
h2 { font-size: 17px; margin: 14px 0 6px; font-weight: 600; }
table { border-collapse: collapse; }
table.scenario td, table.scenario th { padding: 3px 10px; border-bottom: 1px solid var(--line); text-align: left; }
table.scenario tr.tbl th { background: #f3f6f9; padding-top: 6px; }
td.num { font-variant-numeric: tabular-nums; }
.fig { border: 1px solid var(--line); border-radius: 6px; margin: 8px 0 16px; }
.note { color: var(--muted); max-width: 980px; }
code { font-size: 13px; }
"""


def _seconds(x: float) -> str:
    return f"{_num(x, 'g')} s"


def _frames_caption(result: Result, geo: Mapping[str, Any]) -> str:
    """What the animation's frames show, with the real times: how many fall in the deployments
    (each body's programme window from the summary), how many after, and where the view opens."""
    t = np.asarray(geo["t"], dtype=float)
    n = len(t)
    windows = deployment_windows(result)
    t_all = np.asarray(result.t, dtype=float)
    t_end = float(t_all[-1]) if len(t_all) else 0.0
    if not windows:
        return f"{n} frames spread evenly over the run."
    spans = _union(windows, float(t_all[0]), t_end)
    k_in = int(sum(np.count_nonzero((t >= a - 1e-9) & (t <= e + 1e-9)) for a, e in spans))
    if len(windows) <= 6:
        text = ", ".join(f"{html.escape(w)} {_num(a, 'g')}–{_seconds(e)}" for w, a, e in windows)
    else:
        text = ", ".join(f"{_num(a, 'g')}–{_seconds(e)}" for a, e in spans)
    out = f"{n} frames: {k_in} during the deployment ({text}), {n - k_in} over the rest of the run."
    rows_in = int(sum(np.count_nonzero((t_all >= a - 1e-9) & (t_all <= e + 1e-9)) for a, e in spans))
    if rows_in < math.ceil(DENSE_SHARE * min(N_FRAMES, len(t_all))) and rows_in < len(t_all):
        step = ((result.scenario.to_dict() if result.scenario is not None else {}).get("simulation") or {}).get(
            "output_step_s"
        )
        every = f" (output_step_s = {_seconds(step)})" if isinstance(step, (int, float)) else ""
        out += (
            f" The deployment spans only {rows_in} output rows{every}, all of them frames: a smaller "
            "<code>simulation.output_step_s</code> animates it more finely."
        )
    end = max(e for _, _, e in windows)
    t_open = float(t[int(geo["open"])]) if n else 0.0
    if end > t_end + 1e-9:
        out += f" The deployment would end at t = {_seconds(end)}, after the run (t_end = {_seconds(t_end)}): the view opens at its last frame."
    elif abs(t_open - end) <= 1e-9 * max(1.0, end):
        out += f" The view opens at t = {_seconds(t_open)}, the end of the deployment."
    else:
        out += (
            f" The view opens at t = {_seconds(t_open)}, the first frame after the end of the deployment "
            f"(t = {_seconds(end)})."
        )
    return out


def report_html(result: Result, *, wall_s: float | None = None) -> str:
    """The report as one HTML string (see :func:`write_report`)."""
    import plotly.io as pio
    from plotly.offline import get_plotlyjs

    from .._version import __version__

    s = result.summary
    sc = _scenario_dict(result)
    bodies = scenario_bodies(sc)
    rigid = not bodies
    title = deployment_title(bodies)
    if rigid:
        kind = "rigid body"
    elif title is not None:
        kind = f"{title} deployment"
    else:
        kind = "deployment of " + ", ".join(str(b.get("name")) for b in bodies)
    craft = str((sc.get("spacecraft") or {}).get("name") or "")
    sim = sc.get("simulation") or {}
    created = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    ready = "window.deploydynReady = (window.deploydynReady || 0) + 1;"

    def div(fig: Any, div_id: str) -> str:
        return pio.to_html(
            fig,
            include_plotlyjs=False,
            full_html=False,
            div_id=div_id,
            config=_PLOT_CONFIG,
            auto_play=False,
            post_script=ready,
            validate=not isinstance(fig, dict),
        )

    n_plots = 0
    parts: list[str] = []
    if not len(result):
        why = f" (status {html.escape(str(s.get('status', '?')))}"
        why += f": {html.escape(str(s['message']))})" if s.get("message") else ")"
        parts.append(
            f'<p class="norows"><b>The run produced no rows</b>{why}: there is no 3D view and there are no '
            "figures; the summary and the scenario follow.</p>"
        )
    notes: list[str] = []
    if len(result):
        geo = spacecraft_geometry(result)
        view = div(_view3d(result, geo), VIEW3D_ID)
        n_plots += 1
        notes = geo["notes"]
    else:
        view = "<p>No rows: nothing to draw.</p>"
        geo = {}
    numbers = "".join(
        f'<div class="card"><div class="label">{label}</div><div class="value">{value}</div></div>'
        for label, value in headline_numbers(result, wall_s)
    )
    parts.append(f'<section><h2>Headline numbers</h2><div class="cards">{numbers}</div></section>')
    not_drawn = (" Not drawn: " + "; ".join(notes) + ".") if notes else ""
    frames_text = _frames_caption(result, geo) if len(result) else ""
    parts.append(
        f"<section><h2>{'Attitude' if rigid else 'Deployment'} in the orbital frame"
        f"{' — ' + html.escape(craft) if craft else ''}</h2>"
        f'<div class="view" title="3D view: press Play or drag the time slider">{view}</div>'
        '<p class="note">The scene axes are the orbital frame O (x along the orbital velocity, y along '
        "the orbit normal, z to the zenith); the spacecraft turns with the simulated attitude Λ. The bus is the "
        "box <code>spacecraft.size_m</code> when the scenario gives it, else the "
        "uniform box with the carrier's mass and moments of inertia. A ring's drum is a cylinder along body y "
        "with the current outer winding radius, its ring a circle of the current radius r<sub>k</sub> in the "
        "body x–z plane; a boom is a line from its root on the bare drum core (the outer winding radius of a "
        "boom is not among the columns) along its direction with the current length, its tip mass a marker; "
        "a hinged panel is its <code>size_m</code> rectangle (a marker at its centre of mass without "
        "<code>size_m</code>) turned about its hinge line by the current angle; a slide is its "
        "<code>size_m</code> box (length along the slide direction) or a marker; a table body is a marker at "
        "its tabulated centre of mass S/m. A body drawn as a marker only (a table body, a panel without "
        "<code>size_m</code>) also shows the dotted track of its centre of mass over the run and its "
        "inertia-equivalent ellipsoid: the uniform solid ellipsoid with its mass and its current inertia about "
        "its own centre of mass (semi-axes a<sub>i</sub>² = 5/(2m) (I<sub>j</sub> + I<sub>k</sub> − "
        f"I<sub>i</sub>), at least {ELLIPSOID_FLOOR:.0%} of the largest).{not_drawn} {frames_text} ▶ Play animates, "
        "the slider picks a time, drag a scene to rotate it.</p></section>"
    )
    if len(result):
        for div_id, heading, fig in _figures(result):
            parts.append(f"<h2>{heading}</h2><div class=\"fig\">{div(fig, div_id)}</div>")
            n_plots += 1
    parts.append(f"<h2>Carried bodies and warnings</h2>{_bodies_table(result)}")
    parts.append(f"<h2>Scenario</h2>{_scenario_table(result)}")
    parts.append(
        '<p class="note">Frames: N inertial (taken as EME2000 in <code>attitude.aem</code>), O orbital, B body. '
        "Λ takes O into B (scalar first); the inertial momentum K<sub>N</sub> is R<sub>NO</sub>(t) R(Λ) "
        "(Θ<sup>C</sup> ω + K<sub>r</sub>). See docs/formats.md and docs/model.md.</p>"
    )
    title = f"deploydyn report — {craft + ' — ' if craft else ''}{kind}"
    subtitle = (
        f"deploydyn {html.escape(str(s.get('deploydyn_version') or __version__))} · "
        f"{html.escape(str(s.get('status', '?')))} · t<sub>end</sub> = {_num(sim.get('t_end_s'), 'g')} s · "
        f"epoch {html.escape(str(sim.get('epoch_utc', '')))} UTC · written {created}"
    )
    return (
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
        '<link rel="icon" href="data:,">\n'
        f"<title>{html.escape(title)}</title>\n<style>{_CSS}</style>\n"
        f"<script>window.deploydynPlots = {n_plots};</script>\n"
        # plotly.js rejects the promise of an animation that a newer one interrupts (Pause, a slider
        # click during Play) and its buttons do not catch it: swallow exactly those (reason undefined).
        "<script>window.addEventListener('unhandledrejection', function (e) {"
        " if (e.reason === undefined) { e.preventDefault(); } });</script>\n"
        "<script>window.PlotlyConfig = {MathJaxConfig: 'local'};</script>\n"
        f"<script>{get_plotlyjs()}</script>\n"
        "</head>\n<body>\n"
        f"<header><h1>{html.escape(title)}</h1><p>{subtitle}</p></header>\n"
        "<main>\n" + "\n".join(parts) + "\n</main>\n</body>\n</html>\n"
    )


def spacecraft_geometry_rows(result: Result) -> np.ndarray:
    """Result rows shown as animation frames (:func:`frame_rows`)."""
    return frame_rows(result)


def write_report(result: Result, path: str | os.PathLike[str], *, wall_s: float | None = None) -> None:
    """Write the self-contained interactive report of ``result`` to ``path`` (atomically).

    ``wall_s``: total wall time of the run to show next to the engine time (optional; falls back
    to ``summary["wall_s"]`` when present).
    """
    text = report_html(result, wall_s=wall_s)
    p = check_output_file(path, (".html",), key="path", own=True)  # a link or a device is refused
    write_atomic(p, lambda tmp: tmp.write_text(text, encoding="utf-8", newline="\n"))
