"""Small helpers shared by the scenario, key-path and sweep modules (one copy of each).

Nothing here imports another module of the package.
"""

from __future__ import annotations

import json
import numbers
import re
from collections.abc import Mapping, Sequence
from typing import Any

__all__ = ["a_type", "fmt_num", "fmt_value", "is_bool", "is_number", "nesting_depth", "one_line", "short_repr", "suggest", "type_name"]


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
    float (numpy's scalars and arrays too; null for None; otherwise the Python type name)."""
    if is_bool(v):
        return "boolean"
    if isinstance(v, str):
        return "string"
    if isinstance(v, Mapping):
        return "table"
    if isinstance(v, (list, tuple)) or type(v).__name__ == "ndarray":
        return "array"
    if v is None:
        return "null"
    if isinstance(v, numbers.Integral):
        return "integer"
    if isinstance(v, numbers.Real):
        return "float"
    return type(v).__name__


def a_type(v: Any) -> str:
    """The type of a value with its article, for "<value> is ..." messages: "an integer",
    "an array", "a boolean", "a string", "a table", "a float", "null"."""
    name = type_name(v)
    if name == "null":
        return name
    return ("an " if name[:1].lower() in "aeiou" else "a ") + name


def is_bool(v: Any) -> bool:
    """A boolean, Python's or numpy's (``np.bool_``, named ``bool`` from numpy 2)."""
    return isinstance(v, bool) or (type(v).__module__ == "numpy" and type(v).__name__ in ("bool", "bool_"))


def is_number(v: Any) -> bool:
    """A real number that is not a boolean (Python's or numpy's)."""
    if is_bool(v):
        return False
    return isinstance(v, numbers.Real)


#: A line break (``str.splitlines`` breaks there) with the blanks around it.
_BREAK = re.compile(r"[ \t]*[\n\r\v\f\x1c\x1d\x1e\x85\u2028\u2029]+\s*")


def one_line(text: Any) -> str:
    """``text`` on one line: each line break, with the blanks around it, becomes one blank, and
    the ends are stripped. Blanks inside a line are kept as they are, so that a value's repr in
    a message stays intact (``'   '`` is not shown as ``' '``, B21)."""
    return _BREAK.sub(" ", str(text)).strip()


def short_repr(value: Any, limit: int = 120) -> str:
    """``repr`` on one line, cut to ``limit`` characters (numpy scalars shown as Python's)."""
    if type(value).__module__ == "numpy" and hasattr(value, "tolist"):
        value = value.tolist()  # 1.0, not np.float64(1.0)
    text = one_line(repr(value))  # one line, always (a numpy array's repr has line breaks)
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
