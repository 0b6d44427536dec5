"""Command line of sweeps: ``deploydyn sweep | sweep-export | sweep-plot | sweep-sensitivity``.

``add_subcommands(subparsers)`` registers the four commands on the ``deploydyn`` parser; each
sets ``args.func``, which returns the exit code::

    deploydyn sweep SWEEP.toml --out DIR [--dask-local N | --scheduler URL] [--restart]
                                         [--chunk N] [--threads N] [--quiet]
    deploydyn sweep-export DIR --format csv|parquet [--output PATH]
    deploydyn sweep-plot DIR --x KEY --y METRIC [--z METRIC] [--agg mean|median|min|max]
                             [--output PATH]
    deploydyn sweep-sensitivity DIR --method sobol|morris [--metric NAME ...]
                                    [--resamples N] [--conf-level P] [--no-plot]

Exit codes: 0 done (failed runs are recorded in the ledger, with a warning), 1 runs that could
not be carried out (Dask trouble; rerun to retry them), 2 bad input (one line naming the key,
the value and what is allowed), 130/143 interrupted by SIGINT/SIGTERM (the ledger keeps every
committed chunk; rerun the same command to resume).

``python -m deploydyn.cli.sweep sweep ...`` runs the same commands stand-alone.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
from collections.abc import Callable, Sequence
from typing import Any

from ._common import EXIT_FAILED, EXIT_OK, EXIT_USAGE, err, standalone, stop_on_signals


def add_subcommands(subparsers: Any) -> None:
    """Register ``sweep``, ``sweep-export``, ``sweep-plot`` and ``sweep-sensitivity`` on a
    ``add_subparsers()`` object."""
    s = subparsers.add_parser(
        "sweep",
        help="run a sweep file (random, grid, lhs, sobol, halton, saltelli or morris) into a resumable "
        "results ledger DIR/sweep.sqlite",
        description="Run every scenario of a sweep file and record one row per run in DIR/sweep.sqlite. "
        "Rerunning the same command resumes; a changed sweep file is refused unless --restart.",
    )
    s.add_argument(
        "sweep_file", metavar="SWEEP.toml", help="sweep file (base, [sampling], [vary], [metrics])"
    )
    s.add_argument("--out", required=True, metavar="DIR", help="directory of the ledger (sweep.sqlite)")
    where = s.add_mutually_exclusive_group()
    where.add_argument(
        "--dask-local",
        type=int,
        default=None,
        metavar="N",
        help="run on a Dask LocalCluster of N worker processes",
    )
    where.add_argument(
        "--scheduler",
        default=None,
        metavar="URL",
        help="run on an existing Dask cluster, e.g. tcp://host:8786",
    )
    s.add_argument("--restart", action="store_true", help="discard an existing ledger in DIR and start over")
    s.add_argument(
        "--chunk", type=int, default=None, metavar="N",
        help="runs per chunk, task and commit (default 100, fewer with --dask-local N so that every worker gets runs)"
    )
    s.add_argument(
        "--threads",
        type=int,
        default=None,
        metavar="N",
        help="core threads per chunk (default: all cores locally, 1 per Dask task)",
    )
    s.add_argument("--quiet", action="store_true", help="print neither the plan nor progress")
    s.set_defaults(func=_cmd_sweep)

    e = subparsers.add_parser("sweep-export", help="write a sweep ledger as CSV or Parquet")
    e.add_argument("directory", metavar="DIR", help="a sweep output directory (its sweep.sqlite ledger)")
    e.add_argument("--format", required=True, choices=("csv", "parquet"), help="file format of the exported table")
    e.add_argument(
        "--output", default=None, metavar="PATH", help="output file (default DIR/sweep.csv|.parquet)"
    )
    e.set_defaults(func=_cmd_export)

    p = subparsers.add_parser(
        "sweep-plot",
        help="scatter of a metric against a key, or a heatmap over two grid keys",
        description="--x KEY --y METRIC: scatter coloured by status (or by --z METRIC). With --x and --y "
        "both grid keys of a grid sweep: a heatmap of --z METRIC over the grid.",
    )
    p.add_argument("directory", metavar="DIR", help="a sweep output directory (its sweep.sqlite ledger)")
    p.add_argument("--x", required=True, metavar="KEY", help="x axis: a varied key (or any column)")
    p.add_argument(
        "--y", required=True, metavar="METRIC", help="y axis: a metric (or a second grid key for a heatmap)"
    )
    p.add_argument(
        "--z", default=None, metavar="METRIC", help="heatmap value, or the colour of the scatter points"
    )
    p.add_argument(
        "--agg",
        default="mean",
        choices=("mean", "median", "min", "max"),
        help="heatmap: how runs sharing a cell are combined (default mean)",
    )
    p.add_argument(
        "--output", default=None, metavar="PATH", help="image file, .png/.svg/.pdf (default in DIR)"
    )
    p.set_defaults(func=_cmd_plot)

    a = subparsers.add_parser(
        "sweep-sensitivity",
        help="Sobol' or Morris sensitivity indices of a saltelli or morris sweep (SALib)",
        description="First-order and total Sobol' indices (--method sobol, a sweep with mode = \"saltelli\") "
        "or Morris mu*/sigma (--method morris, mode = \"morris\") of each metric to each varied key, with "
        "confidence intervals: DIR/sensitivity.csv and the bar chart DIR/sensitivity.png.",
    )
    a.add_argument("directory", metavar="DIR", help="a sweep output directory (its sweep.sqlite ledger)")
    a.add_argument(
        "--method",
        required=True,
        choices=("sobol", "morris"),
        help="sobol: Sobol' indices S1 and ST (saltelli sweep); morris: elementary effects (morris sweep)",
    )
    a.add_argument(
        "--metric",
        action="extend",
        nargs="+",
        default=None,
        metavar="NAME",
        help="metrics to analyse (repeatable; default: every numeric metric with a value in every run)",
    )
    a.add_argument(
        "--resamples", type=int, default=100, metavar="N", help="bootstrap resamples of the confidence intervals (default 100)"
    )
    a.add_argument(
        "--conf-level", type=float, default=0.95, metavar="P", help="confidence level of the intervals (default 0.95)"
    )
    a.add_argument("--no-plot", action="store_true", help="write sensitivity.csv only, no bar chart")
    a.set_defaults(func=_cmd_sensitivity)


# --------------------------------------------------------------------------------------------
# sweep
# --------------------------------------------------------------------------------------------
def _cmd_sweep(args: argparse.Namespace) -> int:
    from ..config import ConfigError
    from ..errors import MissingExtraError
    from ..sweeps.run import (
        SweepInterrupted,
        SweepRuntimeError,
        engine_busy,
        run_sweep,
    )

    with stop_on_signals() as stop:
        try:
            rep = run_sweep(
                args.sweep_file,
                args.out,
                restart=args.restart,
                chunk=args.chunk,
                threads=args.threads,
                dask_local=args.dask_local,
                scheduler=args.scheduler,
                stop=stop,
                quiet=args.quiet,
            )
        except (SweepInterrupted, KeyboardInterrupt) as e:
            signum = stop.signum or signal.SIGINT
            name = signal.Signals(signum).name
            ledger = getattr(e, "ledger", None)
            if ledger is not None:
                tail = f"; {getattr(e, 'in_ledger', '?')} of {getattr(e, 'planned', '?')} runs are in {ledger}; rerun the same command to resume"
            else:
                tail = "; nothing written" if not isinstance(e, KeyboardInterrupt) else ""
            sys.stderr.write(f"deploydyn: sweep interrupted by {name}{tail}\n")
            sys.stderr.flush()
            code = 128 + int(signum)
            if engine_busy():  # the engine thread is inside the core: do not wait for its chunk
                sys.stdout.flush()
                os._exit(code)
            return code
        except (ConfigError, MissingExtraError) as e:
            err(str(e))
            return EXIT_USAGE
        except SweepRuntimeError as e:
            err(str(e))
            if engine_busy():  # a fault while the engine thread is inside the core: do not wait
                sys.stdout.flush()
                os._exit(EXIT_FAILED)
            return EXIT_FAILED

    counts = rep.status_counts
    total = sum(counts.values())
    parts = ", ".join(f"{counts.get(k, 0)} {k}" for k in ("ok", "inaccurate", "failed"))
    rate = f" ({rep.ran / rep.wall_s:.0f} runs/s)" if rep.ran and rep.wall_s > 0 else ""
    if not args.quiet:
        print(
            f"sweep: {total} of {rep.planned} runs in {rep.ledger} ({parts}); this call ran {rep.ran} "
            f"in {rep.wall_s:.1f} s{rate}"
        )
    if counts.get("failed"):
        sys.stderr.write(
            f"deploydyn: warning: {counts['failed']} runs failed; their messages are in the error column\n"
        )
    if rep.lost:
        err(
            f"{rep.lost} runs were not completed ({rep.lost_errors[0]}); rerun the same command to retry them"
        )
        return EXIT_FAILED
    return EXIT_OK


# --------------------------------------------------------------------------------------------
# sweep-export, sweep-plot
# --------------------------------------------------------------------------------------------
def _guarded(body: Callable[[], int]) -> int:
    """Run a sweep subcommand's body: a usage error (``SweepError``, ``MissingExtraError``) is one
    line and exit 2, a runtime fault (``SweepRuntimeError``) one line and exit 1."""
    from ..errors import ConfigError, MissingExtraError, SweepRuntimeError

    try:
        return body()
    except (ConfigError, MissingExtraError) as e:  # SweepError, and an output path refused
        err(str(e))
        return EXIT_USAGE
    except SweepRuntimeError as e:
        err(str(e))
        return EXIT_FAILED


def _cmd_export(args: argparse.Namespace) -> int:
    from ..sweeps.run import export_sweep

    def body() -> int:
        print(export_sweep(args.directory, args.format, args.output))
        return EXIT_OK

    return _guarded(body)


def _cmd_plot(args: argparse.Namespace) -> int:
    from ..sweeps.run import plot_sweep

    def body() -> int:
        print(plot_sweep(args.directory, args.x, args.y, args.z, agg=args.agg, output=args.output))
        return EXIT_OK

    return _guarded(body)


def _cmd_sensitivity(args: argparse.Namespace) -> int:
    from ..sweeps.sensitivity import analyze_sweep, write_outputs

    def body() -> int:
        res = analyze_sweep(
            args.directory,
            args.method,
            args.metric,
            num_resamples=args.resamples,
            conf_level=args.conf_level,
        )
        for m, why in res.skipped:
            sys.stderr.write(f"deploydyn: note: {m} skipped: {why}\n")
        for note in res.notes:
            sys.stderr.write(f"deploydyn: note: {note}\n")
        if not res.metrics:
            err(f"{args.directory}: no metric varies over the plan; nothing to analyse")
            return EXIT_USAGE
        csv_path, png = write_outputs(args.directory, res, plot=not args.no_plot)
        _print_indices(res)
        print(csv_path)
        if png is not None:
            print(png)
        return EXIT_OK

    return _guarded(body)


def _print_indices(res: Any) -> None:
    width = max(len(k) for k in res.keys)
    for m in res.metrics:
        print(m)
        for r in (r for r in res.rows if r["metric"] == m):
            if res.method == "sobol":
                print(
                    f"  {r['key']:<{width}}  S1 {r['S1']:7.3f} +- {r['S1_conf']:.3f}   "
                    f"ST {r['ST']:7.3f} +- {r['ST_conf']:.3f}"
                )
            else:
                print(
                    f"  {r['key']:<{width}}  mu* {r['mu_star']:11.4g} +- {r['mu_star_conf']:.3g}   sigma {r['sigma']:.4g}"
                )


# --------------------------------------------------------------------------------------------
# Stand-alone entry: python -m deploydyn.cli.sweep
# --------------------------------------------------------------------------------------------
def main(argv: Sequence[str] | None = None) -> int:
    return standalone(add_subcommands, "deploydyn sweeps", argv)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
