"""Global sensitivity of a sweep's metrics to its varied keys (SALib): ``deploydyn sweep-sensitivity``.

A sweep sampled for it (``[sampling] mode = "saltelli"`` for Sobol' indices, ``mode = "morris"``
for Morris screening) records its sample plan in the ledger's ``sample_plan`` meta. The analysis
regenerates the plan's unit-cube design (:func:`deploydyn.sweeps.spec.unit_design`), checks it
against the values the ledger holds, and runs ``SALib.analyze.sobol.analyze`` or
``SALib.analyze.morris.analyze`` on each metric, one dimension per varied key::

    res = analyze_sweep("out/sens", "sobol")           # every numeric metric with values in all runs
    res.rows[0]   # {"metric": "final_attitude_error_deg", "key": "...", "S1": ..., "S1_conf": ..., ...}
    write_outputs("out/sens", res)                     # DIR/sensitivity.csv and DIR/sensitivity.png

The indices are those of the metric as a function of the keys' distributions: each key enters as
its probability ``u`` in the unit cube, mapped through the key's inverse CDF, so Sobol' indices
are the variance shares under the sweep's dispersions, and Morris elementary effects are changes
of the metric per unit of ``u`` (a uniform key on [lo, hi]: per (hi - lo)): ``y = 3 a`` with
``a`` uniform on [0, 2] has mu* = 6. SciPy, SALib and matplotlib are imported
only when needed (the ``analysis`` and ``plot`` extras).
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import os
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._extras import need
from .._output import check_output_file, write_atomic
from .._util import suggest
from ..errors import SweepError
from .ledger import METRIC_DOCS, METRICS, _with_plan, read_runs
from .spec import Param, unit_design

__all__ = [
    "CSV_NAME",
    "COLUMNS",
    "METHODS",
    "PNG_NAME",
    "SensitivityResult",
    "analyze_sweep",
    "numeric_metrics",
    "write_outputs",
]

CSV_NAME = "sensitivity.csv"
PNG_NAME = "sensitivity.png"
#: --method -> the sampling mode it needs
METHODS: dict[str, str] = {"sobol": "saltelli", "morris": "morris"}
#: The columns of ``sensitivity.csv`` per method.
COLUMNS: dict[str, tuple[str, ...]] = {
    "sobol": ("metric", "key", "S1", "S1_conf", "ST", "ST_conf"),
    "morris": ("metric", "key", "mu_star", "mu_star_conf", "sigma"),
}


#: Metrics that measure the machine, not the runs (never analysed unless asked for by name).
TIMING_METRICS: frozenset[str] = frozenset(m for m in METRICS if m.endswith("wall_s"))


def numeric_metrics() -> list[str]:
    """The ledger metrics that can be analysed (REAL and INTEGER columns)."""
    return [m for m in METRICS if METRIC_DOCS[m][0] in ("REAL", "INTEGER")]


@dataclasses.dataclass
class SensitivityResult:
    """The indices of :func:`analyze_sweep`: ``rows`` (one dict per metric and key, the
    :data:`COLUMNS` of the method), the metrics analysed and those skipped with the reason."""

    method: str
    keys: list[str]
    metrics: list[str]
    rows: list[dict[str, Any]]
    skipped: list[tuple[str, str]]
    n_runs: int
    notes: list[str] = dataclasses.field(default_factory=list)
    conf_level: float = 0.95


def _arg_error(key: str, message: str) -> SweepError:
    return SweepError(key, message=message)


def analyze_sweep(
    directory: str | os.PathLike[str],
    method: str = "sobol",
    metrics: Sequence[str] | None = None,
    *,
    num_resamples: int = 100,
    conf_level: float = 0.95,
) -> SensitivityResult:
    """Sobol' (``method="sobol"``, a saltelli sweep) or Morris (``"morris"``) indices of the
    ``metrics`` of the sweep in ``directory`` (default: every numeric metric that has a finite
    value in every run and is not constant, timing fields such as ``engine_wall_s`` excepted;
    the others are in ``skipped``).

    Raises :class:`SweepError` (one line; the CLI exits with 2) for a sweep not sampled for the
    method, a plan that is not complete, a failed run, an unknown metric or a requested metric
    without a value in some run.
    """
    d = Path(directory)
    if method not in METHODS:
        raise SweepError("--method", method, "is not a sensitivity method", " | ".join(METHODS))
    if not 0 < conf_level < 1:
        raise SweepError("--conf-level", conf_level, "is not in (0, 1)", "e.g. 0.95")
    if not isinstance(num_resamples, int) or num_resamples < 2:
        raise SweepError("--resamples", num_resamples, "is not an integer >= 2", "e.g. 100")
    meta, names, rows, _types = read_runs(d)
    mode = meta.get("mode", "")
    need_mode = METHODS[method]
    if mode != need_mode:
        hint = (
            ' (mode = "sobol" is a quasi-random design; Sobol\' indices need the Saltelli plan)'
            if mode == "sobol"
            else ""
        )
        raise _arg_error(
            "--method",
            f"--method {method}: {d} is a {mode or 'unknown'} sweep, not sampled for it{hint}; allowed: a sweep "
            f'with [sampling] mode = "{need_mode}" (--method '
            + ("morris for a morris sweep" if method == "sobol" else "sobol for a saltelli sweep")
            + ")",
        )
    plan_text = _with_plan(meta).get("sample_plan")
    if plan_text is None:  # pragma: no cover - every saltelli/morris ledger has one
        raise _arg_error("sample_plan", f"{d}: the ledger has no sample plan; allowed: a ledger written by deploydyn sweep")
    plan = json.loads(plan_text)
    params = [Param.from_json(p) for p in json.loads(meta.get("parameters", "[]"))]
    keys = [p.key for p in params]
    if keys != list(plan["names"]):
        raise _arg_error("sample_plan", f"{d}: the sample plan's keys {plan['names']} are not the ledger's {keys}")
    n_runs = int(plan["n_runs"])

    # every run of the plan, none failed
    col = {c: i for i, c in enumerate(names)}
    by_id = {int(r[col["run_id"]]): r for r in rows}
    missing = [rid for rid in range(n_runs) if rid not in by_id]
    if missing:
        raise _arg_error(
            str(d),
            f"{d}: {len(missing)} of the {n_runs} runs of the {mode} plan are not in the ledger (first: run "
            f"{missing[0]}); allowed: a complete sweep: rerun the same deploydyn sweep command to finish it",
        )
    failed = [rid for rid in range(n_runs) if by_id[rid][col["status"]] == "failed"]
    if failed:
        err = by_id[failed[0]][col["error"]] or "no message"
        raise _arg_error(
            str(d),
            f"{d}: {len(failed)} of the {n_runs} runs of the plan failed (first: run {failed[0]}: {err}); allowed: a "
            "plan whose every run succeeded (the estimators need all of them): change the sweep so no run fails",
        )
    ordered = [by_id[rid] for rid in range(n_runs)]
    inaccurate = sum(1 for r in ordered if r[col["status"]] == "inaccurate")
    notes = [f"{inaccurate} of {n_runs} runs are marked inaccurate; their values are used"] if inaccurate else []

    # the plan's design, regenerated and checked against the values in the ledger
    u = unit_design(
        mode,
        int(plan["n"]),
        len(keys),
        int(plan["seed"]),
        calc_second_order=bool(plan.get("calc_second_order", True)),
        levels=int(plan.get("levels", 4)),
    )
    if u.shape != (n_runs, len(keys)):  # pragma: no cover - same library, same plan
        raise _arg_error("sample_plan", f"{d}: the regenerated design has shape {u.shape}, the plan {n_runs} runs")
    for j, p in enumerate(params):
        expect = p.ppf(u[:, j])
        got = [r[col[p.key]] for r in ordered]
        if p.dist == "values":
            same = all(a == b for a, b in zip(expect, got, strict=True))
        else:
            e, g = np.asarray(expect, dtype=float), np.asarray(got, dtype=float)
            same = bool(np.allclose(e, g, rtol=1e-9, atol=1e-12 * (1.0 + np.max(np.abs(e)))))
        if not same:
            raise _arg_error(
                "sample_plan",
                f"{d}: the values of {p.key} in the ledger are not those of the regenerated {mode} plan (written "
                f"with SALib {plan.get('salib_version') or '?'}); allowed: the same SALib and SciPy versions as "
                "the sweep, or rerun the sweep with --restart",
            )

    # which metrics
    numeric = numeric_metrics()
    values = {m: [r[col[m]] for r in ordered] for m in numeric}
    skipped: list[tuple[str, str]] = []
    if metrics:
        chosen: list[str] = []
        for m in metrics:
            if m not in numeric:
                why = "is a text metric" if m in METRICS else f"is not a metric{suggest(str(m), numeric)}"
                raise SweepError("--metric", m, why, "a numeric metric of the ledger: " + ", ".join(numeric))
            nulls = sum(v is None for v in values[m])
            if nulls:
                raise SweepError(
                    "--metric",
                    m,
                    f"has no value in {nulls} of the {n_runs} runs",
                    "a metric with a value in every run (" + _why_null(m) + ")",
                )
            bad = _non_finite(values[m])
            if bad:
                raise SweepError(
                    "--metric", m, f"is not finite in {len(bad)} of the {n_runs} runs ({_runs_named(bad)})",
                    "a metric with a finite value in every run of the plan (the ledger stores none but NULL: "
                    "rerun the sweep with --restart)",
                )
            if m not in chosen:
                chosen.append(m)
    else:
        chosen = []
        for m in numeric:
            if m in TIMING_METRICS:
                skipped.append((m, "is a timing field (the machine's noise, not the runs'); name it with --metric to analyse it"))
                continue
            nulls = sum(v is None for v in values[m])
            if nulls:
                skipped.append((m, f"no value in {nulls} of {n_runs} runs ({_why_null(m)})"))
                continue
            bad = _non_finite(values[m])
            if bad:
                skipped.append((m, f"is not finite in {len(bad)} of {n_runs} runs ({_runs_named(bad)})"))
                continue
            chosen.append(m)
    result_rows: list[dict[str, Any]] = []
    analysed: list[str] = []
    problem = {"num_vars": len(keys), "names": keys, "bounds": [[0.0, 1.0]] * len(keys)}
    salib_seed = int(plan["seed"]) + 1  # SALib treats seed 0 as "no seed"
    for m in chosen:
        y = np.asarray(values[m], dtype=np.float64)
        if not np.all(np.isfinite(y)):  # pragma: no cover - NULL is how the ledger stores non-finite
            skipped.append((m, "has non-finite values"))
            continue
        if float(np.ptp(y)) <= 1e-300 or float(np.std(y)) <= 1e-12 * max(1.0, float(np.max(np.abs(y)))):
            skipped.append((m, "is constant over the plan (no variance to apportion)"))
            continue
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            if method == "sobol":
                sa = need("SALib.analyze.sobol", "Sobol' sensitivity analysis")
                si = sa.analyze(
                    problem,
                    y,
                    calc_second_order=bool(plan.get("calc_second_order", True)),
                    num_resamples=num_resamples,
                    conf_level=conf_level,
                    seed=salib_seed,
                )
                for j, k in enumerate(keys):
                    result_rows.append(
                        {
                            "metric": m,
                            "key": k,
                            "S1": float(si["S1"][j]),
                            "S1_conf": float(si["S1_conf"][j]),
                            "ST": float(si["ST"][j]),
                            "ST_conf": float(si["ST_conf"][j]),
                        }
                    )
            else:
                ma = need("SALib.analyze.morris", "Morris sensitivity analysis")
                lv = int(plan.get("levels", 4))
                # SALib divides each step by delta = levels / (2 (levels - 1)) in its grid
                # coordinates; the plan's step in probability is 1/2 (stratum centres), so
                # this factor makes the effects per unit of probability u
                per_u = lv / (lv - 1)
                si = ma.analyze(
                    problem,
                    u,
                    y,
                    num_resamples=num_resamples,
                    conf_level=conf_level,
                    num_levels=lv,
                    seed=salib_seed,
                )
                for j, k in enumerate(keys):
                    result_rows.append(
                        {
                            "metric": m,
                            "key": k,
                            "mu_star": float(si["mu_star"][j]) * per_u,
                            "mu_star_conf": float(si["mu_star_conf"][j]) * per_u,
                            "sigma": float(si["sigma"][j]) * per_u,
                        }
                    )
        analysed.append(m)
    if metrics and not analysed:
        m, why = skipped[0]
        raise SweepError("--metric", m, why, "a metric that varies over the plan")
    return SensitivityResult(method, keys, analysed, result_rows, skipped, n_runs, notes, conf_level)


def _non_finite(values: list[Any]) -> list[tuple[int, float]]:
    """(run id, value) of the values that are numbers but not finite (inf, nan)."""
    return [(rid, float(v)) for rid, v in enumerate(values) if v is not None and not math.isfinite(float(v))]


def _runs_named(bad: list[tuple[int, float]], limit: int = 3) -> str:
    """``run 3: inf, run 7: -inf`` (the first ``limit``, then ``...``)."""
    text = ", ".join(f"run {rid}: {v!r}" for rid, v in bad[:limit])
    return text + (", ..." if len(bad) > limit else "")


def _why_null(metric: str) -> str:
    if metric == "final_attitude_error_deg":
        return "set output.target_krylov_deg in the base scenario"
    if metric == "max_attitude_error_deg":
        return "set output.target_krylov_deg and output.target_window_s in the base scenario"
    if metric.startswith("libration") or metric == "max_gg_torque_nm":
        return "it needs torque.gravity_gradient = true"
    return "failed or cut-off runs have none"


def _fmt(x: Any) -> str:
    if isinstance(x, float):
        return "nan" if math.isnan(x) else repr(x)
    return str(x)


def write_outputs(
    directory: str | os.PathLike[str],
    result: SensitivityResult,
    *,
    csv_path: str | os.PathLike[str] | None = None,
    png_path: str | os.PathLike[str] | None = None,
    plot: bool = True,
) -> tuple[Path, Path | None]:
    """Write ``DIR/sensitivity.csv`` (the :data:`COLUMNS` of the method) and, unless
    ``plot=False``, the bar chart ``DIR/sensitivity.png``; returns both paths."""
    d = Path(directory)
    target = check_output_file(csv_path if csv_path is not None else d / CSV_NAME, (".csv",), key="sensitivity.csv")
    png: Path | None = None
    if plot and result.rows:  # both refused before either is written
        png = check_output_file(png_path if png_path is not None else d / PNG_NAME, (".png",), key="sensitivity.png")
    cols = COLUMNS[result.method]

    def write(tmp: Path) -> None:
        with open(tmp, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh, lineterminator="\n")
            w.writerow(cols)
            for r in result.rows:
                w.writerow([_fmt(r[c]) for c in cols])

    write_atomic(target, write)
    if png is not None:
        _bar_chart(result, png)
    return target, png


def _bar_chart(result: SensitivityResult, path: Path) -> None:
    """One panel per metric: S1 and ST (Sobol') or mu* and sigma (Morris) per key, with the
    confidence intervals as error bars."""
    figure = need("matplotlib.figure", "the sensitivity chart")
    keys = result.keys
    n = len(result.metrics)
    ncols = min(n, 2)
    nrows = -(-n // ncols)
    height = max(2.2, 0.42 * len(keys) + 1.2)
    fig = figure.Figure(figsize=(6.4 * ncols, height * nrows), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False)
    y = np.arange(len(keys))
    h = 0.38
    for i, m in enumerate(result.metrics):
        ax = axes[i // ncols][i % ncols]
        rows = [r for r in result.rows if r["metric"] == m]
        if result.method == "sobol":
            a = [r["S1"] for r in rows]
            ae = [r["S1_conf"] for r in rows]
            b = [r["ST"] for r in rows]
            be = [r["ST_conf"] for r in rows]
            ax.barh(y - h / 2, a, h, xerr=ae, label="first order S1", color="#4c72b0", capsize=2)
            ax.barh(y + h / 2, b, h, xerr=be, label="total ST", color="#dd8452", capsize=2)
            ax.set_xlabel(f"Sobol' index (error bars: {100 * result.conf_level:g} % interval)")
            ax.axvline(0.0, color="0.5", lw=0.6)
        else:
            a = [r["mu_star"] for r in rows]
            ae = [r["mu_star_conf"] for r in rows]
            b = [r["sigma"] for r in rows]
            ax.barh(y - h / 2, a, h, xerr=ae, label="mu* (mean |elementary effect|)", color="#4c72b0", capsize=2)
            ax.set_title(m, fontsize=10)
            ax.barh(y + h / 2, b, h, label="sigma", color="#8c8c8c")
            ax.set_xlabel("elementary effect per unit step of the key's probability")
        ax.set_yticks(y, keys, fontsize=8)
        ax.invert_yaxis()
        ax.set_title(m, fontsize=10)
        ax.legend(fontsize=7, loc="lower right")
    for j in range(n, nrows * ncols):
        axes[j // ncols][j % ncols].set_visible(False)
    what = "Sobol' indices" if result.method == "sobol" else "Morris screening"
    fig.suptitle(f"{what}, {result.n_runs} runs", fontsize=11)
    write_atomic(path, lambda tmp: fig.savefig(tmp, dpi=110, format=path.suffix.lstrip(".") or "png"))
