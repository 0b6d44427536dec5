"""Helpers both benchmark scripts use (``run.py`` imports ``issue_cases.py``, never the other way
round; what both need lives here)."""

from __future__ import annotations

import re
from typing import Any


def parse_perf_report(text: str, top: int) -> list[dict[str, Any]]:
    rows = []
    pat = re.compile(r"^\s*([\d.]+)%\s+(\S+)\s+\[(.)\]\s+(.*?)\s*(?:-\s+-\s*)?$")
    for line in text.splitlines():
        if line.startswith("#"):
            continue
        m = pat.match(line)
        if m:
            rows.append({"pct": float(m.group(1)), "dso": m.group(2), "kind": m.group(3), "symbol": m.group(4).strip()})
    return rows[:top]


def brief(sym: str) -> str:
    """`<a::b::T<P> as c::Tr<7>>::rhs` -> `T::rhs`; `a::b::f` -> `b::f`."""
    prev = None
    while prev != sym:
        prev = sym
        sym = re.sub(r"<([^<>]*)>", lambda m: m.group(0) if " as " in m.group(1) else "", sym)
    m = re.match(r"<(\S+) as \S+>::(\w+)", sym)
    if m:
        sym = f"{m.group(1)}::{m.group(2)}"
    return "::".join(sym.split("::")[-2:])
