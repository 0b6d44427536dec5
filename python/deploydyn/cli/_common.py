"""What every command of ``deploydyn`` shares: the exit codes, the parser with one-line errors,
the error line, a scenario with ``--set`` overrides, the stop event of the resumable commands
(``sweep``, ``design``) and the stand-alone entry of a command group
(``python -m deploydyn.cli.sweep sweep ...``).

Exit codes: 0 success, 1 a run or an evaluation that could not be carried out (or an unexpected
I/O error), 2 bad input (one line naming the key, the value and what is allowed), 128 + the
signal's number when interrupted (130 SIGINT, 143 SIGTERM).
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from typing import Any, NoReturn

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_USAGE = 2


class UsageError(Exception):
    """A command line argparse refuses (printed as the error line, exit 2)."""


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors: ``deploydyn: error: <message>``, exit 2."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(message)


def err(message: str) -> None:
    """Print the error line ``deploydyn: error: <message>`` (line breaks folded, :func:`deploydyn._util.one_line`)."""
    from .._util import one_line

    sys.stderr.write("deploydyn: error: " + one_line(message) + "\n")
    sys.stderr.flush()


def os_error_line(e: OSError) -> str:
    """The error line's message of an unexpected I/O error: ``<file>: <what>``."""
    return f"{e.filename}: {e.strerror or e}" if e.filename else str(e)


def load_scenario(path: str | None, sets: Sequence[str]) -> Any:
    """The scenario file (the paper's without one) with the ``--set KEY.PATH=VALUE`` overrides.
    A relative table path given with ``--set`` resolves against the scenario file's folder, as
    in the file itself (against the current directory for the paper scenario)."""
    import os

    from ..config import Scenario
    from ..keypath import parse_assignment

    sc = Scenario.paper() if path is None else Scenario.from_toml(path)
    changes: dict[str, Any] = dict(parse_assignment(item) for item in sets)
    base_dir = None if path is None else os.path.dirname(os.path.abspath(path))
    return sc.with_changes(changes, base_dir=base_dir) if changes else sc


class Interrupted(BaseException):
    """SIGINT/SIGTERM/SIGHUP while a command runs (raised by the handler of ``deploydyn.cli.main``)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


#: Signals the handler saw during this main() (Python swallows an exception raised in a weakref
#: callback or a __del__: main() then acts on the signal when the command returns).
SEEN: list[int] = []
#: The result directory once write_results has put it in place (the interrupt message says so).
WRITTEN: list[Any] = []


class Stop(threading.Event):
    """Set by the first SIGINT/SIGTERM of a resumable command; ``signum`` says which."""

    signum: int | None = None


@contextlib.contextmanager
def stop_on_signals() -> Iterator[Stop]:
    """While the block runs, the first SIGINT/SIGTERM sets the yielded :class:`Stop` (the
    command stops between batches and keeps what it committed), a second one raises
    ``KeyboardInterrupt``. The handlers before are restored when the block ends."""
    stop = Stop()

    def handler(signum: int, frame: Any) -> None:
        if stop.is_set():  # a second signal: stop waiting for the shutdown
            raise KeyboardInterrupt
        stop.signum = signum
        stop.set()

    old: dict[int, Any] = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            old[sig] = signal.signal(sig, handler)
    try:
        yield stop
    finally:
        for signum, h in old.items():
            signal.signal(signum, h)


def standalone(
    register: Callable[[Any], object],
    description: str,
    argv: Sequence[str] | None = None,
    command: str | None = None,
) -> int:
    """The stand-alone entry of one command group (``python -m deploydyn.cli.sweep sweep ...``):
    a parser with only the commands ``register`` adds, the same error lines and exit codes.
    With ``command``, the command's name may be left out of ``argv``."""
    from .._extras import MissingExtraError

    p = Parser(prog="deploydyn", description=description)
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    register(sub)
    args_in = list(sys.argv[1:] if argv is None else argv)
    if command is not None and args_in[:1] != [command]:
        args_in = [command, *args_in]
    try:
        args = p.parse_args(args_in)
    except UsageError as e:
        err(str(e))
        return EXIT_USAGE
    if getattr(args, "func", None) is None:
        p.print_help(sys.stderr)
        return EXIT_USAGE
    try:
        return int(args.func(args))
    except MissingExtraError as e:
        err(str(e))
        return EXIT_USAGE
    except BrokenPipeError:
        return EXIT_OK
    except OSError as e:
        err(os_error_line(e))
        return EXIT_FAILED
