"""``deploydyn config paper | show | schema | reference``: scenarios and their schema as text.

``add_parser(sub)`` registers the command on the ``deploydyn`` parser (it sets ``args.func``,
which returns the exit code)::

    deploydyn config paper                      # the built-in paper scenario as TOML
    deploydyn config show [SCENARIO.toml] [--set ...]   # a scenario resolved with every key
    deploydyn config schema                     # the JSON Schema of scenario files
    deploydyn config reference                  # the key reference table (Markdown)
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from ._common import EXIT_OK, Parser, UsageError, load_scenario


def add_parser(sub: Any) -> argparse.ArgumentParser:
    """Register ``config`` on an ``add_subparsers()`` object; returns its parser."""
    c = sub.add_parser("config", help="print scenarios as TOML")
    csub = c.add_subparsers(dest="config_command", metavar="WHAT", parser_class=Parser)
    csub.add_parser("paper", help="print the built-in paper scenario")
    csub.add_parser("schema", help="print the JSON Schema of scenario files (for TOML editors, e.g. taplo)")
    csub.add_parser("reference", help="print the key reference table (Markdown, as in the README)")
    show = csub.add_parser("show", help="print a scenario resolved with every key (validates it)")
    show.add_argument("scenario", nargs="?", metavar="SCENARIO.toml", help="scenario file (default: the paper's)")
    show.add_argument(
        "--set", action="append", default=[], metavar="KEY.PATH=VALUE", dest="sets",
        help="override one key (a TOML value; bodies by name: bodies.NAME.key); repeatable",
    )  # fmt: skip
    c.set_defaults(func=_cmd_config)
    return c


def _cmd_config(args: argparse.Namespace) -> int:
    from ..config import Scenario

    if args.config_command == "paper":
        sys.stdout.write(Scenario.paper().to_toml())
        return EXIT_OK
    if args.config_command == "show":
        sys.stdout.write(load_scenario(args.scenario, args.sets).to_toml())
        return EXIT_OK
    if args.config_command == "schema":
        import json

        from ..config import json_schema

        sys.stdout.write(json.dumps(json_schema(), indent=2) + "\n")
        return EXIT_OK
    if args.config_command == "reference":
        from ..config import reference_markdown

        sys.stdout.write(reference_markdown())
        return EXIT_OK
    raise UsageError("config: choose one of: paper, show, schema, reference")

