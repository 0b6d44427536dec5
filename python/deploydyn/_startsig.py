"""The SIGINT/SIGTERM handler of the command's first milliseconds (see ``deploydyn/__init__.py``)."""

from __future__ import annotations

import os
import signal
import sys


def _handler(signum: int, frame: object) -> None:  # no typing import: this runs first
    name = signal.Signals(signum).name
    try:
        sys.stderr.write(f"deploydyn: interrupted by {name}; nothing written\n")
        sys.stderr.flush()
    finally:
        os._exit(128 + signum)


def install() -> None:
    """Install the handler for SIGINT and SIGTERM (main thread only; cli.main replaces it)."""
    try:
        signal.signal(signal.SIGINT, _handler)
        signal.signal(signal.SIGTERM, _handler)
    except ValueError:  # not the main thread
        pass
