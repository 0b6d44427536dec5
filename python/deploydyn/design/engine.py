"""Batches of a design on an engine thread that the caller can abandon at once.

:func:`on_engine_thread` runs one call into the core (``simulate_batch`` of a batch, ``simulate``
of a compare run) on a daemon thread named as the sweep's engine thread, while the calling
thread answers the ``stop`` event of the CLI within 0.05 s, as the sweep's local executor does
(:class:`deploydyn.sweeps.executors.LocalExecutor`). The CLI then exits without waiting for the
batch (:func:`deploydyn.sweeps.executors.engine_busy`).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from ..sweeps.executors import _ENGINE_THREAD

__all__ = ["Stopped", "on_engine_thread"]


class Stopped(Exception):
    """``stop`` was set while a call ran on the engine thread (the call is abandoned)."""


def on_engine_thread(fn: Callable[[], Any], stop: threading.Event | None) -> Any:
    """``fn()`` (a batch in the core) on an engine thread named as the sweep's, while this
    thread answers ``stop`` within 0.05 s as the sweep's executor does: :class:`Stopped` is
    raised at once and the batch is abandoned (the CLI exits without waiting for it,
    :func:`deploydyn.sweeps.executors.engine_busy`). Without ``stop``, ``fn()`` runs here
    (Ctrl-C reaches the core as ``KeyboardInterrupt``)."""
    if stop is None:
        return fn()
    if stop.is_set():
        raise Stopped
    box: dict[str, Any] = {}

    def work() -> None:
        try:
            box["value"] = fn()
        except BaseException as e:  # noqa: BLE001 - handed to the calling thread
            box["error"] = e

    th = threading.Thread(target=work, name=_ENGINE_THREAD, daemon=True)
    th.start()
    while th.is_alive():
        th.join(0.05)
        if stop.is_set() and th.is_alive():
            raise Stopped
    if "error" in box:
        raise box["error"]
    return box["value"]
