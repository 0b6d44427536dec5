"""The paper's figures from a :class:`deploydyn.Result`.

Each ``fig_*`` function returns a :class:`matplotlib.figure.Figure` built with the object API
(no pyplot, no global backend change, never ``show()``); :func:`write_figures` saves all five.
matplotlib is imported only when one of these functions is called.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

    from .results import Result

__all__ = [
    "FIGURES",
    "fig_deployment",
    "fig_inertia",
    "fig_angles",
    "fig_rates",
    "fig_momentum_error",
    "write_figures",
]

_COLORS = ("#1f77b4", "#d62728", "#2ca02c")


def _figure(nrows: int = 1, height: float = 4.2) -> tuple[Figure, Any]:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, height), dpi=110, layout="constrained")
    axes = fig.subplots(nrows, 1, sharex=True, squeeze=False)[:, 0]
    for ax in axes:
        ax.grid(True, alpha=0.35, linewidth=0.6)
    return fig, axes


def _title(result: Result, what: str) -> str:
    sc = result.scenario
    kind = "rigid body" if (sc is not None and sc.rigid) else "ring antenna"
    method = str(result.summary.get("method") or (sc.get("simulation.method") if sc else "")).upper()
    status = "" if result.status == "ok" else f" [{result.status}]"
    return f"{what} — {kind}, {method}{status}"


def _deploy_window(ax: Any, result: Result) -> None:
    sc = result.scenario
    if sc is None or sc.rigid:
        return
    dep = sc.to_dict().get("deployment") or {}
    t0 = dep.get("start_s")
    dur = dep.get("duration_s")
    if t0 is None or dur is None or len(result) == 0:
        return
    t_end = float(result.t[-1])
    lo, hi = max(0.0, t0), min(t_end, t0 + dur)
    if hi > lo and (hi - lo) < 0.99 * t_end:  # shade the deployment only when it is a part of the run
        ax.axvspan(lo, hi, color="0.85", alpha=0.35, linewidth=0, zorder=0)


def fig_deployment(result: Result) -> Figure:
    """Figure 6: ring tape length s, drum angle psi and ring radius r_k against time."""
    fig, axes = _figure(3, height=6.4)
    t = result.t
    for ax, col, label, c in zip(
        axes,
        ("s_m", "psi_rad", "rk_m"),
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
    vals = np.concatenate([result[c] for c in ("Jxx_kgm2", "Jyy_kgm2", "Jzz_kgm2")]) if len(result) else []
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
        ("roll_deg", "pitch_deg", "yaw_deg"), ("roll φ", "pitch ϑ", "yaw ψ"), _COLORS, strict=True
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
    ax.set_ylabel("angular velocity, B axes [rad/s]")
    ax.legend(loc="best")
    _deploy_window(ax, result)
    fig.suptitle(_title(result, "Angular velocity"))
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
    ax.set_ylabel("|K_N(t) − K_N(0)| [kg m²/s]")
    _deploy_window(ax, result)
    fig.suptitle(_title(result, "Angular momentum error in N"))
    return fig


#: File stem -> figure function (the files of ``deploydyn run``).
FIGURES = {
    "fig6_deployment": fig_deployment,
    "fig7_inertia": fig_inertia,
    "fig8_angles": fig_angles,
    "fig9_rates": fig_rates,
    "momentum_error": fig_momentum_error,
}

FORMATS = ("png", "svg", "pdf")


def write_figures(result: Result, directory: str | os.PathLike[str], fmt: str = "png") -> list[Path]:
    """Save the five figures into ``directory`` as ``<stem>.<fmt>``; return their paths.

    Each file is written under a temporary name and renamed, so a figure is complete or absent.
    """
    if fmt not in FORMATS:
        raise ValueError(f"format: {fmt!r} is not supported; allowed: {', '.join(FORMATS)}")
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    meta = {"png": {"Software": "deploydyn"}, "svg": {"Date": None}, "pdf": {"CreationDate": None}}[fmt]
    for stem, make in FIGURES.items():
        fig = make(result)
        path = out / f"{stem}.{fmt}"
        tmp = out / f".{stem}.{os.getpid()}.{fmt}"
        try:
            fig.savefig(tmp, format=fmt, metadata=meta)
            os.replace(tmp, path)
        finally:
            if tmp.exists():
                tmp.unlink()
        paths.append(path)
    return paths
