"""Result files: ``timeseries.csv``, ``summary.json`` and the figures, written atomically.

A run directory is assembled in ``.<name>.tmp-<pid>`` next to the target and renamed into place
only when complete, so a directory named like the target is either a complete result or absent.
:func:`load_results` reads one back and rejects missing, truncated or foreign files.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import signal
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from .config import ConfigError, Scenario, output_rows
from .results import COLUMNS, Result, write_csv

__all__ = [
    "ResultsError",
    "OutputExistsError",
    "write_csv",
    "write_summary",
    "write_results",
    "load_results",
    "CSV_NAME",
    "SUMMARY_NAME",
]

CSV_NAME = "timeseries.csv"
SUMMARY_NAME = "summary.json"


class ResultsError(ValueError):
    """A result directory or file that is missing, truncated or not deploydyn's."""

    def __init__(self, path: str | os.PathLike[str], problem: str) -> None:
        self.path = os.fspath(path)
        self.problem = problem
        super().__init__(" ".join(f"{self.path}: {problem}".split()))


class OutputExistsError(ValueError):
    """The output directory exists and is not empty (use ``force=True`` / ``--force``)."""

    def __init__(self, path: str | os.PathLike[str], problem: str) -> None:
        self.path = os.fspath(path)
        super().__init__(" ".join(f"{self.path}: {problem}".split()))


# --------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------
def _json_safe(v: Any) -> Any:
    if isinstance(v, dict):
        return {str(k): _json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_safe(x) for x in v]
    if isinstance(v, np.ndarray):
        return _json_safe(v.tolist())
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def summary_json(result: Result) -> str:
    return json.dumps(_json_safe(result.summary), indent=2, allow_nan=False) + "\n"


def write_summary(result: Result, path: str | os.PathLike[str]) -> None:
    with open(path, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(summary_json(result))


def check_output_dir(out: str | os.PathLike[str], force: bool = False) -> Path:
    """Refuse an existing non-empty output directory unless ``force``; return its absolute path."""
    p = Path(os.path.abspath(os.fspath(out)))
    if p.exists() or p.is_symlink():
        if not p.is_dir() or p.is_symlink():
            if not force:
                raise OutputExistsError(p, "exists and is not a directory; use --force to replace it")
        elif any(p.iterdir()) and not force:
            raise OutputExistsError(p, "exists and is not empty; use --force to replace it")
    if force and p.is_dir() and not p.is_symlink():
        cwd = Path.cwd().resolve()
        home = Path.home().resolve()
        rp = p.resolve()
        if rp == cwd or rp in cwd.parents or rp == home or rp == Path(rp.anchor):
            raise OutputExistsError(
                p, "refusing to replace the current directory, one of its parents or the home directory"
            )
    return p


@contextlib.contextmanager
def _signals_blocked() -> Iterator[None]:
    """Defer SIGINT/SIGTERM while the result directory is swapped into place."""
    sigs = {signal.SIGINT, signal.SIGTERM}
    try:
        old = signal.pthread_sigmask(signal.SIG_BLOCK, sigs)
    except (AttributeError, OSError, ValueError):  # pragma: no cover - non-POSIX
        yield
        return
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def tmp_dir_for(out: Path) -> Path:
    return out.parent / f".{out.name}.tmp-{os.getpid()}"


def write_results(
    result: Result,
    out: str | os.PathLike[str],
    *,
    force: bool = False,
    figures: bool = True,
    fmt: str = "png",
    aem: bool = True,
    report: bool = True,
    wall_s: float | None = None,
) -> Path:
    """Write ``timeseries.csv``, ``summary.json``, the figures, ``attitude.aem`` (CCSDS AEM v2)
    and ``report.html`` into ``out``, atomically.

    The files are written into ``.<name>.tmp-<pid>`` beside ``out`` and renamed into place only
    when all are complete. An existing non-empty ``out`` is refused unless ``force``; then it is
    replaced (the old directory is renamed aside and removed after the new one is in place).
    """
    target = check_output_dir(out, force)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = tmp_dir_for(target)
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    try:
        write_csv(result, tmp / CSV_NAME)
        if figures:
            from .plots import write_figures

            write_figures(result, tmp, fmt=fmt)
        if aem:
            from .aem import AEM_NAME, write_aem

            write_aem(result, tmp / AEM_NAME)
        if report:
            from .report import REPORT_NAME, write_report

            write_report(result, tmp / REPORT_NAME, wall_s=wall_s)
        write_summary(result, tmp / SUMMARY_NAME)  # last: its presence marks a complete set
        with _signals_blocked():
            check_output_dir(target, force)  # the situation may have changed during the run
            old = None
            if target.exists() or target.is_symlink():
                if target.is_dir() and not target.is_symlink():
                    if any(target.iterdir()):
                        old = target.parent / f".{target.name}.old-{os.getpid()}"
                        if old.exists():
                            shutil.rmtree(old)
                        os.replace(target, old)
                    else:
                        target.rmdir()
                else:
                    target.unlink()
            os.replace(tmp, target)
            if old is not None:
                shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return target


# --------------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------------
def _read_summary(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise ResultsError(path, "missing: not a deploydyn result directory (no summary.json)")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise ResultsError(path, f"cannot be read ({e})") from None
    try:
        summary = json.loads(text)
    except json.JSONDecodeError as e:
        raise ResultsError(path, f"is truncated or not JSON ({e.msg} at line {e.lineno})") from None
    if not isinstance(summary, dict) or "deploydyn_version" not in summary:
        raise ResultsError(path, "is not a deploydyn summary (no deploydyn_version field)")
    for field in ("status", "scenario"):
        if field not in summary:
            raise ResultsError(path, f"is incomplete: the field {field!r} is missing")
    return summary


def _read_csv(path: Path, columns_expected: list[str] | None = None) -> np.ndarray:
    if not path.is_file():
        raise ResultsError(path, "missing from the result directory")
    try:
        with open(path, "rb") as fh:
            header = fh.readline().decode("ascii", errors="replace").rstrip("\r\n")
            body_start = fh.tell()
            fh.seek(0, os.SEEK_END)
            size = fh.tell()
            if size > body_start:
                fh.seek(size - 1)
                last = fh.read(1)
            else:
                last = b"\n"
    except OSError as e:
        raise ResultsError(path, f"cannot be read ({e})") from None
    columns = header.split(",")
    if tuple(columns[: len(COLUMNS)]) != COLUMNS or (columns_expected is not None and columns != columns_expected):
        shown = header if len(header) <= 60 else header[:57] + "..."
        want = len(columns_expected) if columns_expected is not None else f"{len(COLUMNS)} base"
        raise ResultsError(
            path, f"is not a deploydyn time series: header {shown!r} differs from the expected {want} columns"
        )
    if last != b"\n":
        raise ResultsError(path, "is truncated: the last line is incomplete")
    if size == body_start:
        return np.zeros((0, len(columns)))
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2, dtype=np.float64)
    except ValueError as e:
        raise ResultsError(path, f"is truncated or malformed ({' '.join(str(e).split())})") from None
    if data.shape[1] != len(columns):
        raise ResultsError(path, f"has {data.shape[1]} columns, expected {len(columns)}")
    return data


def load_results(directory: str | os.PathLike[str]) -> Result:
    """Read a result directory written by ``deploydyn run`` (or :func:`write_results`).

    Raises :class:`ResultsError` for a missing directory, a missing, truncated or foreign
    ``summary.json`` or ``timeseries.csv``, or files that disagree with each other.
    """
    d = Path(directory)
    if not d.is_dir():
        raise ResultsError(d, "is not a directory" if d.exists() else "does not exist")
    summary = _read_summary(d / SUMMARY_NAME)
    cols = summary.get("columns")
    expected = [str(c) for c in cols] if isinstance(cols, list) and cols else None
    data = _read_csv(d / CSV_NAME, expected)
    csv = d / CSV_NAME
    try:
        scenario = Scenario.from_dict(summary["scenario"]) if summary.get("scenario") else None
    except ConfigError as e:
        raise ResultsError(d / SUMMARY_NAME, f"holds an invalid scenario ({e})") from None
    n = data.shape[0]
    if "n_rows" in summary and isinstance(summary["n_rows"], int) and summary["n_rows"] != n:
        raise ResultsError(csv, f"has {n} data rows but summary.json says {summary['n_rows']}: truncated or mixed files")
    if summary.get("status") in ("ok", "inaccurate") and scenario is not None:
        sim = scenario.to_dict()["simulation"]
        want = output_rows(sim["t_end_s"], sim["output_step_s"])
        if n != want:
            raise ResultsError(csv, f"has {n} data rows, the scenario gives {want}: truncated or mixed files")
    final = summary.get("final")
    complete = summary.get("status") in ("ok", "inaccurate")
    if complete and n and isinstance(final, dict) and isinstance(final.get("t_s"), (int, float)):
        t_last = float(data[-1, 0])
        if not math.isclose(t_last, float(final["t_s"]), rel_tol=1e-12, abs_tol=1e-9):
            raise ResultsError(
                csv, f"ends at t = {t_last!r} s but summary.json says final t_s = {final['t_s']!r}: mixed files"
            )
    return Result(expected or list(COLUMNS), data, summary, scenario)
