"""Sweep files: parsing and validation of a sweep TOML, its run plan and its sampling.

A sweep file names a base scenario, how to sample the varied keys and what to keep::

    base = "paper"                    # "paper" or a scenario TOML, relative to this file
    [sampling]
    mode = "random"                   # "random" | "grid"
    n = 1000                          # random mode: number of runs
    seed = 1
    [vary]                            # key paths (deploydyn.keypath), [i] picks a vector component
    "initial.rate_rel_orbital_rad_s[0]" = { uniform = [-0.05, 0.05] }
    "initial.rate_rel_orbital_rad_s[1]" = { normal = [0.0, 0.01] }
    "deployment.duration_s" = { values = [200.0, 300.0, 400.0] }
    [metrics]
    timeseries_every_s = 0            # 0: summaries only; > 0 also stores decimated time series

:class:`Sweep` is the parsed file; :meth:`Sweep.sample` draws the runs (``run_id`` = index in
the plan) and :meth:`Sweep.specs` validates every generated scenario. Running them is
:mod:`deploydyn.sweeps`; the full description is in ``docs/sweeps.md``.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import itertools
import json
import math
import os
import threading
import tomllib
import zlib
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from . import keypath
from ._util import fmt_value, is_number, suggest, type_name
from .config import Scenario
from .errors import ConfigError, SweepError, SweepInterrupted
from .ledger import TIMESERIES_DIR
from .results import COLUMNS

__all__ = ["MAX_DEPTH", "MAX_FILE_BYTES", "MAX_RUNS", "Param", "Sweep", "canonical_key"]

#: Most runs one sweep file may plan (their specs are held in memory, about 1 kB each).
MAX_RUNS = 1_000_000
#: Largest sweep (and base scenario) file read, in bytes (16 MiB): ``/dev/zero`` or a huge file
#: is refused instead of being read until memory runs out.
MAX_FILE_BYTES = 16 * 1024 * 1024
#: Deepest nesting of tables and arrays accepted in a sweep file (a scenario needs 4).
MAX_DEPTH = 32

_TOP_KEYS = ("base", "sampling", "vary", "metrics")
_SAMPLING_KEYS = ("mode", "n", "seed")
_METRICS_KEYS = ("timeseries_every_s", "timeseries_columns")
_DISTS = ("uniform", "normal", "values")


def _bad(key: str, value: Any, problem: str, allowed: str = "") -> SweepError:
    return SweepError(key, value, problem, allowed)


def _depth(data: Any, limit: int) -> int:
    """Nesting depth of tables and arrays, counted without recursion, stopping past ``limit``."""
    deepest = 0
    stack: list[tuple[Any, int]] = [(data, 1)]
    while stack:
        v, d = stack.pop()
        if isinstance(v, Mapping):
            items: Iterable[Any] = v.values()
        elif isinstance(v, list):
            items = v
        else:
            continue
        deepest = max(deepest, d)
        if deepest > limit:
            return deepest
        stack.extend((x, d + 1) for x in items)
    return deepest


def _read_capped(p: str, what: str) -> bytes:
    """The bytes of a regular file of at most :data:`MAX_FILE_BYTES` (SweepError otherwise)."""
    import stat

    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise SweepError(p, message=f"{p}: {what} not found; allowed: a path to a TOML file") from None
    except OSError as e:
        raise SweepError(p, message=f"{p}: cannot read ({e.strerror or e}); allowed: a readable TOML file") from None
    if stat.S_ISDIR(st.st_mode):
        raise SweepError(p, message=f"{p}: is a directory, expected a {what}; allowed: a path to a TOML file")
    if not stat.S_ISREG(st.st_mode):
        raise SweepError(p, message=f"{p}: is not a regular file; allowed: a {what} (a TOML text file)")
    try:
        with open(p, "rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except OSError as e:
        raise SweepError(p, message=f"{p}: cannot read ({e.strerror or e}); allowed: a readable TOML file") from None
    if len(raw) > MAX_FILE_BYTES:
        raise SweepError(
            p, message=f"{p}: is larger than {MAX_FILE_BYTES} bytes; allowed: a {what} of at most 16 MiB"
        )
    return raw


def _loads(text: str, where: str) -> dict[str, Any]:
    """``tomllib.loads`` with one-line errors for bad TOML and for absurd nesting."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SweepError(where, message=f"{where}: invalid TOML ({e}); allowed: a TOML sweep file") from None
    except RecursionError:
        data = None
    if data is None or _depth(data, MAX_DEPTH) > MAX_DEPTH:
        raise SweepError(
            where,
            message=f"{where}: nests tables or arrays deeper than {MAX_DEPTH} levels; "
            f"allowed: at most {MAX_DEPTH} levels (a sweep file needs 3)",
        )
    return data


def _vary_path(key: Any) -> keypath.KeyPath | None:
    """The key path of a ``[vary]`` key: at least ``table.key``, an index only on the last name."""
    kp = keypath.try_parse(key)
    if kp is None or len(kp.segments) < 2 or any(s.index for s in kp.segments[:-1]):
        return None
    return kp


def canonical_key(key: str) -> str | None:
    """``"initial.rate_rel_orbital_rad_s[ 0 ]"`` -> ``"initial.rate_rel_orbital_rad_s[0]"``;
    None when ``key`` is not a key path of at least ``table.key`` (:mod:`deploydyn.keypath`)
    with an index only after the last name."""
    kp = _vary_path(key)
    return None if kp is None else str(kp)



# --------------------------------------------------------------------------------------------
# The sweep file
# --------------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Param:
    """One varied key: ``dist`` is "uniform" (args lo, hi), "normal" (mean, std) or "values"."""

    key: str
    dist: str
    args: tuple[Any, ...]
    sql_type: str  # "REAL" | "TEXT"

    def describe(self) -> str:
        if self.dist == "uniform":
            return f"uniform [{fmt_value(self.args[0])}, {fmt_value(self.args[1])})"
        if self.dist == "normal":
            return f"normal mean {fmt_value(self.args[0])}, std {fmt_value(self.args[1])}"
        shown = ", ".join(fmt_value(v) for v in self.args[:8]) + (", ..." if len(self.args) > 8 else "")
        return f"values [{shown}] ({len(self.args)})"

    def to_json(self) -> dict[str, Any]:
        return {"key": self.key, "dist": self.dist, "args": list(self.args), "type": self.sql_type}


@dataclasses.dataclass(frozen=True, eq=False)
class Sweep:
    """A parsed, validated sweep file. Build it with :meth:`from_file` or :meth:`from_toml_str`."""

    path: str | None
    text: str
    sha256: str
    base: Scenario
    base_label: str
    mode: str
    n_runs: int
    seed: int
    params: tuple[Param, ...]
    timeseries_every_s: float
    timeseries_columns: tuple[str, ...]

    # -- constructors ----------------------------------------------------------------------
    @classmethod
    def from_file(cls, path: str | os.PathLike[str]) -> Sweep:
        p = os.fspath(path)
        raw = _read_capped(p, "sweep file")
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as e:
            raise SweepError(p, message=f"{p}: is not UTF-8 text ({e}); allowed: a UTF-8 TOML file") from None
        return cls.from_toml_str(text, base_dir=os.path.dirname(os.path.abspath(p)), path=p)

    @classmethod
    def from_toml_str(
        cls, text: str, *, base_dir: str | os.PathLike[str] = ".", path: str | None = None
    ) -> Sweep:
        where = path or "sweep"
        data = _loads(text, where)
        sha = hashlib.sha256(text.encode("utf-8")).hexdigest()
        return _parse(data, text=text, sha=sha, base_dir=os.fspath(base_dir), path=path)

    # -- sampling --------------------------------------------------------------------------
    @property
    def keys(self) -> list[str]:
        return [p.key for p in self.params]

    def sample(self) -> list[tuple[Any, ...]]:
        """The value of every varied key for every run, in plan order (``run_id`` = index).

        Grid mode: the cartesian product of the ``values`` lists, in file order, the last key
        varying fastest. Random mode: each key draws from its own NumPy Generator seeded with
        ``SeedSequence(seed, spawn_key=(crc32(key),))``, so a key's draws do not depend on the
        other keys, on their order or on ``n`` (run k is the same for any n > k).
        """
        if self.mode == "grid":
            return [tuple(r) for r in itertools.product(*(p.args for p in self.params))]
        n = self.n_runs
        cols: list[list[Any]] = []
        for p in self.params:
            rng = np.random.default_rng(
                np.random.SeedSequence(self.seed, spawn_key=(zlib.crc32(p.key.encode("utf-8")),))
            )
            if p.dist == "uniform":
                cols.append([float(x) for x in rng.uniform(p.args[0], p.args[1], n)])
            elif p.dist == "normal":
                cols.append([float(x) for x in rng.normal(p.args[0], p.args[1], n)])
            else:
                idx = rng.integers(0, len(p.args), n)
                cols.append([p.args[int(i)] for i in idx])
            if p.dist != "values":
                bad = next((x for x in cols[-1] if not math.isfinite(x)), None)
                if bad is not None:  # pragma: no cover - the parser bounds the distributions
                    raise _bad(f"vary.{json.dumps(p.key)}", bad, "drew a value that is not finite", "narrower bounds")
        return list(zip(*cols, strict=True)) if cols else [() for _ in range(n)]

    def scenario(self, values: Sequence[Any]) -> Scenario:
        """The (validated) scenario of one run from its varied values: the same as
        ``base.with_changes(dict(zip(keys, values)))``, with a cheaper copy of the base."""
        d = json.loads(self._base_json)
        for kp, v in zip(self._paths, values, strict=True):
            keypath.assign(d, kp, v)
        return Scenario.from_dict(d)

    @functools.cached_property
    def _base_json(self) -> str:
        return self.base.to_json()

    @functools.cached_property
    def _paths(self) -> list[keypath.KeyPath]:
        return [keypath.parse(p.key) for p in self.params]

    def specs(
        self,
        samples: Sequence[tuple[Any, ...]],
        run_ids: Iterable[int],
        stop: threading.Event | None = None,
    ) -> list[tuple[int, str]]:
        """``(run_id, spec_json)`` of the given runs, every scenario validated like a scenario
        file; the first invalid one raises :class:`SweepError` (with the count of invalid ones)."""
        out: list[tuple[int, str]] = []
        first: tuple[int, ConfigError] | None = None
        bad = 0
        ids = list(run_ids)
        for j, rid in enumerate(ids):
            if stop is not None and j % 256 == 0 and stop.is_set():
                raise SweepInterrupted(None, None, 0, len(ids))
            try:
                sc = self.scenario(samples[rid])
                sc.check_limits()
            except ConfigError as e:
                bad += 1
                if first is None:
                    first = (rid, e)
                continue
            out.append((rid, sc.to_json()))
        if first is not None:
            rid, err = first
            vals = ", ".join(f"{k} = {fmt_value(v)}" for k, v in zip(self.keys, samples[rid], strict=True))
            raise SweepError(
                err.key,
                message=f"run {rid} ({vals}): {err.message} [{bad} of {len(ids)} generated scenarios are "
                "invalid; narrow the distributions in [vary]]",
            )
        return out

    def describe(self) -> list[str]:
        """The run plan's parameter lines."""
        width = max([len(k) for k in self.keys] + [10])
        lines = [f"  {p.key:<{width}}  {p.describe()}" for p in self.params]
        if self.timeseries_every_s > 0:
            lines.append(
                f"  time series every {self.timeseries_every_s:g} s "
                f"({len(self.timeseries_columns)} columns) -> {TIMESERIES_DIR}/run_<id>.npz"
            )
        else:
            lines.append("  summaries only (no time series)")
        return lines


def _scenario_keys(base: Scenario) -> list[str]:
    """The key paths of the base's values (``table.key``, deeper for nested tables)."""
    return list(keypath.leaf_paths(base.to_dict()))


def _parse_base(value: Any, base_dir: str) -> tuple[Scenario, str]:
    if value is None or value == "paper":
        return Scenario.paper(), "paper"
    if not isinstance(value, str) or not value.strip():
        raise _bad(
            "base",
            value,
            f"is a {type_name(value)}, expected a string",
            '"paper" or a path to a scenario TOML file',
        )
    p = value if os.path.isabs(value) else os.path.join(base_dir, value)
    where = f"base = {json.dumps(value)}"
    try:
        text = _read_capped(p, "scenario file").decode("utf-8")
    except SweepError as e:
        raise SweepError("base", message=f"{where}: {e.message}") from None
    except UnicodeDecodeError as e:
        raise SweepError("base", message=f"{where}: {p}: is not UTF-8 text ({e}); allowed: a UTF-8 TOML file") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SweepError("base", message=f"{where}: {p}: invalid TOML ({e}); allowed: a scenario TOML file") from None
    except RecursionError:
        data = None
    if data is None or _depth(data, MAX_DEPTH) > MAX_DEPTH:
        raise SweepError(
            "base",
            message=f"{where}: {p}: nests tables or arrays deeper than {MAX_DEPTH} levels; "
            f"allowed: at most {MAX_DEPTH} levels (a scenario needs 4)",
        )
    try:
        return Scenario.from_dict(data, base_dir=os.path.dirname(os.path.abspath(p))), value
    except ConfigError as e:
        raise SweepError("base", message=f"{where}: {e.message}") from None


def _parse_param(raw_key: Any, spec: Any, base: Scenario, mode: str, known: Sequence[str]) -> Param:
    where = f"vary.{json.dumps(str(raw_key))}"
    kp = _vary_path(raw_key) if isinstance(raw_key, str) else None
    if kp is None:
        raise _bad(
            where,
            raw_key,
            "is not a key path",
            'table.key or table.key[i], e.g. "initial.rate_rel_orbital_rad_s[0]"',
        )
    key = str(kp)
    table = kp.segments[0].name
    name_path = str(kp.unindexed())  # the key holding the value: table.key without the index
    base_d = base.to_dict()
    if (
        table == "antenna"
        and base_d.get("antenna") is None
        and name_path in _scenario_keys(Scenario.paper())
    ):
        raise _bad(
            where,
            raw_key,
            "is an antenna key but the base scenario is a rigid body (no [antenna] table)",
            "keys of the base scenario",
        )
    if name_path not in known:
        raise _bad(
            where,
            raw_key,
            f"is not a scenario key{suggest(name_path, known)}",
            "a key of the base scenario, e.g. deployment.duration_s",
        )
    try:
        current = base.get(key)
    except (KeyError, IndexError, TypeError):
        raise _bad(
            where, raw_key, "indexes past the end of the value", f"an index into {name_path}"
        ) from None
    except ConfigError as e:
        raise SweepError(where, message=f"{where}: {e.message}") from None
    if isinstance(current, list):
        eg = f"{key}[0]"
        raise _bad(
            where,
            raw_key,
            f"is an array of {len(current)} values: vary one component at a time",
            f'an index, e.g. "{eg}"',
        )
    if is_number(current):
        sql_type = "REAL"
    elif isinstance(current, str):
        sql_type = "TEXT"
    else:
        raise _bad(
            where,
            raw_key,
            f"is a {type_name(current)} key, which cannot be varied",
            "a number or a string key",
        )
    allowed_tables = "{ uniform = [lo, hi] }, { normal = [mean, std] } or { values = [v1, v2, ...] }"
    if mode == "grid":
        allowed_tables = (
            "{ values = [v1, v2, ...] } (grid mode runs the cartesian product of the values lists)"
        )
    if sql_type == "TEXT":
        allowed_tables = '{ values = ["a", "b", ...] } (a string key)'
    if not isinstance(spec, Mapping):
        raise _bad(where, spec, f"is a {type_name(spec)}, expected a table", allowed_tables)
    given = [k for k in spec if k in _DISTS]
    for k in spec:
        if k not in _DISTS:
            raise _bad(
                f"{where}.{k}",
                spec[k],
                f"is not a distribution{suggest(str(k), _DISTS)}",
                "uniform | normal | values",
            )
    if len(given) != 1:
        raise _bad(where, dict(spec), "must give exactly one distribution", allowed_tables)
    dist = given[0]
    arg = spec[dist]
    dwhere = f"{where}.{dist}"
    if dist in ("uniform", "normal"):
        if mode == "grid":
            raise _bad(dwhere, arg, f"is a {dist} distribution, not allowed in grid mode", allowed_tables)
        if sql_type == "TEXT":
            raise _bad(dwhere, arg, f"is a {dist} distribution for a string key", allowed_tables)
        what = "[lo, hi]" if dist == "uniform" else "[mean, std]"
        if not isinstance(arg, list) or len(arg) != 2 or not all(is_number(x) for x in arg):
            raise _bad(dwhere, arg, f"is not {what}", f"an array of 2 finite numbers {what}")
        a, b = float(arg[0]), float(arg[1])
        if not (math.isfinite(a) and math.isfinite(b)):
            raise _bad(dwhere, arg, "is not finite", f"an array of 2 finite numbers {what}")
        if dist == "uniform" and not a < b:
            raise _bad(dwhere, arg, "needs lo < hi", "[lo, hi] with lo < hi")
        if dist == "normal" and not b > 0:
            raise _bad(dwhere, arg, "needs std > 0", "[mean, std] with std > 0")
        if dist == "uniform" and not math.isfinite(b - a):
            raise _bad(dwhere, arg, "is wider than double range (hi - lo overflows)", "[lo, hi] with hi - lo <= 1.7e308")
        if dist == "normal" and not math.isfinite(abs(a) + 40.0 * b):
            raise _bad(
                dwhere, arg, "can draw values beyond double range", "[mean, std] with |mean| + 40 std <= 1.7e308"
            )
        return Param(key, dist, (a, b), sql_type)
    if not isinstance(arg, list) or not arg:
        raise _bad(dwhere, arg, "is not a non-empty array", "an array of one or more values")
    vals: list[Any] = []
    for i, v in enumerate(arg):
        if sql_type == "REAL":
            if not is_number(v) or not math.isfinite(float(v)):
                raise _bad(
                    f"{dwhere}[{i}]",
                    v,
                    f"is a {type_name(v)}, expected a finite number",
                    "finite numbers (a numeric key)",
                )
            vals.append(float(v))
        else:
            if not isinstance(v, str):
                raise _bad(
                    f"{dwhere}[{i}]", v, f"is a {type_name(v)}, expected a string", "strings (a string key)"
                )
            vals.append(v)
    return Param(key, dist, tuple(vals), sql_type)


def _parse(data: Mapping[str, Any], *, text: str, sha: str, base_dir: str, path: str | None) -> Sweep:
    for k in data:
        if k not in _TOP_KEYS:
            raise _bad(
                str(k), data[k], f"is not a sweep-file key{suggest(str(k), _TOP_KEYS)}", ", ".join(_TOP_KEYS)
            )
    base, label = _parse_base(data.get("base"), base_dir)

    sampling = data.get("sampling")
    if not isinstance(sampling, Mapping):
        raise _bad(
            "sampling",
            sampling,
            "is missing" if sampling is None else f"is a {type_name(sampling)}, expected a table",
            '[sampling] with mode = "random" | "grid"',
        )
    for k in sampling:
        if k not in _SAMPLING_KEYS:
            raise _bad(
                f"sampling.{k}",
                sampling[k],
                f"is not a sampling key{suggest(str(k), _SAMPLING_KEYS)}",
                ", ".join(_SAMPLING_KEYS),
            )
    mode = sampling.get("mode")
    if mode not in ("random", "grid"):
        raise _bad(
            "sampling.mode",
            mode,
            "is missing" if mode is None else "is not a sampling mode",
            '"random" | "grid"',
        )
    seed = sampling.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise _bad("sampling.seed", seed, "is not an integer >= 0", "an integer >= 0")
    n = sampling.get("n")
    if mode == "random":
        if n is None:
            raise SweepError(
                "sampling.n",
                message="sampling.n: is missing; allowed: the number of runs, an integer >= 1 (random mode)",
            )
        if not isinstance(n, int) or isinstance(n, bool) or not 1 <= n <= MAX_RUNS:
            raise _bad(
                "sampling.n",
                n,
                "is not an integer in 1..MAX_RUNS".replace("MAX_RUNS", str(MAX_RUNS)),
                f"an integer from 1 to {MAX_RUNS}",
            )
    elif n is not None:
        raise _bad(
            "sampling.n",
            n,
            "is only for random mode",
            "no n in grid mode: the grid runs the cartesian product of the values lists",
        )

    vary = data.get("vary")
    if not isinstance(vary, Mapping) or not vary:
        raise _bad(
            "vary",
            vary,
            "is missing or empty" if not vary else f"is a {type_name(vary)}, expected a table",
            '[vary] with at least one "table.key" = { ... } entry',
        )
    known = _scenario_keys(base) + [k for k in _scenario_keys(Scenario.paper()) if k.startswith("antenna.")]
    params: list[Param] = []
    seen: dict[str, str] = {}
    for raw_key, spec in vary.items():
        p = _parse_param(raw_key, spec, base, mode, known)
        if p.key in seen:
            raise _bad(
                f"vary.{json.dumps(raw_key)}",
                raw_key,
                f"is the same key as {json.dumps(seen[p.key])}",
                "each key once",
            )
        seen[p.key] = raw_key
        params.append(p)
    if mode == "grid":
        count = 1
        for p in params:
            count *= len(p.args)
        if count > MAX_RUNS:
            raise _bad(
                "vary",
                count,
                f"grid runs are more than the limit of {MAX_RUNS}",
                f"a product of the values lists' lengths <= {MAX_RUNS}",
            )
        n_runs = count
    else:
        n_runs = int(n)  # type: ignore[arg-type]  # checked above

    metrics = data.get("metrics", {})
    if not isinstance(metrics, Mapping):
        raise _bad(
            "metrics", metrics, f"is a {type_name(metrics)}, expected a table", ", ".join(_METRICS_KEYS)
        )
    for k in metrics:
        if k not in _METRICS_KEYS:
            raise _bad(
                f"metrics.{k}",
                metrics[k],
                f"is not a metrics key{suggest(str(k), _METRICS_KEYS)}",
                ", ".join(_METRICS_KEYS),
            )
    every = metrics.get("timeseries_every_s", 0)
    if not is_number(every) or not math.isfinite(float(every)) or every < 0:
        raise _bad(
            "metrics.timeseries_every_s",
            every,
            "is not a finite number >= 0",
            "0 (summaries only) or a time step > 0 [s]",
        )
    cols_raw = metrics.get("timeseries_columns", list(COLUMNS))
    if not isinstance(cols_raw, list) or not cols_raw:
        raise _bad(
            "metrics.timeseries_columns",
            cols_raw,
            "is not a non-empty array",
            'output column names, e.g. ["wy_rad_s"]',
        )
    cols: list[str] = ["t_s"]
    for i, c in enumerate(cols_raw):
        if c not in COLUMNS:
            raise _bad(
                f"metrics.timeseries_columns[{i}]",
                c,
                f"is not an output column{suggest(str(c), COLUMNS)}",
                ", ".join(COLUMNS),
            )
        if c not in cols:
            cols.append(c)
    return Sweep(
        path=path,
        text=text,
        sha256=sha,
        base=base,
        base_label=label,
        mode=mode,
        n_runs=n_runs,
        seed=int(seed),
        params=tuple(params),
        timeseries_every_s=float(every),
        timeseries_columns=tuple(cols),
    )
