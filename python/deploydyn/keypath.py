"""Key paths into a scenario: one grammar for ``Scenario.get`` / ``with_changes``, the CLI's
``--set KEY.PATH=VALUE`` and the ``[vary]`` keys of a sweep file.

Grammar (blanks around the path and inside brackets are ignored)::

    path    = segment *( "." segment )
    segment = name *( "[" integer "]" )
    name    = bare / quoted
    bare    = ( letter / "_" ) *( letter / digit / "_" / "-" )
    quoted  = '"' 1*( any character but '"' ) '"'

Each segment goes one level down. Its name picks a key of a table or, after a key whose value
is an array of tables, the element whose ``name`` key equals it; each ``[i]`` then picks
element ``i`` of an array::

    simulation.method                    table "simulation", key "method"
    initial.rate_rel_orbital_rad_s[0]    a vector component
    bodies.panel_px.angle_deg            the element of the array of tables "bodies" named
                                         "panel_px", its key "angle_deg"
    bodies.antenna.law.duration_s        a table inside that element
    bodies."panel +x".angle_deg          a name that is not bare

A single name (a whole table) takes no index. Bad paths raise :class:`ConfigError` naming the
path, what is wrong and where.
"""

from __future__ import annotations

import copy
import re
import tomllib
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

from ._util import suggest
from .errors import ConfigError

__all__ = [
    "ALLOWED",
    "KeyPath",
    "Segment",
    "assign",
    "canonical",
    "get",
    "leaf_paths",
    "parse",
    "parse_assignment",
    "parse_set_value",
    "try_parse",
]

#: What a key path may be, for the "allowed:" part of the messages.
ALLOWED = (
    "table.key or table.key[index]; deeper keys joined by '.', an element of an array of tables "
    "by its name (e.g. bodies.panel_px.angle_deg)"
)

_BARE = re.compile(r"[A-Za-z_][\w-]*")
_BARE_FULL = re.compile(r"^[A-Za-z_][\w-]*$")
_INDEX = re.compile(r"\[\s*(\d+)\s*\]")


@dataclass(frozen=True)
class Segment:
    """One level of a path: a name and the indices that follow it."""

    name: str
    index: tuple[int, ...] = ()

    def __str__(self) -> str:
        name = self.name if _BARE_FULL.match(self.name) else f'"{self.name}"'
        return name + "".join(f"[{i}]" for i in self.index)


@dataclass(frozen=True)
class KeyPath:
    """A parsed key path; ``str()`` gives its canonical spelling (no blanks, bare names bare)."""

    segments: tuple[Segment, ...]
    text: str = ""  # the path as given (used in messages)

    def __str__(self) -> str:
        return ".".join(str(s) for s in self.segments)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.segments)

    def unindexed(self) -> KeyPath:
        """The same path without its indices (the key that holds the indexed value)."""
        return KeyPath(tuple(Segment(s.name) for s in self.segments), self.text)


# --------------------------------------------------------------------------------------------
# Parsing
# --------------------------------------------------------------------------------------------
class _Bad(Exception):
    pass


def _segments(s: str) -> list[Segment]:
    if not s:
        raise _Bad("it is empty")
    out: list[Segment] = []
    i, n = 0, len(s)
    while True:
        if i >= n or s[i] == ".":
            raise _Bad(f"a name is missing at character {i + 1}")
        if s[i] == '"':
            end = s.find('"', i + 1)
            if end < 0:
                raise _Bad(f"the quote at character {i + 1} is not closed")
            if end == i + 1:
                raise _Bad(f"the quoted name at character {i + 1} is empty")
            name, i = s[i + 1 : end], end + 1
        else:
            m = _BARE.match(s, i)
            if not m:
                raise _Bad(
                    f"{s[i]!r} at character {i + 1} cannot start a name (a letter or '_', or a quoted name)"
                )
            name, i = m.group(), m.end()
        idx: list[int] = []
        while i < n and s[i] == "[":
            m = _INDEX.match(s, i)
            if not m:
                raise _Bad(f"the index at character {i + 1} is not [integer]")
            idx.append(int(m.group(1)))
            i = m.end()
        out.append(Segment(name, tuple(idx)))
        if i >= n:
            return out
        if s[i] != ".":
            raise _Bad(f"unexpected {s[i]!r} at character {i + 1}")
        i += 1


def parse(path: Any) -> KeyPath:
    """Parse a key path; raise :class:`ConfigError` (key = the path) when it is not one."""
    if isinstance(path, KeyPath):
        return path
    if not isinstance(path, str):
        raise ConfigError(str(path), message=f"{path}: is not a key path (not a string); allowed: {ALLOWED}")
    try:
        segs = _segments(path.strip())
    except _Bad as e:
        raise ConfigError(path, message=f"{path}: is not a key path ({e}); allowed: {ALLOWED}") from None
    if len(segs) == 1 and segs[0].index:
        raise ConfigError(path, message=f"{path}: an index needs a key; allowed: table.key[index]")
    return KeyPath(tuple(segs), path)


def try_parse(path: Any) -> KeyPath | None:
    """:func:`parse`, or None for a string that is not a key path."""
    try:
        return parse(path)
    except ConfigError:
        return None


def canonical(path: Any) -> str | None:
    """``"initial.rate_rel_orbital_rad_s[ 0 ]"`` -> ``"initial.rate_rel_orbital_rad_s[0]"``;
    None when ``path`` is not a key path."""
    kp = try_parse(path)
    return None if kp is None else str(kp)


# --------------------------------------------------------------------------------------------
# Reading and writing a nested dict
# --------------------------------------------------------------------------------------------
def _named_tables(v: Any) -> bool:
    """An array of tables (its elements are selected by their ``name``)."""
    return isinstance(v, list) and bool(v) and all(isinstance(e, Mapping) for e in v)


def _element(items: list, name: str, where: str, kp: KeyPath) -> int:
    """Position of the element of ``items`` whose ``name`` is ``name``."""
    hits = [j for j, e in enumerate(items) if e.get("name") == name]
    if len(hits) == 1:
        return hits[0]
    names = [str(e.get("name")) for e in items if isinstance(e.get("name"), str)]
    if not hits:
        raise ConfigError(
            f"{where}.{name}",
            message=f"{kp.text}: {where} has no element named {name!r}{suggest(name, names)}; "
            f"allowed: {', '.join(names) or 'elements with a name key'}",
        )
    raise ConfigError(
        f"{where}.{name}",
        message=f"{kp.text}: {where} has {len(hits)} elements named {name!r}; allowed: unique names",
    )


def get(d: Mapping[str, Any], path: str | KeyPath) -> Any:
    """The value at ``path`` in ``d`` (not a copy).

    A missing top-level name gives None; a missing deeper key or element raises ``KeyError``;
    an index raises what indexing raises (``IndexError``, ``TypeError``, ``KeyError``).
    """
    kp = parse(path)
    first = kp.segments[0]
    v: Any = d.get(first.name)
    for i in first.index:
        v = v[i]
    where = str(Segment(first.name))
    for seg in kp.segments[1:]:
        if isinstance(v, Mapping):
            if seg.name not in v:
                raise KeyError(kp.text)
            v = v[seg.name]
        elif _named_tables(v):
            try:
                v = v[_element(v, seg.name, where, kp)]
            except ConfigError:
                raise KeyError(kp.text) from None
        else:
            raise KeyError(kp.text)
        for i in seg.index:
            v = v[i]
        where += "." + str(seg)
    return v


def assign(d: dict[str, Any], path: str | KeyPath, value: Any) -> None:
    """Set the value at ``path`` in ``d`` to a copy of ``value``, in place.

    Missing tables on the way are created (a value can only be indexed when it exists); an
    element of an array of tables must exist. Raises :class:`ConfigError` naming the path.
    """
    kp = parse(path)
    segs = kp.segments
    container: Any = d
    where = ""
    for k, seg in enumerate(segs):
        last = k == len(segs) - 1
        here = f"{where}.{seg.name}" if where else seg.name
        if isinstance(container, dict):
            if last and not seg.index:
                container[seg.name] = copy.deepcopy(value)
                return
            if seg.name not in container and seg.index:
                raise ConfigError(here, message=f"{kp.text}: cannot index the missing key {here}")
            child = container.get(seg.name)
            if child is None and not seg.index:
                child = container[seg.name] = {}  # a missing table (or None: no antenna) is created
        elif _named_tables(container):
            j = _element(container, seg.name, where, kp)
            if last and not seg.index:
                container[j] = copy.deepcopy(value)
                return
            child = container[j]
        elif isinstance(container, list) and not container:  # an array of tables with no element yet
            raise ConfigError(
                here, message=f"{kp.text}: {where} has no element named {seg.name!r} (it is empty); allowed: the "
                f"name of an element of {where}",
            )
        else:
            raise ConfigError(where, container, "is not a table", "a table of keys")
        for depth, i in enumerate(seg.index):
            if not isinstance(child, list):
                raise ConfigError(here, child, "is not an array", "an index into an array")
            if not 0 <= i < len(child):
                raise ConfigError(
                    f"{here}[{i}]",
                    message=f"{here}[{i}]: index {i} is out of range; allowed: 0..{len(child) - 1}",
                )
            if last and depth == len(seg.index) - 1:
                child[i] = copy.deepcopy(value)
                return
            child = child[i]
            here += f"[{i}]"
        container = child
        where = here


def leaf_paths(d: Mapping[str, Any]) -> Iterator[str]:
    """Canonical paths of the values of ``d`` that are neither tables nor arrays of tables (an
    array of tables goes on by element name; an element's own ``name`` is not listed)."""

    def walk(v: Mapping[str, Any], prefix: str, named: bool) -> Iterator[str]:
        for k, x in v.items():
            if named and k == "name":
                continue
            p = f"{prefix}.{Segment(str(k))}" if prefix else str(Segment(str(k)))
            if isinstance(x, Mapping):
                yield from walk(x, p, False)
            elif _named_tables(x) and all(isinstance(e.get("name"), str) for e in x):
                for e in x:
                    yield from walk(e, f"{p}.{Segment(e['name'])}", True)
            elif prefix:
                yield p

    yield from walk(d, "", False)


# --------------------------------------------------------------------------------------------
# --set KEY.PATH=VALUE
# --------------------------------------------------------------------------------------------
def parse_set_value(text: str) -> Any:
    """Parse the value of ``--set key=value``: a TOML value, else the bare text as a string."""
    if len(text) > 1_000_000 or _nesting(text) > 32:
        raise ConfigError(
            "--set",
            message=f"--set value {text[:40]!r}...: nests arrays or tables deeper than 32 levels or is "
            "longer than 1000000 characters; allowed: a TOML value (number, string, array, inline table)",
        )
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _nesting(text: str) -> int:
    """Deepest run of ``[``/``{`` not closed (outside quotes), counted without recursion."""
    depth = deepest = 0
    quote = ""
    for ch in text:
        if quote:
            if ch == quote:
                quote = ""
        elif ch in "\"'":
            quote = ch
        elif ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth -= 1
    return deepest


def parse_assignment(item: str) -> tuple[str, Any]:
    """``"KEY.PATH=VALUE"`` -> ``(key path, parsed value)`` (the path is checked when applied)."""
    if "=" not in item:
        raise ConfigError(item, message=f"--set {item!r}: has no '=' and no value; allowed: KEY.PATH=VALUE, e.g. "
                          "--set simulation.t_end_s=600")
    key, _, raw = item.partition("=")
    return key.strip(), parse_set_value(raw.strip())
