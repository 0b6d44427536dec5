"""Scenario configuration: reading TOML, names, types and defaults, and the resolved scenario.

Every rule lives in the Rust core (``deploydyn_core::schema`` and ``scenario``): the key table
with types, units, defaults, bounds and choices comes from ``_core.schema_json()``, and every
range and cross-key check runs in ``_core.validate``, which raises :class:`ConfigError` built
from the core's structured error. This module keeps what is Python's: reading TOML, type errors
with the key path, "did you mean", resolving relative file paths::

    spacecraft.mass_kg: -1.0 must be > 0; allowed: a finite number > 0 and <= 1000000000 [kg]

A scenario without an ``[antenna]`` table and without ``[[bodies]]`` is a rigid body with fixed
geometry; ``[deployment]`` without ``[antenna]`` is an error (it would have no effect).

A scenario *file* that leaves out the carrier's ``mass_kg`` or ``inertia_kgm2`` gets the paper's
(55 kg) values with a warning naming them, unless its ``[spacecraft]`` table says
``from = "paper"``: that key is Python's (read and removed here, the core never sees it).
"""

from __future__ import annotations

import copy
import datetime as _dt
import functools
import json
import math
import os
import tomllib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from . import keypath
from ._util import a_type as _a_type
from ._util import fmt_num as _fmt_num
from ._util import is_bool as _is_bool
from ._util import is_number as _is_number
from ._util import nesting_depth as _nesting_depth
from ._util import suggest as _suggest
from .errors import ConfigError
from .keypath import parse_set_value  # noqa: F401 - re-exported (deploydyn.config.parse_set_value)

from . import _core

__all__ = [
    "BODY_SCHEMA",
    "ConfigError",
    "Scenario",
    "DEFAULT_MAX_ROWS",
    "SCHEMA",
    "check_int_arg",
    "check_max_rows",
    "TABLES",
    "file_sha256",
    "fingerprint_change",
    "input_fingerprint",
    "json_schema",
    "output_rows",
    "reference_markdown",
    "schema_list",
    "table_files",
]

#: Largest scenario file read (16 MiB) and its deepest nesting of tables and arrays.
MAX_FILE_BYTES = 16 * 1024 * 1024
MAX_DEPTH = 32


#: Default limit on the number of output rows of one run (``--max-rows`` / ``max_rows=``).
DEFAULT_MAX_ROWS: int = int(_core.DEFAULT_MAX_ROWS)
#: The largest row limit the core takes (an unsigned 64-bit count).
MAX_MAX_ROWS = 2**64 - 1


def check_int_arg(name: str, value: Any, lo: int, hi: int | None, allowed: str) -> int:
    """An integer argument of the API or the CLI (``max_rows``, ``threads``): a Python or numpy
    integer, not a boolean, a float or a string, within ``lo..hi``; otherwise a one-line
    :class:`ConfigError` naming the argument, the value and what is allowed (B21: ``max_rows=-1``
    and ``10**30`` were a bare OverflowError of the binding, ``"5"``, ``2.5`` and ``True`` were
    taken as 5, 2 and 1)."""
    import numbers

    if _is_bool(value) or not isinstance(value, numbers.Integral):
        raise ConfigError(name, value, f"is {_a_type(value)}, expected an integer", allowed)
    v = int(value)
    if v < lo or (hi is not None and v > hi):
        what = f"is less than {lo}" if v < lo else f"is more than {hi}"
        raise ConfigError(name, value, what, allowed)
    return v


def check_max_rows(value: Any, name: str = "max_rows") -> int:
    """The row limit of a run (``max_rows=`` / ``--max-rows``) as an int in 1..2**64-1."""
    return check_int_arg(name, value, 1, MAX_MAX_ROWS, f"an integer from 1 to {MAX_MAX_ROWS} (default {DEFAULT_MAX_ROWS})")


# --------------------------------------------------------------------------------------------
# The schema, from the core (``deploydyn_core::schema``): key paths, types, units, defaults,
# bounds and choices are defined once there. Python uses it for types, names and suggestions;
# every range and cross-key rule is checked by the core (``_core.validate``).
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Key:
    """One scenario key as the core's schema describes it."""

    path: str
    kind: str  # "float" | "vec3" | "vec2" | "inertia" | "str" | "name" | "enum" | "epoch" | "bool" | "float_list" | "path"
    unit: str = ""
    doc: str = ""
    choices: tuple[str, ...] = ()
    allowed_text: str = ""
    range: str = ""
    default: Any = None
    required: bool = False
    kinds: tuple[str, ...] = ()
    extra: str = ""

    def allowed(self) -> str:
        return self.allowed_text

    def range_doc(self) -> str:
        """Allowed range for the README table."""
        if self.kind == "float" or self.kind == "float_list":
            rng = self.range or "finite"
            return rng + (f"; {self.extra}" if self.extra else "")
        if self.kind in ("vec3", "vec2"):
            return f"{3 if self.kind == 'vec3' else 2} finite numbers" + (f"; {self.extra}" if self.extra else "")
        if self.kind == "inertia":
            return "3 moments > 0 (triangle ineq.) or 3x3 SPD"
        if self.kind == "enum":
            return " \\| ".join(f'"{c}"' for c in self.choices)
        if self.kind == "epoch":
            return "ISO 8601 UTC, 1957..2500"
        if self.kind == "bool":
            return "true \\| false"
        if self.kind == "name":
            return "[A-Za-z0-9_]+"
        return "string" + (f"; {self.extra}" if self.extra else "")


def _range_text(k: Mapping[str, Any]) -> str:
    bits = []
    for op, name in ((">", "gt"), (">=", "ge"), ("<", "lt"), ("<=", "le")):
        if k.get(name) is not None:
            bits.append(f"{op} {_fmt_num(k[name])}")
    return " and ".join(bits)


@functools.lru_cache(maxsize=1)
def schema_list() -> tuple[Key, ...]:
    """Every key of the contract, in order (the core's ``schema_json``)."""
    out = []
    for k in json.loads(_core.schema_json()):
        out.append(
            Key(
                path=k["path"],
                kind=k["type"],
                unit=k.get("unit") or "",
                doc=k.get("doc") or "",
                choices=tuple(k.get("choices") or ()),
                allowed_text=k.get("allowed") or "",
                range=_range_text(k),
                default=k.get("default"),
                required=bool(k.get("required")),
                kinds=tuple(k.get("kinds") or ()),
                extra=k.get("extra") or "",
            )
        )
    return tuple(out)


def _build_schema() -> tuple[dict[str, dict[str, Key]], dict[str, Key]]:
    tables: dict[str, dict[str, Key]] = {}
    bodies: dict[str, Key] = {}
    for k in schema_list():
        if k.path.startswith("bodies.*."):
            bodies[k.path[len("bodies.*.") :]] = k
        else:
            t, name = k.path.split(".", 1)
            tables.setdefault(t, {})[name] = k
    return tables, bodies


#: Table name -> key name -> :class:`Key` (top-level tables). Order is the order of ``to_toml``.
SCHEMA: dict[str, dict[str, Key]]
#: ``[[bodies]]`` keys (``law.x`` for the law table) -> :class:`Key`.
BODY_SCHEMA: dict[str, Key]
SCHEMA, BODY_SCHEMA = _build_schema()
TABLES: tuple[str, ...] = tuple(SCHEMA)
#: Body kinds.
BODY_KINDS: tuple[str, ...] = BODY_SCHEMA["kind"].choices


# --------------------------------------------------------------------------------------------
# Type checks (the core checks ranges and cross-key rules)
# --------------------------------------------------------------------------------------------
def _as_list(v: Any) -> list | None:
    """A list for list-likes (list, tuple, numpy array); None otherwise."""
    if isinstance(v, (list, tuple)):
        return list(v)
    tolist = getattr(v, "tolist", None)
    if tolist is not None and getattr(v, "ndim", 0) >= 1:
        return list(tolist())
    return None


def _check_float(path: str, v: Any, spec: Key) -> float:
    allowed = spec.allowed()
    if not _is_number(v):
        raise ConfigError(path, v, f"is {_a_type(v)}, expected a number", allowed)
    try:
        f = float(v)
    except OverflowError:
        raise ConfigError(path, v, "is too large for a double-precision number", allowed) from None
    if not math.isfinite(f):
        raise ConfigError(path, v, "is not finite", allowed)
    return f


def _check_vec(path: str, v: Any, allowed: str, n: int = 3) -> list[float]:
    items = _as_list(v)
    if items is None or isinstance(v, str):
        raise ConfigError(path, v, f"is {_a_type(v)}, expected an array of {n} numbers", allowed)
    if n >= 0 and len(items) != n:
        raise ConfigError(
            path, v, f"is an array of {len(items)} values, expected an array of {n} numbers", allowed
        )
    out = []
    for i, x in enumerate(items):
        out.append(_check_float(f"{path}[{i}]", x, Key(path, "float", allowed_text=allowed)))
    return out


def _check_inertia(path: str, v: Any, spec: Key) -> list[float] | list[list[float]]:
    """Shape only: 3 numbers or a 3x3 nested list (symmetry, definiteness and the triangle
    inequalities are the core's rules)."""
    allowed = spec.allowed()
    items = _as_list(v)
    if items is None or isinstance(v, str):
        raise ConfigError(
            path, v, f"is {_a_type(v)}, expected an array of 3 numbers or a 3x3 nested list", allowed
        )
    if len(items) == 3 and all(_as_list(r) is not None and not isinstance(r, str) for r in items):
        return [_check_vec(f"{path}[{i}]", r, allowed) for i, r in enumerate(items)]
    if any(_as_list(r) is not None and not isinstance(r, str) for r in items):
        raise ConfigError(path, v, "is neither an array of 3 numbers nor a 3x3 nested list", allowed)
    return _check_vec(path, v, allowed)


def _check_value(path: str, v: Any, spec: Key) -> Any:
    k = spec.kind
    if k == "float":
        return _check_float(path, v, spec)
    if k == "vec3":
        return _check_vec(path, v, spec.allowed())
    if k == "vec2":
        return _check_vec(path, v, spec.allowed(), 2)
    if k == "float_list":
        return _check_vec(path, v, spec.allowed(), -1)
    if k == "inertia":
        return _check_inertia(path, v, spec)
    if k == "bool":
        if not _is_bool(v):
            raise ConfigError(path, v, f"is {_a_type(v)}, expected a boolean", "true | false")
        return bool(v)  # numpy's np.bool_ too
    if k == "enum":
        if not isinstance(v, str):
            raise ConfigError(path, v, f"is {_a_type(v)}, expected a string", spec.allowed())
        if v not in spec.choices:
            hint = _suggest(v.lower(), spec.choices)
            raise ConfigError(path, v, f"is not a known choice{hint}", spec.allowed())
        return v
    if k == "epoch":
        if isinstance(v, (_dt.datetime, _dt.date)):
            return v.isoformat()
    if not isinstance(v, str):
        raise ConfigError(path, v, f"is {_a_type(v)}, expected a string", spec.allowed())
    return v


def reference_markdown() -> str:
    """The README's key reference table, generated from the core's schema (a test checks that
    the committed README equals this)."""
    rows = ["| key | unit | default | allowed | meaning |", "|---|---|---|---|---|"]
    for k in schema_list():
        default = "required" if k.required else ("—" if k.default is None else f"`{json.dumps(k.default)}`")
        kinds = f" ({', '.join(k.kinds)})" if k.kinds and k.path not in ("bodies.*.name", "bodies.*.kind") else ""
        rows.append(f"| `{k.path}`{kinds} | {k.unit or '—'} | {default} | {k.range_doc()} | {k.doc} |")
        if k.path == _LAST_SPACECRAFT_KEY:
            rows.append(f"| `spacecraft.{CARRIER_FROM_KEY}` | — | — | {_CARRIER_FROM_RANGE} | {_CARRIER_FROM_DOC} |")
    return "\n".join(rows) + "\n"


def _json_type(k: Key) -> dict[str, Any]:
    num: dict[str, Any] = {"type": "number"}
    if k.kind in ("float", "float_list"):
        for op, name in (("exclusiveMinimum", "gt"), ("minimum", "ge"), ("exclusiveMaximum", "lt"), ("maximum", "le")):
            raw = _raw_bounds().get(k.path, {}).get(name)
            if raw is not None:
                num[op] = raw
    t: dict[str, Any]
    if k.kind == "float":
        t = num
    elif k.kind in ("vec3", "vec2"):
        n = 3 if k.kind == "vec3" else 2
        t = {"type": "array", "items": {"type": "number"}, "minItems": n, "maxItems": n}
    elif k.kind == "float_list":
        t = {"type": "array", "items": num, "minItems": 2}
    elif k.kind == "inertia":
        row = {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3}
        t = {"oneOf": [row, {"type": "array", "items": row, "minItems": 3, "maxItems": 3}]}
    elif k.kind == "bool":
        t = {"type": "boolean"}
    elif k.kind == "enum":
        t = {"enum": list(k.choices)}
    elif k.kind == "name":
        t = {"type": "string", "pattern": "^[A-Za-z0-9_]{1,64}$"}
    else:
        t = {"type": "string"}
    desc = k.doc + (f" [{k.unit}]" if k.unit else "") + (f"; allowed: {k.allowed()}" if k.allowed() else "")
    t["description"] = desc
    if k.default is not None:
        t["default"] = k.default
    return t


@functools.lru_cache(maxsize=1)
def _raw_bounds() -> dict[str, dict[str, float]]:
    return {
        k["path"]: {n: k[n] for n in ("gt", "ge", "lt", "le") if k.get(n) is not None}
        for k in json.loads(_core.schema_json())
    }


def json_schema() -> dict[str, Any]:
    """A JSON Schema (draft 2020-12) of scenario files, generated from the core's schema, for
    editors that validate TOML against one (types, bounds, choices, descriptions; the core's
    cross-key rules are only described)."""
    props: dict[str, Any] = {}
    for table, keys in SCHEMA.items():
        props[table] = {
            "type": "object",
            "additionalProperties": False,
            "properties": {name: _json_type(k) for name, k in keys.items()},
        }
    props["spacecraft"]["properties"][CARRIER_FROM_KEY] = {
        "enum": list(CARRIER_FROM_CHOICES),
        "description": f"{_CARRIER_FROM_DOC}; allowed: {_carrier_from_allowed()}",
    }
    variants = []
    for kind in BODY_KINDS:
        kprops: dict[str, Any] = {}
        law: dict[str, Any] = {}
        required = []
        for name, k in BODY_SCHEMA.items():
            if kind not in k.kinds:
                continue
            if name.startswith("law."):
                law[name[4:]] = _json_type(k)
                continue
            kprops[name] = _json_type(k)
            if k.required:
                required.append(name)
        kprops["kind"] = {"const": kind}
        if law:
            kprops["law"] = {"type": "object", "additionalProperties": False, "properties": law}
            required.append("law")
        variants.append({"type": "object", "additionalProperties": False, "properties": kprops, "required": required})
    props["bodies"] = {"type": "array", "items": {"oneOf": variants}}
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "deploydyn scenario",
        "type": "object",
        "additionalProperties": False,
        "properties": props,
    }


def output_rows(t_end_s: float, output_step_s: float) -> int:
    """Number of output rows, t = 0, output_step_s, ..., t_end_s inclusive (the core's rule)."""
    return _core.output_rows(float(t_end_s), float(output_step_s))


# --------------------------------------------------------------------------------------------
# The paper scenario (defaults) from the core
# --------------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=1)
def _paper_json() -> str:
    return _core.paper_scenario_json()


def _paper_dict() -> dict[str, Any]:
    return json.loads(_paper_json())


# --------------------------------------------------------------------------------------------
# The carrier a scenario file leaves out (Python's rule: the core fills every key silently)
# --------------------------------------------------------------------------------------------
#: ``[spacecraft] from = "paper"``: the file chooses the paper's carrier for the keys it leaves
#: out. Not a key of the core's schema: it is removed before the scenario reaches the core.
CARRIER_FROM_KEY = "from"
CARRIER_FROM_CHOICES: tuple[str, ...] = ("paper",)
#: The carrier's keys whose silent default changes the physics (name and id only label outputs).
CARRIER_KEYS: tuple[str, ...] = ("mass_kg", "inertia_kgm2")
_LAST_SPACECRAFT_KEY = "spacecraft.id"
_CARRIER_FROM_RANGE = '"paper"'
_CARRIER_FROM_DOC = (
    "the carrier's mass_kg and inertia_kgm2 that [spacecraft] leaves out are the paper's, chosen on "
    "purpose: without it a scenario file that leaves them out runs with a warning naming the values"
)


def _carrier_from_allowed() -> str:
    return '"paper" (the paper\'s values for the [spacecraft] keys the file leaves out)'


def _take_carrier_choice(user: Any) -> tuple[Any, bool]:
    """``user`` without ``spacecraft.from`` (a shallow copy when it had one) and whether the
    file chose the paper's carrier with it; a bad value is a ConfigError."""
    if not isinstance(user, Mapping) or not isinstance(user.get("spacecraft"), Mapping):
        return user, False
    sc = user["spacecraft"]
    if CARRIER_FROM_KEY not in sc:
        return user, False
    v = sc[CARRIER_FROM_KEY]
    path = f"spacecraft.{CARRIER_FROM_KEY}"
    if not isinstance(v, str):
        raise ConfigError(path, v, f"is {_a_type(v)}, expected a string", _carrier_from_allowed())
    if v not in CARRIER_FROM_CHOICES:
        raise ConfigError(path, v, f"is not a known choice{_suggest(v.lower(), CARRIER_FROM_CHOICES)}", _carrier_from_allowed())
    out = dict(user)
    out["spacecraft"] = {k: x for k, x in sc.items() if k != CARRIER_FROM_KEY}
    return out, True


def _carrier_left_out(user: Any) -> tuple[str, ...]:
    """The :data:`CARRIER_KEYS` that the file's ``[spacecraft]`` (or its absence) leaves out."""
    sc = user.get("spacecraft") if isinstance(user, Mapping) else None
    given = sc if isinstance(sc, Mapping) else {}
    return tuple(k for k in CARRIER_KEYS if k not in given)


def carrier_warning(left_out: Sequence[str], resolved: Mapping[str, Any], *, table: bool = True) -> str | None:
    """The warning for carrier keys a scenario file left out (None for none), naming the values
    taken (the resolved scenario's: the paper's); ``table=False`` when it has no ``[spacecraft]``."""
    if not left_out:
        return None
    sc = resolved.get("spacecraft") or {}
    values = ", ".join(f"{k} = {_toml_value(sc.get(k))} {SCHEMA['spacecraft'][k].unit}".rstrip() for k in left_out)
    if not table:
        what = "spacecraft: the scenario file has no [spacecraft] table"
    else:
        what = f"spacecraft.{left_out[0]}: the scenario file's [spacecraft] leaves out " + " and ".join(left_out)
    return (
        f"{what}, so the paper's carrier values are used ({values}); give them in [spacecraft], "
        f'or write from = "paper" in [spacecraft] to choose the paper\'s carrier'
    )


# --------------------------------------------------------------------------------------------
# Resolution (names, types and defaults) and validation (the core)
# --------------------------------------------------------------------------------------------
def _resolve_table(table: str, given: Any, defaults: Mapping[str, Any]) -> dict[str, Any]:
    if not isinstance(given, Mapping):
        raise ConfigError(table, given, f"is {_a_type(given)}, expected a table", "a table of keys")
    keys = list(SCHEMA[table])
    for k in given:
        if not isinstance(k, str) or k not in keys:
            raise ConfigError(
                f"{table}.{k}", given[k], f"is not a known key{_suggest(str(k), keys)}", ", ".join(keys)
            )
    out: dict[str, Any] = {}
    for k, spec in SCHEMA[table].items():
        path = f"{table}.{k}"
        if k in given:
            out[k] = _check_value(path, given[k], spec)
        elif k in defaults:
            out[k] = copy.deepcopy(defaults[k])
        elif spec.default is not None:
            out[k] = copy.deepcopy(spec.default)
    return out


def _anchor(v: Any, spec: Key, base_dir: str | None) -> Any:
    """A file path made absolute: a relative one against ``base_dir`` (the folder of the file
    that names it), or against the current directory without one (where the core would read
    it), so that a result, a ledger or a ``best.toml`` names the same file from anywhere."""
    if spec.kind != "path" or not isinstance(v, str) or not v or os.path.isabs(v):
        return v
    return os.path.abspath(os.path.join(base_dir, v) if base_dir else v)


def _resolve_body(i: int, b: Any, base_dir: str | None) -> dict[str, Any]:
    where = f"bodies[{i}]"
    if not isinstance(b, Mapping):
        raise ConfigError(where, b, f"is {_a_type(b)}, expected a table", "a [[bodies]] table")
    name = b.get("name")
    if not isinstance(name, str):
        raise ConfigError(f"{where}.name", name, "is required: a name of letters, digits and _", BODY_SCHEMA["name"].allowed())
    prefix = f"bodies.{name}"
    kind = _check_value(f"{prefix}.kind", b.get("kind"), BODY_SCHEMA["kind"])
    allowed_keys = [k for k, spec in BODY_SCHEMA.items() if kind in spec.kinds and not k.startswith("law.")]
    law_keys = [k[4:] for k, spec in BODY_SCHEMA.items() if kind in spec.kinds and k.startswith("law.")]
    if law_keys:
        allowed_keys.append("law")
    out: dict[str, Any] = {}
    for k in b:
        if not isinstance(k, str) or k not in allowed_keys:
            raise ConfigError(
                f"{prefix}.{k}",
                b[k],
                f"is not a key of a {kind} body{_suggest(str(k), allowed_keys)}",
                ", ".join(allowed_keys),
            )
    for k in allowed_keys:
        if k == "law":
            continue
        spec = BODY_SCHEMA[k]
        path = f"{prefix}.{k}"
        if k in b:
            v = _check_value(path, b[k], spec)
            out[k] = _anchor(v, spec, base_dir)
        elif spec.default is not None:
            out[k] = copy.deepcopy(spec.default)
        elif spec.required:
            raise ConfigError(path, message=f"{path}: is required for a {kind} body; allowed: {spec.allowed()}")
    if law_keys:
        law = b.get("law")
        if law is None:
            raise ConfigError(f"{prefix}.law", message=f"{prefix}.law: is required for a {kind} body (a [bodies.law] table)")
        if not isinstance(law, Mapping):
            raise ConfigError(f"{prefix}.law", law, f"is {_a_type(law)}, expected a table", "a [bodies.law] table")
        lo: dict[str, Any] = {}
        for k in law:
            if not isinstance(k, str) or k not in law_keys:
                raise ConfigError(
                    f"{prefix}.law.{k}", law[k], f"is not a law key{_suggest(str(k), law_keys)}", ", ".join(law_keys)
                )
        for k in law_keys:
            spec = BODY_SCHEMA[f"law.{k}"]
            path = f"{prefix}.law.{k}"
            if k in law:
                v = _check_value(path, law[k], spec)
                lo[k] = _anchor(v, spec, base_dir)
            elif spec.default is not None:
                lo[k] = copy.deepcopy(spec.default)
        out["law"] = lo
    return {"name": name, "kind": kind, **{k: v for k, v in out.items() if k not in ("name", "kind")}}


def _resolve(user: Any, base_dir: str | None = None) -> tuple[dict[str, Any], list[str]]:
    """Names, types and defaults in Python; every rule in the core (once): the resolved dict and
    the core's warnings (``spacecraft.from`` is accepted and dropped: the core has no such key)."""
    user, _ = _take_carrier_choice(user)
    out = _resolve_only(user, base_dir)
    _check_encodable(out)
    warnings = _core.validate(json.dumps(out, allow_nan=False), DEFAULT_MAX_ROWS * 1000)
    return out, list(warnings)


def _check_encodable(out: Mapping[str, Any]) -> None:
    """Every string of the resolved scenario is valid Unicode: a lone surrogate (what Python makes
    of a file name that is not UTF-8, ``os.fsdecode``) is refused in one line naming the key (B21:
    the core's JSON parser said ``(as given) lone leading surrogate in hex escape at line 1 ...``)."""
    stack: list[tuple[str, Any]] = list(reversed(list(out.items())))  # popped in the scenario's order
    while stack:
        where, v = stack.pop()
        if isinstance(v, str):
            try:
                v.encode("utf-8")
            except UnicodeEncodeError as e:
                file = where.endswith("file")
                raise ConfigError(
                    where, v, f"holds the lone surrogate {v[e.start]!r} at character {e.start} "
                    f"({'a file name that is not UTF-8' if file else 'text that is not UTF-8'}), which cannot be encoded",
                    "a path whose name is valid Unicode (rename the file)" if file else "valid Unicode text",
                ) from None
        elif isinstance(v, Mapping):
            stack.extend(reversed([(f"{where}.{k}", x) for k, x in v.items()]))
        elif isinstance(v, list):
            items = []
            for i, x in enumerate(v):
                name = x.get("name") if where == "bodies" and isinstance(x, Mapping) else None
                ok = isinstance(name, str) and name.isascii() and keypath.try_parse(f"bodies.{name}") is not None
                items.append((f"bodies.{name}" if ok else f"{where}[{i}]", x))
            stack.extend(reversed(items))


def _resolve_only(user: Any, base_dir: str | None = None) -> dict[str, Any]:
    if not isinstance(user, Mapping):
        raise ConfigError("scenario", user, f"is {_a_type(user)}, expected a table", "a table of tables")
    paper = _paper_dict()
    tables = [*SCHEMA, "bodies"]
    for t in user:
        if not isinstance(t, str) or t not in tables:
            raise ConfigError(str(t), user[t], f"is not a known table{_suggest(str(t), tables)}", ", ".join(tables))
    out: dict[str, Any] = {}
    has_antenna = user.get("antenna") is not None
    for table in SCHEMA:
        given = user.get(table)
        if table == "antenna" and not has_antenna:
            out["antenna"] = None
            continue
        if table == "deployment" and not has_antenna and given is None:
            out["deployment"] = None
            continue
        out[table] = _resolve_table(table, {} if given is None else given, paper.get(table) or {})
    bodies = user.get("bodies")
    if bodies is not None:
        items = _as_list(bodies)
        if items is None or isinstance(bodies, (str, Mapping)):
            raise ConfigError("bodies", bodies, f"is {_a_type(bodies)}, expected an array of tables", "[[bodies]] tables")
        out["bodies"] = [_resolve_body(i, b, base_dir) for i, b in enumerate(items)]
    else:
        out["bodies"] = []
    return out


def _toml_value(v: Any) -> str:
    """One TOML value on one line (arrays inline, floats with repr precision)."""
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    import tomli_w

    return tomli_w.dumps({"v": v}).strip()[len("v = ") :]


def _toml_hint(text: str, err: Exception) -> str:
    """What a TOML error means in a scenario, when the parser's words do not say it: a sub-table of
    a body (``[bodies.law]``) written before any ``[[bodies]]`` entry it could belong to."""
    import re

    m = re.search(r"at line (\d+)", str(err))
    if not m or "Cannot overwrite a value" not in str(err):
        return ""
    lines = text.splitlines()
    n = int(m.group(1))
    line = lines[n - 1].strip() if 0 < n <= len(lines) else ""
    if not re.match(r"^\[\[\s*bodies\s*\]\]", line):
        return ""
    for k, earlier in enumerate(lines[: n - 1], start=1):
        sub = re.match(r"^\s*\[\s*bodies\s*\.\s*([A-Za-z0-9_]+)\s*\]", earlier)
        if re.match(r"^\s*\[\[\s*bodies\s*\]\]", earlier):
            return ""
        if sub:
            t = f"[bodies.{sub.group(1)}]"
            return (
                f": line {k} opens {t} before any [[bodies]] entry, so [[bodies]] on line {n} cannot follow; "
                f"a {t} table must follow the [[bodies]] entry it belongs to"
            )
    return ""


class Scenario:
    """A validated, fully resolved scenario (immutable: the changing methods return new ones)."""

    __slots__ = ("_d", "_warnings", "_carrier")

    def __init__(
        self, resolved: dict[str, Any], *, _validated: bool = False, _warnings: list[str] | None = None
    ) -> None:
        # The core checks a scenario once, when it is made; its warnings are kept with it.
        if _validated:
            self._d, self._warnings = resolved, _warnings
        else:
            self._d, self._warnings = _resolve(resolved)
        # Python's own warning: the carrier keys a scenario file left out ("" first: no table).
        self._carrier: tuple[str, ...] = ()

    @property
    def warnings(self) -> list[str]:
        """What is allowed but probably not meant: the carrier a scenario file leaves out
        (:attr:`input_warnings`), then the core's (a programme cut off by ``t_end_s``, one
        that never starts); each run repeats them in its summary."""
        if self._warnings is None:  # made from an already checked dict: ask the core once
            self._warnings = list(_core.validate(self.to_json(), DEFAULT_MAX_ROWS * 1000))
        return self.input_warnings + list(self._warnings)

    @property
    def input_warnings(self) -> list[str]:
        """The warnings about the input that only Python finds, not the core (which the run's
        summary repeats): a scenario file that leaves out the carrier's ``mass_kg`` or
        ``inertia_kgm2`` without ``[spacecraft] from = "paper"``."""
        table = not (self._carrier and self._carrier[0] == "")
        note = carrier_warning([k for k in self._carrier if k], self._d, table=table)
        return [note] if note else []

    def input_warnings_after(self, keys: Iterable[str]) -> list[str]:
        """:attr:`input_warnings` once ``keys`` are given elsewhere (varied by a sweep, free or
        dispersed in a design): a carrier key among them is chosen, not left out."""
        left = _carrier_after(self._carrier, dict.fromkeys(keys))
        table = not (left and left[0] == "")
        note = carrier_warning([k for k in left if k], self._d, table=table)
        return [note] if note else []

    def base_warnings(self, label: str, keys: Iterable[str]) -> list[str]:
        """The warnings of a sweep's or a design's base file ``label`` (``base = "label": ...``),
        which ``run_sweep`` and ``design`` print once on stderr when every input is checked:
        :meth:`input_warnings_after` the ``keys`` the sweep varies or the design frees or disperses."""
        return [f"base = {json.dumps(label)}: {w}" for w in self.input_warnings_after(keys)]

    def _with_carrier(self, left_out: Sequence[str]) -> Scenario:
        self._carrier = tuple(left_out)
        return self

    # -- constructors ----------------------------------------------------------------------
    @classmethod
    def paper(cls) -> Scenario:
        """The built-in paper scenario (its values come from the Rust core)."""
        return cls.from_dict(_paper_dict())

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], *, base_dir: str | None = None, file: bool = False) -> Scenario:
        """Validate ``d`` (missing keys and tables filled from the paper scenario, except
        ``antenna`` and ``deployment``: without them there is no ring). Relative file paths of
        ``[[bodies]]`` resolve against ``base_dir`` (the scenario file's folder).

        ``file=True`` (what :meth:`from_toml` does) treats ``d`` as a scenario file's tables: one
        that leaves out the carrier's ``mass_kg`` or ``inertia_kgm2`` warns (:attr:`warnings`,
        the run's ``summary["warnings"]``) unless ``d["spacecraft"]["from"] == "paper"``."""
        user, chosen = _take_carrier_choice(d)
        resolved, warnings = _resolve(user, base_dir)
        sc = cls(resolved, _validated=True, _warnings=warnings)
        if file and not chosen:
            left = _carrier_left_out(user)
            no_table = not isinstance(user.get("spacecraft"), Mapping)
            sc._with_carrier((("",) if no_table else ()) + left)
        return sc

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> Scenario:
        p = os.fspath(path)
        import stat

        try:
            if not stat.S_ISREG(os.stat(p).st_mode) and not os.path.isdir(p):
                raise ConfigError(p, message=f"{p}: is not a regular file; allowed: a scenario TOML file")
            with open(p, "rb") as fh:
                raw = fh.read(MAX_FILE_BYTES + 1)
            if len(raw) > MAX_FILE_BYTES:
                raise ConfigError(
                    p, message=f"{p}: is larger than {MAX_FILE_BYTES} bytes; allowed: a scenario file of at most 16 MiB"
                )
            data = tomllib.loads(raw.decode("utf-8"))
        except RecursionError:
            data = None
        except FileNotFoundError:
            raise ConfigError(p, message=f"{p}: scenario file not found; allowed: a path to a scenario TOML file") from None
        except IsADirectoryError:
            raise ConfigError(p, message=f"{p}: is a directory; allowed: a path to a scenario TOML file") from None
        except OSError as e:
            raise ConfigError(p, message=f"{p}: cannot read ({e.strerror or e}); allowed: a readable scenario TOML "
                              "file") from None
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
            hint = _toml_hint(raw.decode("utf-8", "replace"), e)
            raise ConfigError(p, message=f"{p}: invalid TOML ({e}){hint}; allowed: a scenario TOML file") from None
        if data is None or _nesting_depth(data, MAX_DEPTH) > MAX_DEPTH:
            raise ConfigError(
                p,
                message=f"{p}: nests tables or arrays deeper than {MAX_DEPTH} levels; allowed: at most "
                f"{MAX_DEPTH} levels (a scenario needs 4)",
            )
        return cls.from_dict(data, base_dir=os.path.dirname(os.path.abspath(p)), file=True)

    @classmethod
    def from_toml_str(cls, text: str) -> Scenario:
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise ConfigError("scenario", message=f"scenario: invalid TOML ({e}){_toml_hint(text, e)}") from None
        return cls.from_dict(data, file=True)

    # -- views -----------------------------------------------------------------------------
    @property
    def rigid(self) -> bool:
        """True when there is no carried body (fixed geometry)."""
        return self._d.get("antenna") is None and not self._d.get("bodies")

    def to_dict(self) -> dict[str, Any]:
        """The resolved scenario: every table and key (``antenna`` is None for a rigid body)."""
        return copy.deepcopy(self._d)

    def to_json(self) -> str:
        """The resolved scenario as JSON, the input of ``deploydyn._core``."""
        return json.dumps(self._d, allow_nan=False)

    def to_toml(self, *, comments: bool = True) -> str:
        """The resolved scenario as TOML (round-trips through :meth:`from_toml`)."""
        lines = ["# deploydyn scenario (SI units; the unit of each key is in its name)"]
        if self.rigid:
            lines.append("# no [antenna] table and no [[bodies]]: a rigid body with fixed geometry")

        def entry(k: str, v: Any, spec: Key | None) -> str:
            text = f"{k} = {_toml_value(v)}"
            if comments and spec is not None:
                note = spec.doc
                if spec.unit:
                    note = f"[{spec.unit}] {note}"
                if spec.kind == "enum":
                    note += " (" + " | ".join(f'"{c}"' for c in spec.choices) + ")"
                text = f"{text:<40} # {note}"
            return text

        for table, body in self._d.items():
            if body is None or table == "bodies":
                continue
            lines.append("")
            lines.append(f"[{table}]")
            for k, v in body.items():
                lines.append(entry(k, v, SCHEMA.get(table, {}).get(k)))
        for b in self._d.get("bodies") or []:
            lines.append("")
            lines.append("[[bodies]]")
            for k, v in b.items():
                if k != "law":
                    lines.append(entry(k, v, BODY_SCHEMA.get(k)))
            if "law" in b:
                lines.append("[bodies.law]")
                for k, v in b["law"].items():
                    lines.append(entry(k, v, BODY_SCHEMA.get(f"law.{k}")))
        return "\n".join(lines) + "\n"

    def get(self, path: str) -> Any:
        """Value at a dotted path, e.g. ``sc.get("simulation.method")``."""
        return copy.deepcopy(keypath.get(self._d, path))

    def __getitem__(self, table: str) -> Any:
        return copy.deepcopy(self._d[table])

    # -- changes ---------------------------------------------------------------------------
    def with_changes(
        self, changes: Mapping[str, Any] | None = None, /, *, base_dir: str | os.PathLike[str] | None = None, **kw: Any
    ) -> Scenario:
        """A new scenario with dotted-path overrides, validated like any other input::

            sc.with_changes({"simulation.method": "dop853",
                             "initial.rate_rel_orbital_rad_s[1]": 0.01})

        A whole table can be replaced (``{"antenna": None}`` makes a rigid body). A relative
        table path among the changes (``bodies.X.file``, ``bodies.X.law.file``) resolves
        against ``base_dir`` (the CLI passes the scenario file's folder), or the current
        directory without it; the scenario's own paths are absolute already.
        """
        d = copy.deepcopy(self._d)
        items = dict(changes or {})
        items.update(kw)
        for path, value in items.items():
            try:
                keypath.assign(d, path, value)
            except ConfigError as e:
                hint = _shorthand_hint(d, path)
                if hint is None:
                    raise
                raise ConfigError(e.key, message=hint) from None
        if "antenna" in items and items["antenna"] is None and "deployment" not in items:
            d["deployment"] = None  # the ring's timing goes with the ring
        out = Scenario.from_dict(d, base_dir=None if base_dir is None else os.fspath(base_dir))
        return out._with_carrier(_carrier_after(self._carrier, items))

    def check_limits(self, max_rows: int = DEFAULT_MAX_ROWS) -> None:
        """Refuse runaway runs: too many output rows or RK4 steps (raises ConfigError).

        The RK4 step limit and every other rule were checked when the scenario was made; only a
        row limit below the one it was checked with needs the core again (for its message)."""
        max_rows = check_max_rows(max_rows)
        if self.n_rows > max_rows:
            _core.validate(self.to_json(), max_rows)

    @property
    def n_rows(self) -> int:
        sim = self._d["simulation"]
        return output_rows(sim["t_end_s"], sim["output_step_s"])

    # -- dunder ----------------------------------------------------------------------------
    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Scenario):
            return NotImplemented
        return self._d == other._d

    def __hash__(self) -> int:
        return hash(self.to_json())

    def _bodies_text(self) -> str:
        names = (["antenna (ring)"] if self._d.get("antenna") is not None else []) + [
            f"{b['name']} ({b['kind']})" for b in self._d.get("bodies") or []
        ]
        return ", ".join(names) if names else "rigid body"

    def __repr__(self) -> str:
        sim = self._d["simulation"]
        return f"Scenario({self._bodies_text()}, method={sim['method']!r}, t_end_s={sim['t_end_s']!r})"

    def _repr_html_(self) -> str:
        import html

        sim, sc = self._d["simulation"], self._d["spacecraft"]
        rows = [
            ("spacecraft", f"{sc['name']}: {sc['mass_kg']} kg, J = {sc['inertia_kgm2']} kg m²"),
            ("bodies", self._bodies_text()),
            ("method", f"{sim['method']} (step {sim['step_s']} s, rtol {sim['rtol']})"),
            ("t_end / output step [s]", f"{sim['t_end_s']} / {sim['output_step_s']}"),
            ("torque", f"constant {self._d['torque']['constant_body_nm']} N m, gravity gradient {self._d['torque']['gravity_gradient']}"),
        ]
        body = "".join(f"<tr><th style='text-align:left'>{html.escape(k)}</th><td>{html.escape(str(v))}</td></tr>" for k, v in rows)
        return f"<table><caption>deploydyn Scenario</caption>{body}</table>"

    def __getstate__(self) -> dict[str, Any]:
        # a copy: pickling must not hand out the internal (immutable) dict
        return {"d": copy.deepcopy(self._d), "carrier": list(self._carrier)}

    def __setstate__(self, state: Any) -> None:
        """Unpickle: the state is validated as the constructor validates a dict (B21: any state
        was taken, and the run failed later with ``(as given) missing field ...``). A table
        body's file must be readable where it is unpickled, as for running it."""
        d = state.get("d") if isinstance(state, Mapping) else None
        carrier = state.get("carrier", ()) if isinstance(state, Mapping) else None
        if (not isinstance(d, Mapping) or not isinstance(carrier, (list, tuple))
                or not all(k == "" or k in CARRIER_KEYS for k in carrier)):
            raise ConfigError(
                "scenario", state, "is not the state of a pickled Scenario",
                "{'d': a scenario table, 'carrier': [spacecraft] keys left out}, as Scenario.__getstate__ gives it",
            )
        self._d, self._warnings = _resolve(dict(d))
        self._carrier = tuple(carrier)

    def __copy__(self) -> Scenario:  # immutable: a copy is the scenario itself (not validated again)
        return self

    def __deepcopy__(self, memo: dict[int, Any]) -> Scenario:
        return self


def _shorthand_hint(d: Mapping[str, Any], path: Any) -> str | None:
    """The message for a ``bodies.antenna.…`` change of a scenario whose ring is the ``[antenna]``
    shorthand (B21: it said ``bodies: [] is not a table``): the shorthand's keys are
    ``antenna.*`` and ``deployment.*``; None when that is not the case."""
    kp = keypath.try_parse(str(path))
    if kp is None or len(kp.segments) < 2 or [s.name for s in kp.segments[:2]] != ["bodies", "antenna"]:
        return None
    if d.get("antenna") is None or any(b.get("name") == "antenna" for b in d.get("bodies") or [] if isinstance(b, Mapping)):
        return None
    rest = [s.name for s in kp.segments[2:]]
    same = None
    if len(rest) == 2 and rest[0] == "law" and rest[1] in SCHEMA["deployment"]:
        same = f"deployment.{rest[1]}"
    elif len(rest) == 1 and rest[0] in SCHEMA["antenna"]:
        same = f"antenna.{rest[0]}"
    keys = "the shorthand's keys are antenna.* for the ring and deployment.* for its programme"
    return (f"{kp.text}: the scenario's ring is the [antenna] shorthand, not a [[bodies]] entry named 'antenna'; "
            f"allowed: {f'{same} ({keys})' if same else keys}")


def _carrier_after(left_out: tuple[str, ...], changes: Mapping[str, Any]) -> tuple[str, ...]:
    """The carrier keys still left out after ``with_changes(changes)``: a change of a key (or of
    the whole ``spacecraft`` table, or ``spacecraft.from = "paper"``) is a choice of it."""
    if not left_out:
        return ()
    paths = {str(p).replace(" ", "") for p in changes}
    if "spacecraft" in paths or f"spacecraft.{CARRIER_FROM_KEY}" in paths:
        return ()
    keep = tuple(k for k in left_out if k and f"spacecraft.{k}" not in paths)
    return (("",) if "" in left_out else ()) + keep if keep else ()


def scenario_bodies(sc: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The carried bodies of a resolved scenario dict (name, kind and keys), the ``[antenna]`` +
    ``[deployment]`` shorthand included as what the core makes of it: the ring body named
    ``antenna`` (its columns are ``antenna_*``)."""
    bodies = [dict(b) for b in (sc.get("bodies") or []) if isinstance(b, Mapping)]
    ant = sc.get("antenna")
    if isinstance(ant, Mapping) and not any(b.get("name") == "antenna" for b in bodies):
        bodies.insert(0, {"name": "antenna", "kind": "ring", **ant})
    return bodies


def deployment_words(sc: Mapping[str, Any]) -> str:
    """What the run carries, for titles and file comments: "while the ring antenna antenna
    deploys", "while 3 bodies deploy: panel_px (hinged panel), …", or "with no carried body
    (fixed geometry)". Kind titles come from the core (``_core.KIND_TITLES``)."""
    bodies = scenario_bodies(sc)
    if not bodies:
        return "with no carried body (fixed geometry)"
    named = [(str(b.get("name")), _core.KIND_TITLES.get(str(b.get("kind")), str(b.get("kind")))) for b in bodies]
    if len(named) == 1:
        return f"while the {named[0][1]} {named[0][0]} deploys"
    text = f"while {len(named)} bodies deploy: " + ", ".join(f"{n} ({t})" for n, t in named)
    return text if len(text) <= 160 else text[:157] + "..."


def deployment_title(bodies: Sequence[Mapping[str, Any]]) -> str | None:
    """What one carried body is called in titles (its kind's title from the core), or None for
    none or several."""
    if len(bodies) != 1:
        return None
    return _core.KIND_TITLES.get(str(bodies[0].get("kind")))


# --------------------------------------------------------------------------------------------
# What a run depends on besides the scenario: its table files (resume checks, result copies)
# --------------------------------------------------------------------------------------------
def table_files(sc: Scenario | Mapping[str, Any]) -> list[tuple[str, str]]:
    """``(key path, file)`` of every table file a scenario reads: a table body's
    ``bodies.NAME.file`` and a table law's ``bodies.NAME.law.file``, in body order."""
    d = sc.to_dict() if isinstance(sc, Scenario) else sc
    out: list[tuple[str, str]] = []
    for b in d.get("bodies") or []:
        if not isinstance(b, Mapping):
            continue
        name = b.get("name")
        if isinstance(b.get("file"), str) and b["file"]:
            out.append((f"bodies.{name}.file", b["file"]))
        law = b.get("law")
        if isinstance(law, Mapping) and isinstance(law.get("file"), str) and law["file"]:
            out.append((f"bodies.{name}.law.file", law["file"]))
    return out


def file_sha256(path: str | os.PathLike[str], key: str = "file") -> str:
    """SHA-256 of a table file's content (ConfigError naming ``key`` and the file when it is
    not a regular file or cannot be read)."""
    import hashlib
    import stat

    p = os.fspath(path)
    h = hashlib.sha256()
    try:
        with open(p, "rb") as fh:
            if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
                raise ConfigError(key, message=f"{key}: {p} is not a regular file; allowed: a CSV file")
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    except OSError as e:
        raise ConfigError(key, message=f"{key}: {p} cannot be read ({e.strerror or e}); allowed: a readable CSV file") from None
    return h.hexdigest()


def input_fingerprint(
    scenarios: Sequence[Scenario | Mapping[str, Any]], files: Sequence[tuple[str, str]] = ()
) -> dict[str, Any]:
    """What runs of these scenarios depend on, as recorded by a resumable command (sweep,
    design): ``{"scenario": sha256 of the resolved scenarios, "files": {file: sha256 of its
    content}}`` for every table file they read (and the extra ``files``, ``(key, path)``, e.g.
    a sweep's varied table paths). Relative paths count from the current directory, where the
    core reads them. Compare two with :func:`fingerprint_change`."""
    import hashlib

    dicts = [s.to_dict() if isinstance(s, Scenario) else s for s in scenarios]
    text = json.dumps(dicts, sort_keys=True, allow_nan=False, default=str)
    found: dict[str, str] = {}
    for key, f in [*(kf for d in dicts for kf in table_files(d)), *files]:
        path = os.path.abspath(f)
        if path not in found:
            found[path] = file_sha256(path, key)
    return {"scenario": hashlib.sha256(text.encode("utf-8")).hexdigest(), "files": found}


def fingerprint_change(old: Any, new: Mapping[str, Any]) -> str | None:
    """What differs between a recorded :func:`input_fingerprint` and the current one, in words
    ("the table file /x/t.csv changed", "the scenario changed"), or None when they agree. A
    record that is not a fingerprint counts as a change."""
    if not isinstance(old, Mapping) or not isinstance(old.get("files"), Mapping):
        return "the record of the inputs is missing or damaged"
    if old.get("scenario") != new["scenario"]:
        return "the resolved base scenario changed"
    for f, h in new["files"].items():
        if f not in old["files"]:
            return f"the table file {f} is new"
        if old["files"][f] != h:
            return f"the content of the table file {f} changed"
    gone = sorted(set(old["files"]) - set(new["files"]))
    if gone:
        return f"the table file {gone[0]} is no longer read"
    return None
