"""Command line: ``deploydyn run | config | plot | report | export | design | sweep | sweep-export |
sweep-plot``.

Exit codes: 0 success (also a run flagged "inaccurate", with a warning), 1 a run that failed
numerically (its partial result is still written) or an unexpected I/O error, 2 bad input
(nothing written under --out), 130/143 interrupted by SIGINT/SIGTERM (nothing written).
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import sys
import threading
import time
from collections.abc import Sequence
from typing import Any, NoReturn

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_USAGE = 2


class _UsageError(Exception):
    pass


class _Interrupted(BaseException):
    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


#: Signals the handler saw during this main() (Python swallows an exception raised in a weakref
#: callback or a __del__: main() then acts on the signal when the command returns).
_SEEN: list[int] = []
#: The result directory once write_results has put it in place (the interrupt message says so).
_WRITTEN: list[Any] = []


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors: ``deploydyn: error: <message>``, exit 2."""

    def error(self, message: str) -> NoReturn:
        raise _UsageError(message)


def _build_parser() -> argparse.ArgumentParser:
    from ._version import __version__

    p = _Parser(
        prog="deploydyn",
        description="Attitude motion of a spacecraft while a ring antenna unwinds from a tape drum.",
    )
    p.add_argument("--version", action="version", version=f"deploydyn {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    r = sub.add_parser("run", help="run a scenario and write timeseries.csv, summary.json and figures")
    r.add_argument("scenario", nargs="?", metavar="SCENARIO.toml", help="scenario file (default: the paper scenario)")
    r.add_argument("--out", required=True, metavar="DIR", help="output directory")
    r.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY.PATH=VALUE",
        dest="sets",
        help="override one key, e.g. --set simulation.method=dop853 (value parsed as TOML)",
    )
    r.add_argument("--force", action="store_true", help="replace an existing non-empty output directory")
    r.add_argument("--quiet", action="store_true", help="print no summary table")
    r.add_argument("--json", action="store_true", help="print summary.json to stdout instead of the table")
    r.add_argument("--max-rows", type=int, default=None, metavar="N", help="refuse runs with more output rows (default 10000000)")
    r.add_argument("--no-figures", action="store_true", help="do not draw the PNG figures")
    r.add_argument("--no-aem", action="store_true", help="do not write attitude.aem (CCSDS AEM v2)")
    r.add_argument("--no-report", action="store_true", help="do not write report.html")
    r.add_argument(
        "--format",
        choices=("csv", "parquet", "netcdf"),
        default="csv",
        dest="data_format",
        help="format of timeseries.* and massprops.* (default csv; parquet needs the 'parquet' extra, netcdf the 'data' extra)",
    )

    c = sub.add_parser("config", help="print scenarios as TOML")
    csub = c.add_subparsers(dest="config_command", metavar="WHAT", parser_class=_Parser)
    csub.add_parser("paper", help="print the built-in paper scenario")
    csub.add_parser("schema", help="print the JSON Schema of scenario files (for TOML editors, e.g. taplo)")
    csub.add_parser("reference", help="print the key reference table (Markdown, as in the README)")
    show = csub.add_parser("show", help="print a scenario resolved with every key (validates it)")
    show.add_argument("scenario", nargs="?", metavar="SCENARIO.toml", help="scenario file (default: the paper's)")
    show.add_argument(
        "--set", action="append", default=[], metavar="KEY.PATH=VALUE", dest="sets",
        help="override one key (a TOML value; bodies by name: bodies.NAME.key); repeatable",
    )  # fmt: skip

    pl = sub.add_parser("plot", help="(re)draw the figures of a result directory")
    pl.add_argument("directory", metavar="DIR", help="a result directory written by 'deploydyn run'")
    pl.add_argument("--format", choices=("png", "svg", "pdf"), default="png", help="image format (default png)")
    pl.add_argument("--quiet", action="store_true", help="do not list the files written")

    rp = sub.add_parser("report", help="(re)build report.html (and attitude.aem) of a result directory")
    rp.add_argument("directory", metavar="DIR", help="a result directory written by 'deploydyn run'")
    rp.add_argument("--no-aem", action="store_true", help="do not rewrite attitude.aem")
    rp.add_argument("--quiet", action="store_true", help="do not list the files written")

    from .sweep_cli import add_subcommands

    add_subcommands(sub)
    from .export_cli import add_parser as add_export_parser

    add_export_parser(sub)
    from .design_cli import add_parser as add_design_parser

    add_design_parser(sub)
    return p


def _err(message: str) -> None:
    sys.stderr.write("deploydyn: error: " + " ".join(str(message).split()) + "\n")
    sys.stderr.flush()


def _load_scenario(path: str | None, sets: Sequence[str]) -> Any:
    from .config import Scenario
    from .keypath import parse_assignment

    sc = Scenario.paper() if path is None else Scenario.from_toml(path)
    changes: dict[str, Any] = dict(parse_assignment(item) for item in sets)
    return sc.with_changes(changes) if changes else sc


# --------------------------------------------------------------------------------------------
# run
# --------------------------------------------------------------------------------------------
def _run_engine(sc: Any, max_rows: int, show_progress: bool = False) -> Any:
    """Run the simulation on the main thread: the core releases the GIL and wakes every 50 ms
    to run Python's signal handlers, so SIGINT/SIGTERM raise here at once, the engine is
    cancelled and joined, and nothing is left running. With ``show_progress`` (a terminal,
    not --quiet) a run longer than a second shows the simulated time reached on stderr."""
    from .api import simulate

    t_end = float(sc.to_dict()["simulation"]["t_end_s"])
    t0 = time.monotonic()
    shown = [False]

    def progress(t_s: float) -> None:
        if time.monotonic() - t0 < 1.0:
            return
        shown[0] = True
        frac = min(max(t_s / t_end, 0.0), 1.0)
        bar = "#" * int(30 * frac)
        sys.stderr.write(f"\rdeploydyn: [{bar:<30}] {100 * frac:5.1f}%  t = {t_s:.6g} of {t_end:g} s")
        sys.stderr.flush()

    try:
        return simulate(sc, max_rows=max_rows, warn=False, massprops=True, progress=progress if show_progress else None)
    finally:
        if shown[0]:
            sys.stderr.write("\r\033[K")
            sys.stderr.flush()


def _cmd_run(args: argparse.Namespace) -> int:
    from .config import DEFAULT_MAX_ROWS, ConfigError
    from .io import check_data_format, check_output_dir, summary_json, write_results

    max_rows = DEFAULT_MAX_ROWS if args.max_rows is None else args.max_rows
    if max_rows < 1:
        raise ConfigError("--max-rows", message=f"--max-rows: {max_rows!r} must be >= 1")
    t0 = time.perf_counter()
    sc = _load_scenario(args.scenario, args.sets)
    sc.check_limits(max_rows)
    check_output_dir(args.out, args.force)  # refuse before spending time on the run
    check_data_format(args.data_format)  # a missing extra, too
    res = _run_engine(sc, max_rows, show_progress=not args.quiet and not args.json and sys.stderr.isatty())
    _print_warnings(res)
    figures, report = _optional_outputs(args)
    res.summary["wall_s"] = time.perf_counter() - t0  # validation + engine + Python, before writing
    target = write_results(
        res,
        args.out,
        force=args.force,
        figures=figures,
        aem=not args.no_aem,
        report=report,
        wall_s=res.summary["wall_s"],
        data_format=args.data_format,
    )
    _WRITTEN.append(target)
    if args.json:
        sys.stdout.write(summary_json(res))
    elif not args.quiet:
        from .summary_table import format_summary

        print(format_summary(res.summary, os.path.relpath(target) if not os.path.isabs(args.out) else str(target)))
    if res.status == "failed":
        t_fail = res.summary.get("t_fail_s")
        known = isinstance(t_fail, (int, float)) and math.isfinite(t_fail)
        when = f" at t = {t_fail:g} s" if known and "at t =" not in str(res.message) else ""
        if len(res) == 0:
            _err(
                f"the run failed{when}: {res.message}; no row was computed: {target} holds summary.json "
                "(status failed) and a header-only timeseries.csv, no AEM, figures or report"
            )
        else:
            _err(f"the run failed{when}: {res.message}; the rows computed so far are in {target}")
        return EXIT_FAILED
    if res.status == "inaccurate":
        sys.stderr.write(f"deploydyn: warning: {res.message}\n")
    return EXIT_OK


def _optional_outputs(args: argparse.Namespace) -> tuple[bool, bool]:
    """Figures and report when asked for and installed; say what is skipped and why."""
    from ._extras import available

    figures, report = not args.no_figures, not args.no_report
    if figures and not available("matplotlib"):
        figures = False
        sys.stderr.write("deploydyn: note: figures skipped: they need the 'plot' extra: pip install 'deploydyn[plot]'\n")
    if report and not available("plotly"):
        report = False
        sys.stderr.write(
            "deploydyn: note: report.html skipped: it needs the 'report' extra: pip install 'deploydyn[report]'\n"
        )
    return figures, report


def _print_warnings(res: Any) -> None:
    """The run's own warnings (a programme cut off by t_end_s, a step too coarse, ...)."""
    for w in res.summary.get("warnings") or []:
        sys.stderr.write(f"deploydyn: warning: {' '.join(str(w).split())}\n")
    sys.stderr.flush()


def _cmd_config(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from .config import Scenario

    if args.config_command == "paper":
        sys.stdout.write(Scenario.paper().to_toml())
        return EXIT_OK
    if args.config_command == "show":
        sys.stdout.write(_load_scenario(args.scenario, args.sets).to_toml())
        return EXIT_OK
    if args.config_command == "schema":
        import json

        from .config import json_schema

        sys.stdout.write(json.dumps(json_schema(), indent=2) + "\n")
        return EXIT_OK
    if args.config_command == "reference":
        from .config import reference_markdown

        sys.stdout.write(reference_markdown())
        return EXIT_OK
    raise _UsageError("config: choose one of: paper, show, schema, reference")


def _cmd_plot(args: argparse.Namespace) -> int:
    from ._extras import need
    from .io import load_results
    from .plots import write_figures

    need("matplotlib", "plot")

    from .io import require_rows

    res = load_results(args.directory)
    require_rows(res, args.directory, "draw")
    paths = write_figures(res, args.directory, fmt=args.format)
    if not args.quiet:
        for p in paths:
            print(p)
    return EXIT_OK


def _cmd_report(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .io import load_results
    from .report import REPORT_NAME, write_report

    from ._extras import need

    need("plotly", "report")
    from .io import require_rows

    res = load_results(args.directory)
    require_rows(res, args.directory, "report")
    written = [Path(args.directory) / REPORT_NAME]
    write_report(res, written[0])
    if not args.no_aem:
        from .aem import AEM_NAME, write_aem

        written.append(Path(args.directory) / AEM_NAME)
        write_aem(res, written[1])
    if not args.quiet:
        for p in written:
            print(p)
    return EXIT_OK


def _install_handlers() -> dict[int, Any]:
    def handler(signum: int, frame: Any) -> None:
        _SEEN.append(signum)
        raise _Interrupted(signum)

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
    except _Interrupted as e:  # while they were being installed
        return _interrupted(e.signum, None, None)


def _main_hooked(argv: Sequence[str] | None) -> int:
    _SEEN.clear()
    _WRITTEN.clear()
    old_hook = sys.unraisablehook

    def quiet(u: Any) -> None:  # our _Interrupted inside a callback: acted on below, not printed
        if not isinstance(u.exc_value, _Interrupted):
            old_hook(u)

    sys.unraisablehook = quiet
    try:
        code = _main(argv)
        if _SEEN and code < 128:  # a signal whose exception Python swallowed
            return _interrupted(_SEEN[0], None, _WRITTEN[0] if _WRITTEN else None)
        return code
    finally:
        sys.unraisablehook = old_hook


def _main(argv: Sequence[str] | None = None) -> int:
    from .config import ConfigError
    from .errors import MissingExtraError
    from .io import OutputExistsError, ResultsError

    parser = _build_parser()
    old = _install_handlers()
    try:
        try:
            args = parser.parse_args(argv)
            if args.command is None:
                parser.print_help(sys.stderr)
                return EXIT_USAGE
            if args.command == "run":
                return _cmd_run(args)
            if args.command == "config":
                return _cmd_config(args, parser)
            if args.command == "report":
                return _cmd_report(args)
            if args.command == "plot":
                return _cmd_plot(args)
            if args.command == "design":
                return int(args.design_func(args))
            if args.command == "export":
                from .export_cli import run as run_export

                return run_export(args)
            return int(args.sweep_func(args))
        except _UsageError as e:
            _err(str(e))
            return EXIT_USAGE
        except (ConfigError, OutputExistsError, ResultsError, MissingExtraError) as e:
            _err(str(e))
            return EXIT_USAGE
        except BrokenPipeError:
            return EXIT_OK
        except OSError as e:
            _err(f"{e.filename or ''}: {e.strerror or e}" if e.filename else str(e))
            return EXIT_FAILED
        except Exception:
            # A signal's exception raised inside a C extension's callback (matplotlib's Agg
            # renderer turns it into "ValueError: Invalid bounding box") is still an interrupt.
            if _SEEN:
                raise _Interrupted(_SEEN[0]) from None
            raise
    except _Interrupted as e:
        _SEEN.clear()
        out = getattr(locals().get("args"), "out", None)
        written = getattr(e, "result_dir", None) or (_WRITTEN[0] if _WRITTEN else None)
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
