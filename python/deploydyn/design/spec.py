"""Design files: parsing and validation of a ``deploydyn design`` TOML (docs/design.md).

    base = "panels_then_ring.toml"              # or "paper"; relative to this file
    [set]                                       # optional fixed changes to the base
    "simulation.method" = "dop853"
    [free]                                      # the design variables (key paths)
    "bodies.antenna.law.start_s" = { bounds = [0.0, 120.0] }
    "bodies.antenna.law.knots"   = { bounds = [0.2, 5.0], n = 4 }
    "bodies.antenna.law.shape"   = { choices = ["septic", "spline"] }
    [objective]
    minimize = "final_attitude_error_deg"       # a metric, { expr = "..." } or a list (Pareto)
    target_krylov_deg = [0.0, 0.0, 0.0]         # -> output.target_krylov_deg
    window_s = 100.0                            # -> output.target_window_s (max_attitude_error_deg)
    at = "t_end"                                # -> output.target_at
    [constraints]
    "max_omega_rad_s" = { max = 0.05 }
    [robust]                                    # optional
    n = 50
    statistic = "p95"
    seed = 1
    [robust.vary]
    "initial.rate_rel_orbital_rad_s[0]" = { normal = [0.0, 0.005] }
    [optimizer]
    method = "cmaes"                            # cmaes | de | nelder-mead | nsga2
    budget = 2000
    seed = 1

:class:`DesignSpec` is the parsed file. Categorical keys (``choices``) are not given to the
optimiser: every combination of choices is a :class:`Combo` with its own continuous box, and
the budget is shared between the combinations (:meth:`DesignSpec.combos`). A law key that a
combination's shape does not take (``knots`` of a septic law, ``ramp_s`` of a spline law) is
dropped from that combination's box and from its scenario.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import re
import tomllib
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import keypath
from .._util import a_type, is_number, nesting_depth, short_repr, suggest
from ..config import BODY_SCHEMA, SCHEMA, Scenario
from ..sweeps.spec import MAX_DEPTH, _normal_args, _read_capped, _uniform_args
from .expr import Expr, parse_expr
from ..errors import ConfigError

__all__ = ["METHODS", "STATISTICS", "Combo", "Constraint", "DesignSpec", "Free", "Robust", "Term"]

METHODS = ("cmaes", "de", "nelder-mead", "nsga2")
STATISTICS = ("mean", "max", "p95", "p99")
MAX_BUDGET = 10_000_000
MAX_COMBOS = 64
MAX_ROBUST_N = 100_000
_TOP = ("base", "set", "free", "objective", "constraints", "robust", "optimizer")
_OBJ_KEYS = ("minimize", "target_krylov_deg", "at", "window_s")
_ROBUST_KEYS = ("n", "statistic", "seed", "vary")
_OPT_KEYS = ("method", "budget", "seed", "popsize", "sigma0")
#: The law keys each programme shape takes (besides ``shape`` and ``start_s``).
SHAPE_KEYS = {
    "septic": ("duration_s", "ramp_s"),
    "cycloidal": ("duration_s", "ramp_s"),
    "spline": ("duration_s", "knots"),
    "table": ("file",),
}
_LAW_OPTIONAL = ("duration_s", "ramp_s", "knots", "file")


def _check_depth(data: Any, where: str) -> None:
    """The nesting guard of scenario and sweep files (:func:`deploydyn._util.nesting_depth`,
    :data:`MAX_DEPTH` levels), for a design file or dict (None: the TOML parser gave up)."""
    if data is None or nesting_depth(data, MAX_DEPTH) > MAX_DEPTH:
        raise ConfigError(
            where,
            message=f"{where}: nests tables or arrays deeper than {MAX_DEPTH} levels; "
            f"allowed: at most {MAX_DEPTH} levels (a design file needs 4)",
        )


def _bad(key: str, value: Any, problem: str, allowed: str = "") -> ConfigError:
    return ConfigError(key, value, problem, allowed)


def _q(key: str) -> str:
    return json.dumps(key)


# --------------------------------------------------------------------------------------------
# Parts of a design file
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Free:
    """One free key: ``kind`` "real" (bounds), "vector" (bounds, n entries) or "choice"."""

    key: str
    kind: str
    lo: float = 0.0
    hi: float = 0.0
    n: int = 1
    choices: tuple[Any, ...] = ()

    def describe(self) -> str:
        if self.kind == "choice":
            return "choices " + ", ".join(json.dumps(c) for c in self.choices)
        rng = f"[{self.lo:g}, {self.hi:g}]"
        return rng if self.kind == "real" else f"{self.n} entries, each in {rng}"


@dataclass(frozen=True)
class Term:
    """An objective or constrained quantity: an expression over metrics and scenario keys."""

    text: str
    expr: Expr
    metrics: tuple[str, ...]
    keys: tuple[str, ...]


@dataclass(frozen=True)
class Constraint:
    term: Term
    max: float | None = None
    min: float | None = None

    def describe(self) -> str:
        bits = []
        if self.min is not None:
            bits.append(f">= {self.min:g}")
        if self.max is not None:
            bits.append(f"<= {self.max:g}")
        return f"{self.term.text} " + " and ".join(bits)

    def violation(self, v: float) -> float:
        """0 when satisfied, else the excess relative to the limit (or absolute for a limit 0)."""
        if not math.isfinite(v):
            return math.inf
        out = 0.0
        if self.max is not None and v > self.max:
            out += (v - self.max) / (abs(self.max) if self.max != 0 else 1.0)
        if self.min is not None and v < self.min:
            out += (self.min - v) / (abs(self.min) if self.min != 0 else 1.0)
        return out


@dataclass(frozen=True)
class Dispersion:
    key: str
    dist: str  # uniform | normal | values
    args: tuple[Any, ...]


@dataclass(frozen=True)
class Robust:
    n: int
    statistic: str
    seed: int
    vary: tuple[Dispersion, ...]

    def draws(self) -> list[dict[str, Any]]:
        """The n dispersions, the same for every candidate (common random numbers). Each key
        draws from its own Generator seeded with ``SeedSequence(seed, spawn_key=(crc32(key),))``
        as in sweeps."""
        cols: list[list[Any]] = []
        for d in self.vary:
            rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(zlib.crc32(d.key.encode()),)))
            if d.dist == "uniform":
                cols.append([float(x) for x in rng.uniform(d.args[0], d.args[1], self.n)])
            elif d.dist == "normal":
                cols.append([float(x) for x in rng.normal(d.args[0], d.args[1], self.n)])
            else:
                cols.append([d.args[int(i)] for i in rng.integers(0, len(d.args), self.n)])
        return [{d.key: cols[j][i] for j, d in enumerate(self.vary)} for i in range(self.n)]

    def reduce(self, values: Sequence[float]) -> float:
        a = np.asarray(values, dtype=float)
        if a.size == 0 or not np.all(np.isfinite(a)):
            return math.nan
        if self.statistic == "mean":
            return float(a.mean())
        if self.statistic == "max":
            return float(a.max())
        return float(np.percentile(a, 95.0 if self.statistic == "p95" else 99.0))


@dataclass(frozen=True)
class Dim:
    """One continuous coordinate of a combination's box: ``key`` (and ``index`` for a vector)."""

    key: str
    index: int | None
    lo: float
    hi: float


@dataclass(frozen=True)
class Combo:
    """One combination of the categorical choices, with its base and its continuous box."""

    index: int
    choices: dict[str, Any]
    base: dict[str, Any]  # the resolved base with the choices applied and the law tables fixed
    dims: tuple[Dim, ...]
    free: tuple[Free, ...]  # the continuous free keys active in this combination

    def label(self) -> str:
        return ", ".join(f"{k} = {json.dumps(v)}" for k, v in self.choices.items()) or "(no choices)"

    def values(self, u: Sequence[float]) -> dict[str, Any]:
        """{free key: value} for a point ``u`` of the unit box (clipped into it)."""
        out: dict[str, Any] = dict(self.choices)
        j = 0
        for f in self.free:
            vals = []
            for _ in range(f.n):
                x = min(max(float(u[j]), 0.0), 1.0)
                vals.append(f.lo + x * (f.hi - f.lo))
                j += 1
            out[f.key] = vals if f.kind == "vector" else vals[0]
        return out

    def unit(self, values: Mapping[str, Any]) -> list[float]:
        """The unit-box point of ``values`` (the inverse of :meth:`values`), clipped into the box."""
        u: list[float] = []
        for f in self.free:
            v = values.get(f.key)
            vs = v if isinstance(v, list) else [v] * f.n
            for x in vs[: f.n] + [None] * (f.n - len(vs)):
                if not is_number(x):
                    u.append(0.5)
                else:
                    u.append(min(max((float(x) - f.lo) / (f.hi - f.lo), 0.0), 1.0))  # type: ignore[arg-type]
        return u

    def scenario_dict(self, values: Mapping[str, Any]) -> dict[str, Any]:
        d = json.loads(self._base_json)
        for k, v in values.items():
            if k not in self.choices:
                keypath.assign(d, k, v)
        return d

    @property
    def _base_json(self) -> str:
        return self.__dict__.setdefault("_bj", json.dumps(self.base))


def _law_of(key: str) -> tuple[str, str] | None:
    """``("bodies.antenna.law", "knots")`` for a law key of a body, else None."""
    kp = keypath.parse(key)
    names = kp.names
    if len(names) == 4 and names[0] == "bodies" and names[2] == "law":
        return f"bodies.{keypath.Segment(names[1])}.law", names[3]
    return None


def _fix_law(law: dict[str, Any]) -> None:
    """Drop the keys the law's shape does not take (after a change of shape)."""
    takes = SHAPE_KEYS.get(law.get("shape", "septic"), ())
    for k in _LAW_OPTIONAL:
        if k not in takes:
            law.pop(k, None)


# --------------------------------------------------------------------------------------------
# The design file
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class DesignSpec:
    path: str | None
    text: str
    sha256: str
    base: Scenario  # with [set] and the objective's target applied
    base_label: str
    free: tuple[Free, ...]
    objectives: tuple[Term, ...]
    constraints: tuple[Constraint, ...]
    robust: Robust | None
    method: str
    budget: int
    seed: int
    popsize: int | None
    sigma0: float
    target_krylov_deg: tuple[float, float, float] | None = None
    at: str = "t_end"
    _combos: list[Combo] = field(default_factory=list, repr=False)

    # -- constructors ----------------------------------------------------------------------
    @classmethod
    def from_file(cls, path: str | os.PathLike[str]) -> DesignSpec:
        p = os.fspath(path)
        # a regular file of at most 16 MiB, read as sweep files are (a FIFO or a device is
        # refused at once, a larger file is refused rather than cut)
        raw = _read_capped(p, "design file")
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as e:
            raise ConfigError(p, message=f"{p}: is not UTF-8 text ({e}); allowed: a UTF-8 TOML design file") from None
        return cls.from_toml_str(text, base_dir=os.path.dirname(os.path.abspath(p)), path=p)

    @classmethod
    def from_toml_str(cls, text: str, *, base_dir: str | os.PathLike[str] = ".", path: str | None = None) -> DesignSpec:
        where = path or "design"
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise ConfigError(where, message=f"{where}: invalid TOML ({e}); allowed: a TOML design file") from None
        except RecursionError:  # nested far beyond MAX_DEPTH
            data = None
        _check_depth(data, where)
        assert data is not None
        sha = hashlib.sha256(text.encode("utf-8")).hexdigest()
        return _parse(data, text=text, sha=sha, base_dir=os.fspath(base_dir), path=path)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, base_dir: str | os.PathLike[str] = ".") -> DesignSpec:
        _check_depth(data, "design")
        text = json.dumps(data, sort_keys=True, default=str)
        sha = hashlib.sha256(text.encode("utf-8")).hexdigest()
        return _parse(data, text=text, sha=sha, base_dir=os.fspath(base_dir), path=None)

    # -- views -----------------------------------------------------------------------------
    @property
    def pareto(self) -> bool:
        return len(self.objectives) > 1

    def combos(self) -> list[Combo]:
        """Every combination of the choices (file order, the last key fastest), validated."""
        return self._combos

    def describe(self) -> list[str]:
        lines = [f"  base: {self.base_label}"]
        width = max([len(f.key) for f in self.free] + [10])
        lines += [f"  free {f.key:<{width}}  {f.describe()}" for f in self.free]
        for t in self.objectives:
            lines.append(f"  minimize {t.text}")
        if self.target_krylov_deg is not None:
            lines.append(f"  target Krylov angles {list(self.target_krylov_deg)} deg at {self.at}")
        for c in self.constraints:
            lines.append(f"  subject to {c.describe()}")
        if self.robust is not None:
            lines.append(
                f"  robust: {self.robust.statistic} over {self.robust.n} dispersions of "
                + ", ".join(d.key for d in self.robust.vary)
            )
        n = len(self._combos)
        lines.append(
            f"  optimizer {self.method}, budget {self.budget} candidates, seed {self.seed}"
            + (f", {n} combinations of choices" if n > 1 else "")
        )
        return lines


# --------------------------------------------------------------------------------------------
# Parsing
# --------------------------------------------------------------------------------------------
def _base(value: Any, base_dir: str) -> tuple[Scenario, str]:
    if value is None or value == "paper":
        return Scenario.paper(), "paper"
    if not isinstance(value, str) or not value.strip():
        raise _bad("base", value, f"is {a_type(value)}, expected a string", '"paper" or a scenario TOML path')
    p = value if os.path.isabs(value) else os.path.join(base_dir, value)
    try:
        return Scenario.from_toml(p), value
    except ConfigError as e:
        raise ConfigError("base", message=f"base = {_q(value)}: {e.message}") from None


def _schema_key(path: str) -> Any:
    kp = keypath.parse(path).unindexed()
    names = kp.names
    if names and names[0] == "bodies" and len(names) >= 3:
        return BODY_SCHEMA.get(".".join(names[2:]))
    if len(names) == 2:
        return SCHEMA.get(names[0], {}).get(names[1])
    return None


def _known_key(base_d: Mapping[str, Any], key: str) -> bool:
    """A leaf of the base, or a law key of one of its bodies (``knots`` of a septic law)."""
    kp = keypath.parse(key)
    plain = str(kp.unindexed())
    if plain in set(keypath.leaf_paths(base_d)):
        return True
    law = _law_of(key)
    if law is not None and f"law.{law[1]}" in BODY_SCHEMA:
        try:
            keypath.get(base_d, law[0])
            return True
        except (KeyError, ConfigError):
            return False
    return False


def _parse_free(raw_key: Any, spec: Any, base_d: Mapping[str, Any], known: list[str]) -> Free:
    where = f"free.{_q(str(raw_key))}"
    kp = keypath.try_parse(raw_key) if isinstance(raw_key, str) else None
    if kp is None or len(kp.segments) < 2:
        raise _bad(where, raw_key, "is not a key path", "table.key, table.key[i] or bodies.NAME.law.key")
    key = str(kp)
    if not _known_key(base_d, key):
        raise _bad(where, raw_key, f"is not a key of the base scenario{suggest(str(kp.unindexed()), known)}",
                   "a key of the base scenario, e.g. bodies.antenna.law.duration_s")
    allowed = "{ bounds = [lo, hi] }, { bounds = [lo, hi], n = N } (a vector key) or { choices = [...] }"
    if not isinstance(spec, Mapping):
        raise _bad(where, spec, f"is {a_type(spec)}, expected a table", allowed)
    for k in spec:
        if k not in ("bounds", "n", "choices"):
            raise _bad(f"{where}.{k}", spec[k], f"is not a free-key option{suggest(str(k), ['bounds', 'n', 'choices'])}", allowed)
    sk = _schema_key(key)
    if "choices" in spec:
        if "bounds" in spec or "n" in spec:
            raise _bad(where, dict(spec), "gives choices together with bounds or n", allowed)
        ch = spec["choices"]
        if not isinstance(ch, list) or not ch:
            raise _bad(f"{where}.choices", ch, "is not a non-empty array", "an array of values")
        for i, c in enumerate(ch):
            if sk is not None and sk.kind == "enum" and c not in sk.choices:
                raise _bad(f"{where}.choices[{i}]", c, f"is not a value of {key}{suggest(str(c), sk.choices)}",
                           " | ".join(json.dumps(x) for x in sk.choices))
            if not (isinstance(c, str) or is_number(c)):
                raise _bad(f"{where}.choices[{i}]", c, f"is {a_type(c)}", "strings or numbers")
        if len(set(map(json.dumps, ch))) != len(ch):
            raise _bad(f"{where}.choices", ch, "repeats a value", "distinct values")
        return Free(key, "choice", choices=tuple(ch))
    b = spec.get("bounds")
    if b is None:
        raise _bad(where, dict(spec), "has neither bounds nor choices", allowed)
    if not isinstance(b, list) or len(b) != 2 or not all(is_number(x) for x in b):
        raise _bad(f"{where}.bounds", b, "is not [lo, hi]", "an array of 2 finite numbers")
    try:
        lo, hi = float(b[0]), float(b[1])
    except OverflowError:  # a 400-digit integer: beyond any double
        raise _bad(f"{where}.bounds", short_repr(b, 60), "has a bound beyond the range of a double (1.8e308)",
                   "[lo, hi] with finite lo < hi") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise _bad(f"{where}.bounds", b, "needs finite lo < hi", "[lo, hi] with lo < hi")
    is_vec = sk is not None and sk.kind == "float_list" and not kp.segments[-1].index
    if "n" in spec:
        n = spec["n"]
        if not is_vec:
            raise _bad(f"{where}.n", n, "is only for a vector key (e.g. bodies.NAME.law.knots)", "leave it out")
        if not isinstance(n, int) or isinstance(n, bool) or not 1 <= n <= 64:
            raise _bad(f"{where}.n", n, "is not an integer in 1..64", "the number of free entries")
        return Free(key, "vector", lo, hi, n)
    if is_vec:
        raise _bad(where, dict(spec), "is a vector key: give n, the number of entries", "{ bounds = [lo, hi], n = N }")
    if sk is not None and sk.kind not in ("float", "vec3", "vec2", "inertia", "float_list"):
        what = {"bool": "a boolean", "enum": "a choice", "epoch": "an epoch", "name": "a name", "path": "a path",
                "str": "a string"}.get(sk.kind, f"a {sk.kind}")
        raise _bad(where, raw_key, f"is {what} key, which cannot have bounds", "choices = [...] for it")
    if sk is not None and sk.kind in ("vec3", "vec2") and not kp.segments[-1].index:
        raise _bad(where, raw_key, "is a vector: free one component at a time", f'an index, e.g. "{key}[0]"')
    return Free(key, "real", lo, hi)


def _term(
    text: Any, where: str, scenario_keys: set[str], free_keys: set[str], base_d: Mapping[str, Any] | None = None
) -> Term:
    e = parse_expr(text, where)
    metrics, keys = [], []
    for name in e.names():
        plain = re.sub(r"\[\d+\]", "", name)
        if plain in scenario_keys or name in free_keys or plain in free_keys or _law_of_safe(name) in free_keys:
            if base_d is not None and plain in scenario_keys and name != plain:
                try:
                    keypath.get(base_d, name)
                except (KeyError, IndexError, TypeError, ConfigError):
                    value = keypath.get(base_d, plain)
                    n = len(value) if isinstance(value, (list, tuple)) else 0
                    raise _bad(where, name, f"indexes past the end of {plain} ({n} entries)",
                               f"{plain}[0] .. {plain}[{max(n - 1, 0)}]") from None
            keys.append(name)
        else:
            metrics.append(name)
    return Term(text if isinstance(text, str) else str(text), e, tuple(metrics), tuple(keys))


def _law_of_safe(name: str) -> str | None:
    try:
        law = _law_of(name)
    except ConfigError:
        return None
    return None if law is None else f"{law[0]}.{law[1]}"


def _int(where: str, v: Any, lo: int, hi: int) -> int:
    if not isinstance(v, int) or isinstance(v, bool) or not lo <= v <= hi:
        raise _bad(where, v, f"is not an integer in {lo}..{hi}", f"an integer from {lo} to {hi}")
    return int(v)


def _parse(data: Mapping[str, Any], *, text: str, sha: str, base_dir: str, path: str | None) -> DesignSpec:
    for k in data:
        if k not in _TOP:
            raise _bad(str(k), data[k], f"is not a design-file key{suggest(str(k), _TOP)}", ", ".join(_TOP))
    base, label = _base(data.get("base"), base_dir)
    sets = data.get("set", {})
    if not isinstance(sets, Mapping):
        raise _bad("set", sets, f"is {a_type(sets)}, expected a table", '"key.path" = value entries')
    if sets:
        try:
            base = base.with_changes(dict(sets), base_dir=base_dir)  # table paths: against this file
        except ConfigError as e:
            raise ConfigError(e.key, message=f"[set]: {e.message}") from None

    obj = data.get("objective")
    if not isinstance(obj, Mapping):
        raise _bad("objective", obj, "is missing" if obj is None else f"is {a_type(obj)}", "[objective] with minimize = ...")
    for k in obj:
        if k not in _OBJ_KEYS:
            raise _bad(f"objective.{k}", obj[k], f"is not an objective key{suggest(str(k), _OBJ_KEYS)}", ", ".join(_OBJ_KEYS))
    target = obj.get("target_krylov_deg")
    at = obj.get("at", "t_end")
    if at not in ("t_end", "deployment_end"):
        raise _bad("objective.at", at, "is not a time of the attitude error", '"t_end" | "deployment_end"')
    if target is not None:
        if not isinstance(target, list) or len(target) != 3 or not all(is_number(x) and math.isfinite(float(x)) for x in target):
            raise _bad("objective.target_krylov_deg", target, "is not 3 finite angles", "[roll, pitch, yaw] in deg")
        base = base.with_changes({"output.target_krylov_deg": [float(x) for x in target], "output.target_at": at})
    elif "at" in obj:
        base = base.with_changes({"output.target_at": at})
    if "window_s" in obj:
        window = obj["window_s"]
        if target is None:
            raise _bad("objective.window_s", window, "has no effect without objective.target_krylov_deg",
                       "target_krylov_deg = [roll, pitch, yaw] with it, or no window_s")
        if not is_number(window):
            raise _bad("objective.window_s", window, f"is {a_type(window)}, expected a number",
                       "a window in s, 0 < window_s <= simulation.t_end_s")
        try:
            base = base.with_changes({"output.target_window_s": float(window)})
        except ConfigError as e:
            raise ConfigError("objective.window_s", message=f"objective.window_s: {e.message}") from None
    base_d = base.to_dict()
    leafs = list(keypath.leaf_paths(base_d))

    free_raw = data.get("free")
    if not isinstance(free_raw, Mapping) or not free_raw:
        raise _bad("free", free_raw, "is missing or empty" if not free_raw else f"is {a_type(free_raw)}",
                   '[free] with at least one "key.path" = { bounds = [lo, hi] } entry')
    free: list[Free] = []
    for rk, sp in free_raw.items():
        f = _parse_free(rk, sp, base_d, leafs)
        if any(g.key == f.key for g in free):
            raise _bad(f"free.{_q(rk)}", rk, "is given twice", "each key once")
        free.append(f)
    free_keys = {f.key for f in free}
    skeys = set(leafs)

    mini = obj.get("minimize")
    if mini is None:
        raise _bad("objective.minimize", None, "is missing", 'a metric, { expr = "..." } or a list of them')
    items = mini if isinstance(mini, list) else [mini]
    if not items:
        raise _bad("objective.minimize", mini, "is an empty list", "one or more metrics or expressions")
    objectives = []
    for i, it in enumerate(items):
        w = "objective.minimize" + (f"[{i}]" if isinstance(mini, list) else "")
        if isinstance(it, Mapping):
            if set(it) != {"expr"}:
                raise _bad(w, dict(it), "is a table without exactly the key expr", '{ expr = "..." }')
            it = it["expr"]
        objectives.append(_term(it, w, skeys, free_keys, base_d))

    cons_raw = data.get("constraints", {})
    if not isinstance(cons_raw, Mapping):
        raise _bad("constraints", cons_raw, f"is {a_type(cons_raw)}, expected a table", '"metric" = { max = v }')
    constraints = []
    for ck, cv in cons_raw.items():
        w = f"constraints.{_q(ck)}"
        if not isinstance(cv, Mapping) or not cv or any(k not in ("max", "min") for k in cv):
            raise _bad(w, cv, "is not { max = v } / { min = v }", "{ max = v }, { min = v } or both")
        lims = {}
        for k, v in cv.items():
            if not is_number(v) or not math.isfinite(float(v)):
                raise _bad(f"{w}.{k}", v, "is not a finite number", "a finite number")
            lims[k] = float(v)
        if "max" in lims and "min" in lims and lims["min"] > lims["max"]:
            raise _bad(w, dict(cv), "has min > max", "min <= max")
        constraints.append(Constraint(_term(ck, w, skeys, free_keys, base_d), lims.get("max"), lims.get("min")))

    robust = _parse_robust(data.get("robust"), base, leafs, free)

    opt = data.get("optimizer", {})
    if not isinstance(opt, Mapping):
        raise _bad("optimizer", opt, f"is {a_type(opt)}, expected a table", ", ".join(_OPT_KEYS))
    for k in opt:
        if k not in _OPT_KEYS:
            raise _bad(f"optimizer.{k}", opt[k], f"is not an optimizer key{suggest(str(k), _OPT_KEYS)}", ", ".join(_OPT_KEYS))
    method = opt.get("method", "nsga2" if len(objectives) > 1 else "cmaes")
    if method not in METHODS:
        raise _bad("optimizer.method", method, f"is not an optimizer{suggest(str(method), METHODS)}", " | ".join(METHODS))
    if len(objectives) > 1 and method != "nsga2":
        raise _bad("optimizer.method", method, "cannot minimise a list of objectives", '"nsga2" (a Pareto front)')
    if len(objectives) == 1 and method == "nsga2":
        raise _bad("optimizer.method", method, "needs a list of objectives", 'minimize = ["a", "b"], or "cmaes" | "de" | "nelder-mead"')
    budget = _int("optimizer.budget", opt.get("budget", 500), 1, MAX_BUDGET)
    seed = _int("optimizer.seed", opt.get("seed", 0), 0, 2**32 - 1)
    popsize = opt.get("popsize")
    if popsize is not None:
        popsize = _int("optimizer.popsize", popsize, 2, 100_000)
    sigma0 = opt.get("sigma0", 0.3)
    if not is_number(sigma0) or not 0 < float(sigma0) <= 1:
        raise _bad("optimizer.sigma0", sigma0, "is not in (0, 1]", "the initial CMA-ES step as a fraction of each bound's width")

    spec = DesignSpec(
        path=path, text=text, sha256=sha, base=base, base_label=label, free=tuple(free),
        objectives=tuple(objectives), constraints=tuple(constraints), robust=robust, method=method,
        budget=budget, seed=seed, popsize=popsize, sigma0=float(sigma0),
        target_krylov_deg=None if target is None else (float(target[0]), float(target[1]), float(target[2])), at=at,
    )
    spec._combos.extend(_build_combos(spec, base_d))
    return spec


def _free_overlap(key: str, free: Sequence[Free]) -> str | None:
    """The free key that ``key`` (a dispersed key, one component at a time) would override."""
    plain = re.sub(r"\[\d+\]$", "", key)
    for f in free:
        if f.key == key or f.key == plain:  # the same key, or a component of a free vector
            return f.key
    return None


def _parse_robust(r: Any, base: Scenario, leafs: list[str], free: Sequence[Free] = ()) -> Robust | None:
    if r is None:
        return None
    if not isinstance(r, Mapping):
        raise _bad("robust", r, f"is {a_type(r)}, expected a table", ", ".join(_ROBUST_KEYS))
    for k in r:
        if k not in _ROBUST_KEYS:
            raise _bad(f"robust.{k}", r[k], f"is not a robust key{suggest(str(k), _ROBUST_KEYS)}", ", ".join(_ROBUST_KEYS))
    n = _int("robust.n", r.get("n", 50), 1, MAX_ROBUST_N)
    stat = r.get("statistic", "mean")
    if stat not in STATISTICS:
        raise _bad("robust.statistic", stat, f"is not a statistic{suggest(str(stat), STATISTICS)}", " | ".join(STATISTICS))
    seed = _int("robust.seed", r.get("seed", 0), 0, 2**32 - 1)
    vary = r.get("vary")
    if not isinstance(vary, Mapping) or not vary:
        raise _bad("robust.vary", vary, "is missing or empty", '"key.path" = { normal = [mean, std] } entries')
    out = []
    for k, sp in vary.items():
        w = f"robust.vary.{_q(str(k))}"
        kp = keypath.try_parse(k)
        if kp is None or str(kp.unindexed()) not in leafs:
            raise _bad(w, k, f"is not a key of the base scenario{suggest(str(k), leafs)}", "a scenario key, one component at a time")
        try:
            cur = base.get(str(kp))
        except (KeyError, IndexError, TypeError):
            raise _bad(w, k, "indexes past the end of the value", "a valid index") from None
        if isinstance(cur, list):
            raise _bad(w, k, "is an array: vary one component at a time", f'"{kp}[0]"')
        over = _free_overlap(str(kp), free)
        if over is not None:
            raise _bad(w, k, f"is also the free key {_q(over)}: its dispersion would replace the design variable "
                       "in every run", "a key that is not in [free]")
        if not isinstance(sp, Mapping) or len(sp) != 1 or next(iter(sp)) not in ("uniform", "normal", "values"):
            raise _bad(w, sp, "is not one distribution", "{ uniform = [lo, hi] }, { normal = [mean, std] } or { values = [...] }")
        dist, a = next(iter(sp.items()))
        if dist == "values":
            if not isinstance(a, list) or not a:
                raise _bad(f"{w}.values", a, "is not a non-empty array", "an array of values")
            for i, v in enumerate(a):  # each value as the key takes it (type, range, choices)
                if is_number(cur) and not (is_number(v) and math.isfinite(float(v))):
                    raise _bad(f"{w}.values[{i}]", v, f"is {a_type(v)}, expected a finite number",
                               "finite numbers (a numeric key)")
                if isinstance(cur, str) and not isinstance(v, str):
                    raise _bad(f"{w}.values[{i}]", v, f"is {a_type(v)}, expected a string", "strings (a string key)")
                try:
                    base.with_changes({str(kp): v})
                except (ConfigError, OverflowError) as e:
                    msg = e.message if isinstance(e, ConfigError) else str(e)
                    raise ConfigError(f"{w}.values[{i}]", message=f"{w}.values[{i}]: {msg}") from None
            out.append(Dispersion(str(kp), dist, tuple(a)))
            continue
        what = "[lo, hi]" if dist == "uniform" else "[mean, std]"
        if not isinstance(a, list) or len(a) != 2 or not all(is_number(x) for x in a):
            raise _bad(f"{w}.{dist}", a, "is not 2 finite numbers", what)
        try:
            lo, hi = float(a[0]), float(a[1])
        except OverflowError:  # a 400-digit integer
            lo = hi = math.inf
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise _bad(f"{w}.{dist}", short_repr(a, 60), "is not 2 finite numbers", what)
        # the sweep's checks: a uniform wider than double range, a normal that can draw beyond it
        (_uniform_args if dist == "uniform" else _normal_args)(f"{w}.{dist}", lo, hi)
        out.append(Dispersion(str(kp), dist, (lo, hi)))
    return Robust(n, stat, seed, tuple(out))


def _build_combos(spec: DesignSpec, base_d: dict[str, Any]) -> list[Combo]:
    choice = [f for f in spec.free if f.kind == "choice"]
    cont = [f for f in spec.free if f.kind != "choice"]
    product = list(itertools.product(*(f.choices for f in choice)))
    if len(product) > MAX_COMBOS:
        raise _bad("free", len(product), f"combinations of choices are more than {MAX_COMBOS}", f"at most {MAX_COMBOS}")
    combos = []
    for i, vals in enumerate(product):
        d = json.loads(json.dumps(base_d))
        chosen = {f.key: v for f, v in zip(choice, vals, strict=True)}
        laws = set()
        for k, v in chosen.items():
            keypath.assign(d, k, v)
            law = _law_of(k)
            if law is not None and law[1] == "shape":
                laws.add(law[0])
        for lp in laws:
            _fix_law(keypath.get(d, lp))
        active = []
        for f in cont:
            law = _law_of(f.key)
            if law is not None:
                shape = keypath.get(d, law[0]).get("shape", "septic")
                if law[1] in _LAW_OPTIONAL and law[1] not in SHAPE_KEYS.get(shape, ()):
                    continue  # this combination's shape does not take the key
            active.append(f)
        dims = tuple(
            Dim(f.key, j if f.kind == "vector" else None, f.lo, f.hi) for f in active for j in range(f.n)
        )
        combo = Combo(i, chosen, d, dims, tuple(active))
        # validate at the centre of the box (every key and cross-key rule, by the core)
        centre = combo.values([0.5] * len(dims))
        try:
            Scenario.from_dict(combo.scenario_dict(centre)).check_limits()
        except ConfigError as e:
            what = f" ({combo.label()})" if chosen else ""
            raise ConfigError(e.key, message=f"free{what}: the centre of the bounds is not a valid scenario: {e.message}") from None
        combos.append(combo)
    return combos
