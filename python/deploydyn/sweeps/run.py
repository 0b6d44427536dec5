"""Sweeps and Monte Carlo dispersions: the run loop that drives a sweep into its ledger.

:func:`run_sweep` takes a sweep file (:mod:`deploydyn.sweeps.spec`: parsing, validation,
sampling), validates every generated scenario, then runs them in chunks on an executor
(:mod:`deploydyn.sweeps.executors`: local threads or Dask) and commits each chunk to
``DIR/sweep.sqlite`` (:mod:`deploydyn.sweeps.ledger`). A rerun resumes. :func:`load_sweep` reads the
ledger into a pandas DataFrame, :func:`export_sweep` writes it as CSV or Parquet and
:func:`plot_sweep` (:mod:`deploydyn.sweeps.plots`) draws it. The full description is in
``docs/sweeps.md``.

Every name of the sweep modules that was first defined here is still importable from here.
pandas, Dask and matplotlib are imported only by the functions that need them.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, TextIO

from .._output import check_output_file, write_atomic
from .._version import __version__
from ..config import ConfigError, Scenario, fingerprint_change, input_fingerprint  # noqa: F401 - re-exported
from ..errors import SweepError, SweepInterrupted, SweepRuntimeError
from .executors import (
    MAX_THREADS,
    ChunkResult,
    DaskExecutor,
    LocalExecutor,
    check_scheduler,
    engine_busy,  # noqa: F401 - re-exported (the CLI uses it)
)
from .ledger import (  # noqa: F401 - LEDGER_NAME, LedgerError, metrics_from_summary: re-exported
    LEDGER_NAME,
    METRICS,
    TIMESERIES_DIR,
    Ledger,
    LedgerError,
    LedgerIOError,
    SweepLock,
    io_faults,
    ledger_path,
    load_sweep,
    load_timeseries,
    metrics_from_summary,
    read_meta,
    remove_files,
    status_counts_on_disk,
)
from .plots import plot_sweep
from .spec import (
    MAX_RUNS,
    Param,
    Sweep,
    _bad,
    canonical_key,  # noqa: F401 - re-exported
    varied_files,
)

__all__ = [
    "DEFAULT_CHUNK",
    "MAX_RUNS",
    "METRICS",
    "Param",
    "Sweep",
    "SweepError",
    "SweepInterrupted",
    "SweepReport",
    "SweepRuntimeError",
    "export_sweep",
    "load_sweep",
    "load_timeseries",
    "plot_sweep",
    "run_sweep",
]

#: Runs per chunk: one ``simulate_batch`` call locally, one task on Dask, one ledger commit.
DEFAULT_CHUNK = 100


# --------------------------------------------------------------------------------------------
# Progress
# --------------------------------------------------------------------------------------------
def _hms(seconds: float) -> str:
    if not math.isfinite(seconds) or seconds < 0:
        return "--:--"
    s = int(round(seconds))
    h, rem = divmod(s, 3600)
    m, s = divmod(rem, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m:02d}:{s:02d}"


class Progress:
    """A progress bar with rate and ETA on a terminal, plain periodic lines otherwise."""

    def __init__(
        self,
        total: int,
        done: int,
        stream: TextIO | None,
        *,
        tty: bool | None = None,
        interval_s: float = 10.0,
    ) -> None:
        self.total = total
        self.start_done = done
        self.done = done
        self.stream = stream
        self.tty = bool(stream is not None and (stream.isatty() if tty is None else tty))
        self.interval = 0.1 if self.tty else interval_s
        self.t0 = time.perf_counter()
        self._last = -math.inf
        self._shown: int | None = None
        self._closed = False

    def restart_clock(self) -> None:
        """Measure the rate from now (after a cluster start-up)."""
        self.t0 = time.perf_counter()

    def _line(self) -> str:
        el = time.perf_counter() - self.t0
        ran = self.done - self.start_done
        rate = ran / el if el > 0 else 0.0
        left = self.total - self.done
        eta = left / rate if rate > 0 else math.inf
        pct = 100.0 * self.done / self.total if self.total else 100.0
        if self.tty:
            width = 24
            fill = int(width * self.done / self.total) if self.total else width
            bar = "#" * fill + "-" * (width - fill)
            return (
                f"\rsweep [{bar}] {self.done}/{self.total} {pct:5.1f}%  {rate:7.1f} runs/s  ETA {_hms(eta)} "
            )
        return (
            f"sweep progress: {self.done}/{self.total} runs ({pct:.1f}%), {rate:.1f} runs/s, "
            f"elapsed {_hms(el)}, ETA {_hms(eta)}\n"
        )

    def update(self, added: int) -> None:
        self.done += added
        if self.stream is None:
            return
        now = time.perf_counter()
        if now - self._last >= self.interval or self.done >= self.total:
            self._last = now
            self._shown = self.done
            self.stream.write(self._line())
            self.stream.flush()

    def close(self) -> None:
        if self._closed or self.stream is None:
            return
        self._closed = True
        if self._shown != self.done and self.done > self.start_done:
            self.stream.write(self._line())
        if self.tty and self._shown is not None:
            self.stream.write("\n")
        self.stream.flush()


# --------------------------------------------------------------------------------------------
# run_sweep
# --------------------------------------------------------------------------------------------
@dataclasses.dataclass
class SweepReport:
    """What :func:`run_sweep` did."""

    ledger: Path
    planned: int
    skipped: int  # already in the ledger before this call
    ran: int  # runs computed and added by this call
    lost: int  # runs of chunks that did not complete (not in the ledger; a rerun retries them)
    status_counts: dict[str, int]
    wall_s: float
    executor: str
    lost_errors: list[str] = dataclasses.field(default_factory=list)

    @property
    def complete(self) -> bool:
        return sum(self.status_counts.values()) >= self.planned


def _positive_int(name: str, value: Any, minimum: int) -> int:
    if not isinstance(value, int) or isinstance(value, bool) or value < minimum:
        raise _bad(name, value, f"is not an integer >= {minimum}", f"an integer >= {minimum}")
    return int(value)


def sweep_inputs(sw: Sweep) -> dict[str, Any]:
    """The fingerprint of what the sweep's runs read besides the sweep file: the resolved base
    and the content of every table file it and the ``values`` lists name
    (:func:`deploydyn.config.input_fingerprint`)."""
    return input_fingerprint([sw.base], varied_files(sw))


def _meta_for(sw: Sweep) -> dict[str, str]:
    return {
        "inputs": json.dumps(sweep_inputs(sw)),
        "sweep_file": sw.text,
        "sweep_sha256": sw.sha256,
        "sweep_path": os.path.abspath(sw.path) if sw.path else "",
        "base": sw.base_label,
        "base_scenario_json": sw.base.to_json(),
        "deploydyn_version": __version__,
        "mode": sw.mode,
        "n_runs": str(sw.n_runs),
        "seed": str(sw.seed),
        "parameters": json.dumps([p.to_json() for p in sw.params]),
        "timeseries_every_s": repr(sw.timeseries_every_s),
        "timeseries_columns": json.dumps(list(sw.timeseries_columns)),
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }


def _existing(out: Path, sw: Sweep, restart: bool) -> tuple[dict[str, str] | None, set[int]]:
    """The existing ledger's meta and completed run_ids; refuses a ledger of another sweep."""
    if out.exists() and not out.is_dir():
        raise _bad("--out", str(out), "is not a directory", "a directory for the sweep ledger")
    try:
        meta = read_meta(out)
    except LedgerError as e:
        if restart:
            return None, set()
        raise SweepError("--out", message=f"--out: {e}, or --restart to replace it") from None
    if meta is None or restart:
        return meta, set()
    lp = ledger_path(out)
    if meta.get("sweep_sha256") != sw.sha256:
        raise SweepError(
            "--out",
            message=f"--out {out}: {lp} was written from a different sweep file (sha256 "
            f"{meta.get('sweep_sha256', '')[:12]}, this file {sw.sha256[:12]}); allowed: the same "
            "sweep file to resume, or --restart to discard the ledger and start over",
        )
    if meta.get("base_scenario_json") != sw.base.to_json():
        raise SweepError(
            "--out",
            message=f"--out {out}: the base scenario {json.dumps(sw.base_label)} changed since {lp} was "
            "written; allowed: the same base to resume, or --restart to discard the ledger and start over",
        )
    now = sweep_inputs(sw)
    if "inputs" in meta or now["files"]:  # a ledger of an older version has no record: the base check above
        try:
            old: Any = json.loads(meta.get("inputs", ""))
        except ValueError:
            old = None
        change = fingerprint_change(old, now)
        if change is not None:
            raise SweepError(
                "--out",
                message=f"--out {out}: {lp} was written from other inputs ({change}); allowed: the same base "
                "scenario and table files to resume, or --restart to discard the ledger and start over",
            )
    if meta.get("deploydyn_version") not in (None, __version__):
        sys.stderr.write(
            f"deploydyn: warning: {lp} was written by deploydyn {meta.get('deploydyn_version')}, "
            f"this is {__version__}; resuming anyway\n"
        )
    con = Ledger.open(out)
    try:
        done = con.done_ids()
    finally:
        con.close()
    return meta, done


def _remove_ledger(out: Path) -> None:
    with io_faults(ledger_path(out), "remove the old ledger"):
        remove_files(ledger_path(out))
        ts = out / TIMESERIES_DIR
        if ts.is_dir():
            shutil.rmtree(ts)


def _write_npz(ts_dir: Path, rid: int, blob: bytes) -> Path:
    """``DIR/timeseries/run_<rid>.npz`` through a temporary file that never outlives a fault."""
    target = ts_dir / f"run_{rid}.npz"
    tmp = ts_dir / f".run_{rid}.npz.tmp-{os.getpid()}"
    try:
        with io_faults(target, "write the time series"):
            tmp.write_bytes(blob)
            os.replace(tmp, target)
    finally:
        try:
            tmp.unlink()
        except FileNotFoundError:
            pass
        except OSError:  # pragma: no cover
            pass
    return target


def run_sweep(
    sweep: Sweep | str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    restart: bool = False,
    chunk: int | None = None,
    threads: int | None = None,
    dask_local: int | None = None,
    scheduler: str | None = None,
    client: Any = None,
    retries: int = 3,
    stop: threading.Event | None = None,
    on_chunk: Callable[[int, int], None] | None = None,
    quiet: bool = False,
    stdout: TextIO | None = None,
    stderr: TextIO | None = None,
) -> SweepReport:
    """Run (or resume) a sweep into ``out/sweep.sqlite``.

    Local by default (``simulate_batch`` on ``threads`` cores, 0/None = all); ``dask_local=N``
    starts a LocalCluster of N worker processes, ``scheduler="tcp://host:port"`` connects to a
    running one, ``client=`` uses a ``distributed.Client`` you made. Each chunk of ``chunk`` runs
    is committed when it completes; runs already in the ledger are skipped. A ledger of another
    sweep file (or base scenario) is refused unless ``restart=True`` (which discards it).
    ``on_chunk(added, in_ledger)`` is called after each commit. Setting ``stop`` makes the call
    raise :class:`SweepInterrupted` within about 0.1 s, keeping every committed chunk.
    """
    t_start = time.perf_counter()
    out_s = stdout if stdout is not None else sys.stdout
    err_s = stderr if stderr is not None else sys.stderr
    say = (lambda s: (out_s.write(s + "\n"), out_s.flush())) if not quiet else (lambda s: None)

    sw = sweep if isinstance(sweep, Sweep) else Sweep.from_file(sweep)
    auto_chunk = chunk is None
    chunk = DEFAULT_CHUNK if chunk is None else _positive_int("--chunk", chunk, 1)
    if threads is not None:
        threads = _positive_int("--threads", threads, 0)
        if threads > MAX_THREADS:
            raise _bad(
                "--threads",
                threads,
                f"is more than {MAX_THREADS} threads",
                f"0 (all cores) to {MAX_THREADS}; locally at most the {os.cpu_count() or 1} CPUs are used",
            )
    retries = _positive_int("retries", retries, 0)
    if sum(x is not None for x in (dask_local, scheduler, client)) > 1:
        raise SweepError(
            "--dask-local",
            message="--dask-local, --scheduler: give at most one; "
            "allowed: local (default), --dask-local N or --scheduler URL",
        )
    if dask_local is not None:
        dask_local = _positive_int("--dask-local", dask_local, 1)
    if scheduler is not None:
        check_scheduler(scheduler)  # SweepError for anything but tcp://host[:port]
    if (
        threads
        and dask_local is None
        and scheduler is None
        and client is None
        and threads > (os.cpu_count() or 1)
    ):
        cpus = os.cpu_count() or 1
        err_s.write(f"deploydyn: warning: --threads {threads} is more than the {cpus} CPUs; using {cpus}\n")
        err_s.flush()
        threads = cpus
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise _bad("--out", str(out), "is not a directory", "a directory for the sweep ledger")
    lock = SweepLock.acquire(out)  # refuses at once when another driver has the directory
    try:
        return _run_locked(
            sw, out, lock, restart=restart, chunk=chunk, auto_chunk=auto_chunk, threads=threads, dask_local=dask_local,
            scheduler=scheduler, client=client, retries=retries, stop=stop, on_chunk=on_chunk,
            quiet=quiet, say=say, err_s=err_s, t_start=t_start,
        )
    finally:
        lock.release(remove_dir=True)  # the directory only if this driver made it and it is empty


def _run_locked(
    sw: Sweep,
    out: Path,
    lock: SweepLock,
    *,
    restart: bool,
    chunk: int,
    auto_chunk: bool,
    threads: int | None,
    dask_local: int | None,
    scheduler: str | None,
    client: Any,
    retries: int,
    stop: threading.Event | None,
    on_chunk: Callable[[int, int], None] | None,
    quiet: bool,
    say: Callable[[str], Any],
    err_s: TextIO,
    t_start: float,
) -> SweepReport:
    """The sweep, once this driver holds the directory's lock."""

    samples = sw.sample()
    meta, done = _existing(out, sw, restart)
    todo = [rid for rid in range(sw.n_runs) if rid not in done]
    if auto_chunk and dask_local and todo:
        # the default chunk shrinks so that every local worker gets runs (63 runs on 2 workers:
        # chunks of 32, not one chunk of 63 on one worker)
        chunk = max(1, min(chunk, -(-len(todo) // dask_local)))
    executor: LocalExecutor | DaskExecutor
    if dask_local is None and scheduler is None and client is None:
        executor = LocalExecutor(0 if threads is None else threads)  # 0: all cores
    else:
        executor = DaskExecutor(
            n_local=dask_local,
            scheduler=scheduler,
            client=client,
            threads=1 if threads is None else threads,
            retries=retries,
        )

    # The run plan, first.
    name = sw.path or "<sweep>"
    say(
        f"sweep {name}: {sw.mode} sampling, {sw.n_runs} runs"
        + (f", seed {sw.seed}" if sw.mode == "random" else "")
        + f", base {json.dumps(sw.base_label)} ({sw.base.get('simulation.method')}, "
        f"t_end {sw.base.get('simulation.t_end_s'):g} s)"
    )
    for line in sw.describe():
        say(line)
    lp = ledger_path(out)
    if restart and meta is not None:
        state = "existing ledger discarded (--restart)"
    elif meta is None:
        state = "new"
    else:
        state = f"resuming, {len(done)} of {sw.n_runs} runs already done"
    say(f"  ledger {lp}: {state}")
    n_chunks = -(-len(todo) // chunk)
    if todo:
        say(f"  {len(todo)} runs to run in {n_chunks} chunks of up to {chunk}: {executor.description}")
    else:
        say(f"  nothing to run: all {sw.n_runs} runs are in the ledger")

    if isinstance(executor, DaskExecutor) and todo:
        executor.start_in_background()  # the cluster starts while the scenarios are validated
    try:
        specs = sw.specs(samples, todo, stop)  # every scenario validated before anything runs
        if isinstance(executor, DaskExecutor) and todo:
            executor.wait_started(stop)  # an unreachable cluster leaves no ledger behind
    except BaseException:
        executor.close()
        raise

    try:
        if restart:
            _remove_ledger(out)
        if meta is not None and not restart:
            ledger = Ledger.open(out)
        else:
            ledger = Ledger.create(out, {p.key: p.sql_type for p in sw.params}, _meta_for(sw))
    except BaseException:
        executor.close()
        raise
    for w in sw.base.base_warnings(sw.base_label, sw.keys):  # once every input is checked (as `deploydyn run`)
        err_s.write(f"deploydyn: warning: {w}\n")
    err_s.flush()
    ts_dir = out / TIMESERIES_DIR
    try:
        if sw.timeseries_every_s > 0:
            with io_faults(ts_dir, "create the time-series folder"):
                ts_dir.mkdir(exist_ok=True)
    except BaseException:
        ledger.close()
        executor.close()
        raise
    progress = Progress(sw.n_runs, len(done), None if quiet else err_s)
    state_box = {"added": 0}
    lost: list[tuple[list[int], str]] = []

    committed: set[int] = set()

    def handle(rows: ChunkResult) -> None:
        recs = []
        written: list[Path] = []
        try:
            for rid, metrics, blob in rows:
                if blob is not None:
                    p = _write_npz(ts_dir, rid, blob)
                    if rid not in committed:
                        written.append(p)
                recs.append((rid, *samples[rid], *metrics))
            added = ledger.add_chunk(recs)
            committed.update(rid for rid, _, _ in rows)
        except BaseException:
            for p in written:  # the chunk is not in the ledger: neither are its time series
                try:
                    p.unlink()
                except OSError:
                    pass
            raise
        state_box["added"] += added
        progress.update(len(rows))
        if on_chunk is not None:
            on_chunk(added, len(done) + state_box["added"])

    chunks = [specs[i : i + chunk] for i in range(0, len(specs), chunk)]
    finished = False
    try:
        if chunks:
            if isinstance(executor, DaskExecutor):
                progress.restart_clock()
            lost = executor.run(chunks, sw.timeseries_every_s, sw.timeseries_columns, handle, stop)
        progress.close()
        finished = True
    except SweepInterrupted as e:
        progress.close()
        try:
            in_ledger = ledger.count()
        except LedgerIOError:
            in_ledger = 0
        raise SweepInterrupted(getattr(stop, "signum", None), lp, in_ledger, sw.n_runs) from e
    finally:
        try:
            # what the file at the path holds, through a new connection (before the writer
            # closes, so that its close still checkpoints and removes the WAL)
            counts = status_counts_on_disk(out) if finished else {}
        finally:
            ledger.close()
            executor.close()
    lost_ids = [rid for ids, _ in lost for rid in ids]
    rep = SweepReport(
        ledger=lp,
        planned=sw.n_runs,
        skipped=len(done),
        ran=state_box["added"],
        lost=len(lost_ids),
        status_counts={str(k): int(v) for k, v in counts.items()},
        wall_s=time.perf_counter() - t_start,
        executor=executor.description,
        lost_errors=[m for _, m in lost],
    )
    return rep


def export_sweep(
    directory: str | os.PathLike[str], fmt: str, output: str | os.PathLike[str] | None = None
) -> Path:
    """Write the ledger as ``csv`` or ``parquet`` (default ``DIR/sweep.csv|.parquet``)."""
    if fmt not in ("csv", "parquet"):
        raise _bad("--format", fmt, "is not an export format", "csv | parquet")
    df = load_sweep(directory)
    target = Path(output) if output is not None else Path(directory) / f"sweep.{fmt}"
    check_output_file(target, (f".{fmt}",) if fmt == "csv" else (".parquet", ".pq"), key="--output")
    if fmt == "csv":
        write_atomic(target, lambda tmp: df.to_csv(tmp, index=False))
    else:
        try:
            import pyarrow  # noqa: F401
        except ImportError:
            raise SweepRuntimeError("parquet export needs pyarrow: pip install pyarrow") from None
        write_atomic(target, lambda tmp: df.to_parquet(tmp, index=False, engine="pyarrow"))
    return target
