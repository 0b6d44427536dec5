"""``deploydyn sweep-plot``: one figure of a sweep ledger, a scatter or a grid heatmap.

matplotlib (and pandas) are imported only inside the functions, and matplotlib only in this
module of the package.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any

import numpy as np

from .._output import check_output_file, write_atomic
from .._util import fmt_value, suggest
from ..errors import SweepError
from .ledger import METRICS, load_sweep
from .spec import _bad, canonical_key

__all__ = ["plot_sweep"]

_STATUS_STYLE = {"ok": ("#1f77b4", "o"), "inaccurate": ("#ff7f0e", "s"), "failed": ("#d62728", "x")}


def _isna(v: Any) -> bool:
    import pandas as pd

    return bool(pd.isna(v))


def _group_colors(n: int) -> list[Any]:
    from matplotlib import colormaps

    if n <= 10:
        return [colormaps["tab10"](i) for i in range(n)]
    return [colormaps["viridis"](i / max(n - 1, 1)) for i in range(n)]


def _safe(name: str) -> str:
    return re.sub(r"[^\w.-]+", "_", name).strip("_")


def plot_sweep(
    directory: str | os.PathLike[str],
    x: str,
    y: str,
    z: str | None = None,
    *,
    agg: str = "mean",
    output: str | os.PathLike[str] | None = None,
) -> Path:
    """Draw one figure of a sweep and write it (PNG unless ``output`` ends in .svg or .pdf).

    * ``x`` a column, ``y`` a numeric column: a scatter of y against x, coloured by status, or
      by ``z`` (a numeric column) with a colour bar when ``z`` is given.
    * ``x`` and ``y`` both grid keys (``mode = "grid"``): a heatmap of ``z`` (required) over the
      grid; runs that share a cell (other keys varied too) are combined with ``agg``
      (mean | median | min | max).

    Default output: ``DIR/plot_<y>_vs_<x>.png`` (scatter), ``DIR/heatmap_<z>_<x>_<y>.png``.
    """
    df = load_sweep(directory)
    params = list(df.attrs.get("parameters", []))
    allowed_cols = ["run_id", *params, *METRICS]

    def col(opt: str, name: str | None) -> str | None:
        if name is None:
            return None
        c = canonical_key(name) if canonical_key(name) in df.columns else name
        if c not in allowed_cols:
            raise _bad(
                opt,
                name,
                f"is not a column of this sweep{suggest(name, allowed_cols)}",
                ", ".join(allowed_cols),
            )
        return c

    cx, cy, cz = col("--x", x), col("--y", y), col("--z", z)
    assert cx is not None and cy is not None
    if agg not in ("mean", "median", "min", "max"):
        raise _bad("--agg", agg, "is not an aggregation", "mean | median | min | max")
    grid = df.attrs.get("mode") == "grid"
    heat = grid and cx in params and cy in params

    def numeric(c: str | None) -> bool:
        return c is not None and (df[c].dtype.kind in "fiu" or str(df[c].dtype) == "Int64")

    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.5, 5.2), dpi=120, layout="constrained")
    ax = fig.add_subplot()
    n = len(df)
    if heat:
        if cx == cy:
            raise _bad("--y", y, "is the same key as --x", "another grid key")
        if cz is None:
            raise SweepError(
                "--z",
                message=f"--z: is missing: --x {cx} and --y {cy} are both grid keys, so the plot is a heatmap "
                f"of --z METRIC; allowed: {', '.join(METRICS)}",
            )
        if not numeric(cz):
            raise _bad("--z", z, "is not a numeric column", ", ".join(METRICS))
        table = df.pivot_table(index=cy, columns=cx, values=cz, aggfunc=agg, dropna=False)
        vals = table.to_numpy(dtype=float)
        im = ax.imshow(vals, origin="lower", aspect="auto", cmap="viridis", interpolation="nearest")
        ax.set_xticks(
            range(table.shape[1]), [fmt_value(v) for v in table.columns], rotation=45 if table.shape[1] > 8 else 0
        )
        ax.set_yticks(range(table.shape[0]), [fmt_value(v) for v in table.index])
        if vals.size <= 150:
            finite = vals[np.isfinite(vals)]
            mid = float(np.mean([finite.min(), finite.max()])) if finite.size else 0.0
            for (i, j), v in np.ndenumerate(vals):
                if np.isfinite(v):
                    ax.text(
                        j,
                        i,
                        f"{v:.3g}",
                        ha="center",
                        va="center",
                        fontsize=7,
                        color="white" if v < mid else "black",
                    )
        cb = fig.colorbar(im, ax=ax)
        cb.set_label(cz + (f" ({agg})" if len(df) > vals.size else ""))
        ax.set_title(f"{cz} over the grid — {n} runs", fontsize=10)
        default = f"heatmap_{_safe(cz)}_{_safe(cx)}_{_safe(cy)}.png"
    else:
        if not numeric(cy):
            raise _bad(
                "--y", y, "is not a numeric column", ", ".join([*(p for p in params if numeric(p)), *METRICS])
            )
        groups = sorted(set(df[cz].dropna())) if cz is not None else []
        discrete = cz is not None and (not numeric(cz) or len(groups) <= 8)
        if cz is not None and not numeric(cz) and len(groups) > 12:
            raise _bad(
                "--z",
                z,
                f"is a text column with {len(groups)} values",
                "a numeric column, or a key with at most 12 values",
            )
        xs = df[cx]
        if numeric(cx):
            xv = xs.to_numpy(dtype=float, na_value=np.nan)
        else:
            cats = sorted(set(xs.dropna()))
            pos = {c: i for i, c in enumerate(cats)}
            xv = np.array([pos.get(v, np.nan) if isinstance(v, str) else np.nan for v in xs], dtype=float)
            ax.set_xticks(range(len(cats)), cats)
        yv = df[cy].to_numpy(dtype=float, na_value=np.nan)
        shown = np.isfinite(xv) & np.isfinite(yv)
        ms = 14 if n > 2000 else 22
        if discrete:
            zs = df[cz].to_numpy(dtype=object)
            shown &= np.array([not _isna(v) for v in zs])
            colors = _group_colors(len(groups))
            for g, color in zip(groups, colors, strict=True):
                m = shown & np.array([v == g for v in zs])
                ax.scatter(
                    xv[m], yv[m], s=ms, color=color, linewidths=0, label=f"{cz} = {fmt_value(g)} ({int(m.sum())})"
                )
            ax.legend(loc="best", fontsize=8)
        elif cz is not None:
            zv = df[cz].to_numpy(dtype=float, na_value=np.nan)
            shown &= np.isfinite(zv)
            sc = ax.scatter(xv[shown], yv[shown], c=zv[shown], s=ms, cmap="viridis", linewidths=0)
            fig.colorbar(sc, ax=ax).set_label(cz)
        else:
            status = df["status"].astype(str).to_numpy()
            for st, (color, marker) in _STATUS_STYLE.items():
                m = shown & (status == st)
                if m.any():
                    ax.scatter(
                        xv[m],
                        yv[m],
                        s=ms,
                        c=color,
                        marker=marker,
                        label=f"{st} ({int(m.sum())})",
                        linewidths=0 if marker != "x" else 1.0,
                    )
            ax.legend(loc="best", fontsize=8)
        missing = int(n - shown.sum())
        note = f", {missing} without a value not shown" if missing else ""
        ax.set_title(f"{cy} vs {cx} — {n} runs ({df.attrs.get('mode', '')} sweep{note})", fontsize=10)
        ax.grid(True, alpha=0.35, linewidth=0.6)
        default = f"plot_{_safe(cy)}_vs_{_safe(cx)}" + (f"_by_{_safe(cz)}" if cz else "") + ".png"
    ax.set_xlabel(cx)
    ax.set_ylabel(cy)
    target = Path(output) if output is not None else Path(directory) / default
    fmt = target.suffix.lower().lstrip(".") or "png"
    if fmt not in ("png", "svg", "pdf"):
        raise _bad(
            "--output", str(target), "has an unknown image type", "a path ending in .png, .svg or .pdf"
        )
    check_output_file(target, (f".{fmt}",), key="--output")
    write_atomic(target, lambda tmp: fig.savefig(tmp, format=fmt, metadata={"Software": None} if fmt == "png" else None))
    return target
