"""The short summary table printed at the end of ``deploydyn run`` (plain text, aligned).

    from deploydyn.plots.summary_table import format_summary
    print(format_summary(result.summary, "out/paper"))

It needs only the ``summary.json`` fields, so it works the same on a fresh result and on one read
back with :func:`deploydyn.load_results`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from typing import Any

from .. import _core

__all__ = ["format_summary", "KNOWN_FILES"]

#: Result files listed when present, in this order (other files follow alphabetically).
KNOWN_FILES = ("timeseries.csv", "summary.json", "attitude.aem", "report.html")

_LABEL_W = 24
_COL_W = 14


def _is_num(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(float(x))


def _f(x: Any, spec: str) -> str:
    return format(float(x), spec) if _is_num(x) else "-"


def _row(label: str, values: Sequence[Any], spec: str) -> str:
    return f"{label:<{_LABEL_W}}" + "".join(f"{_f(v, spec):>{_COL_W}}" for v in values)


def _triple(v: Any) -> list[Any]:
    return list(v)[:3] + [None] * (3 - len(list(v)[:3])) if isinstance(v, (list, tuple)) else [None] * 3


def _files(out_dir: str) -> list[str]:
    try:
        names = sorted(n for n in os.listdir(out_dir) if not n.startswith("."))
    except OSError:
        return []
    known = [n for n in KNOWN_FILES if n in names]
    return known + [n for n in names if n not in KNOWN_FILES]


def format_summary(
    summary: Mapping[str, Any], out_dir: str | os.PathLike[str] | None = None, *, total_wall_s: float | None = None
) -> str:
    """A dozen aligned lines: run line, final Krylov angles, total turn about each axis, final
    and max |ω|, max dKN (absolute and relative to |KN(0)|), peak |K_r|, engine time, the run's
    wall time (checks, engine and Python, before the outputs), the total wall time with the
    outputs written (``total_wall_s``, when given), and the result files in ``out_dir`` (omitted
    when None). Missing fields print as ``-``."""
    s = summary
    final: Mapping[str, Any] = s["final"] if isinstance(s.get("final"), Mapping) else {}
    scen: Mapping[str, Any] = s["scenario"] if isinstance(s.get("scenario"), Mapping) else {}
    sim: Mapping[str, Any] = scen["simulation"] if isinstance(scen.get("simulation"), Mapping) else {}
    method = str(s.get("method") or sim.get("method") or "?").upper()
    if sim.get("method") == "rk4" and _is_num(sim.get("step_s")):
        method += f" h={float(sim['step_s']):g} s"
    elif _is_num(sim.get("rtol")):
        method += f" rtol={float(sim['rtol']):g}"
    n_bodies = len(scen.get("bodies") or []) + (scen.get("antenna") is not None)
    ran: Mapping[str, Any] = s["bodies"] if isinstance(s.get("bodies"), Mapping) else {}
    kinds = [b.get("kind") for b in ran.values() if isinstance(b, Mapping)]
    title = _core.KIND_TITLES.get(str(kinds[0])) if len(kinds) == 1 == n_bodies else None
    kind = (
        ("rigid body" if n_bodies == 0 else title if title else f"{n_bodies} carried bodies") if scen else "scenario unknown"
    )
    t_end = final.get("t_s") if _is_num(final.get("t_s")) else sim.get("t_end_s")
    status = str(s.get("status", "?"))
    head = f"deploydyn {s.get('deploydyn_version', '')}".rstrip() + f": {kind}, {method}, t_end={_f(t_end, 'g')} s"
    head += f", status {status}"
    lines = [head]
    if s.get("message"):
        lines.append(f"  {' '.join(str(s['message']).split())}")
    lines.append(f"{'':<{_LABEL_W}}" + "".join(f"{h:>{_COL_W}}" for h in ("x / roll", "y / pitch", "z / yaw")))
    lines.append(_row("final Krylov [deg]", _triple(final.get("krylov_deg")), ".4f"))
    lines.append(_row("total turn [deg]", _triple(s.get("turn_deg")), ".4f"))
    lines.append(_row("final omega [rad/s]", _triple(final.get("omega_rad_s")), ".4g"))
    lines.append(f"{'max |omega| [rad/s]':<{_LABEL_W}}{_f(s.get('max_omega_rad_s'), '.6g'):>{_COL_W}}")
    kn0 = s.get("KN0_kgm2_s")
    dkn = s.get("max_dKN_kgm2_s")
    rel = ""
    if _is_num(dkn) and isinstance(kn0, (list, tuple)) and all(_is_num(v) for v in kn0):
        norm = math.sqrt(sum(float(v) ** 2 for v in kn0))
        if norm > 0:
            rel = f"   ({float(dkn or 0.0) / norm:.2g} of |KN(0)| = {norm:.4g})"
    lines.append(f"{'max dKN [kg m^2/s]':<{_LABEL_W}}{_f(dkn, '.3e'):>{_COL_W}}{rel}")
    lines.append(f"{'peak |Kr| [kg m^2/s]':<{_LABEL_W}}{_f(s.get('max_Kr_kgm2_s'), '.4g'):>{_COL_W}}")
    steps = f"   ({_f(s.get('steps'), '.0f')} steps, {_f(s.get('rhs_evals'), '.0f')} rhs evaluations)"
    lines.append(f"{'engine time [s]':<{_LABEL_W}}{_f(s.get('engine_wall_s'), '.4f'):>{_COL_W}}{steps}")
    if _is_num(s.get("wall_s")):
        lines.append(f"{'run wall time [s]':<{_LABEL_W}}{_f(s.get('wall_s'), '.3f'):>{_COL_W}}   (checks, engine, Python)")
    if total_wall_s is not None:
        lines.append(
            f"{'total wall time [s]':<{_LABEL_W}}{_f(total_wall_s, '.3f'):>{_COL_W}}   (the run plus writing its outputs: "
            "data, figures, report)"
        )
    if out_dir is not None:
        d = os.fspath(out_dir)
        files = _files(d)
        rows = f", {int(s['n_rows'])} rows" if _is_num(s.get("n_rows")) else ""
        lines.append(f"{'results in':<{_LABEL_W}}{d.rstrip(os.sep) + os.sep}{rows}")
        lines.append(f"{'':<{_LABEL_W}}" + ("  ".join(files) if files else "(no files yet)"))
    return "\n".join(lines)
