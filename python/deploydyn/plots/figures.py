"""The paper's figures from a :class:`deploydyn.Result`.

Each ``fig_*`` function returns a :class:`matplotlib.figure.Figure` built with the object API
(no pyplot, no global backend change, never ``show()``); :func:`write_figures` saves the five of
:data:`FIGURES` and, with the gravity-gradient torque on, ``fig10_libration`` too. A result
without rows gives no figures (:func:`write_figures` says so on stderr and writes nothing).
matplotlib is imported only when one of these functions is called.
"""

from __future__ import annotations

import functools
import math
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._output import check_output_file, write_atomic

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from ..results import Result

__all__ = [
    "FIGURES",
    "fig_deployment",
    "fig_inertia",
    "fig_angles",
    "fig_rates",
    "fig_momentum_error",
    "fig_libration",
    "LIBRATION_FIGURE",
    "write_figures",
]

_COLORS = ("#1f77b4", "#d62728", "#2ca02c")
#: One colour per carried body (scenario order).
_BODY_COLORS = ("#ff7f0e", "#9467bd", "#17becf", "#e377c2", "#8c564b", "#bcbd22", "#1f77b4", "#d62728")
#: The most bodies named in the legend of figure 6 (the rest are counted in one entry).
MAX_LEGEND_BODIES = 12
_MU_EARTH = 3.986004418e14  # m^3/s^2
_R_EARTH = 6378137.0  # m


#: Colour and opacity of the libration bands (figure 10 as PNG and in the report: one palette).
LIBRATION_BANDS: dict[str, tuple[str, float]] = {"captured": ("#2ca02c", 0.13), "inverted": ("#d62728", 0.10)}


def _scenario_dict(result: Result) -> dict[str, Any]:
    return result.scenario.to_dict() if result.scenario is not None else {}


def _bodies(result: Result) -> list[dict[str, Any]]:
    """The carried bodies, the ``[antenna]`` shorthand as the ring named ``antenna``."""
    from ..config import scenario_bodies

    return scenario_bodies(_scenario_dict(result))


def _has_antenna_ring(result: Result) -> bool:
    """The run has the ring named ``antenna`` whose 0.1 columns (ψ, s, r_k) the figures show."""
    return "antenna_psi_rad" in result and "antenna_rk_m" in result


def gravity_gradient_on(result: Result) -> bool:
    """True when the run has the gravity-gradient torque on and its zenith-angle column."""
    torque = _scenario_dict(result).get("torque") or {}
    return bool(torque.get("gravity_gradient")) and "zenith_angle_deg" in result


def _figure(nrows: int = 1, height: float = 4.2) -> tuple[Figure, Any]:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, height), dpi=110, layout="constrained")
    axes = fig.subplots(nrows, 1, sharex=True, squeeze=False)[:, 0]
    for ax in axes:
        ax.grid(True, alpha=0.35, linewidth=0.6)
    return fig, axes


def _title(result: Result, what: str) -> str:
    sc = result.scenario
    bodies = _bodies(result)
    from ..config import deployment_title

    title = deployment_title(bodies)
    if not bodies:
        kind = "rigid body"
    elif title is not None:
        kind = title
    else:
        kind = f"{len(bodies)} carried bod{'y' if len(bodies) == 1 else 'ies'}"
    name = (_scenario_dict(result).get("spacecraft") or {}).get("name")
    if name:
        kind = f"{name}, {kind}"
    method = str(result.summary.get("method") or (sc.get("simulation.method") if sc else "")).upper()
    status = "" if result.status == "ok" else f" [{result.status}]"
    return f"{what} — {kind}, {method}{status}"


def _deploy_window(ax: Any, result: Result) -> None:
    """Shade the deployment (first body start to last body end, from the summary)."""
    if len(result) == 0:
        return
    bodies = result.summary.get("bodies") or {}
    starts = [b.get("start_s") for b in bodies.values() if isinstance(b, dict)]
    ends = [b.get("end_s") for b in bodies.values() if isinstance(b, dict)]
    ends_f: list[float] = [float(x) for x in ends if isinstance(x, (int, float))]
    starts_f: list[float] = [float(x) for x in starts if isinstance(x, (int, float))]
    if not starts_f or not ends_f:
        dep = _scenario_dict(result).get("deployment") or {}
        if dep.get("start_s") is None or dep.get("duration_s") is None:
            return
        starts_f, ends_f = [float(dep["start_s"])], [float(dep["start_s"]) + float(dep["duration_s"])]
    t_end = float(result.t[-1])
    lo, hi = max(0.0, min(starts_f)), min(t_end, max(ends_f))
    if hi > lo and (hi - lo) < 0.99 * t_end:  # shade the deployment only when it is a part of the run
        ax.axvspan(lo, hi, color="0.85", alpha=0.35, linewidth=0, zorder=0)


def fig_deployment(result: Result) -> Figure:
    """Figure 6: the progress of every carried body (one line each, legend by name) and, with the
    ring named ``antenna``, its tape length s, drum angle psi and ring radius r_k against time."""
    bodies = [b for b in _bodies(result) if f"{b.get('name')}_progress" in result]
    ring = _has_antenna_ring(result)
    n_panels = 1 + (3 if ring else 0)
    fig, axes = _figure(n_panels, height=2.6 + 1.6 * n_panels if ring else 4.2)
    t = result.t
    ax = axes[0]
    # a legend of every body does not fit beyond a few dozen (matplotlib then warns that the
    # constrained layout is not applied, B21): the first ones by name, then how many more
    named = len(bodies) if len(bodies) <= MAX_LEGEND_BODIES else MAX_LEGEND_BODIES - 1
    for i, b in enumerate(bodies):
        ax.plot(t, result[f"{b['name']}_progress"], color=_BODY_COLORS[i % len(_BODY_COLORS)], linewidth=1.4,
                label=str(b["name"]) if i < named else "_nolegend_")  # fmt: skip
    if named < len(bodies):
        ax.plot([], [], " ", label=f"… and {len(bodies) - named} more bodies")
    ax.set_ylabel("progress [0–1]")
    if bodies:
        ax.legend(loc="best", fontsize=8)
    else:
        ax.text(0.5, 0.5, "no carried body", transform=ax.transAxes, ha="center", va="center", color="0.4")
    _deploy_window(ax, result)
    if ring:
        psi = "antenna_psi_rad" if "antenna_psi_rad" in result else "psi_rad"
        rk = "antenna_rk_m" if "antenna_rk_m" in result else "rk_m"
        for ax, col, label, c in zip(
            axes[1:],
            ("s_m", psi, rk),
            ("ring tape length s [m]", "drum angle ψ [rad]", "ring radius $r_k$ [m]"),
            _COLORS,
            strict=True,
        ):
            ax.plot(t, result[col], color=c, linewidth=1.4)
            ax.set_ylabel(label)
            _deploy_window(ax, result)
    axes[-1].set_xlabel("time t [s]")
    fig.suptitle(_title(result, "Deployment"))
    return fig


def fig_inertia(result: Result) -> Figure:
    """Figure 7: principal-axis entries of the system inertia tensor about C (log scale)."""
    fig, (ax,) = _figure(1)
    t = result.t
    for col, label, c in zip(
        ("Jxx_kgm2", "Jyy_kgm2", "Jzz_kgm2"), ("$J_{xx}$", "$J_{yy}$", "$J_{zz}$"), _COLORS, strict=True
    ):
        ax.plot(t, result[col], color=c, linewidth=1.4, label=label)
    vals: Any = np.concatenate([result[c] for c in ("Jxx_kgm2", "Jyy_kgm2", "Jzz_kgm2")]) if len(result) else []
    if len(vals) and np.all(np.asarray(vals) > 0):
        ax.set_yscale("log")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("inertia about C, B axes [kg m²]")
    ax.legend(loc="best")
    _deploy_window(ax, result)
    fig.suptitle(_title(result, "Inertia tensor diagonal"))
    return fig


def fig_angles(result: Result) -> Figure:
    """Figure 8: Krylov angles (roll, pitch, yaw) of B relative to O, unwrapped."""
    fig, (ax,) = _figure(1)
    for col, label, c in zip(
        ("roll_deg", "pitch_deg", "yaw_deg"), ("roll φ", "pitch ϑ", "yaw"), _COLORS, strict=True
    ):
        ax.plot(result.t, result[col], color=c, linewidth=1.4, label=label)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("Krylov angle, B relative to O [deg]")
    ax.legend(loc="best")
    _deploy_window(ax, result)
    fig.suptitle(_title(result, "Attitude relative to the orbital frame"))
    return fig


def fig_rates(result: Result) -> Figure:
    """Figure 9: absolute angular velocity of B in B axes."""
    fig, (ax,) = _figure(1)
    for col, label, c in zip(
        ("wx_rad_s", "wy_rad_s", "wz_rad_s"), ("$ω_x$", "$ω_y$", "$ω_z$"), _COLORS, strict=True
    ):
        ax.plot(result.t, result[col], color=c, linewidth=1.4, label=label)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("absolute rate of B, B axes [rad/s]")
    ax.legend(loc="best")
    _deploy_window(ax, result)
    fig.suptitle(_title(result, "Absolute angular rate of B"))
    return fig


def fig_momentum_error(result: Result) -> Figure:
    """Drift of the total angular momentum in N, |K_N(t) - K_N(0)| (log scale)."""
    fig, (ax,) = _figure(1)
    d = np.asarray(result["dKN_kgm2_s"], dtype=float) if len(result) else np.zeros(0)
    positive = np.isfinite(d) & (d > 0)
    if positive.any():
        ax.semilogy(result.t, np.where(positive, d, np.nan), color=_COLORS[0], linewidth=1.0)
        ax.set_title(f"max |ΔK_N| = {np.nanmax(d[positive]):.3g} kg m²/s", fontsize=10)
    else:
        ax.plot(result.t, d, color=_COLORS[0], linewidth=1.0)
        ax.set_title("|ΔK_N| is zero at every output time", fontsize=10)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("|K_N(t) − K_N(0) − ∫m_N dt| [kg m²/s]")
    _deploy_window(ax, result)
    fig.suptitle(_title(result, "Angular momentum balance error in N"))
    return fig


def orbit_rate(result: Result) -> float | None:
    """ω_o = sqrt(μ / (R_E + altitude)³) of the circular orbit [rad/s], None without an altitude."""
    alt = (_scenario_dict(result).get("orbit") or {}).get("altitude_m")
    if not isinstance(alt, (int, float)):
        return None
    return math.sqrt(_MU_EARTH / (_R_EARTH + float(alt)) ** 3)


def fig_libration(result: Result) -> Figure:
    """Figure 10: zenith angle of ``output.zenith_axis`` against time in orbits (t ω_o / 2π), the
    capture bands 0..capture_deg and 180 − capture_deg..180 shaded, the libration state in the
    title. Needs the ``zenith_angle_deg`` column (gravity gradient on)."""
    if "zenith_angle_deg" not in result:
        raise ValueError("fig_libration: the result has no zenith_angle_deg column (gravity gradient off)")
    out_cfg = _scenario_dict(result).get("output") or {}
    axis = str(out_cfg.get("zenith_axis", "+z"))
    cap = float(out_cfg.get("capture_deg") or 30.0)
    w_o = orbit_rate(result)
    t = np.asarray(result.t, dtype=float)
    x = t * w_o / (2.0 * math.pi) if w_o else t
    fig, (ax,) = _figure(1)
    (c_cap, a_cap), (c_inv, a_inv) = LIBRATION_BANDS["captured"], LIBRATION_BANDS["inverted"]
    ax.axhspan(0.0, cap, color=c_cap, alpha=a_cap, linewidth=0, zorder=0, label=f"captured (< {cap:g}°)")
    ax.axhspan(180.0 - cap, 180.0, color=c_inv, alpha=a_inv, linewidth=0, zorder=0,
               label=f"inverted (> {180.0 - cap:g}°)")  # fmt: skip
    ax.plot(x, result["zenith_angle_deg"], color=_COLORS[0], linewidth=1.0, label=f"body {axis} axis")
    ax.set_ylim(0.0, 180.0)
    ax.set_yticks(np.arange(0.0, 181.0, 30.0))
    ax.set_xlabel("time t ω$_o$/2π [orbits]" if w_o else "time t [s]")
    ax.set_ylabel(f"zenith angle of body {axis} [deg]")
    ax.legend(loc="upper right", fontsize=8)
    lib = result.summary.get("libration") or {}
    state = lib.get("state") if isinstance(lib, dict) else None
    what = "Libration" + (f": {state}" if state else "")
    fig.suptitle(_title(result, what))
    return fig


#: File stem -> figure function (the files of ``deploydyn run``).
FIGURES = {
    "fig6_deployment": fig_deployment,
    "fig7_inertia": fig_inertia,
    "fig8_angles": fig_angles,
    "fig9_rates": fig_rates,
    "momentum_error": fig_momentum_error,
}

#: The figure written in addition with the gravity-gradient torque on.
LIBRATION_FIGURE = ("fig10_libration", fig_libration)

FORMATS = ("png", "svg", "pdf")


def _save(fig: Any, tmp: Path, *, fmt: str, metadata: Any) -> None:
    fig.savefig(tmp, format=fmt, metadata=metadata)


def write_figures(result: Result, directory: str | os.PathLike[str], fmt: str = "png") -> list[Path]:
    """Save the five figures of :data:`FIGURES` into ``directory`` as ``<stem>.<fmt>`` and, with
    the gravity-gradient torque on, ``fig10_libration``; return their paths.

    A result without rows (a run that failed at t = 0) has nothing to draw: no file is written,
    a message goes to stderr and the list is empty. Each file is written under a temporary name
    and renamed, so a figure is complete or absent.
    """
    if fmt not in FORMATS:
        raise ValueError(f"format: {fmt!r} is not supported; allowed: {', '.join(FORMATS)}")
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    if len(result) == 0:
        print(f"deploydyn: the result has no rows: figures skipped ({out})", file=sys.stderr)
        return []
    paths = []
    meta = {"png": {"Software": "deploydyn"}, "svg": {"Date": None}, "pdf": {"CreationDate": None}}[fmt]
    figures = list(FIGURES.items())
    if gravity_gradient_on(result):
        figures.append(LIBRATION_FIGURE)
    for stem, make in figures:
        fig = make(result)
        path = check_output_file(out / f"{stem}.{fmt}", (f".{fmt}",), key="path", own=True)
        write_atomic(path, functools.partial(_save, fig, fmt=fmt, metadata=meta))
        paths.append(path)
    return paths
