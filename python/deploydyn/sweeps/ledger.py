"""The results ledger of a sweep: ``DIR/sweep.sqlite`` (SQLite in WAL mode; a finished sweep,
and every reader of this module, leaves the one file without ``-wal``/``-shm`` beside it).

Two tables:

``runs``
    one row per completed run: ``run_id INTEGER PRIMARY KEY`` (the run's index in the plan), one
    column per varied parameter named by its dotted key (``"initial.rate_rel_orbital_rad_s[0]"``,
    REAL, or TEXT for a string key), the metrics of :data:`METRICS` (REAL, NULL where a failed run
    has no value), ``status`` ("ok" | "inaccurate" | "failed") and ``error`` (the run's message,
    NULL when there is none).
``meta``
    ``key TEXT PRIMARY KEY, value TEXT``: the sweep file text and its SHA-256, the resolved base
    scenario (JSON), the deploydyn version, the sampling mode, the planned run count, the
    parameters (JSON) and the time-series setting; for a saltelli or morris sweep also
    ``sample_plan`` (JSON, :func:`plan_record`), what ``deploydyn sweep-sensitivity`` needs to
    regenerate the design.

Rows are written with ``INSERT OR IGNORE`` (a chunk that Dask computed twice adds nothing) and
committed once per chunk, so an interrupted sweep keeps every completed chunk and a rerun skips
the ``run_id`` s already present.

One driver at a time: :class:`SweepLock` holds an advisory ``flock`` on ``DIR/.sweep.lock``
for the whole run; a second driver on the same directory is refused at once. The kernel
releases the lock when the holder exits in any way (also SIGKILL or a crash), so a lock file left
behind is never stale: the next driver takes it.

A fault of the file (disk full, an immutable or read-only file, damaged pages) raises
:class:`LedgerIOError`, one line naming the file and the fault; SQLite rolls the failing chunk
back, so the ledger stays as it was before the failing write.

Decimated time series (``metrics.timeseries_every_s > 0``) are ``DIR/timeseries/run_<id>.npz``.
:func:`load_sweep` and :func:`load_timeseries` read a sweep directory back (pandas is imported
only by :func:`load_sweep`); ``deploydyn.sweeps`` re-exports both.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import math
import os
import re
import sqlite3
import time
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._util import one_line, short_repr
from ..errors import SweepError, SweepRuntimeError

__all__ = [
    "LEDGER_NAME",
    "LOCK_NAME",
    "METRICS",
    "METRIC_DOCS",
    "PLAN_DEFAULTS",
    "SCHEMA_VERSION",
    "TIMESERIES_DIR",
    "Ledger",
    "LedgerBusy",
    "LedgerError",
    "LedgerIOError",
    "SweepLock",
    "io_faults",
    "connect",
    "ledger_path",
    "load_sweep",
    "load_timeseries",
    "metrics_from_summary",
    "plan_record",
    "quote_ident",
    "read_meta",
    "read_runs",
    "remove_files",
]

LEDGER_NAME = "sweep.sqlite"
#: The advisory lock file of a running driver (``flock``; holds its pid and start time).
LOCK_NAME = ".sweep.lock"
#: Folder of the decimated time series, ``run_<id>.npz`` each.
TIMESERIES_DIR = "timeseries"
SCHEMA_VERSION = "2"  # 2: deployment, attitude-error and libration metrics

#: Metric columns of ``runs``, in order, with their SQL type and meaning.
METRIC_DOCS: dict[str, tuple[str, str]] = {
    "final_roll_deg": ("REAL", "final Krylov roll angle (unwrapped) [deg]"),
    "final_pitch_deg": ("REAL", "final Krylov pitch angle (unwrapped) [deg]"),
    "final_yaw_deg": ("REAL", "final Krylov yaw angle (unwrapped) [deg]"),
    "final_omega_rad_s": ("REAL", "final |omega|, absolute angular rate of B [rad/s]"),
    "max_omega_rad_s": ("REAL", "max |omega| over the run [rad/s]"),
    "turn_y_deg": ("REAL", "total turn about y: final minus initial unwrapped pitch [deg]"),
    "max_dKN_kgm2_s": ("REAL", "max |K_N(t) - K_N(0) - impulse|, angular-momentum balance error [kg m^2/s]"),
    "max_Kr_kgm2_s": ("REAL", "peak |K_r^C| of the moving parts [kg m^2/s]"),
    "engine_wall_s": ("REAL", "wall time of the integration in the core [s]"),
    "rhs_evals": ("INTEGER", "right-hand-side evaluations"),
    "deployment_complete": ("INTEGER", "1 when every programme started and ended within the run"),
    "final_attitude_error_deg": ("REAL", "angle between B and output.target_krylov_deg (when set) [deg]"),
    "max_attitude_error_deg": ("REAL", "largest angle between B and the target over output.target_window_s (when set) [deg]"),
    "final_rate_rel_orbital_rad_s": ("REAL", "final |omega - omega_O|, the rate relative to the orbital frame [rad/s]"),
    "max_gg_torque_nm": ("REAL", "peak |gravity-gradient torque| (gravity gradient on) [N m]"),
    "libration_max_zenith_deg": ("REAL", "largest zenith angle of output.zenith_axis over the last orbit [deg]"),
    "libration_min_zenith_deg": ("REAL", "smallest zenith angle of output.zenith_axis over the last orbit [deg]"),
    "libration_captured": ("INTEGER", "1 captured, -1 inverted, 0 tumbling (gravity gradient on)"),
    "libration_state": ("TEXT", "captured | inverted | tumbling (gravity gradient on)"),
}
METRICS: tuple[str, ...] = tuple(METRIC_DOCS)
STATUS_COLUMNS: tuple[str, ...] = ("status", "error")

#: Defaults of the ``[sampling]`` keys that shape a sensitivity plan.
PLAN_DEFAULTS: dict[str, Any] = {"seed": 0, "calc_second_order": True, "levels": 4}


def plan_record(mode: str, sampling: Mapping[str, Any], names: Sequence[str]) -> dict[str, Any] | None:
    """The ``sample_plan`` meta of a saltelli or morris sweep (None for other modes): what
    regenerates its design (``deploydyn.sweeps.spec.unit_design``) and the library that made it.

    ``sampling``: the sweep file's ``[sampling]`` table (defaults :data:`PLAN_DEFAULTS`);
    ``names``: the varied keys in plan order (one dimension each).
    """
    if mode not in ("saltelli", "morris"):
        return None
    import importlib.metadata

    try:
        salib = importlib.metadata.version("SALib")
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover - checked by the parser
        salib = ""
    get = {**PLAN_DEFAULTS, **dict(sampling)}
    n, d = int(get["n"]), len(names)
    rec: dict[str, Any] = {"mode": mode, "n": n, "dimensions": d, "names": list(names), "seed": int(get["seed"])}
    if mode == "saltelli":
        cso = bool(get["calc_second_order"])
        rec.update(
            analysis="sobol",
            calc_second_order=cso,
            n_runs=n * (2 * d + 2 if cso else d + 2),
            sampler="SALib.sample.sobol.sample(scramble=True) in the unit cube, then each key's inverse CDF",
        )
    else:
        lv = int(get["levels"])
        rec.update(
            analysis="morris",
            levels=lv,
            n_runs=n * (d + 1),
            sampler="SALib.sample.morris.sample in the unit cube, level k at probability (k + 0.5) / levels, "
            "then each key's inverse CDF",
        )
    rec["salib_version"] = salib
    return rec


def _with_plan(meta: Mapping[str, str]) -> dict[str, str]:
    """``meta`` with its ``sample_plan`` (from its sweep file text and parameters) when the
    mode has one and it is not given."""
    out = {str(k): str(v) for k, v in meta.items()}
    if "sample_plan" in out or out.get("mode") not in ("saltelli", "morris") or "sweep_file" not in out:
        return out
    import tomllib

    try:
        sampling = tomllib.loads(out["sweep_file"]).get("sampling") or {}
        names = [p["key"] for p in json.loads(out.get("parameters", "[]"))]
        rec = plan_record(out["mode"], sampling, names)
    except (tomllib.TOMLDecodeError, ValueError, KeyError, TypeError):  # pragma: no cover - parsed before
        return out
    if rec is not None:
        out["sample_plan"] = json.dumps(rec)
    return out


class LedgerError(ValueError):
    """A ledger that is missing, foreign, or from another sweep file (one-line message)."""

    def __init__(self, message: str) -> None:
        super().__init__(one_line(message))


class LedgerIOError(SweepRuntimeError):
    """The ledger file cannot be read or written (disk full, immutable or read-only file,
    damaged pages): one line naming the file and the fault. The CLI exits with code 1."""


class LedgerBusy(SweepError):
    """Another driver holds the directory's lock (the CLI exits with code 2 at once)."""


def ledger_path(directory: str | os.PathLike[str]) -> Path:
    return Path(directory) / LEDGER_NAME


def _fault(e: BaseException) -> str:
    if isinstance(e, OSError):
        return e.strerror or str(e)
    return one_line(e) or type(e).__name__


@contextlib.contextmanager
def io_faults(path: str | os.PathLike[str], doing: str) -> Iterator[None]:
    """Turn ``sqlite3.Error`` and ``OSError`` into :class:`LedgerIOError` naming ``path``."""
    try:
        yield
    except (sqlite3.Error, OSError) as e:
        raise LedgerIOError(f"{os.fspath(path)}: cannot {doing} ({_fault(e)})") from None


class SweepLock:
    """An exclusive advisory lock on ``DIR/.sweep.lock`` for one sweep driver.

    ``flock`` locks belong to the open file: the kernel drops them when the process exits for
    any reason, so a crashed driver never leaves a lock that blocks the next one (the pid in the
    file is only shown in the refusal). :meth:`release` unlinks the file while still holding the
    lock; :meth:`acquire` checks that the file it locked is still the one at the path.
    """

    def __init__(self, directory: Path, fd: int, created_dir: bool, name: str = LOCK_NAME) -> None:
        self.directory = directory
        self.path = directory / name
        self._fd: int | None = fd
        self.created_dir = created_dir

    @classmethod
    def acquire(
        cls, directory: str | os.PathLike[str], label: str = "--out", *, name: str = LOCK_NAME, what: str = "sweep"
    ) -> SweepLock:
        """Lock ``directory`` (made when missing); ``name``: the lock file (``.design.lock`` for a
        design), ``what``: the kind of driver, for the messages."""
        d = Path(directory)
        created = False
        with io_faults(d, f"create the {what} directory"):
            if not d.exists():
                try:
                    d.mkdir(parents=True)
                    created = True
                except FileExistsError:
                    pass
        path = d / name
        for _ in range(100):
            with io_faults(path, "open the lock file"):
                fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as e:
                holder = ""
                try:
                    holder = os.pread(fd, 200, 0).decode("ascii", "replace").strip()
                except OSError:
                    pass
                os.close(fd)
                if e.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                    raise LedgerIOError(f"{path}: cannot lock ({_fault(e)})") from None
                who = f" ({holder})" if holder else ""
                raise LedgerBusy(
                    label,
                    message=f"{label} {d}: is in use by another deploydyn {what}{who}; allowed: one "
                    f"{what} per directory at a time: wait for it to end, or choose another --out",
                ) from None
            try:
                same = os.fstat(fd).st_ino == os.stat(path).st_ino
            except FileNotFoundError:
                same = False
            if not same:  # the holder before us unlinked it: lock the new file
                os.close(fd)
                continue
            try:
                os.ftruncate(fd, 0)
                os.pwrite(
                    fd,
                    f"pid {os.getpid()}, since {time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())}\n".encode(),
                    0,
                )
            except OSError:  # a full disk: the lock holds anyway, the text is only informative
                pass
            return cls(d, fd, created, name)
        raise LedgerIOError(f"{path}: cannot lock (the file keeps being replaced)")  # pragma: no cover

    def release(self, *, remove_dir: bool = False) -> None:
        """Unlink the lock file and drop the lock; ``remove_dir``: also remove the directory
        when this driver created it and it is empty (a sweep that wrote nothing)."""
        if self._fd is None:
            return
        try:
            try:
                os.unlink(self.path)
            except OSError:
                pass
            if remove_dir and self.created_dir:
                try:
                    self.directory.rmdir()
                except OSError:
                    pass
        finally:
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> SweepLock:
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def quote_ident(name: str) -> str:
    """An SQL identifier in double quotes (dotted keys and brackets are fine inside)."""
    return '"' + str(name).replace('"', '""') + '"'


def _finite(x: Any) -> float | None:
    if x is None or isinstance(x, bool):
        return None
    try:
        f = float(x)
    except (TypeError, ValueError):
        return None
    return f if math.isfinite(f) else None


def metrics_from_summary(summary: Mapping[str, Any]) -> tuple[Any, ...]:
    """The ledger's metric values (in :data:`METRICS` order), then status and error, from one
    core summary (``deploydyn._core.simulate_batch(...)[i]["summary"]``)."""
    final = summary.get("final") or {}
    kry = list(final.get("krylov_deg") or ()) + [None, None, None]
    omega = final.get("omega_rad_s")
    w_final = None
    if omega is not None and len(omega) == 3:
        comps = [_finite(c) for c in omega]
        if all(c is not None for c in comps):
            w_final = _finite(math.sqrt(sum(c * c for c in comps)))  # type: ignore[operator, misc]
    turn = list(summary.get("turn_deg") or ()) + [None, None, None]
    lib_raw = summary.get("libration")
    lib: Mapping[str, Any] = lib_raw if isinstance(lib_raw, Mapping) else {}
    evals = summary.get("rhs_evals")
    status = str(summary.get("status") or "failed")
    message = summary.get("message")
    clean = None if message is None else " ".join(str(message).split())
    n_rows = summary.get("n_rows")
    if status == "failed" and (not isinstance(n_rows, int) or n_rows == 0 or not final):
        # no row was computed: the core's accumulators are their initial zeros, not values
        return (*(None for _ in METRICS), status, clean)
    return (
        _finite(kry[0]),
        _finite(kry[1]),
        _finite(kry[2]),
        w_final,
        _finite(summary.get("max_omega_rad_s")),
        _finite(turn[1]),
        _finite(summary.get("max_dKN_kgm2_s")),
        _finite(summary.get("max_Kr_kgm2_s")),
        _finite(summary.get("engine_wall_s")),
        int(evals) if isinstance(evals, int) and not isinstance(evals, bool) else None,
        None if summary.get("deployment_complete") is None else int(bool(summary.get("deployment_complete"))),
        _finite(summary.get("final_attitude_error_deg")),
        _finite(summary.get("max_attitude_error_deg")),
        _finite(summary.get("final_rate_rel_orbital_rad_s")),
        _finite(summary.get("max_gg_torque_nm")),
        _finite(lib.get("max_zenith_angle_deg")),
        _finite(lib.get("min_zenith_angle_deg")),
        {"captured": 1, "inverted": -1, "tumbling": 0}.get(str(lib.get("state"))) if lib else None,
        str(lib["state"]) if lib.get("state") is not None else None,
        status,
        clean,
    )


def connect(path: Path, *, check_same_thread: bool = True) -> sqlite3.Connection:
    """A read-write connection to an SQLite ledger in WAL mode (the sweep's, and the design's
    ``design.sqlite``)."""
    con = sqlite3.connect(str(path), timeout=30.0, isolation_level="DEFERRED", check_same_thread=check_same_thread)
    con.execute("PRAGMA journal_mode=WAL")
    con.execute("PRAGMA synchronous=NORMAL")  # WAL: a commit survives a crash of the process
    return con


def _reader(path: Path) -> sqlite3.Connection:
    """A connection that only reads the ledger. It is opened read-write (``query_only``) when
    the file allows it, so that, being the last connection to close, it removes the
    ``-wal``/``-shm`` files that opening a WAL database creates; a read-only file is opened
    read-only (those files may then stay)."""
    uri = Path(path).absolute().as_uri()
    try:
        con = sqlite3.connect(f"{uri}?mode=rw", uri=True, timeout=30.0)
    except sqlite3.Error:
        return sqlite3.connect(f"{uri}?mode=ro", uri=True, timeout=30.0)
    try:
        con.execute("PRAGMA query_only = 1")
    except sqlite3.Error:
        con.close()
        return sqlite3.connect(f"{uri}?mode=ro", uri=True, timeout=30.0)
    return con


def read_meta(directory: str | os.PathLike[str]) -> dict[str, str] | None:
    """The ``meta`` table of ``DIR/sweep.sqlite``; None when there is no ledger file.

    Raises :class:`LedgerError` for a file that is not a deploydyn sweep ledger.
    """
    path = ledger_path(directory)
    if not path.exists():
        return None
    if not path.is_file():
        raise LedgerError(f"{path}: is not a file; allowed: a sweep ledger written by deploydyn sweep")
    try:
        con = _reader(path)
        try:
            rows = con.execute("SELECT key, value FROM meta").fetchall()
            con.execute("SELECT run_id, status FROM runs LIMIT 0")
        finally:
            con.close()
    except sqlite3.DatabaseError as e:
        raise LedgerError(
            f"{path}: is not a deploydyn sweep ledger ({e}); allowed: a ledger written by deploydyn sweep"
        ) from None
    meta = {str(k): str(v) for k, v in rows}
    if "sweep_sha256" not in meta:
        raise LedgerError(
            f"{path}: is not a deploydyn sweep ledger (no sweep_sha256 in its meta table); "
            "allowed: a ledger written by deploydyn sweep"
        )
    problem = _meta_problem(meta)
    if problem is not None:
        raise LedgerError(f"{path}: is damaged: {problem}; allowed: a ledger written by deploydyn sweep")
    return meta


def _meta_problem(meta: Mapping[str, str]) -> str | None:
    """What is wrong with the meta entries the readers parse (``parameters``, ``n_runs``,
    ``sample_plan``), or None: a tampered ledger is one line, never a traceback."""
    try:
        params = json.loads(meta.get("parameters", "[]"))
    except ValueError as e:
        return f"its meta 'parameters' is not JSON ({e})"
    ok = isinstance(params, list) and all(
        isinstance(p, dict)
        and isinstance(p.get("key"), str)
        and isinstance(p.get("dist"), str)
        and isinstance(p.get("args"), list)
        for p in params
    )
    if not ok:
        return f"its meta 'parameters' is {short_repr(params, 80)}, not a list of {{key, dist, args}} objects"
    if not re.fullmatch(r"[0-9]{1,12}", meta.get("n_runs", "0") or "0"):
        return f"its meta 'n_runs' is {short_repr(meta.get('n_runs'), 80)}, not a count"
    if "sample_plan" in meta:
        try:
            plan = json.loads(meta["sample_plan"])
        except ValueError as e:
            return f"its meta 'sample_plan' is not JSON ({e})"
        ints = ("n_runs", "n", "seed")
        ok = (
            isinstance(plan, dict)
            and isinstance(plan.get("names"), list)
            and all(isinstance(x, str) for x in plan["names"])
            and all(isinstance(plan.get(k), int) and not isinstance(plan.get(k), bool) for k in ints)
            and isinstance(plan.get("levels", 4), int)
        )
        if not ok:
            return f"its meta 'sample_plan' is {short_repr(plan, 80)}, not a sample plan"
    return None


def _check_cells(path: Path, names: Sequence[str], rows: Sequence[tuple[Any, ...]], types: Mapping[str, str]) -> None:
    """Every cell of the runs table has its column's type (a number or NULL in a REAL or
    INTEGER column, text or NULL in a TEXT one): :class:`SweepError` naming the run and column."""
    for j, name in enumerate(names):
        t = types.get(name, "")
        if t == "REAL":
            good: Any = lambda v: v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))
            what = "a number or NULL"
        elif t == "INTEGER":
            good = lambda v: v is None or (isinstance(v, int) and not isinstance(v, bool))
            what = "an integer or NULL"
        elif t == "TEXT":
            good = lambda v: v is None or isinstance(v, str)
            what = "text or NULL"
        else:
            continue
        for r in rows:
            if not good(r[j]):
                rid = r[names.index("run_id")] if "run_id" in names else "?"
                raise SweepError(
                    str(path),
                    message=f"{path}: is damaged: run {rid} has {short_repr(r[j], 60)} in the {t} column "
                    f"{name!r}; allowed: {what} (a ledger written by deploydyn sweep)",
                )


class Ledger:
    """An open ledger. Use :meth:`create` for a new one and :meth:`open` to resume."""

    def __init__(self, con: sqlite3.Connection, path: Path, params: Sequence[str]) -> None:
        self._con = con
        self.path = path
        self.params = tuple(params)
        cols = ["run_id", *self.params, *METRICS, *STATUS_COLUMNS]
        self._insert = (
            f"INSERT OR IGNORE INTO runs ({', '.join(quote_ident(c) for c in cols)}) "
            f"VALUES ({', '.join('?' for _ in cols)})"
        )

    # -- lifecycle -------------------------------------------------------------------------
    @classmethod
    def create(
        cls,
        directory: str | os.PathLike[str],
        params: Mapping[str, str],
        meta: Mapping[str, str],
    ) -> Ledger:
        """Create ``DIR/sweep.sqlite`` (``params``: column name -> "REAL" | "TEXT")."""
        d = Path(directory)
        path = d / LEDGER_NAME
        coldefs = ["run_id INTEGER PRIMARY KEY"]
        coldefs += [f"{quote_ident(k)} {t}" for k, t in params.items()]
        coldefs += [f"{quote_ident(m)} {METRIC_DOCS[m][0]}" for m in METRICS]
        coldefs += ["status TEXT NOT NULL", "error TEXT"]
        con = None
        try:
            with io_faults(path, "create the ledger"):
                d.mkdir(parents=True, exist_ok=True)
                remove_files(path)
                con = connect(path)
                with con:
                    con.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
                    con.execute(f"CREATE TABLE runs ({', '.join(coldefs)})")
                    con.executemany(
                        "INSERT INTO meta (key, value) VALUES (?, ?)",
                        [("schema_version", SCHEMA_VERSION), *_with_plan(meta).items()],
                    )
        except BaseException:
            if con is not None:
                con.close()
            try:  # a ledger half created is no ledger: leave none
                remove_files(path)
            except OSError:
                pass
            raise
        return cls(con, path, list(params))

    @classmethod
    def open(cls, directory: str | os.PathLike[str]) -> Ledger:
        path = ledger_path(directory)
        meta = read_meta(directory)
        if meta is None:
            raise LedgerError(
                f"{path}: no sweep ledger here; allowed: a directory written by deploydyn sweep"
            )
        params = [p["key"] for p in json.loads(meta.get("parameters", "[]"))]
        with io_faults(path, "open the ledger"):
            return cls(connect(path), path, params)

    def close(self) -> None:
        """Close the connection, leaving the ledger as one file: the WAL is checkpointed into
        it and the journal mode switched back from WAL, so no ``sweep.sqlite-wal`` or ``-shm``
        stays behind (and readers opened later, which are read-only, create none). When
        another connection holds the file (a reader of the running sweep), the switch is left
        to the last one: the file stays in WAL mode, which is just as valid."""
        try:
            try:
                self._con.execute("PRAGMA busy_timeout = 200")
                self._con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
            except sqlite3.Error:
                pass
            self._con.close()
        except sqlite3.Error:  # pragma: no cover
            pass

    def __enter__(self) -> Ledger:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- content ---------------------------------------------------------------------------
    def set_meta(self, items: Mapping[str, str]) -> None:
        with io_faults(self.path, "write the ledger"), self._con:
            self._con.executemany(
                "INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)",
                [(str(k), str(v)) for k, v in items.items()],
            )

    def meta(self) -> dict[str, str]:
        with io_faults(self.path, "read the ledger"):
            return {str(k): str(v) for k, v in self._con.execute("SELECT key, value FROM meta")}

    def done_ids(self) -> set[int]:
        with io_faults(self.path, "read the ledger"):
            return {int(r[0]) for r in self._con.execute("SELECT run_id FROM runs")}

    def status_counts(self) -> dict[str, int]:
        """Rows per status, e.g. ``{"ok": 998, "failed": 2}``."""
        with io_faults(self.path, "read the ledger"):
            rows = self._con.execute("SELECT status, COUNT(*) FROM runs GROUP BY status").fetchall()
        return {str(k): int(v) for k, v in rows}

    def count(self) -> int:
        with io_faults(self.path, "read the ledger"):
            return int(self._con.execute("SELECT COUNT(*) FROM runs").fetchone()[0])

    def add_chunk(self, rows: Iterable[Sequence[Any]]) -> int:
        """Insert one chunk of rows (run_id, params..., metrics..., status, error) and commit.

        Returns the number of rows actually added (rows whose run_id is present are ignored).
        A fault rolls the whole chunk back and raises :class:`LedgerIOError`.
        """
        with io_faults(self.path, "write the ledger"), self._con:
            before = self._con.total_changes
            self._con.executemany(self._insert, rows)
            return self._con.total_changes - before


def remove_files(path: Path) -> None:
    """Remove a ledger file and its WAL, shared-memory and journal files."""
    for suffix in ("", "-wal", "-shm", "-journal"):
        p = Path(str(path) + suffix)
        if p.exists() or p.is_symlink():
            p.unlink()


def status_counts_on_disk(directory: str | os.PathLike[str]) -> dict[str, int]:
    """Rows per status read through a new connection from the file now at ``DIR/sweep.sqlite``
    (what the final report states is what the file holds)."""
    path = ledger_path(directory)
    if not path.is_file():
        raise LedgerIOError(f"{path}: has disappeared during the sweep")
    with io_faults(path, "read the ledger"):
        con = _reader(path)
        try:
            rows = con.execute("SELECT status, COUNT(*) FROM runs GROUP BY status").fetchall()
        finally:
            con.close()
    return {str(k): int(v) for k, v in rows}


# --------------------------------------------------------------------------------------------
# Reading the ledger back
# --------------------------------------------------------------------------------------------
def _read_ledger(
    directory: str | os.PathLike[str],
) -> tuple[dict[str, str], list[str], list[tuple[Any, ...]], dict[str, str]]:
    d = Path(directory)
    try:
        meta = read_meta(d)
    except LedgerError as e:
        raise SweepError(str(d), message=str(e)) from None
    if meta is None:
        raise SweepError(
            str(d),
            message=f"{d}: no sweep ledger ({LEDGER_NAME}) here; allowed: a directory written by deploydyn sweep",
        )
    with io_faults(ledger_path(d), "read the ledger"):
        con = _reader(ledger_path(d))
        try:
            cur = con.execute("SELECT * FROM runs ORDER BY run_id")
            names = [c[0] for c in cur.description]
            rows = cur.fetchall()
            types = {str(r[1]): str(r[2]).upper() for r in con.execute("PRAGMA table_info(runs)")}
        finally:
            con.close()
    _check_cells(ledger_path(d), names, rows, types)
    return meta, names, rows, types


def read_runs(
    directory: str | os.PathLike[str],
) -> tuple[dict[str, str], list[str], list[tuple[Any, ...]], dict[str, str]]:
    """``(meta, column names, rows sorted by run_id, column -> SQL type)`` of a sweep ledger,
    without pandas (:class:`SweepError` for a directory without a ledger)."""
    return _read_ledger(directory)


def load_sweep(directory: str | os.PathLike[str]) -> Any:
    """The ledger of a sweep as a pandas DataFrame, one row per run, sorted by ``run_id``.

    Columns: ``run_id`` (int64), the varied keys (float64, or string for a string key), the
    metrics (float64; ``rhs_evals`` Int64), ``status`` and ``error`` (string; error is <NA>
    when a run has no message). ``df.attrs`` holds the mode, the parameters and the sweep file.
    """
    import pandas as pd

    meta, names, rows, types = _read_ledger(directory)
    cols = list(zip(*rows, strict=True)) if rows else [() for _ in names]
    data: dict[str, Any] = {}
    for name, values in zip(names, cols, strict=True):
        t = types.get(name, "")
        if name == "run_id":
            data[name] = pd.Series(np.asarray(values, dtype=np.int64), dtype="int64")
        elif t == "INTEGER":
            data[name] = pd.Series(list(values), dtype="Int64")
        elif t == "REAL":
            data[name] = pd.Series(np.asarray([np.nan if v is None else v for v in values], dtype=np.float64))
        else:
            data[name] = pd.Series(list(values), dtype="string")
    df = pd.DataFrame(data, columns=names)
    df.attrs = {
        "mode": meta.get("mode", ""),
        "parameters": [p["key"] for p in json.loads(meta.get("parameters", "[]"))],
        "n_runs": int(meta.get("n_runs", "0") or 0),
        "deploydyn_version": meta.get("deploydyn_version", ""),
        "sweep_sha256": meta.get("sweep_sha256", ""),
    }
    return df


def load_timeseries(directory: str | os.PathLike[str], run_id: int) -> dict[str, np.ndarray]:
    """The decimated time series of one run (``DIR/timeseries/run_<id>.npz``): column -> array."""
    p = Path(directory) / TIMESERIES_DIR / f"run_{int(run_id)}.npz"
    if not p.is_file():
        raise SweepError(
            str(p),
            message=f"{p}: no time series for run {run_id} (metrics.timeseries_every_s = 0, or the run is not "
            "done); allowed: a run_id of the ledger of a sweep with metrics.timeseries_every_s > 0",
        )
    try:
        with np.load(p, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError) as e:
        raise LedgerIOError(f"{p}: cannot be read ({' '.join(str(e).split())})") from None
