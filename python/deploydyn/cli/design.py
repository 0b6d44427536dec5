"""Command line of programme design: ``deploydyn design``.

``add_parser(sub)`` registers the command on the ``deploydyn`` parser (it sets
``args.func``); ``run(args)`` carries it out and returns the exit code::

    deploydyn design DESIGN.toml --out DIR [--dask-local N | --scheduler ADDR] [--restart]
                                           [--threads N] [--no-compare] [--no-figures] [--quiet]

Exit codes: 0 done (an optimum satisfying every constraint), 1 done but infeasible (no
candidate satisfies the constraints: design.json says by how much the least violating misses)
or the evaluations could not be carried out (Dask trouble), 2 bad input (one line naming the
key, the value and what is allowed; nothing runs), 130/143 interrupted by SIGINT/SIGTERM (the
ledger DIR/design.sqlite keeps every finished batch; rerun the same command to resume).

``python -m deploydyn.cli.design DESIGN.toml --out DIR`` runs it stand-alone.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
from collections.abc import Sequence
from typing import Any

from ._common import EXIT_FAILED, EXIT_OK, EXIT_USAGE, err, os_error_line, standalone, stop_on_signals


def add_parser(sub: Any) -> argparse.ArgumentParser:
    """Register ``design`` on an ``add_subparsers()`` object; returns its parser."""
    p = sub.add_parser(
        "design",
        help="search deployment programmes for the least attitude disturbance (resumable)",
        description="Optimise the free keys of a design file (laws, durations, ramps, start times, order) "
        "against its objective and constraints; every evaluation is recorded in DIR/design.sqlite. "
        "Rerunning the same command resumes; a changed design file is refused unless --restart.",
    )
    p.add_argument("design_file", metavar="DESIGN.toml", help="design file (base, [free], [objective], ...)")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory (ledger, best.toml, design.json)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--dask-local", type=int, default=None, metavar="N",
                       help="evaluate on a Dask LocalCluster of N worker processes")
    where.add_argument("--scheduler", default=None, metavar="ADDR",
                       help="evaluate on an existing Dask cluster, e.g. tcp://host:8786")
    p.add_argument("--restart", action="store_true", help="discard an existing ledger in DIR and start over")
    p.add_argument("--threads", type=int, default=None, metavar="N",
                   help="core threads for local evaluation (default: all cores)")
    p.add_argument("--no-compare", action="store_true", help="do not write compare/ (baseline vs optimum runs)")
    p.add_argument("--no-figures", action="store_true", help="draw no PNG figures")
    p.add_argument("--quiet", action="store_true", help="print neither the plan nor progress")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Carry out ``deploydyn design``; returns the exit code."""
    from ..design.search import DesignInterrupted, design
    from ..errors import ConfigError, SweepRuntimeError
    from ..sweeps.executors import engine_busy

    if args.dask_local is not None and args.dask_local < 1:
        err(f"--dask-local: {args.dask_local} must be >= 1; allowed: a number of worker processes")
        return EXIT_USAGE
    if args.threads is not None and args.threads < 0:
        err(f"--threads: {args.threads} must be >= 0; allowed: 0 (all cores) or a number of threads")
        return EXIT_USAGE
    if args.scheduler is not None:
        from ..sweeps.executors import check_scheduler

        try:
            check_scheduler(args.scheduler)
        except ConfigError as e:
            err(str(e))
            return EXIT_USAGE
    with stop_on_signals() as stop:
        try:
            res = design(
                args.design_file, args.out, restart=args.restart, threads=args.threads, dask_local=args.dask_local,
                scheduler=args.scheduler, stop=stop, quiet=args.quiet, compare=not args.no_compare,
                figures=not args.no_figures,
            )
        except (DesignInterrupted, KeyboardInterrupt) as e:
            signum = stop.signum or signal.SIGINT
            n = getattr(e, "evaluations", None)
            ledger = getattr(e, "ledger", None)
            if n is not None:
                tail = f"; {n} evaluations are in {ledger}"
                if getattr(e, "outputs", False):
                    tail += f"; the outputs in {args.out} are as they were before"
                tail += "; rerun the same command to resume"
            else:
                tail = f"; nothing written to {args.out}" if isinstance(e, DesignInterrupted) else ""
            sys.stderr.write(f"deploydyn: design interrupted by {signal.Signals(signum).name}{tail}\n")
            sys.stderr.flush()
            code = 128 + int(signum)
            if engine_busy():  # the engine thread is inside the core: do not wait for its batch (as sweep)
                sys.stdout.flush()
                os._exit(code)
            return code
        except ConfigError as e:
            err(str(e))
            return EXIT_USAGE
        except SweepRuntimeError as e:  # the ledger's I/O faults, an unreachable scheduler: one line, as sweep
            err(str(e))
            if engine_busy():
                sys.stdout.flush()
                os._exit(EXIT_FAILED)
            return EXIT_FAILED
        except OSError as e:
            err(os_error_line(e))
            return EXIT_FAILED
        except MemoryError:  # B15: one line, never a traceback (a batch is run in bounded chunks)
            err(f"{args.design_file}: out of memory while running the design; allowed: a smaller robust.n, "
                "optimizer.popsize or simulation grid (fewer output rows per run), or more memory")
            if engine_busy():
                sys.stdout.flush()
                os._exit(EXIT_FAILED)
            return EXIT_FAILED
        except Exception as e:  # Dask trouble and the like: one line, exit 1
            if type(e).__module__.startswith(("distributed", "dask", "tornado", "asyncio")) or isinstance(e, (TimeoutError, RuntimeError)):
                err(f"the evaluations could not be carried out ({type(e).__name__}: {e})")
                return EXIT_FAILED
            raise
    if stop.is_set():  # a signal held back while the outputs were put in place: they are complete
        signum = stop.signum or signal.SIGINT
        sys.stderr.write(f"deploydyn: design interrupted by {signal.Signals(signum).name}; the outputs are "
                         f"complete in {args.out}\n")
        sys.stderr.flush()
        return 128 + int(signum)
    if not args.quiet:
        print(f"design: {res.message}; {res.evaluations} evaluations ({res.simulations} simulated now, "
              f"{res.runs} runs) in {res.wall_s:.1f} s on {res.runner}")
        for note in res.notes:
            print(f"  note: {note}")
        if res.feasible:
            for k, v in res.best.items():
                print(f"  {k} = {v!r}")
            print(f"  best objective {res.best_objective!r} (baseline {res.baseline.get('objective')!r})")
            print(f"  wrote {os.path.join(args.out, 'best.toml')} and {os.path.join(args.out, 'design.json')}")
    if not res.feasible:
        err(res.message)
        return EXIT_FAILED
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m deploydyn.cli.design DESIGN.toml --out DIR ...`` (the same as ``deploydyn design``)."""
    return standalone(add_parser, "deploydyn programme design", argv, command="design")


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
