"""Result files: ``timeseries.csv``, ``summary.json`` and the figures, written atomically.

The time series (and, when the run kept it, the system mass-property table ``massprops.*``) is
CSV by default, or Parquet (``timeseries.parquet``, the ``parquet`` extra) or NetCDF-4
(``timeseries.nc``, the ``data`` extra) instead: :data:`DATA_FORMATS`.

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
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from .. import keypath
from .._extras import need
from .._util import one_line
from ..config import ConfigError, Scenario, file_sha256, output_rows, table_files
from ..errors import MissingExtraError
from ..results import COLUMNS, Result, split_unit, write_csv, write_csv_table

__all__ = [
    "CSV_NAME",
    "DATA_FORMATS",
    "SUMMARY_NAME",
    "TABLES_DIR",
    "OutputExistsError",
    "ResultsError",
    "check_data_format",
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
#: Folder of a result directory holding a copy of every table file the run read (a table body's
#: ``file``, a table law's ``file``): ``tables/NAME.csv`` and ``tables/NAME.law.csv``, listed in
#: summary.json's ``tables`` (key path -> file and sha256). The result is read back from them.
TABLES_DIR = "tables"
_TABLE_COPY_RE = re.compile(r"^tables/[A-Za-z0-9_]+(?:\.law)?\.csv$")
#: ``deploydyn run --format`` -> (file suffix, extra, modules needed to write it). The time
#: series is ``timeseries<suffix>`` and the mass-property table ``massprops<suffix>``; a result
#: directory holds one format (the time series is written instead of timeseries.csv, not beside).
#: h5netcdf writes through h5py, which it declares only as its own optional extra.
DATA_FORMATS: dict[str, tuple[str, str, tuple[str, ...]]] = {
    "csv": (".csv", "", ()),
    "parquet": (".parquet", "parquet", ("pyarrow", "pyarrow.parquet")),
    "netcdf": (".nc", "data", ("xarray", "h5netcdf", "h5py")),
}
_TABLES = ("timeseries", "massprops")
#: Leading columns every mass-property table has.
MASSPROPS_BASE = ("t_s", "mass_kg")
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
        super().__init__(one_line(f"{self.path}: {problem}"))


class OutputExistsError(ValueError):
    """The output directory exists and is not empty (use ``force=True`` / ``--force``), or it
    cannot be a result directory (not a directory, not deploydyn's, a name too long)."""

    def __init__(self, path: str | os.PathLike[str], problem: str) -> None:
        self.path = os.fspath(path)
        super().__init__(one_line(f"{self.path}: {problem}"))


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


def check_data_format(data_format: str, feature: str | None = None) -> None:
    """Refuse an unknown ``data_format`` (:class:`ValueError`) or one whose extra is missing
    (:class:`~deploydyn.errors.MissingExtraError`, "--format parquet needs the 'parquet'
    extra: ..."). The CLI calls it before the run starts."""
    if data_format not in DATA_FORMATS:
        raise ValueError(
            f"data_format: {data_format!r} is not a format; allowed: " + " | ".join(f'"{f}"' for f in DATA_FORMATS)
        )
    _, extra, modules = DATA_FORMATS[data_format]
    for module in modules:
        try:
            need(module)
        except MissingExtraError:
            raise MissingExtraError(feature or f"--format {data_format}", extra) from None


def _write_table(result: Result, kind: str, data_format: str, path: Path) -> None:
    cols, data = result._table(kind)
    if data_format == "csv":
        write_csv_table(cols, data, path)
    elif data_format == "parquet":
        pa = need("pyarrow")
        pq = need("pyarrow.parquet")
        fields = [pa.field(c, pa.float64(), nullable=False, metadata={"units": split_unit(c)[1]}) for c in cols]
        meta = {"deploydyn_table": kind, "deploydyn_version": str(result.summary.get("deploydyn_version", ""))}
        schema = pa.schema(fields, metadata=meta)
        arrays = [pa.array(np.ascontiguousarray(data[:, j]), type=pa.float64()) for j in range(len(cols))]
        pq.write_table(pa.Table.from_arrays(arrays, schema=schema), path)
    else:
        ds = result.to_xarray(kind)
        ds.attrs["deploydyn_table"] = kind
        ds.attrs["deploydyn_columns"] = json.dumps(list(cols))
        for v in ds.variables.values():
            v.encoding["_FillValue"] = None  # no fill value: a NaN of the run stays a NaN, bit for bit
        ds.to_netcdf(path, engine="h5netcdf")


def _copy_tables(result: Result, tmp: Path) -> dict[str, dict[str, str]]:
    """Copy every table file of the result's scenario into ``tmp/tables``; return summary.json's
    ``tables`` entry (key path -> ``{"file": "tables/NAME.csv", "sha256": ...}``)."""
    out: dict[str, dict[str, str]] = {}
    if result.scenario is None:
        return out
    for key, src in table_files(result.scenario):
        rel = f"{TABLES_DIR}/{key[len('bodies.') : -len('.file')]}.csv"  # NAME.csv or NAME.law.csv
        (tmp / TABLES_DIR).mkdir(exist_ok=True)
        shutil.copyfile(src, tmp / rel)
        out[key] = {"file": rel, "sha256": file_sha256(tmp / rel, key)}
    return out


def _with_table_copies(d: Path, summary: dict[str, Any]) -> Any:
    """summary.json's scenario with every table path replaced by the copy in ``d/tables`` that
    the ``tables`` entry names (checked against its sha256), so that the result reads back
    wherever the directory is and whatever happened to the original files."""
    scen = summary.get("scenario")
    tables = summary.get("tables")
    if tables is None or not scen:
        return scen
    where = d / SUMMARY_NAME
    if not isinstance(tables, dict) or not isinstance(scen, dict):
        raise ResultsError(where, "has a 'tables' field that is not an object; allowed: a summary.json written by deploydyn")
    scen = json.loads(json.dumps(scen))
    keys = dict(table_files(scen))
    for key, entry in tables.items():
        ok = (
            isinstance(entry, dict)
            and isinstance(entry.get("file"), str)
            and _TABLE_COPY_RE.match(entry["file"]) is not None
            and isinstance(entry.get("sha256"), str)
        )
        if not ok or key not in keys:
            raise ResultsError(
                where,
                f"has the tables entry {key!r}: {entry!r}; allowed: a table key of the scenario with "
                "{'file': 'tables/NAME.csv', 'sha256': ...}",
            )
        copy = d / entry["file"]
        try:
            regular = stat.S_ISREG(copy.lstat().st_mode)
        except OSError:
            regular = False
        if not regular:
            raise ResultsError(copy, f"is missing: the copy of the table the run read ({key}); allowed: the result directory as written")
        try:
            digest = file_sha256(copy, key)
        except ConfigError as e:
            raise ResultsError(copy, e.message) from None
        if digest != entry["sha256"]:
            raise ResultsError(
                copy, f"differs from the table the run read ({key}, sha256 {entry['sha256'][:12]}...); "
                "allowed: the copy written with the result",
            )
        keypath.assign(scen, key, str(copy.resolve()))
    return scen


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
    data_format: str = "csv",
) -> Path:
    """Write ``timeseries.csv``, ``summary.json``, the figures, ``attitude.aem`` (CCSDS AEM v2)
    and ``report.html`` into ``out``, atomically.

    ``data_format`` ("csv" | "parquet" | "netcdf", :data:`DATA_FORMATS`) writes the time series
    as ``timeseries.csv``, ``timeseries.parquet`` or ``timeseries.nc``; a result that kept its
    mass properties (``simulate(..., massprops=True)``) also gets ``massprops`` in the same
    format. A missing extra raises :class:`~deploydyn.errors.MissingExtraError` before anything
    is written.

    The files are written into ``.<name>.tmp-<pid>`` beside ``out`` and renamed into place only
    when all are complete. An existing non-empty ``out`` is refused unless ``force``; then it is
    replaced (the old directory is renamed aside and removed after the new one is in place).
    """
    check_data_format(data_format, f"write_results(data_format={data_format!r})")
    target = check_output_dir(out, force)
    target.parent.mkdir(parents=True, exist_ok=True)
    clean_stale_debris(target.parent)
    tmp = tmp_dir_for(target)
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir()
    rows = len(result) > 0  # a run that failed at t = 0 has no rows: no AEM, figures or report
    try:
        suffix = DATA_FORMATS[data_format][0]
        _write_table(result, "timeseries", data_format, tmp / f"timeseries{suffix}")
        if result.massprops is not None:
            _write_table(result, "massprops", data_format, tmp / f"massprops{suffix}")
        copies = _copy_tables(result, tmp)
        if copies:
            result.summary["tables"] = copies
        if figures and rows:
            from ..plots import write_figures

            write_figures(result, tmp, fmt=fmt)
        if aem and rows:
            from .aem import AEM_NAME, write_aem

            write_aem(result, tmp / AEM_NAME)
        if report and rows:
            from ..plots.report import REPORT_NAME, write_report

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


_WHAT = {"timeseries": "time series", "massprops": "mass-property table"}


def _check_header(path: Path, columns: list[str], expected: list[str] | None, kind: str) -> None:
    base = COLUMNS if kind == "timeseries" else MASSPROPS_BASE
    if tuple(columns[: len(base)]) != base or (expected is not None and columns != expected):
        header = ",".join(columns)
        shown = header if len(header) <= 60 else header[:57] + "..."
        want = len(expected) if expected is not None else f"{len(base)} base"
        raise ResultsError(
            path, f"is not a deploydyn {_WHAT[kind]}: header {shown!r} differs from the expected {want} columns"
        )


def _read_csv(path: Path, columns_expected: list[str] | None = None, kind: str = "timeseries") -> tuple[list[str], np.ndarray]:
    if not path.is_file():
        raise ResultsError(path, "missing from the result directory")
    try:
        with open(path, "rb") as fh:
            line = fh.readline()
            header = line.decode("ascii", errors="replace").rstrip("\r\n")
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
    if not line.endswith(b"\n"):
        raise ResultsError(path, "is truncated: the header line is incomplete")
    columns = header.split(",")
    _check_header(path, columns, columns_expected, kind)
    if last != b"\n":
        raise ResultsError(path, "is truncated: the last line is incomplete")
    if size == body_start:
        return columns, np.zeros((0, len(columns)))
    try:
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2, dtype=np.float64)
    except ValueError as e:
        raise ResultsError(path, f"is truncated or malformed ({' '.join(str(e).split())})") from None
    if data.shape[1] != len(columns):
        raise ResultsError(path, f"has {data.shape[1]} columns, expected {len(columns)}")
    return columns, data


def _text(v: Any) -> Any:
    return v.decode("utf-8", errors="replace") if isinstance(v, bytes) else v


def _read_parquet(path: Path, expected: list[str] | None, kind: str) -> tuple[list[str], np.ndarray]:
    check_data_format("parquet", f"reading {path.name}")
    pa = need("pyarrow")
    pq = need("pyarrow.parquet")
    if not path.is_file():
        raise ResultsError(path, "missing from the result directory")
    try:
        table = pq.read_table(path)
    except Exception as e:  # noqa: BLE001 - a truncated or foreign file: pyarrow says why
        raise ResultsError(path, f"is truncated or not a Parquet file ({type(e).__name__}: {e})") from None
    meta = table.schema.metadata or {}
    if _text(meta.get(b"deploydyn_table")) != kind:
        raise ResultsError(path, f"is not a deploydyn {_WHAT[kind]} (no deploydyn_table = {kind!r} in its metadata)")
    columns = [str(c) for c in table.column_names]
    _check_header(path, columns, expected, kind)
    for f in table.schema:
        if f.type != pa.float64():
            raise ResultsError(path, f"has the column {f.name!r} of type {f.type}; allowed: double (float64)")
        if table.column(f.name).null_count:
            raise ResultsError(path, f"has missing values in the column {f.name!r}")
    data = np.empty((table.num_rows, len(columns)), dtype=np.float64)
    for j in range(len(columns)):
        data[:, j] = table.column(j).to_numpy()
    return columns, data


def _read_netcdf(path: Path, expected: list[str] | None, kind: str) -> tuple[list[str], np.ndarray]:
    check_data_format("netcdf", f"reading {path.name}")
    h5netcdf = need("h5netcdf")
    if not path.is_file():
        raise ResultsError(path, "missing from the result directory")
    try:
        with h5netcdf.File(path, "r") as f:
            if _text(f.attrs.get("deploydyn_table")) != kind:
                raise ResultsError(
                    path, f"is not a deploydyn {_WHAT[kind]} (no deploydyn_table = {kind!r} attribute)"
                )
            try:
                columns = json.loads(_text(f.attrs.get("deploydyn_columns")))
            except (TypeError, ValueError):
                columns = None
            if not isinstance(columns, list) or not all(isinstance(c, str) for c in columns) or not columns:
                raise ResultsError(path, "is not a deploydyn table (no deploydyn_columns attribute)")
            _check_header(path, columns, expected, kind)
            names = ["time", *columns[1:]]
            if sorted(f.variables) != sorted(names):
                extra = sorted(set(f.variables) - set(names))
                missing = sorted(set(names) - set(f.variables))
                raise ResultsError(path, f"has the variables {extra} and lacks {missing}; allowed: time and the columns")
            arrays = []
            for name in names:
                v = f.variables[name]
                if tuple(v.dimensions) != ("time",) or v.dtype != np.float64:
                    raise ResultsError(
                        path, f"has the variable {name!r} as {v.dtype}{tuple(v.dimensions)}; allowed: float64(time)"
                    )
                arrays.append(np.asarray(v[...], dtype=np.float64))
    except ResultsError:
        raise
    except Exception as e:  # noqa: BLE001 - a truncated or foreign file: h5py says why
        raise ResultsError(path, f"is truncated or not a NetCDF-4 file ({type(e).__name__}: {e})") from None
    data = np.empty((len(arrays[0]), len(columns)), dtype=np.float64)
    for j, a in enumerate(arrays):
        data[:, j] = a
    return columns, data


_Reader = Callable[[Path, "list[str] | None", str], "tuple[list[str], np.ndarray]"]
_READERS: dict[str, _Reader] = {"csv": _read_csv, "parquet": _read_parquet, "netcdf": _read_netcdf}


def _data_files(d: Path) -> tuple[str, Path, Path | None]:
    """The format of the tables in ``d``, the time series and the mass-property table (or None);
    :class:`ResultsError` when tables of more than one format are present."""
    found = {
        (kind, fmt): d / f"{kind}{suffix}"
        for fmt, (suffix, _, _) in DATA_FORMATS.items()
        for kind in _TABLES
        if os.path.lexists(d / f"{kind}{suffix}")
    }
    formats = sorted({fmt for _, fmt in found}, key=list(DATA_FORMATS).index)
    if len(formats) > 1:
        names = ", ".join(sorted(p.name for p in found.values()))
        raise ResultsError(
            d, f"holds {names}: tables of more than one format (mixed files); allowed: one format per directory"
        )
    fmt = formats[0] if formats else "csv"
    ts = d / f"timeseries{DATA_FORMATS[fmt][0]}"  # a reader says when it is missing
    return fmt, ts, found.get(("massprops", fmt))


def load_results(directory: str | os.PathLike[str]) -> Result:
    """Read a result directory written by ``deploydyn run`` (or :func:`write_results`).

    The tables are read in the format present (``timeseries.csv``, ``timeseries.parquet`` or
    ``timeseries.nc``, and ``massprops.*`` beside it when the run kept it; Parquet needs the
    ``parquet`` extra, NetCDF the ``data`` extra), every value bit for bit as written.
    Raises :class:`ResultsError` for a missing directory, a missing, truncated or foreign
    ``summary.json`` or table, tables of two formats, or files that disagree with each other.
    """
    d = Path(directory)
    if not d.is_dir():
        raise ResultsError(d, "is not a directory" if d.exists() else "does not exist")
    summary = _read_summary(d / SUMMARY_NAME)
    cols = summary.get("columns")
    expected = [str(c) for c in cols] if isinstance(cols, list) and cols else None
    fmt, csv, mp_path = _data_files(d)
    _, data = _READERS[fmt](csv, expected, "timeseries")
    scen = _with_table_copies(d, summary)
    try:
        scenario = Scenario.from_dict(scen) if scen else None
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
    massprops = None
    if mp_path is not None:
        mcols, mdata = _READERS[fmt](mp_path, None, "massprops")
        if mdata.shape[0] != n or not np.array_equal(mdata[:, 0], data[:, 0]):
            raise ResultsError(
                mp_path, f"has {mdata.shape[0]} rows at other times than the {n} of {csv.name}: truncated or mixed files"
            )
        massprops = (mcols, mdata)
    return Result(expected or list(COLUMNS), data, summary, scenario, massprops=massprops)
