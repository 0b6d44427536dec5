"""Command line: ``deploydyn run | config | plot | report | export | design | sweep | sweep-export |
sweep-plot | sweep-sensitivity``.

One module per command group registers its commands on the parser: :mod:`.run` (run, plot,
report), :mod:`.config`, :mod:`.export`, :mod:`.sweep` (sweep, sweep-export, sweep-plot,
sweep-sensitivity) and :mod:`.design`; :mod:`._common` holds what they share (exit codes, the
parser, the error line). :func:`main` is the ``deploydyn`` command (``deploydyn.cli:main``).

Exit codes: 0 success (also a run flagged "inaccurate", with a warning), 1 a run that failed
numerically (its partial result is still written) or an unexpected I/O error, 2 bad input
(nothing written under --out), 130/143 interrupted by SIGINT/SIGTERM (nothing written).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from collections.abc import Sequence
from typing import Any

from ._common import (
    EXIT_FAILED,
    EXIT_OK,
    EXIT_USAGE,
    SEEN,
    WRITTEN,
    Interrupted,
    Parser,
    UsageError,
    err,
    os_error_line,
)

__all__ = ["EXIT_FAILED", "EXIT_OK", "EXIT_USAGE", "main"]


def _build_parser() -> argparse.ArgumentParser:
    from .._version import __version__
    from . import config, design, export, run, sweep

    p = Parser(
        prog="deploydyn",
        description="Attitude motion of a spacecraft while parts of it deploy (ring antennas, booms, panels, ...).",
    )
    p.add_argument("--version", action="version", version=f"deploydyn {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    run.add_run_parser(sub)
    config.add_parser(sub)
    run.add_result_parsers(sub)
    sweep.add_subcommands(sub)
    export.add_parser(sub)
    design.add_parser(sub)
    return p


def _install_handlers() -> dict[int, Any]:
    def handler(signum: int, frame: Any) -> None:
        SEEN.append(signum)
        raise Interrupted(signum)

    old: dict[int, Any] = {}
    if threading.current_thread() is not threading.main_thread():
        return old
    for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        old[s] = signal.signal(s, handler)
    return old


def _interrupted(signum: int, out: Any, result_dir: Any) -> int:
    """Print the one line of an interrupted command; return its exit code."""
    name = signal.Signals(signum).name
    if result_dir is not None:
        tail = f"; the new result is complete in {result_dir}"
    elif out:
        tail = f"; nothing written to {out}"
    else:
        tail = ""
    sys.stderr.write(f"deploydyn: interrupted by {name}{tail}\n")
    sys.stderr.flush()
    return 128 + signum


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``deploydyn`` command; returns the exit code."""
    try:
        return _main_hooked(argv)
    except KeyboardInterrupt:  # before the handlers were installed
        return _interrupted(signal.SIGINT, None, None)
    except Interrupted as e:  # while they were being installed
        return _interrupted(e.signum, None, None)


def _main_hooked(argv: Sequence[str] | None) -> int:
    SEEN.clear()
    WRITTEN.clear()
    old_hook = sys.unraisablehook

    def quiet(u: Any) -> None:  # our Interrupted inside a callback: acted on below, not printed
        if not isinstance(u.exc_value, Interrupted):
            old_hook(u)

    sys.unraisablehook = quiet
    try:
        code = _main(argv)
        if SEEN and code < 128:  # a signal whose exception Python swallowed
            return _interrupted(SEEN[0], None, WRITTEN[0] if WRITTEN else None)
        return code
    finally:
        sys.unraisablehook = old_hook


def _main(argv: Sequence[str] | None = None) -> int:
    from ..config import ConfigError
    from ..errors import MissingExtraError
    from ..io.results_dir import OutputExistsError, ResultsError

    parser = _build_parser()
    old = _install_handlers()
    try:
        try:
            args = parser.parse_args(argv)
            if args.command is None:
                parser.print_help(sys.stderr)
                return EXIT_USAGE
            return int(args.func(args))
        except UsageError as e:
            err(str(e))
            return EXIT_USAGE
        except (ConfigError, OutputExistsError, ResultsError, MissingExtraError) as e:
            err(str(e))
            return EXIT_USAGE
        except BrokenPipeError:
            return EXIT_OK
        except MemoryError:
            # The core refuses an output grid that does not fit before it runs; what is left is
            # the outputs written after the run (each is written aside and renamed: nothing
            # half-written remains).
            err(
                "out of memory while writing the outputs; allowed: fewer output rows "
                "(a larger simulation.output_step_s or a shorter t_end_s), or more memory"
            )
            return EXIT_FAILED
        except OSError as e:
            err(os_error_line(e))
            return EXIT_FAILED
        except Exception:
            # A signal's exception raised inside a C extension's callback (matplotlib's Agg
            # renderer turns it into "ValueError: Invalid bounding box") is still an interrupt.
            if SEEN:
                raise Interrupted(SEEN[0]) from None
            raise
    except Interrupted as e:
        SEEN.clear()
        out = getattr(locals().get("args"), "out", None)
        written = getattr(e, "result_dir", None) or (WRITTEN[0] if WRITTEN else None)
        code = _interrupted(e.signum, out, written)
        if any(t.name == "deploydyn-engine" and t.is_alive() for t in threading.enumerate()):
            sys.stdout.flush()
            os._exit(code)  # the engine thread is still inside the core: do not wait for it
        return code
    finally:
        for s, h in old.items():
            signal.signal(s, h)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
