"""Small helpers shared by the scenario, key-path and sweep modules (one copy of each).

Nothing here imports another module of the package.
"""

from __future__ import annotations

import json
import numbers
from collections.abc import Mapping, Sequence
from typing import Any

__all__ = ["fmt_num", "fmt_value", "is_number", "nesting_depth", "short_repr", "suggest", "type_name"]


def nesting_depth(data: Any, limit: int) -> int:
    """Nesting depth of tables and arrays (a scalar is 1), counted without recursion and
    stopping as soon as it exceeds ``limit``: the guard of scenario and sweep files."""
    deepest = 0
    stack: list[tuple[Any, int]] = [(data, 1)]
    while stack:
        v, d = stack.pop()
        if isinstance(v, Mapping):
            items: Any = v.values()
        elif isinstance(v, list):
            items = v
        else:
            continue
        deepest = max(deepest, d)
        if deepest > limit:
            return deepest
        stack.extend((x, d + 1) for x in items)
    return deepest


def suggest(name: str, candidates: Sequence[str]) -> str:
    """``" (did you mean 'x'?)"`` for the closest candidate, or ``""``: one "did you mean" for
    scenarios, key paths and sweeps."""
    import difflib

    close = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.5)
    return f" (did you mean '{close[0]}'?)" if close else ""


def type_name(v: Any) -> str:
    """The TOML name of a value's type, for messages: boolean, string, table, array, integer,
    float (null for None; otherwise the Python type name)."""
    if isinstance(v, bool):
        return "boolean"
    if isinstance(v, str):
        return "string"
    if isinstance(v, Mapping):
        return "table"
    if isinstance(v, (list, tuple)):
        return "array"
    if v is None:
        return "null"
    if isinstance(v, int):
        return "integer"
    if isinstance(v, float):
        return "float"
    return type(v).__name__


def is_number(v: Any) -> bool:
    """A real number that is not a boolean (Python's or numpy's)."""
    if isinstance(v, bool) or type(v).__name__ == "bool_":
        return False
    return isinstance(v, numbers.Real)


def short_repr(value: Any, limit: int = 120) -> str:
    """``repr`` on one line, cut to ``limit`` characters (numpy scalars shown as Python's)."""
    if type(value).__module__ == "numpy" and hasattr(value, "tolist"):
        value = value.tolist()  # 1.0, not np.float64(1.0)
    text = repr(value)
    text = " ".join(text.split())  # one line, always
    if len(text) > limit:
        text = text[: limit - 3] + "..."
    return text


def fmt_num(x: float) -> str:
    """A bound in an "allowed" text: an integral value without its ".0", otherwise ``repr``."""
    if float(x).is_integer() and abs(x) < 1e15:
        return str(int(x))
    return repr(float(x))


def fmt_value(x: Any) -> str:
    """A value in a short description: floats with ``%g``, strings as JSON, the rest ``str``."""
    if isinstance(x, float):
        return f"{x:g}"
    if isinstance(x, str):
        return json.dumps(x)
    return str(x)
