"""Command line of exports: ``deploydyn export DIR --czml | --oem [--out FILE] [--step S]``.

``add_parser(subparsers)`` registers ``export`` on the ``deploydyn`` parser; ``run(args)`` carries
it out and returns the exit code (``args.func`` is ``run``)::

    deploydyn export DIR --czml              # DIR/deploydyn.czml: orbit + attitude for CesiumJS
    deploydyn export DIR --oem               # DIR/orbit.oem: CCSDS OEM v2 beside attitude.aem
    deploydyn export DIR --czml --oem        # both, at their default paths
    deploydyn export DIR --oem --out o.oem --step 0

Exit codes: 0 written, 2 bad input (not a result directory, no scenario, no rows, a missing
extra, --out with two formats), 1 an I/O error.

``python -m deploydyn.cli.export export ...`` runs it stand-alone.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ._common import EXIT_OK, EXIT_USAGE, err, standalone


def _step(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a number of seconds"
        ) from None
    if not (math.isfinite(v) and v >= 0.0):
        raise argparse.ArgumentTypeError(
            f"{text!r} must be a finite number of seconds >= 0"
        )
    return v


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``export`` on a ``add_subparsers()`` object; returns its parser."""
    e = subparsers.add_parser(
        "export",
        help="write a result directory as CZML (CesiumJS) and/or a CCSDS OEM orbit ephemeris",
        description="Export a result directory written by `deploydyn run`. --czml writes the orbit and "
        "attitude as a CZML document for CesiumJS (position in INERTIAL, orientation body -> Earth-fixed); "
        "--oem writes the circular orbit as a CCSDS OEM v2 (EME2000, km, km/s) to go with attitude.aem.",
    )
    e.add_argument(
        "directory",
        metavar="DIR",
        help="result directory (timeseries.csv, summary.json)",
    )
    e.add_argument(
        "--czml",
        action="store_true",
        help="write a CZML document (default DIR/deploydyn.czml)",
    )
    e.add_argument(
        "--oem",
        action="store_true",
        help="write a CCSDS OEM v2 KVN file (default DIR/orbit.oem)",
    )
    e.add_argument(
        "--out",
        default=None,
        metavar="FILE",
        help="output file (only with one of --czml/--oem; default in DIR)",
    )
    e.add_argument(
        "--step",
        type=_step,
        default=None,
        metavar="SECONDS",
        help="keep one sample every SECONDS of the output times (0: every row; "
        "default: every row for CZML, 10 s for OEM)",
    )
    e.add_argument(
        "--quiet", action="store_true", help="do not print the paths written"
    )
    e.set_defaults(func=run)
    return e


def run(args: argparse.Namespace) -> int:
    """Carry out ``deploydyn export``; returns the exit code."""
    from .._output import OutputRefused, check_output_file
    from ..errors import MissingExtraError
    from ..io.czml import CZML_ENDINGS
    from ..io.oem import OEM_ENDINGS
    from ..io.results_dir import ResultsError, load_results

    if not (args.czml or args.oem):
        err("export: choose --czml, --oem or both")
        return EXIT_USAGE
    if args.out is not None and args.czml and args.oem:
        err("export: --out names one file: give it with only one of --czml/--oem")
        return EXIT_USAGE
    if args.czml:  # fail on a missing extra before reading anything
        from .._extras import need

        try:
            need("czml3", "CZML export")
        except MissingExtraError as e:
            err(str(e))
            return EXIT_USAGE
    if args.out is not None:  # refused before the result is read
        try:
            check_output_file(args.out, CZML_ENDINGS if args.czml else OEM_ENDINGS, key="--out")
        except OutputRefused as e:
            err(str(e))
            return EXIT_USAGE
    try:
        res = load_results(args.directory)
    except ResultsError as e:
        err(str(e))
        return EXIT_USAGE
    d = Path(args.directory)
    written: list[tuple[Path, int, str]] = []
    try:
        if args.czml:
            from ..io.czml import CZML_NAME, write_czml

            p = Path(args.out) if args.out is not None else d / CZML_NAME
            n = write_czml(res, p, step_s=0.0 if args.step is None else args.step)
            written.append((p, n, "samples"))
        if args.oem:
            from ..io.oem import DEFAULT_STEP_S, OEM_NAME, write_oem

            p = Path(args.out) if args.out is not None else d / OEM_NAME
            n = write_oem(
                res, p, step_s=DEFAULT_STEP_S if args.step is None else args.step
            )
            written.append((p, n, "states"))
    except (MissingExtraError, OutputRefused) as e:
        err(str(e))
        return EXIT_USAGE
    except ValueError as e:
        err(f"{args.directory}: {e}")
        return EXIT_USAGE
    if not args.quiet:
        for p, n, what in written:
            print(f"{p} ({n} {what})")
    return EXIT_OK


# --------------------------------------------------------------------------------------------
# Stand-alone entry: python -m deploydyn.cli.export export ...
# --------------------------------------------------------------------------------------------
def main(argv: Sequence[str] | None = None) -> int:
    return standalone(add_parser, "deploydyn exports", argv)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
