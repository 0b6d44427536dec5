"""Commands on one run and its result directory: ``deploydyn run | plot | report``.

``add_run_parser(sub)`` registers ``run``, ``add_result_parsers(sub)`` ``plot`` and ``report`` on
the ``deploydyn`` parser (each sets ``args.func``, which returns the exit code)::

    deploydyn run [SCENARIO.toml] --out DIR [--set key.path=value ...] [--force] [--quiet] [--json]
                  [--max-rows N] [--no-figures] [--no-aem] [--no-report] [--format csv|parquet|netcdf]
    deploydyn plot DIR [--format png|svg|pdf] [--quiet]
    deploydyn report DIR [--no-aem] [--quiet]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from typing import Any

from ._common import EXIT_FAILED, EXIT_OK, WRITTEN, err, load_scenario


def add_run_parser(sub: Any) -> argparse.ArgumentParser:
    """Register ``run`` on an ``add_subparsers()`` object; returns its parser."""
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
    r.set_defaults(func=_cmd_run)
    return r


def add_result_parsers(sub: Any) -> None:
    """Register ``plot`` and ``report`` on an ``add_subparsers()`` object."""
    pl = sub.add_parser("plot", help="(re)draw the figures of a result directory")
    pl.add_argument("directory", metavar="DIR", help="a result directory written by 'deploydyn run'")
    pl.add_argument("--format", choices=("png", "svg", "pdf"), default="png", help="image format (default png)")
    pl.add_argument("--quiet", action="store_true", help="do not list the files written")
    pl.set_defaults(func=_cmd_plot)

    rp = sub.add_parser("report", help="(re)build report.html (and attitude.aem) of a result directory")
    rp.add_argument("directory", metavar="DIR", help="a result directory written by 'deploydyn run'")
    rp.add_argument("--no-aem", action="store_true", help="do not rewrite attitude.aem")
    rp.add_argument("--quiet", action="store_true", help="do not list the files written")
    rp.set_defaults(func=_cmd_report)


def _run_engine(sc: Any, max_rows: int, show_progress: bool = False) -> Any:
    """Run the simulation on the main thread: the core releases the GIL and wakes every 50 ms
    to run Python's signal handlers, so SIGINT/SIGTERM raise here at once, the engine is
    cancelled and joined, and nothing is left running. With ``show_progress`` (a terminal,
    not --quiet) a run longer than a second shows the simulated time reached on stderr."""
    from ..api import simulate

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
    from ..config import DEFAULT_MAX_ROWS, check_max_rows
    from ..io.results_dir import DATA_FORMATS, check_data_format, check_output_dir, summary_json, write_results

    max_rows = DEFAULT_MAX_ROWS if args.max_rows is None else check_max_rows(args.max_rows, "--max-rows")
    t0 = time.perf_counter()
    sc = load_scenario(args.scenario, args.sets)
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
    WRITTEN.append(target)
    if args.json:
        sys.stdout.write(summary_json(res))
    elif not args.quiet:
        from ..plots.summary_table import format_summary

        shown = os.path.relpath(target) if not os.path.isabs(args.out) else str(target)
        print(format_summary(res.summary, shown, total_wall_s=time.perf_counter() - t0))
    if res.status == "failed":
        t_fail = res.summary.get("t_fail_s")
        known = isinstance(t_fail, (int, float)) and math.isfinite(t_fail)
        when = f" at t = {t_fail:g} s" if known and "at t =" not in str(res.message) else ""
        if len(res) == 0:
            suffix = DATA_FORMATS[args.data_format][0]
            table = "a header-only timeseries.csv" if suffix == ".csv" else f"a timeseries{suffix} of no rows"
            err(
                f"the run failed{when}: {res.message}; no row was computed: {target} holds summary.json "
                f"(status failed) and {table}, no AEM, figures or report"
            )
        else:
            err(f"the run failed{when}: {res.message}; the rows computed so far are in {target}")
        return EXIT_FAILED
    if res.status == "inaccurate":
        sys.stderr.write(f"deploydyn: warning: {res.message}\n")
    return EXIT_OK


def _optional_outputs(args: argparse.Namespace) -> tuple[bool, bool]:
    """Figures and report when asked for and installed; say what is skipped and why."""
    from .._extras import available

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


def _cmd_plot(args: argparse.Namespace) -> int:
    from .._extras import need
    from ..io.results_dir import load_results
    from ..plots import write_figures

    need("matplotlib", "plot")

    from ..io.results_dir import require_rows

    res = load_results(args.directory)
    require_rows(res, args.directory, "draw")
    paths = write_figures(res, args.directory, fmt=args.format)
    if not args.quiet:
        for p in paths:
            print(p)
    return EXIT_OK


def _cmd_report(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ..io.results_dir import load_results
    from ..plots.report import REPORT_NAME, write_report

    from .._extras import need

    need("plotly", "report")
    from ..io.results_dir import require_rows

    res = load_results(args.directory)
    require_rows(res, args.directory, "report")
    written = [Path(args.directory) / REPORT_NAME]
    write_report(res, written[0])
    if not args.no_aem:
        from ..io.aem import AEM_NAME, write_aem

        written.append(Path(args.directory) / AEM_NAME)
        write_aem(res, written[1])
    if not args.quiet:
        for p in written:
            print(p)
    return EXIT_OK
