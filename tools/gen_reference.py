"""Rewrite the README's key reference table from the core's schema (between the keys markers).

    .venv/bin/python tools/gen_reference.py          # rewrite README.md
    .venv/bin/python tools/gen_reference.py --check  # exit 1 if README.md is out of date
"""

from __future__ import annotations

import sys
from pathlib import Path

from deploydyn.config import reference_markdown

README = Path(__file__).resolve().parents[1] / "README.md"


def main() -> int:
    text = README.read_text(encoding="utf-8")
    a = text.index("<!-- keys:begin")
    a = text.index("\n", a) + 1
    b = text.index("<!-- keys:end -->")
    new = text[:a] + reference_markdown() + text[b:]
    if "--check" in sys.argv:
        return 0 if new == text else 1
    README.write_text(new, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
