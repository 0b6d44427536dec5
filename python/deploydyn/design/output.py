"""Files of a design (:func:`deploydyn.design.design` with ``out``)::

    DIR/design.sqlite      the ledger (one row per evaluation; resumable)
    DIR/design.json        best, best_objective, constraints, evaluations, wall_s, history, ...
    DIR/best.toml          the base with the optimum applied (deploydyn run DIR/best.toml)
    DIR/convergence.png    objective of every evaluation and the best so far
    DIR/compare/           baseline/ and optimum/ run directories (report.html each) and
                           compare.png (Krylov angles and rates of both runs)
    DIR/pareto.csv         a list objective: the non-dominated candidates, each with the
    DIR/pareto.png         scenario file pareto/point_NNN.toml

They are written as one set, as ``deploydyn run`` writes a result: assembled in
``DIR/.outputs.tmp-<pid>`` and renamed into place (:func:`_swap`, with SIGINT/SIGTERM held back
by the result writer's :func:`deploydyn.io.results_dir._signals_deferred`): the previous set is
moved aside (``design.json`` first) and removed once the new one (``design.json`` last) is in
place, so an output of an earlier design never stays beside a newer ``design.json``. A fault
(a full disk) or a stop while the set is assembled leaves the previous set as it was; the error
names the file that could not be written.
"""

from __future__ import annotations

import contextlib
import csv
import functools
import json
import math
import os
import re
import shutil
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from ..config import Scenario

__all__ = ["OUTPUT_NAMES", "write_outputs"]

#: Everything a design writes beside its ledger (one set: replaced together).
OUTPUT_NAMES = ("best.toml", "convergence.png", "compare", "pareto", "pareto.csv", "pareto.png", "design.json")
_STAGE_RE = re.compile(r"^\.outputs\.(?:tmp|old)-\d+$")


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


@contextlib.contextmanager
def _naming(stage: Path, outdir: Path, name: str) -> Iterator[None]:
    """An ``OSError`` while the set is assembled names the file as the user will see it
    (``DIR/compare/optimum/report.html``, not the staging path; else the output ``name`` being
    written) and says that the previous set stands."""
    try:
        yield
    except OSError as e:
        fn = str(e.filename) if e.filename else ""
        if fn.startswith(str(stage)):
            shown = str(outdir) + fn[len(str(stage)):]
            shown = re.sub(r"/\.([^/]+)\.tmp-\d+", r"/\1", shown)  # a result's or a file's own temporary name
        else:
            shown = fn or str(outdir / name)
        raise OSError(e.errno, f"cannot write the design's outputs ({e.strerror or e}); the previous outputs "
                      f"in {outdir} are unchanged", shown) from None


def write_outputs(res: Any, outdir: Path, *, compare: bool = True, figures: bool = True,
                  stop: threading.Event | None = None,
                  interrupted: Callable[[], BaseException] | None = None) -> None:
    """Write the set of outputs of ``res`` into ``outdir`` (see the module's docstring).
    ``stop`` (the CLI's SIGINT/SIGTERM) is answered between files and within 0.05 s during the
    compare runs by raising ``interrupted()``; the previous set is then left as it was."""
    outdir.mkdir(parents=True, exist_ok=True)
    for e in os.scandir(outdir):  # the staging of a design that was killed (the lock is ours)
        if _STAGE_RE.match(e.name) and e.is_dir(follow_symlinks=False):
            shutil.rmtree(e.path, ignore_errors=True)
    stage = outdir / f".outputs.tmp-{os.getpid()}"
    stage.mkdir()

    def check() -> None:
        if stop is not None and stop.is_set():
            raise interrupted() if interrupted is not None else KeyboardInterrupt

    try:
        check()
        if res.best_record is not None and res.feasible:
            with _naming(stage, outdir, "best.toml"):
                _atomic_text(stage / "best.toml", _header(res, "the optimum of a design") + res.best_scenario.to_toml())
        if res.spec.pareto:
            with _naming(stage, outdir, "pareto.csv"):
                _write_pareto(res, stage, figures)
        check()
        if figures:
            with _naming(stage, outdir, "convergence.png"):
                _convergence(res, stage / "convergence.png")
        check()
        if compare and res.best_record is not None and res.feasible:
            with _naming(stage, outdir, "compare"):
                _compare(res, stage / "compare", figures, stop, check)
        check()
        with _naming(stage, outdir, "design.json"):
            _atomic_text(stage / "design.json", json.dumps(res.to_json(), indent=2, allow_nan=False) + "\n")
        _swap(stage, outdir)
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def _swap(stage: Path, outdir: Path) -> None:
    """Put the set assembled in ``stage`` in place of the previous one, signals held back."""
    from ..io.results_dir import _signals_deferred

    old = outdir / f".outputs.old-{os.getpid()}"
    moved_out: list[str] = []
    moved_in: list[str] = []
    with _signals_deferred() as deferred:
        try:
            with _naming(stage, outdir, ".outputs.old"):
                old.mkdir()
                for name in ("design.json", *OUTPUT_NAMES[:-1]):  # design.json first: no set claims completeness
                    p = outdir / name
                    if p.exists() or p.is_symlink():
                        os.replace(p, old / name)
                        moved_out.append(name)
                for name in OUTPUT_NAMES:  # design.json last
                    if (stage / name).exists():
                        os.replace(stage / name, outdir / name)
                        moved_in.append(name)
        except BaseException:
            for name in reversed(moved_in):  # put the previous set back
                with contextlib.suppress(OSError):
                    os.replace(outdir / name, stage / name)
            for name in reversed(moved_out):
                with contextlib.suppress(OSError):
                    os.replace(old / name, outdir / name)
            shutil.rmtree(old, ignore_errors=True)
            raise
        shutil.rmtree(old, ignore_errors=True)
    deferred.deliver(outdir)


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


def _compare(res: Any, cdir: Path, figures: bool, stop: threading.Event | None = None,
             check: Callable[[], None] = lambda: None) -> None:
    from ..api import simulate
    from ..io.results_dir import write_results
    from .engine import Stopped, on_engine_thread

    cdir.mkdir(parents=True, exist_ok=True)
    runs = {"baseline": res.spec.base, "optimum": res.best_scenario}
    results = {}
    for name, sc in runs.items():
        try:
            r = on_engine_thread(functools.partial(simulate, sc, warn=False), stop)
        except Stopped:
            check()
            raise
        results[name] = r
        check()
        write_results(r, cdir / name, force=True, figures=figures, aem=False, report=True)
        check()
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
    