"""Files of a design (:func:`deploydyn.design.design` with ``out``)::

    DIR/design.sqlite      the ledger (one row per evaluation; resumable)
    DIR/design.json        best, best_objective, constraints, evaluations, wall_s, history, ...
    DIR/best.toml          the base with the optimum applied (deploydyn run DIR/best.toml)
    DIR/convergence.png    objective of every evaluation and the best so far
    DIR/compare/           baseline/ and optimum/ run directories (report.html each) and
                           compare.png (Krylov angles and rates of both runs)
    DIR/pareto.csv         a list objective: the non-dominated candidates, each with the
    DIR/pareto.png         scenario file pareto/point_NNN.toml
"""

from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path
from typing import Any

from ..config import Scenario

__all__ = ["write_outputs"]


def _atomic_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


def _header(res: Any, what: str) -> str:
    lines = [f"# {what}", f"# deploydyn design {res.spec.path or ''} ({res.spec.method}, seed {res.spec.seed})"]
    for k, v in res.best.items():
        lines.append(f"#   {k} = {json.dumps(v)}")
    if math.isfinite(res.best_objective):
        lines.append(f"#   objective {res.spec.objectives[0].text} = {res.best_objective!r}")
    return "\n".join(lines) + "\n"


def write_outputs(res: Any, outdir: Path, *, compare: bool = True, figures: bool = True) -> None:
    outdir.mkdir(parents=True, exist_ok=True)
    if res.best_record is not None and res.feasible:
        _atomic_text(outdir / "best.toml", _header(res, "the optimum of a design") + res.best_scenario.to_toml())
    elif (outdir / "best.toml").exists():
        (outdir / "best.toml").unlink()
    if res.spec.pareto:
        _write_pareto(res, outdir, figures)
    if figures:
        _convergence(res, outdir / "convergence.png")
    if compare and res.best_record is not None and res.feasible:
        _compare(res, outdir / "compare", figures)
    _atomic_text(outdir / "design.json", json.dumps(res.to_json(), indent=2, allow_nan=False) + "\n")


def _convergence(res: Any, path: Path) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 4), dpi=110)
    ax = fig.add_subplot()
    n = [h["evaluation"] for h in res.history]
    obj = [h["objective"] if h["objective"] is not None else math.nan for h in res.history]
    best = [h["best"] if h["best"] is not None else math.nan for h in res.history]
    ax.plot(n, obj, ".", ms=2, color="0.6", label="feasible evaluation")
    ax.plot(n, best, "-", color="C0", lw=1.6, label="best so far")
    base = res.baseline.get("objective")
    if base is not None:
        ax.axhline(base, color="C3", ls="--", lw=1, label=f"baseline {base:.4g}")
    finite = [x for x in obj + best + ([base] if base is not None else []) if x is not None and math.isfinite(x)]
    if finite and min(finite) > 0 and max(finite) / min(finite) > 100:
        ax.set_yscale("log")
    ax.set_xlabel("evaluation")
    ax.set_ylabel(res.spec.objectives[0].text if len(res.spec.objectives) == 1 else "first objective")
    ax.set_title(f"design convergence ({res.spec.method}, {res.evaluations} evaluations)", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)


def _compare(res: Any, cdir: Path, figures: bool) -> None:
    from ..api import simulate
    from ..io.results_dir import write_results

    cdir.mkdir(parents=True, exist_ok=True)
    runs = {"baseline": res.spec.base, "optimum": res.best_scenario}
    results = {}
    for name, sc in runs.items():
        r = simulate(sc, warn=False)
        results[name] = r
        write_results(r, cdir / name, force=True, figures=figures, aem=False, report=True)
    if figures:
        compare_figure(results["baseline"], results["optimum"], cdir / "compare.png")


def compare_figure(base: Any, best: Any, path: Path) -> None:
    """Krylov angles and body rates of the baseline and the optimum, one figure."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 5.5), dpi=110)
    axes = fig.subplots(2, 3, sharex=True)
    for j, (col, lab) in enumerate((("roll_deg", "roll"), ("pitch_deg", "pitch"), ("yaw_deg", "yaw"))):
        for r, name, style in ((base, "baseline", "--"), (best, "optimum", "-")):
            axes[0, j].plot(r.t, r[col], style, lw=1.2, label=name)
        axes[0, j].set_title(f"Krylov {lab} [deg]", fontsize=9)
    for j, col in enumerate(("wx_rad_s", "wy_rad_s", "wz_rad_s")):
        for r, name, style in ((base, "baseline", "--"), (best, "optimum", "-")):
            axes[1, j].plot(r.t, r[col], style, lw=1.2, label=name)
        axes[1, j].set_title(f"{col[:2]} [rad/s]", fontsize=9)
        axes[1, j].set_xlabel("t [s]")
    for ax in axes.flat:
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("baseline vs optimum programme", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)


def _write_pareto(res: Any, outdir: Path, figures: bool) -> None:
    pdir = outdir / "pareto"
    pdir.mkdir(exist_ok=True)
    keys = [f.key for f in res.spec.free]
    names = [t.text for t in res.spec.objectives]
    rows = []
    for i, p in enumerate(res.pareto):
        combo = res.spec.combos()[p["combo"]]
        sc = Scenario.from_dict(combo.scenario_dict(p["values"]))
        fn = pdir / f"point_{i:03d}.toml"
        _atomic_text(fn, f"# Pareto point {i} of a design: " + ", ".join(
            f"{n} = {v!r}" for n, v in zip(names, p["objectives"], strict=True)) + "\n" + sc.to_toml())
        rows.append([i] + [json.dumps(p["values"].get(k)) if isinstance(p["values"].get(k), (list, str))
                           else p["values"].get(k) for k in keys] + list(p["objectives"]) + [f"pareto/{fn.name}"])
    with open(outdir / "pareto.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["point"] + keys + names + ["scenario"])
        w.writerows(rows)
    if figures and len(names) >= 2:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(6, 4.5), dpi=110)
        ax = fig.add_subplot()
        allf = [r.objectives for r in res.records if r.feasible]
        if allf:
            ax.plot([f[0] for f in allf], [f[1] for f in allf], ".", ms=2, color="0.7", label="feasible evaluations")
        ax.plot([p["objectives"][0] for p in res.pareto], [p["objectives"][1] for p in res.pareto], "o-", ms=3,
                color="C0", label="Pareto front")
        ax.set_xlabel(names[0])
        ax.set_ylabel(names[1])
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(outdir / "pareto.png")
    