"""One self-contained interactive HTML report of a run (``DIR/report.html``).

    from deploydyn import report
    report.write_report(result, "out/paper/report.html", wall_s=1.9)

The page works offline: plotly.js is embedded inline once, from the installed plotly wheel
(``plotly.offline.get_plotlyjs()``, the bundle ``include_plotlyjs=True`` writes); there are no CDN
links, fonts, MathJax or images to fetch. It holds the
headline numbers, an animated 3D view of the spacecraft in the orbital frame O, interactive
versions of the paper's figures 6–9 and of the momentum error, and the scenario as a table.

The 3D view has two scenes with equal axes, both in O axes (x along the velocity, y the orbit
normal, z the zenith) and turning with the simulated attitude Λ (``p_O = R(Λ) p_B``):
the whole spacecraft to scale with its origin at the system centre of mass C (the 15 m ring
dominates once deployed: that is the physics), and a close-up of the bus and drum with its origin
at the carrier centre of mass C1. The bus is drawn as the uniform box with the carrier's mass and
principal moments of inertia, the drum as a cylinder along body y at ``drum_center_m`` with the
current outer winding radius r_L, and the ring as a circle of the current radius r_k in the body
x–z plane, centre ``(a_x − r_L + r_k, a_y, a_z)``, tangent to the drum.
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from .results import Result

__all__ = ["REPORT_NAME", "N_FRAMES", "write_report", "report_html", "spacecraft_geometry"]

#: File name of the report in a result directory.
REPORT_NAME = "report.html"
#: Number of animation frames of the 3D view (spread evenly over the run).
N_FRAMES = 121
#: Points per time-series trace at most (longer series are decimated).
MAX_POINTS = 1500
#: The element ids the browser test relies on.
VIEW3D_ID = "view3d"

_AXIS_COLORS = ("#d62728", "#2ca02c", "#1f77b4")  # body x, y, z
_BUS_COLOR = "#5b6b7c"
_DRUM_COLOR = "#9c7a1c"
_RING_COLOR = "#ff7f0e"
_SERIES_COLORS = ("#1f77b4", "#d62728", "#2ca02c")
_PLOT_CONFIG = {"displaylogo": False, "responsive": True}


# --------------------------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------------------------
def _scenario_dict(result: Result) -> dict[str, Any]:
    return result.scenario.to_dict() if result.scenario is not None else {}


def _rigid(result: Result) -> bool:
    sc = _scenario_dict(result)
    return not sc or sc.get("antenna") is None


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
    """Edge lengths (x, y, z) of the uniform box with the carrier's mass and principal moments."""
    craft = sc.get("spacecraft") or {}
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


_DRUM_N = 28


def _drum_mesh_faces() -> tuple[list[int], list[int], list[int]]:
    n = _DRUM_N
    i: list[int] = []
    j: list[int] = []
    k: list[int] = []
    for a in range(n):
        b = (a + 1) % n
        # side: ring 0 (y-) vertices 0..n-1, ring 1 (y+) n..2n-1
        i += [a, b]
        j += [b, n + b]
        k += [n + a, n + a]
        # caps: centres 2n (y-) and 2n+1 (y+)
        i += [2 * n, 2 * n + 1]
        j += [b, n + a]
        k += [a, n + b]
    return i, j, k


def _drum_vertices(center: np.ndarray, radius: float, width: float) -> np.ndarray:
    th = np.linspace(0.0, 2.0 * np.pi, _DRUM_N, endpoint=False)
    ring = np.stack([radius * np.cos(th), np.zeros_like(th), radius * np.sin(th)], axis=1)
    lo = ring + center + [0.0, -0.5 * width, 0.0]
    hi = ring + center + [0.0, 0.5 * width, 0.0]
    caps = np.array([center + [0.0, -0.5 * width, 0.0], center + [0.0, 0.5 * width, 0.0]])
    return np.concatenate([lo, hi, caps])


_RING_N = 121


def _ring_points(center: np.ndarray, radius: float) -> np.ndarray:
    th = np.linspace(0.0, 2.0 * np.pi, _RING_N)
    return np.stack(
        [center[0] + radius * np.cos(th), np.full_like(th, center[1]), center[2] + radius * np.sin(th)], axis=1
    )


def _axes_lines(length: float) -> list[np.ndarray]:
    return [np.array([[0.0, 0.0, 0.0], length * e]) for e in np.eye(3)]


def _frame_rows(n: int, n_frames: int = N_FRAMES) -> np.ndarray:
    if n == 0:
        return np.zeros(0, dtype=int)
    return np.unique(np.round(np.linspace(0, n - 1, min(n, n_frames))).astype(int))


def spacecraft_geometry(result: Result, n_frames: int = N_FRAMES) -> dict[str, Any]:
    """Body-frame geometry and attitude at the animation frames.

    Returns a dict with ``rows`` (result row of each frame), ``t``, ``R`` (n, 3, 3) = R(Λ),
    ``box_dims``, ``r_c`` (n, 3) system centre of mass in B, ``antenna`` (bool) and, with an
    antenna, ``drum_center``, ``tape_width``, ``r_L`` and ``r_k`` (n,) [m].
    """
    from . import _core
    from .aem import dcm_from_quat

    sc = _scenario_dict(result)
    rows = _frame_rows(len(result), n_frames)
    t = np.asarray(result.t, dtype=float)[rows]
    lam = np.stack([np.asarray(result[c])[rows] for c in ("q0", "q1", "q2", "q3")], axis=1)
    lam = lam / np.linalg.norm(lam, axis=1, keepdims=True)
    geo: dict[str, Any] = {
        "rows": rows,
        "t": t,
        "R": dcm_from_quat(lam),
        "box_dims": _bus_box_dims(sc),
        "r_c": np.zeros((len(rows), 3)),
        "antenna": False,
    }
    ant = sc.get("antenna") if sc else None
    if ant is None:
        return geo
    spec = result.scenario.to_json()  # type: ignore[union-attr]
    r_l = np.empty(len(rows))
    r_c = np.empty((len(rows), 3))
    for i, ti in enumerate(t):
        mp = _core.mass_props(spec, float(ti))
        r_l[i] = float(mp["rL"][0])
        r_c[i] = mp["system"]["r_c_m"]
    geo.update(
        antenna=True,
        drum_center=np.asarray(ant["drum_center_m"], dtype=float),
        tape_width=float(ant["tape_width_m"]),
        r_L=r_l,
        r_k=np.asarray(result["rk_m"], dtype=float)[rows],
        r_c=r_c,
    )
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


def _view3d(result: Result) -> dict[str, Any]:
    """The animated 3D figure as a plotly figure dict (built directly: fast and compact)."""
    geo = spacecraft_geometry(result)
    rows = geo["rows"]
    dims = geo["box_dims"]
    box_v, box_f = _box_mesh(dims)
    drum_f = _drum_mesh_faces()
    bus_half = float(np.linalg.norm(dims) / 2)

    # scene sizes: whole spacecraft (origin C) and close-up (origin C1)
    if geo["antenna"]:
        d = geo["drum_center"]
        ext = []
        for k in range(len(rows)):
            c = np.array([d[0] - geo["r_L"][k] + geo["r_k"][k], d[1], d[2]])
            ext.append(np.linalg.norm(c - geo["r_c"][k]) + geo["r_k"][k])
            ext.append(np.linalg.norm(d - geo["r_c"][k]) + geo["r_L"][k])
        full_half = 1.08 * max(max(ext), bus_half + float(np.linalg.norm(geo["r_c"], axis=1).max()), 1.0)
        close_half = 1.15 * max(bus_half, float(np.linalg.norm(d)) + float(geo["r_L"].max()) + 0.1)
    else:
        full_half = 1.9 * bus_half
        close_half = full_half
    full_axis = max(0.25 * full_half, 1.5 * bus_half)
    close_axis = 0.8 * close_half
    two_scenes = bool(geo["antenna"])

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
        if geo["antenna"]:
            d = geo["drum_center"]
            add("mesh3d", _drum_vertices(d, float(geo["r_L"][k]), geo["tape_width"]),
                {"i": drum_f[0], "j": drum_f[1], "k": drum_f[2], "color": _DRUM_COLOR, "flatshading": True,
                 "name": "drum (tape still wound)", "legendgroup": "drum"})
            c = np.array([d[0] - geo["r_L"][k] + geo["r_k"][k], d[1], d[2]])
            add("scatter3d", _ring_points(c, float(geo["r_k"][k])),
                {"mode": "lines", "line": {"color": _RING_COLOR, "width": 5}, "name": "ring (deployed tape)",
                 "legendgroup": "ring"})
        return out  # fmt: skip

    def all_traces(k: int, first: bool) -> list[dict[str, Any]]:
        full = traces_at(k, "scene", geo["r_c"][k], full_axis, first)
        return full + traces_at(k, "scene2", None, close_axis, first) if two_scenes else full

    data = all_traces(0, True)
    n_traces = len(data)
    frames = [
        {"name": f"f{k}", "data": all_traces(k, False), "traces": list(range(n_traces))} for k in range(len(rows))
    ]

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
    layout = {
        "height": 700,
        "margin": {"l": 0, "r": 0, "t": 10, "b": 0},
        "paper_bgcolor": "#ffffff",
        "font": {"family": "system-ui, DejaVu Sans, sans-serif", "color": "#2a3f5f"},
        "scene": scene_layout(full_half, [0.0, 0.58] if two_scenes else [0.0, 1.0]),
        "legend": {"orientation": "h", "x": 0.0, "y": 0.10, "yanchor": "bottom", "font": {"size": 12}},
        "annotations": [
            {"text": "<b>whole spacecraft to scale</b> · origin C (system centre of mass)" if two_scenes
             else "<b>rigid body</b> (no antenna) · origin C", "x": 0.01, "y": 0.995,
             "xanchor": "left", "yanchor": "top", "xref": "paper", "yref": "paper", "showarrow": False,
             "font": title_font},
        ] + ([
            {"text": "<b>close-up of bus and drum</b> · origin C1", "x": 0.61, "y": 0.995, "xanchor": "left",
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
                "active": 0, "x": 0.17, "len": 0.82, "y": 0.0, "yanchor": "bottom", "pad": {"t": 0, "b": 6},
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
                    x=tx, y=yy, mode="lines", name=name, line={"color": _SERIES_COLORS[s_i % 3], "width": 1.6},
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
        legend={"orientation": "h", "y": 1.02, "yanchor": "bottom", "x": 1.0, "xanchor": "right"},
        hovermode="x unified",
    )
    return fig


def _figures(result: Result) -> list[tuple[str, str, Any]]:
    """(div id, heading html, figure) of the paper's figures 6–9 and the momentum error."""
    r = result
    out: list[tuple[str, str, Any]] = []
    if not _rigid(r):
        fig6 = _series_figure(
            r,
            [[("s", r["s_m"])], [("ψ", r["psi_rad"])], [("r<sub>k</sub>", r["rk_m"])]],
            ["s [m]", "ψ [rad]", "r<sub>k</sub> [m]"],
            height_per_panel=190,
        )
        out.append(("fig6", "Figure 6 — deployment: ring tape length s, drum angle ψ, ring radius r<sub>k</sub>", fig6))
    fig7 = _series_figure(
        r,
        [[("Θ<sub>xx</sub>", r["Jxx_kgm2"]), ("Θ<sub>yy</sub>", r["Jyy_kgm2"]), ("Θ<sub>zz</sub>", r["Jzz_kgm2"])]],
        ["Θ [kg m²]"],
        height_per_panel=360,
    )
    heading7 = "Figure 7 — diagonal of the inertia tensor Θ<sup>C</sup> about the system centre of mass C"
    out.append(("fig7", heading7, fig7))
    fig8 = _series_figure(
        r,
        [[("roll φ", r["roll_deg"]), ("pitch ϑ", r["pitch_deg"]), ("yaw ψ", r["yaw_deg"])]],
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
    out.append(("fig9", "Figure 9 — absolute angular velocity ω of B, body axes", fig9))
    kr = np.linalg.norm(np.stack([r["Krx_kgm2_s"], r["Kry_kgm2_s"], r["Krz_kgm2_s"]], axis=1), axis=1)
    fig_k = _series_figure(
        r,
        [[("|ΔK<sub>N</sub>|", r["dKN_kgm2_s"])], [("|K<sub>r</sub>|", kr)]],
        ["|K<sub>N</sub>(t) − K<sub>N</sub>(0)| [kg m²/s]", "|K<sub>r</sub>| [kg m²/s]"],
        log_panels=(0,),
        height_per_panel=220,
    )
    heading = (
        "Momentum check — |K<sub>N</sub>(t) − K<sub>N</sub>(0)| (log scale) and |K<sub>r</sub>| of the moving parts"
    )
    out.append(("figK", heading, fig_k))
    return out


# --------------------------------------------------------------------------------------------
# Tables
# --------------------------------------------------------------------------------------------
def _value_text(v: Any) -> str:
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value_text(x) for x in v) + "]"
    if isinstance(v, float):
        return _num(v, ".10g")
    return html.escape(str(v))


def _scenario_table(result: Result) -> str:
    sc = _scenario_dict(result)
    if not sc:
        return "<p>The result carries no scenario.</p>"
    try:
        from .config import SCHEMA
    except ImportError:  # pragma: no cover
        SCHEMA = {}  # noqa: N806
    rows = []
    for table, body in sc.items():
        if body is None:
            note = "none: rigid body with fixed geometry" if table == "antenna" else "none"
            rows.append(f'<tr class="tbl"><th colspan="4">[{html.escape(table)}] — {note}</th></tr>')
            continue
        rows.append(f'<tr class="tbl"><th colspan="4">[{html.escape(table)}]</th></tr>')
        if not isinstance(body, Mapping):
            rows.append(f"<tr><td></td><td>{_value_text(body)}</td><td></td><td></td></tr>")
            continue
        for key, value in body.items():
            spec = SCHEMA.get(table, {}).get(key)
            unit = html.escape(spec.unit) if spec is not None else ""
            doc = html.escape(spec.doc) if spec is not None else ""
            rows.append(
                f"<tr><td><code>{html.escape(key)}</code></td><td class=num>{_value_text(value)}</td>"
                f"<td>{unit}</td><td>{doc}</td></tr>"
            )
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

    if len(result):
        wmax = [float(np.max(np.abs(result[c]))) for c in ("wx_rad_s", "wy_rad_s", "wz_rad_s")]
    else:
        wmax = [None, None, None]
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
    return [
        ("status", status),
        (
            "integrator",
            f"{html.escape(method)}; {s.get('steps', '–')} steps, {s.get('rhs_evals', '–')} RHS evaluations",
        ),
        ("simulated time", f"{_num(t_end, 'g')} s, {len(result)} output rows"),
        (
            "final attitude (Krylov, deg)",
            " &nbsp; ".join(f"{n}&nbsp;{_num(v, '.4f')}" for n, v in zip(("roll", "pitch", "yaw"), kry, strict=False)),
        ),
        ("final quaternion Λ (O→B)", " ".join(_num(x, ".6f") for x in q)),
        ("turn about each axis (deg)", triple(turn, ".3f")),
        ("max |ω| (rad/s)", f"{_num(s.get('max_omega_rad_s'), '.5g')} &nbsp; (components: {triple(wmax, '.4g')})"),
        ("final ω (rad/s)", triple(w_final, ".3g")),
        ("max dK<sub>N</sub> (kg m²/s)", f"{_num(dkn, '.3g')}{rel}"),
        ("peak |K<sub>r</sub>| (kg m²/s)", _num(s.get("max_Kr_kgm2_s"), ".4g")),
        (
            "wall time",
            f"engine {_num(s.get('engine_wall_s'), '.3g')} s"
            + (f", whole run {_num(wall_s, '.3g')} s" if wall_s is not None else ""),
        ),
    ]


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


def report_html(result: Result, *, wall_s: float | None = None) -> str:
    """The report as one HTML string (see :func:`write_report`)."""
    import plotly.io as pio
    from plotly.offline import get_plotlyjs

    from ._version import __version__

    s = result.summary
    rigid = _rigid(result)
    kind = "rigid body" if rigid else "ring antenna deployment"
    sim = _scenario_dict(result).get("simulation") or {}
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
    if len(result):
        view = div(_view3d(result), VIEW3D_ID)
        n_plots += 1
    else:
        view = "<p>No rows: nothing to draw.</p>"
    numbers = "".join(
        f'<div class="card"><div class="label">{label}</div><div class="value">{value}</div></div>'
        for label, value in headline_numbers(result, wall_s)
    )
    parts.append(f'<section><h2>Headline numbers</h2><div class="cards">{numbers}</div></section>')
    parts.append(
        f"<section><h2>{'Attitude' if _rigid(result) else 'Deployment'} in the orbital frame</h2>"
        f'<div class="view" title="3D view: press Play or drag the time slider">{view}</div>'
        '<p class="note">The scene axes are the orbital frame O (x along the orbital velocity, y along '
        "the orbit normal, z to the zenith); the spacecraft turns with the simulated attitude Λ. The bus is the "
        "uniform box with the carrier's mass and moments of inertia, the drum a cylinder along body y with the "
        "current outer winding radius, the ring a circle of the current radius r<sub>k</sub> in the body x–z "
        f"plane. {len(spacecraft_geometry_rows(result))} frames spread over the run: ▶ Play animates, the "
        "slider picks a time, drag a scene to rotate it.</p></section>"
    )
    if len(result):
        for div_id, heading, fig in _figures(result):
            parts.append(f"<h2>{heading}</h2><div class=\"fig\">{div(fig, div_id)}</div>")
            n_plots += 1
    else:
        parts.append("<p>The run produced no rows.</p>")
    parts.append(f"<h2>Scenario</h2>{_scenario_table(result)}")
    parts.append(
        '<p class="note">Frames: N inertial (taken as EME2000 in <code>attitude.aem</code>), O orbital, B body. '
        "Λ takes O into B (scalar first); the inertial momentum K<sub>N</sub> is R<sub>NO</sub>(t) R(Λ) "
        "(Θ<sup>C</sup> ω + K<sub>r</sub>). See docs/formats.md and docs/model.md.</p>"
    )
    title = f"deploydyn report — {kind}"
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
    """Result rows shown as animation frames."""
    return _frame_rows(len(result))


def write_report(result: Result, path: str | os.PathLike[str], *, wall_s: float | None = None) -> None:
    """Write the self-contained interactive report of ``result`` to ``path`` (atomically).

    ``wall_s``: total wall time of the run to show next to the engine time (optional; falls back
    to ``summary["wall_s"]`` when present).
    """
    text = report_html(result, wall_s=wall_s)
    p = Path(os.fspath(path))
    tmp = p.with_name(f".{p.name}.tmp-{os.getpid()}")
    try:
        tmp.write_text(text, encoding="utf-8", newline="\n")
        os.replace(tmp, p)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
