"""The results ledger of a sweep: ``DIR/sweep.sqlite`` (SQLite in WAL mode).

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
    parameters (JSON) and the time-series setting.

Rows are written with ``INSERT OR IGNORE`` (a chunk that Dask computed twice adds nothing) and
committed once per chunk, so an interrupted sweep keeps every completed chunk and a rerun skips
the ``run_id`` s already present.

Decimated time series (``metrics.timeseries_every_s > 0``) are ``DIR/timeseries/run_<id>.npz``.
:func:`load_sweep` and :func:`load_timeseries` read a sweep directory back (pandas is imported
only by :func:`load_sweep`); ``deploydyn.sweeps`` re-exports both.
"""

from __future__ import annotations

import json
import math
import os
import sqlite3
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .errors import SweepError

__all__ = [
    "LEDGER_NAME",
    "METRICS",
    "METRIC_DOCS",
    "SCHEMA_VERSION",
    "TIMESERIES_DIR",
    "Ledger",
    "LedgerError",
    "ledger_path",
    "load_sweep",
    "load_timeseries",
    "metrics_from_summary",
    "quote_ident",
    "read_meta",
]

LEDGER_NAME = "sweep.sqlite"
#: Folder of the decimated time series, ``run_<id>.npz`` each.
TIMESERIES_DIR = "timeseries"
SCHEMA_VERSION = "1"

#: Metric columns of ``runs``, in order, with their SQL type and meaning.
METRIC_DOCS: dict[str, tuple[str, str]] = {
    "final_roll_deg": ("REAL", "final Krylov roll angle (unwrapped) [deg]"),
    "final_pitch_deg": ("REAL", "final Krylov pitch angle (unwrapped) [deg]"),
    "final_yaw_deg": ("REAL", "final Krylov yaw angle (unwrapped) [deg]"),
    "final_omega_rad_s": ("REAL", "final |omega|, absolute angular rate of B [rad/s]"),
    "max_omega_rad_s": ("REAL", "max |omega| over the run [rad/s]"),
    "turn_y_deg": ("REAL", "total turn about y: final minus initial unwrapped pitch [deg]"),
    "max_dKN_kgm2_s": ("REAL", "max |K_N(t) - K_N(0)|, angular-momentum drift [kg m^2/s]"),
    "max_Kr_kgm2_s": ("REAL", "peak |K_r|, relative angular momentum of the antenna [kg m^2/s]"),
    "engine_wall_s": ("REAL", "wall time of the integration in the core [s]"),
    "rhs_evals": ("INTEGER", "right-hand-side evaluations"),
}
METRICS: tuple[str, ...] = tuple(METRIC_DOCS)
STATUS_COLUMNS: tuple[str, ...] = ("status", "error")


class LedgerError(ValueError):
    """A ledger that is missing, foreign, or from another sweep file (one-line message)."""

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(str(message).split()))


def ledger_path(directory: str | os.PathLike[str]) -> Path:
    return Path(directory) / LEDGER_NAME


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
            w_final = _finite(math.sqrt(sum(c * c for c in comps)))  # type: ignore[operator]
    turn = list(summary.get("turn_deg") or ()) + [None, None, None]
    evals = summary.get("rhs_evals")
    status = str(summary.get("status") or "failed")
    message = summary.get("message")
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
        status,
        None if message is None else " ".join(str(message).split()),
    )


def _connect(path: Path) -> sqlite3.Connection:
    con = sqlite3.connect(str(path), timeout=30.0, isolation_level="DEFERRED")
    con.execute("PRAGMA journal_mode=WAL")
    con.execute("PRAGMA synchronous=NORMAL")  # WAL: a commit survives a crash of the process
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
        con = sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=30.0)
        try:
            rows = con.execute("SELECT key, value FROM meta").fetchall()
            con.execute("SELECT run_id, status FROM runs LIMIT 0")
        finally:
            con.close()
    except sqlite3.DatabaseError as e:
        raise LedgerError(f"{path}: is not a deploydyn sweep ledger ({e})") from None
    meta = {str(k): str(v) for k, v in rows}
    if "sweep_sha256" not in meta:
        raise LedgerError(f"{path}: is not a deploydyn sweep ledger (no sweep_sha256 in its meta table)")
    return meta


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
        d.mkdir(parents=True, exist_ok=True)
        path = d / LEDGER_NAME
        for suffix in ("", "-wal", "-shm", "-journal"):
            p = Path(str(path) + suffix)
            if p.exists():
                p.unlink()
        con = _connect(path)
        coldefs = ["run_id INTEGER PRIMARY KEY"]
        coldefs += [f"{quote_ident(k)} {t}" for k, t in params.items()]
        coldefs += [f"{quote_ident(m)} {METRIC_DOCS[m][0]}" for m in METRICS]
        coldefs += ["status TEXT NOT NULL", "error TEXT"]
        with con:
            con.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
            con.execute(f"CREATE TABLE runs ({', '.join(coldefs)})")
            con.executemany(
                "INSERT INTO meta (key, value) VALUES (?, ?)",
                [("schema_version", SCHEMA_VERSION), *((str(k), str(v)) for k, v in meta.items())],
            )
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
        return cls(_connect(path), path, params)

    def close(self) -> None:
        try:
            self._con.close()
        except sqlite3.Error:  # pragma: no cover
            pass

    def __enter__(self) -> Ledger:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- content ---------------------------------------------------------------------------
    def set_meta(self, items: Mapping[str, str]) -> None:
        with self._con:
            self._con.executemany(
                "INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)",
                [(str(k), str(v)) for k, v in items.items()],
            )

    def meta(self) -> dict[str, str]:
        return {str(k): str(v) for k, v in self._con.execute("SELECT key, value FROM meta")}

    def done_ids(self) -> set[int]:
        return {int(r[0]) for r in self._con.execute("SELECT run_id FROM runs")}

    def status_counts(self) -> dict[str, int]:
        """Rows per status, e.g. ``{"ok": 998, "failed": 2}``."""
        rows = self._con.execute("SELECT status, COUNT(*) FROM runs GROUP BY status").fetchall()
        return {str(k): int(v) for k, v in rows}

    def count(self) -> int:
        return int(self._con.execute("SELECT COUNT(*) FROM runs").fetchone()[0])

    def add_chunk(self, rows: Iterable[Sequence[Any]]) -> int:
        """Insert one chunk of rows (run_id, params..., metrics..., status, error) and commit.

        Returns the number of rows actually added (rows whose run_id is present are ignored).
        """
        with self._con:
            before = self._con.total_changes
            self._con.executemany(self._insert, rows)
            return self._con.total_changes - before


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
    con = sqlite3.connect(f"file:{ledger_path(d)}?mode=ro", uri=True, timeout=30.0)
    try:
        cur = con.execute("SELECT * FROM runs ORDER BY run_id")
        names = [c[0] for c in cur.description]
        rows = cur.fetchall()
        types = {str(r[1]): str(r[2]).upper() for r in con.execute("PRAGMA table_info(runs)")}
    finally:
        con.close()
    return meta, names, rows, types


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
            message=f"{p}: no time series for run {run_id} (metrics.timeseries_every_s = 0, or the run is not done)",
        )
    with np.load(p, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}
