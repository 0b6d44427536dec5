"""Executors of a sweep: chunks of ``(run_id, spec_json)`` run locally (one engine thread,
``_core.simulate_batch`` over all cores) or as Dask tasks, each result handed back to the run
loop of :mod:`deploydyn.sweeps`, which commits it to the ledger.

Dask is imported only when a Dask executor starts.
"""

from __future__ import annotations

import io
import os
import queue
import re
import socket
import sys
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from .._version import __version__
from ..errors import SweepError, SweepInterrupted, SweepRuntimeError
from .ledger import metrics_from_summary
from ..results import COLUMNS

__all__ = ["MAX_THREADS", "ChunkResult", "DaskExecutor", "LocalExecutor", "check_scheduler", "engine_busy"]

_ENGINE_THREAD = "deploydyn-sweep-engine"

#: Most core threads a sweep may ask for per chunk (``--threads``); locally the core also caps
#: them at the number of CPUs (with a warning from the run loop).
MAX_THREADS = 1024
#: Default port of a Dask scheduler.
DASK_PORT = 8786
#: Seconds the TCP probe of ``--scheduler`` waits for an answer before giving up.
PROBE_TIMEOUT_S = 10.0

_SCHEDULER_RE = re.compile(
    r"^(?:(?P<scheme>[A-Za-z][A-Za-z0-9+.-]*)://)?"
    r"(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+)(?::(?P<port>\d{1,5}))?/?$"
)


def check_scheduler(url: str) -> tuple[str, int]:
    """``(host, port)`` of a ``--scheduler`` address: ``tcp://host[:port]`` or ``host[:port]``.

    Other Dask protocols (``inproc://`` is in-process only, ``tls://`` needs certificates this
    command has no options for, ``ucx://`` a UCX build) are refused with :class:`SweepError`.
    """
    allowed = f"tcp://host:port or host:port (port 1-65535, default {DASK_PORT})"
    text = str(url).strip()
    m = _SCHEDULER_RE.match(text)
    if m is None:
        raise SweepError("--scheduler", url, "is not a scheduler address", allowed)
    scheme = (m["scheme"] or "tcp").lower()
    if scheme != "tcp":
        raise SweepError(
            "--scheduler", url, f"uses the protocol {scheme}://, which deploydyn sweep does not support", allowed
        )
    port = int(m["port"]) if m["port"] else DASK_PORT
    if not 1 <= port <= 65535:
        raise SweepError("--scheduler", url, f"has the port {port}, outside 1-65535", allowed)
    return m["host"].strip("[]"), port


def _probe(url: str, stop: threading.Event | None = None) -> None:
    """Fail fast when nothing answers at the scheduler's address (a refused connection is known
    at once; ``distributed.Client`` would retry it until its connect timeout)."""
    host, port = check_scheduler(url)
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except socket.gaierror as e:
        raise SweepRuntimeError(f"--scheduler {url}: cannot resolve {host!r} ({e.strerror or e})") from None
    last: OSError | None = None
    for family, kind, proto, _, addr in infos:
        with socket.socket(family, kind, proto) as sock:
            sock.settimeout(PROBE_TIMEOUT_S)
            try:
                sock.connect(addr)
                return
            except OSError as e:
                last = e
    what = "timed out" if isinstance(last, (TimeoutError, socket.timeout)) else (
        (last.strerror or str(last)).lower() if last is not None else "no address"
    )
    raise SweepRuntimeError(
        f"--scheduler {url}: cannot connect to {host} port {port} ({what}); "
        "allowed: the address of a running Dask scheduler"
    )


# --------------------------------------------------------------------------------------------
# One chunk of runs (runs in this process or on a Dask worker)
# --------------------------------------------------------------------------------------------
def _timeseries_npz(raw: Mapping[str, Any], every_s: float, columns: Sequence[str]) -> bytes:
    """The run's rows at the first output time at or after each multiple of ``every_s`` (and the
    last row), the chosen columns, as the bytes of an ``.npz`` (one array per column)."""
    names = list(raw.get("columns") or COLUMNS)
    data = raw.get("data")
    arr = (
        np.zeros((0, len(names)))
        if data is None
        else np.asarray(data, dtype=np.float64).reshape(-1, len(names))
    )
    if len(arr):
        t = arr[:, 0]
        k = np.floor(t / every_s + 1e-9)
        keep = np.ones(len(t), dtype=bool)
        keep[1:] = k[1:] != k[:-1]
        keep[-1] = True
        arr = arr[keep]
    index = {c: i for i, c in enumerate(names)}
    buf = io.BytesIO()
    arrays: dict[str, Any] = {c: np.ascontiguousarray(arr[:, index[c]]) for c in columns if c in index}
    np.savez(buf, **arrays)
    return buf.getvalue()


def _run_chunk(
    items: Sequence[tuple[int, str]],
    threads: int = 1,
    every_s: float = 0.0,
    columns: Sequence[str] = (),
) -> list[tuple[int, tuple[Any, ...], bytes | None]]:
    """Run one chunk of ``(run_id, spec_json)``: ``[(run_id, metrics + (status, error), npz)]``.

    This is the Dask task: only plain data goes in and out; the worker imports deploydyn and
    the core rebuilds each scenario from its JSON spec.
    """
    from .. import _core

    full = every_s > 0
    raws = _core.simulate_batch([s for _, s in items], int(threads), full)
    if len(raws) != len(items):  # pragma: no cover - a core bug
        raise RuntimeError(f"simulate_batch returned {len(raws)} results for {len(items)} runs")
    out = []
    for (rid, _), raw in zip(items, raws, strict=True):
        summary = raw.get("summary") or {}
        blob = _timeseries_npz(raw, every_s, columns) if full else None
        out.append((int(rid), metrics_from_summary(summary), blob))
    return out


def _ignore_sigint() -> None:
    """Run on each LocalCluster worker (in its main thread): ignore SIGINT."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _worker_info() -> tuple[str, int]:
    """Run on each Dask worker: its deploydyn version and process id."""
    return __version__, os.getpid()


# --------------------------------------------------------------------------------------------
# Executors
# --------------------------------------------------------------------------------------------
ChunkResult = list[tuple[int, tuple[Any, ...], "bytes | None"]]


def _check_stop(stop: threading.Event | None) -> None:
    if stop is not None and stop.is_set():
        raise SweepInterrupted(getattr(stop, "signum", None), None, 0, 0)


class LocalExecutor:
    """Chunks through ``_core.simulate_batch`` on one engine thread (Rayon over all cores);
    the calling thread writes the ledger while the next chunk runs."""

    def __init__(self, threads: int) -> None:
        self.threads = threads
        self.description = (
            f"local, {'all cores' if threads == 0 else f'{threads} thread' + ('s' if threads > 1 else '')}"
        )

    def run(
        self,
        chunks: Sequence[list[tuple[int, str]]],
        every_s: float,
        columns: Sequence[str],
        handle: Callable[[ChunkResult], None],
        stop: threading.Event | None,
    ) -> list[tuple[list[int], str]]:
        q: queue.Queue[tuple[str, Any]] = queue.Queue()
        halt = threading.Event()
        slots = threading.Semaphore(2)  # at most two finished chunks waiting for the ledger

        def work() -> None:
            try:
                for ch in chunks:
                    while not slots.acquire(timeout=0.1):
                        if halt.is_set():
                            return
                    if halt.is_set():
                        return
                    q.put(("chunk", _run_chunk(ch, self.threads, every_s, columns)))
            except BaseException as e:  # noqa: BLE001 - handed to the calling thread
                q.put(("error", e))
            q.put(("end", None))

        th = threading.Thread(target=work, name=_ENGINE_THREAD, daemon=True)
        th.start()
        try:
            while True:
                _check_stop(stop)
                try:
                    kind, val = q.get(timeout=0.1)
                except queue.Empty:
                    continue
                if kind == "end":
                    break
                if kind == "error":
                    raise val
                slots.release()
                handle(val)
        finally:
            halt.set()
        return []

    def close(self) -> None:
        pass


#: Settings of the LocalCluster of ``--dask-local`` (its workers inherit them): chunks are equal
#: and CPU-bound, so the statistical profiler, work stealing and fast system monitoring only take
#: CPU from the runs (about 7 % of a 2-core machine with the defaults, under 1 % with these).
_LOCAL_CLUSTER_CONFIG: dict[str, Any] = {
    "distributed.worker.profile.enabled": False,
    "distributed.scheduler.work-stealing": False,
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.admin.tick.interval": "500ms",
    "distributed.worker.memory.monitor-interval": "1s",
}


class DaskExecutor:
    """Chunks as Dask tasks on a LocalCluster or an existing scheduler, gathered with
    ``as_completed``; a chunk on a lost worker is recomputed by Dask."""

    def __init__(
        self, *, n_local: int | None, scheduler: str | None, client: Any, threads: int, retries: int
    ) -> None:
        self.threads = threads  # core threads per task (0: all cores of the worker's machine)
        self.retries = retries
        self._cluster: Any = None
        self._own_client = client is None
        self.client = client
        if client is not None:
            self.description = (
                f"Dask client {getattr(client, 'scheduler', None) and client.scheduler.address}"
            )
        elif n_local is not None:
            self.description = f"Dask LocalCluster, {n_local} worker processes"
        else:
            self.description = f"Dask scheduler {scheduler}"
        self._n_local = n_local
        self._scheduler = scheduler
        self._starter: threading.Thread | None = None
        self._start_error: BaseException | None = None

    def start_in_background(self) -> None:
        """Start the cluster / connect on a thread; :meth:`wait_started` joins it."""

        def go() -> None:
            try:
                self.start()
            except BaseException as e:  # noqa: BLE001 - re-raised by wait_started
                self._start_error = e

        self._starter = threading.Thread(target=go, name="deploydyn-dask-start", daemon=True)
        self._starter.start()

    def wait_started(self, stop: threading.Event | None) -> None:
        if self._starter is None:
            self.start()
        else:
            while self._starter.is_alive():
                _check_stop(stop)
                self._starter.join(0.1)
        if self._start_error is not None:
            raise self._start_error
        _check_stop(stop)

    def start(self) -> None:
        if self.client is not None:
            return
        try:
            import distributed
        except ImportError:
            raise SweepRuntimeError('Dask is not installed: pip install "dask[distributed]"') from None
        import logging

        if self._n_local is not None:
            import dask

            with dask.config.set(_LOCAL_CLUSTER_CONFIG):
                self._cluster = distributed.LocalCluster(
                    n_workers=self._n_local,
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    dashboard_address=":0",
                    silence_logs=logging.ERROR,
                )
            self.client = distributed.Client(self._cluster)
            # The worker processes share our terminal's process group: let Ctrl-C reach only
            # this process, which shuts the cluster down cleanly.
            self.client.run(_ignore_sigint)
        else:
            import dask

            timeout = dask.config.get("distributed.comm.timeouts.connect")
            _probe(str(self._scheduler))
            try:
                self.client = distributed.Client(self._scheduler, timeout=timeout)
            except (OSError, TimeoutError) as e:
                raise SweepRuntimeError(
                    f"--scheduler {self._scheduler}: cannot connect within {timeout} ({type(e).__name__}: {e})"
                ) from None
            except Exception as e:  # noqa: BLE001 - something answers, but not a Dask scheduler
                raise SweepRuntimeError(
                    f"--scheduler {self._scheduler}: the server there does not answer as a Dask "
                    f"scheduler ({type(e).__name__}: {' '.join(str(e).split())[:200]})"
                ) from None
        self._check_workers()

    def _check_workers(self) -> None:
        try:
            info = self.client.run(_worker_info)
        except Exception as e:  # noqa: BLE001 - a worker without deploydyn, or none at all
            raise SweepRuntimeError(
                f"the Dask workers cannot run deploydyn ({type(e).__name__}: {e})"
            ) from None
        if not info:
            raise SweepRuntimeError(f"{self.description}: no Dask workers")
        versions = {v for v, _ in info.values()}
        if versions != {__version__}:
            sys.stderr.write(
                f"deploydyn: warning: Dask workers run deploydyn {', '.join(sorted(versions))}, "
                f"this process {__version__}\n"
            )

    def worker_pids(self) -> dict[str, int]:
        return {addr: pid for addr, (_, pid) in self.client.run(_worker_info).items()}

    def run(
        self,
        chunks: Sequence[list[tuple[int, str]]],
        every_s: float,
        columns: Sequence[str],
        handle: Callable[[ChunkResult], None],
        stop: threading.Event | None,
    ) -> list[tuple[list[int], str]]:
        import uuid

        from distributed import as_completed

        client = self.client
        slots = sum(client.nthreads().values()) or 1
        window = max(4, 2 * slots + 2)
        token = uuid.uuid4().hex[:8]
        todo = iter(enumerate(chunks))
        pending: dict[Any, list[tuple[int, str]]] = {}
        ac = as_completed(with_results=True, raise_errors=False)
        lost: list[tuple[list[int], str]] = []

        def submit_next() -> None:
            nxt = next(todo, None)
            if nxt is None:
                return
            ci, ch = nxt
            fut = client.submit(
                _run_chunk,
                ch,
                self.threads,
                every_s,
                tuple(columns),
                key=f"deploydyn-sweep-{token}-chunk-{ci}",
                retries=self.retries,
                pure=False,
            )
            pending[fut.key] = ch
            ac.add(fut)

        try:
            for _ in range(window):
                submit_next()
            while ac.count():
                _check_stop(stop)
                if not ac.has_ready():
                    time.sleep(0.01)
                    continue
                for fut, res in ac.next_batch(block=False):
                    ch = pending.pop(fut.key, None)
                    if ch is None:
                        continue
                    if fut.status == "finished":
                        handle(res)
                    else:
                        err = res[1] if isinstance(res, tuple) and len(res) == 3 else res
                        lost.append(([rid for rid, _ in ch], f"{type(err).__name__}: {err}"))
                    fut.release()
                    submit_next()
        finally:
            if pending:
                try:
                    client.cancel(list(_futures_of(ac)), force=True)
                except Exception:  # noqa: BLE001 - shutting down anyway
                    pass
        return lost

    def close(self) -> None:
        if self._starter is not None and self._starter.is_alive():
            if self._n_local is None:
                return  # still connecting to a scheduler: nothing of ours to stop; abandon it
            self._starter.join(60)  # a cluster half started cannot be stopped; let it finish
        if self._own_client and self.client is not None:
            try:
                self.client.close(timeout=10)
            except Exception:  # noqa: BLE001
                pass
        if self._cluster is not None:
            try:
                self._cluster.close(timeout=20)
            except Exception:  # noqa: BLE001
                pass


def _futures_of(ac: Any) -> list[Any]:
    with ac.lock:
        return list(ac.futures)


def engine_busy() -> bool:
    """True while a local sweep's engine thread is still inside the core (after an interrupt)."""
    return any(t.name == _ENGINE_THREAD and t.is_alive() for t in threading.enumerate())
