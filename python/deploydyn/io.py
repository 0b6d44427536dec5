"""Result files: ``timeseries.csv``, ``summary.json`` and the figures, written atomically.

A run directory is assembled in ``.<name>.tmp-<pid>`` next to the target and renamed into place
only when complete, so a directory named like the target is either a complete result or absent.
The swap into place defers SIGINT/SIGTERM (whichever thread the kernel hands them to): after a
signal the target holds the old result or the new one, never neither, and the exception raised
after a completed swap carries ``result_dir``. Debris of a writer that was killed (SIGKILL,
SIGHUP, a crash), ``.<name>.tmp-<pid>`` / ``.<name>.old-<pid>`` of a process that no longer
exists, is removed by the next write into the same parent folder.

``--force`` replaces only an empty directory or a deploydyn result (a ``summary.json`` with a
``deploydyn_version``); any other directory, a file, a link or a device is refused.

:func:`load_results` reads one back and rejects missing, truncated, foreign or inconsistent
files (summary.json over 64 MiB or nested deeper than 64 levels, times that are not finite and
strictly increasing, an unknown status).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import shutil
import signal
import stat
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from .config import ConfigError, Scenario, output_rows
from .results import COLUMNS, Result, write_csv

__all__ = [
    "CSV_NAME",
    "SUMMARY_NAME",
    "OutputExistsError",
    "ResultsError",
    "check_output_dir",
    "clean_stale_debris",
    "is_result_dir",
    "load_results",
    "require_rows",
    "skipped_outputs",
    "write_csv",
    "write_results",
    "write_summary",
]

CSV_NAME = "timeseries.csv"
SUMMARY_NAME = "summary.json"
#: Statuses a result may have.
STATUSES = ("ok", "inaccurate", "failed")
#: Largest summary.json read back (64 MiB) and its deepest nesting.
MAX_SUMMARY_BYTES = 64 * 1024 * 1024
MAX_SUMMARY_DEPTH = 64
#: Longest ``.<name>.tmp-<pid>`` suffix added to an output name (the pid has at most 7 digits).
_TMP_SUFFIX = len("..old-") + 7
_DEBRIS_RE = re.compile(r"^\.(?P<name>.+)\.(?:tmp|old)-(?P<pid>\d+)$")


class ResultsError(ValueError):
    """A result directory or file that is missing, truncated or not deploydyn's."""

    def __init__(self, path: str | os.PathLike[str], problem: str) -> None:
        self.path = os.fspath(path)
        self.problem = problem
        super().__init__(" ".join(f"{self.path}: {problem}".split()))


class OutputExistsError(ValueError):
    """The output directory exists and is not empty (use ``force=True`` / ``--force``), or it
    cannot be a result directory (not a directory, not deploydyn's, a name too long)."""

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


def is_result_dir(p: Path) -> bool:
    """True when ``p`` holds a deploydyn result: a ``summary.json`` (regular file, at most
    :data:`MAX_SUMMARY_BYTES`) that is a JSON object with a ``deploydyn_version``."""
    f = p / SUMMARY_NAME
    try:
        st = f.lstat()
        if not stat.S_ISREG(st.st_mode) or st.st_size > MAX_SUMMARY_BYTES:
            return False
        data = json.loads(f.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return False
    return isinstance(data, dict) and "deploydyn_version" in data


def _name_max(parent: Path) -> int:
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    try:
        return int(os.pathconf(parent, "PC_NAME_MAX"))
    except (OSError, ValueError):  # pragma: no cover - non-POSIX
        return 255


def check_output_dir(out: str | os.PathLike[str], force: bool = False) -> Path:
    """Refuse an output path that cannot take a result; return its absolute path.

    Refused: a name too long for the temporary ``.<name>.tmp-<pid>`` beside it; an existing
    non-empty directory unless ``force``; with ``force``, anything but an empty directory or a
    deploydyn result (another directory, a file, a link, a device node), the current directory,
    one of its parents and the home directory.
    """
    p = Path(os.path.abspath(os.fspath(out)))
    limit = _name_max(p.parent) - _TMP_SUFFIX
    if len(os.fsencode(p.name)) > limit:
        raise OutputExistsError(
            p,
            f"the name is {len(os.fsencode(p.name))} bytes long, too long for the temporary "
            f"directory written beside it; allowed: an output name of at most {limit} bytes",
        )
    allowed = "allowed: a new or empty directory, or (with --force) a directory holding a deploydyn result"
    if p.exists() or p.is_symlink():
        if not p.is_dir() or p.is_symlink():
            kind = "a symbolic link" if p.is_symlink() else ("a file" if p.is_file() else "not a directory")
            raise OutputExistsError(p, f"exists and is {kind}; refusing to replace it; {allowed}")
        if any(p.iterdir()):
            if not force:
                raise OutputExistsError(p, "exists and is not empty; use --force to replace it")
            if not is_result_dir(p):
                raise OutputExistsError(
                    p,
                    "is not a deploydyn result directory (no summary.json with a deploydyn_version); "
                    f"--force replaces only results; {allowed}",
                )
    if force and p.is_dir() and not p.is_symlink():
        cwd = Path.cwd().resolve()
        home = Path.home().resolve()
        rp = p.resolve()
        if rp == cwd or rp in cwd.parents or rp == home or rp == Path(rp.anchor):
            raise OutputExistsError(
                p, "refusing to replace the current directory, one of its parents or the home directory"
            )
    return p


_DEFERRED = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class _Deferred:
    """Signals that arrived while deferred: :meth:`deliver` runs the saved handlers after."""

    def __init__(self) -> None:
        self.pending: list[int] = []
        self.saved: dict[int, Any] = {}

    def record(self, signum: int, frame: Any) -> None:
        self.pending.append(signum)

    def deliver(self, result_dir: Path | None) -> None:
        """Run the handler each pending signal would have run (the CLI's raises); an exception
        it raises carries ``result_dir`` (the new result is complete there, or None)."""
        for signum in self.pending:
            h = self.saved.get(signum, signal.SIG_DFL)
            try:
                if callable(h):
                    h(signum, None)
                elif h == signal.SIG_DFL:
                    if signum == signal.SIGINT:
                        raise KeyboardInterrupt
                    signal.signal(signum, signal.SIG_DFL)
                    os.kill(os.getpid(), signum)
            except BaseException as e:
                e.result_dir = result_dir  # type: ignore[attr-defined]
                raise


@contextlib.contextmanager
def _signals_deferred() -> Iterator[_Deferred]:
    """Hold SIGINT/SIGTERM/SIGHUP back while the result directory is swapped into place.

    A blocking mask (``pthread_sigmask``) covers only the calling thread; the kernel gives a
    process signal to any thread that does not block it (a core or plotting thread), and
    Python then runs the handler on the main thread anyway. So the Python-level handlers are
    replaced by a recorder for the duration; the caller delivers what was recorded afterwards.
    """
    d = _Deferred()
    if threading.current_thread() is not threading.main_thread():
        yield d  # only the main thread runs Python signal handlers: nothing to defer here
        return
    try:
        for sig in _DEFERRED:
            d.saved[sig] = signal.signal(sig, d.record)
        yield d
    finally:
        for num, h in d.saved.items():
            signal.signal(num, h if h is not None else signal.SIG_DFL)


def _pid_alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def clean_stale_debris(parent: Path) -> list[Path]:
    """Remove ``.<name>.tmp-<pid>`` and ``.<name>.old-<pid>`` directories in ``parent`` whose
    process is gone (a writer killed by SIGKILL or SIGHUP, a crash). Only directories holding
    nothing but files are removed. Returns what was removed."""
    removed: list[Path] = []
    try:
        entries = list(os.scandir(parent))
    except OSError:
        return removed
    for e in entries:
        m = _DEBRIS_RE.match(e.name)
        if m is None or int(m["pid"]) == os.getpid() or _pid_alive(int(m["pid"])):
            continue
        try:
            if not e.is_dir(follow_symlinks=False):
                continue
            if any(not c.is_file(follow_symlinks=False) for c in os.scandir(e.path)):
                continue
            shutil.rmtree(e.path)
            removed.append(Path(e.path))
        except OSError:
            continue
    return removed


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
    clean_stale_debris(target.parent)
    tmp = tmp_dir_for(target)
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    rows = len(result) > 0  # a run that failed at t = 0 has no rows: no AEM, figures or report
    try:
        write_csv(result, tmp / CSV_NAME)
        if figures and rows:
            from .plots import write_figures

            write_figures(result, tmp, fmt=fmt)
        if aem and rows:
            from .aem import AEM_NAME, write_aem

            write_aem(result, tmp / AEM_NAME)
        if report and rows:
            from .report import REPORT_NAME, write_report

            write_report(result, tmp / REPORT_NAME, wall_s=wall_s)
        write_summary(result, tmp / SUMMARY_NAME)  # last: its presence marks a complete set
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    swapped = False
    with _signals_deferred() as deferred:
        try:
            check_output_dir(target, force)  # the situation may have changed during the run
            old = None
            if target.exists():
                if any(target.iterdir()):
                    old = target.parent / f".{target.name}.old-{os.getpid()}"
                    if old.exists():
                        shutil.rmtree(old)
                    os.replace(target, old)
                else:
                    target.rmdir()
            try:
                os.replace(tmp, target)
            except BaseException:
                if old is not None:  # put the old result back
                    os.replace(old, target)
                raise
            swapped = True
            if old is not None:
                shutil.rmtree(old, ignore_errors=True)
        finally:
            if not swapped:
                shutil.rmtree(tmp, ignore_errors=True)
    deferred.deliver(target)  # a signal that came during the swap acts now, the result in place
    return target


def skipped_outputs(result: Result) -> list[str]:
    """What :func:`write_results` leaves out for this result: the AEM, figures and report of a
    run without rows (it failed at t = 0); empty otherwise."""
    return [] if len(result) else ["attitude.aem", "figures", "report.html"]


def require_rows(result: Result, directory: str | os.PathLike[str], what: str) -> None:
    """Raise :class:`ResultsError` when a loaded result has no rows to draw or report."""
    if len(result) == 0:
        raise ResultsError(
            Path(directory),
            f"has no rows: the run failed at t = 0 ({result.message or 'no message'}), there is "
            f"nothing to {what}; allowed: a result directory with at least one row",
        )


# --------------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------------
def _read_summary(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise ResultsError(path, "missing: not a deploydyn result directory (no summary.json)")
    try:
        with open(path, "rb") as fh:
            raw = fh.read(MAX_SUMMARY_BYTES + 1)
        if len(raw) > MAX_SUMMARY_BYTES:
            raise ResultsError(
                path, f"is larger than {MAX_SUMMARY_BYTES} bytes; allowed: a summary.json written by deploydyn"
            )
        text = raw.decode("utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise ResultsError(path, f"cannot be read ({e})") from None
    if _json_depth(text) > MAX_SUMMARY_DEPTH:
        raise ResultsError(
            path,
            f"nests objects or arrays deeper than {MAX_SUMMARY_DEPTH} levels; allowed: a summary.json "
            "written by deploydyn",
        )
    try:
        summary = json.loads(text)
    except json.JSONDecodeError as e:
        raise ResultsError(path, f"is truncated or not JSON ({e.msg} at line {e.lineno})") from None
    except RecursionError:  # pragma: no cover - the depth check comes first
        raise ResultsError(path, "nests objects or arrays too deeply") from None
    if not isinstance(summary, dict) or "deploydyn_version" not in summary:
        raise ResultsError(path, "is not a deploydyn summary (no deploydyn_version field)")
    for field in ("status", "scenario"):
        if field not in summary:
            raise ResultsError(path, f"is incomplete: the field {field!r} is missing")
    if summary["status"] not in STATUSES:
        raise ResultsError(
            path,
            f"has the status {summary['status']!r}; allowed: " + " | ".join(f'"{x}"' for x in STATUSES),
        )
    return summary


def _json_depth(text: str) -> int:
    """Deepest nesting of ``[`` and ``{`` outside strings (a scan, no recursion)."""
    depth = deepest = 0
    in_str = esc = False
    for ch in text:
        if in_str:
            if esc:
                esc = False
            elif ch == "\\":
                esc = True
            elif ch == '"':
                in_str = False
        elif ch == '"':
            in_str = True
        elif ch in "[{":
            depth += 1
            if depth > deepest:
                deepest = depth
                if deepest > MAX_SUMMARY_DEPTH:
                    return deepest
        elif ch in "]}":
            depth -= 1
    return deepest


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
    if n:
        t = data[:, 0]
        if not np.all(np.isfinite(t)):
            i = int(np.flatnonzero(~np.isfinite(t))[0])
            raise ResultsError(csv, f"has the time {float(t[i])!r} on data row {i + 1}; allowed: finite times")
        steps = np.diff(t)
        if np.any(steps <= 0):
            i = int(np.flatnonzero(steps <= 0)[0])
            raise ResultsError(
                csv,
                f"has the time {float(t[i + 1])!r} after {float(t[i])!r} on data row {i + 2}; "
                "allowed: strictly increasing times",
            )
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
