"""Sweeps and Monte Carlo dispersions: sweep files, sampling, execution and the results ledger.

A sweep file names a base scenario, how to sample the varied keys and what to keep::

    base = "paper"                    # "paper" or a scenario TOML, relative to this file
    [sampling]
    mode = "random"                   # "random" | "grid"
    n = 1000                          # random mode: number of runs
    seed = 1
    [vary]                            # dotted key paths, [i] picks a vector component
    "initial.rate_rel_orbital_rad_s[0]" = { uniform = [-0.05, 0.05] }
    "initial.rate_rel_orbital_rad_s[1]" = { normal = [0.0, 0.01] }
    "deployment.duration_s" = { values = [200.0, 300.0, 400.0] }
    [metrics]
    timeseries_every_s = 0            # 0: summaries only; > 0 also stores decimated time series

:func:`run_sweep` samples the runs (``run_id`` = index in the plan), validates every generated
scenario, then runs them in chunks, locally (``deploydyn._core.simulate_batch`` over all cores)
or on Dask, and commits each chunk to ``DIR/sweep.sqlite`` (:mod:`deploydyn.ledger`). A rerun
resumes. :func:`load_sweep` reads the ledger into a pandas DataFrame. The full description is in
``docs/sweeps.md``.

pandas, Dask and matplotlib are imported only by the functions that need them.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import io
import itertools
import json
import math
import os
import queue
import re
import shutil
import sys
import threading
import time
import tomllib
import zlib
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from .config import ConfigError, Scenario
from .ledger import (
    LEDGER_NAME,
    METRICS,
    Ledger,
    LedgerError,
    ledger_path,
    metrics_from_summary,
    read_meta,
)

__all__ = [
    "DEFAULT_CHUNK",
    "MAX_RUNS",
    "METRICS",
    "Param",
    "Sweep",
    "SweepError",
    "SweepInterrupted",
    "SweepReport",
    "SweepRuntimeError",
    "export_sweep",
    "load_sweep",
    "load_timeseries",
    "plot_sweep",
    "run_sweep",
]

#: Runs per chunk: one ``simulate_batch`` call locally, one task on Dask, one ledger commit.
DEFAULT_CHUNK = 100
#: Most runs one sweep file may plan (their specs are held in memory, about 1 kB each).
MAX_RUNS = 1_000_000
TIMESERIES_DIR = "timeseries"

_TOP_KEYS = ("base", "sampling", "vary", "metrics")
_SAMPLING_KEYS = ("mode", "n", "seed")
_METRICS_KEYS = ("timeseries_every_s", "timeseries_columns")
_DISTS = ("uniform", "normal", "values")
_KEY_RE = re.compile(r"^\s*([A-Za-z_][\w-]*)\.([A-Za-z_][\w-]*)((?:\[\s*\d+\s*\])*)\s*$")
_ENGINE_THREAD = "deploydyn-sweep-engine"


# --------------------------------------------------------------------------------------------
# Errors
# --------------------------------------------------------------------------------------------
class SweepError(ConfigError):
    """Bad sweep input (a sweep-file value, an option, a generated scenario): one line naming
    the key, the value and what is allowed. The CLI exits with code 2."""


class SweepRuntimeError(RuntimeError):
    """The sweep could not be carried out (Dask scheduler unreachable, workers without
    deploydyn, chunks lost). The CLI exits with code 1."""

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(str(message).split()))


class SweepInterrupted(Exception):
    """Raised by :func:`run_sweep` when its ``stop`` event is set (the CLI's SIGINT/SIGTERM)."""

    def __init__(self, signum: int | None, ledger: Path | None, in_ledger: int, planned: int) -> None:
        super().__init__("sweep interrupted")
        self.signum = signum
        self.ledger = ledger
        self.in_ledger = in_ledger
        self.planned = planned


from .config import _suggest  # noqa: E402 - one "did you mean" for scenarios and sweeps


def _bad(key: str, value: Any, problem: str, allowed: str = "") -> SweepError:
    return SweepError(key, value, problem, allowed)


def _type_name(v: Any) -> str:
    if isinstance(v, bool):
        return "boolean"
    if isinstance(v, str):
        return "string"
    if isinstance(v, Mapping):
        return "table"
    if isinstance(v, (list, tuple)):
        return "array"
    if isinstance(v, int):
        return "integer"
    if isinstance(v, float):
        return "float"
    return type(v).__name__


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _fmt(x: Any) -> str:
    if isinstance(x, float):
        return f"{x:g}"
    if isinstance(x, str):
        return json.dumps(x)
    return str(x)


def canonical_key(key: str) -> str | None:
    """``"initial.rate_rel_orbital_rad_s[ 0 ]"`` -> ``"initial.rate_rel_orbital_rad_s[0]"``;
    None when ``key`` is not a ``table.key[i]...`` path."""
    m = _KEY_RE.match(key) if isinstance(key, str) else None
    if not m:
        return None
    idx = "".join(f"[{int(i)}]" for i in re.findall(r"\d+", m.group(3) or ""))
    return f"{m.group(1)}.{m.group(2)}{idx}"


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
            return f"uniform [{_fmt(self.args[0])}, {_fmt(self.args[1])})"
        if self.dist == "normal":
            return f"normal mean {_fmt(self.args[0])}, std {_fmt(self.args[1])}"
        shown = ", ".join(_fmt(v) for v in self.args[:8]) + (", ..." if len(self.args) > 8 else "")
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
        try:
            raw = Path(p).read_bytes()
        except FileNotFoundError:
            raise SweepError(p, message=f"{p}: sweep file not found") from None
        except IsADirectoryError:
            raise SweepError(p, message=f"{p}: is a directory, expected a sweep TOML file") from None
        except OSError as e:
            raise SweepError(p, message=f"{p}: cannot read ({e.strerror or e})") from None
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as e:
            raise SweepError(p, message=f"{p}: is not UTF-8 text ({e})") from None
        return cls.from_toml_str(text, base_dir=os.path.dirname(os.path.abspath(p)), path=p)

    @classmethod
    def from_toml_str(
        cls, text: str, *, base_dir: str | os.PathLike[str] = ".", path: str | None = None
    ) -> Sweep:
        where = path or "sweep"
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise SweepError(where, message=f"{where}: invalid TOML ({e})") from None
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
        return list(zip(*cols, strict=True)) if cols else [() for _ in range(n)]

    def scenario(self, values: Sequence[Any]) -> Scenario:
        """The (validated) scenario of one run from its varied values: the same as
        ``base.with_changes(dict(zip(keys, values)))``, with a cheaper copy of the base."""
        d = json.loads(self._base_json)
        for (table, key, idx), v in zip(self._paths, values, strict=True):
            if idx:
                target = d[table][key]
                for i in idx[:-1]:
                    target = target[i]
                target[idx[-1]] = v
            else:
                d[table][key] = v
        return Scenario.from_dict(d)

    @functools.cached_property
    def _base_json(self) -> str:
        return self.base.to_json()

    @functools.cached_property
    def _paths(self) -> list[tuple[str, str, list[int]]]:
        out = []
        for p in self.params:
            table, _, rest = p.key.partition(".")
            key = re.sub(r"\[.*$", "", rest)
            out.append((table, key, [int(i) for i in re.findall(r"\[(\d+)\]", rest)]))
        return out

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
            rid, e = first
            vals = ", ".join(f"{k} = {_fmt(v)}" for k, v in zip(self.keys, samples[rid], strict=True))
            raise SweepError(
                e.key,
                message=f"run {rid} ({vals}): {e.message} [{bad} of {len(ids)} generated scenarios are "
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
    out = []
    for table, body in base.to_dict().items():
        if isinstance(body, Mapping):
            out += [f"{table}.{k}" for k in body]
    return out


def _parse_base(value: Any, base_dir: str) -> tuple[Scenario, str]:
    if value is None or value == "paper":
        return Scenario.paper(), "paper"
    if not isinstance(value, str) or not value.strip():
        raise _bad(
            "base",
            value,
            f"is a {_type_name(value)}, expected a string",
            '"paper" or a path to a scenario TOML file',
        )
    p = value if os.path.isabs(value) else os.path.join(base_dir, value)
    try:
        return Scenario.from_toml(p), value
    except ConfigError as e:
        raise SweepError("base", message=f"base = {json.dumps(value)}: {e.message}") from None


def _parse_param(raw_key: Any, spec: Any, base: Scenario, mode: str, known: Sequence[str]) -> Param:
    where = f"vary.{json.dumps(str(raw_key))}"
    key = canonical_key(raw_key) if isinstance(raw_key, str) else None
    if key is None:
        raise _bad(
            where,
            raw_key,
            "is not a key path",
            'table.key or table.key[i], e.g. "initial.rate_rel_orbital_rad_s[0]"',
        )
    table, _, rest = key.partition(".")
    name = re.sub(r"\[.*$", "", rest)
    base_d = base.to_dict()
    if (
        table == "antenna"
        and base_d.get("antenna") is None
        and f"{table}.{name}" in _scenario_keys(Scenario.paper())
    ):
        raise _bad(
            where,
            raw_key,
            "is an antenna key but the base scenario is a rigid body (no [antenna] table)",
            "keys of the base scenario",
        )
    if f"{table}.{name}" not in known:
        raise _bad(
            where,
            raw_key,
            f"is not a scenario key{_suggest(f'{table}.{name}', known)}",
            "a key of the base scenario, e.g. deployment.duration_s",
        )
    try:
        current = base.get(key)
    except (KeyError, IndexError, TypeError):
        raise _bad(
            where, raw_key, "indexes past the end of the value", f"an index into {table}.{name}"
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
    if _is_num(current):
        sql_type = "REAL"
    elif isinstance(current, str):
        sql_type = "TEXT"
    else:
        raise _bad(
            where,
            raw_key,
            f"is a {_type_name(current)} key, which cannot be varied",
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
        raise _bad(where, spec, f"is a {_type_name(spec)}, expected a table", allowed_tables)
    given = [k for k in spec if k in _DISTS]
    for k in spec:
        if k not in _DISTS:
            raise _bad(
                f"{where}.{k}",
                spec[k],
                f"is not a distribution{_suggest(str(k), _DISTS)}",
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
        if not isinstance(arg, list) or len(arg) != 2 or not all(_is_num(x) for x in arg):
            raise _bad(dwhere, arg, f"is not {what}", f"an array of 2 finite numbers {what}")
        a, b = float(arg[0]), float(arg[1])
        if not (math.isfinite(a) and math.isfinite(b)):
            raise _bad(dwhere, arg, "is not finite", f"an array of 2 finite numbers {what}")
        if dist == "uniform" and not a < b:
            raise _bad(dwhere, arg, "needs lo < hi", "[lo, hi] with lo < hi")
        if dist == "normal" and not b > 0:
            raise _bad(dwhere, arg, "needs std > 0", "[mean, std] with std > 0")
        return Param(key, dist, (a, b), sql_type)
    if not isinstance(arg, list) or not arg:
        raise _bad(dwhere, arg, "is not a non-empty array", "an array of one or more values")
    vals: list[Any] = []
    for i, v in enumerate(arg):
        if sql_type == "REAL":
            if not _is_num(v) or not math.isfinite(float(v)):
                raise _bad(
                    f"{dwhere}[{i}]",
                    v,
                    f"is a {_type_name(v)}, expected a finite number",
                    "finite numbers (a numeric key)",
                )
            vals.append(float(v))
        else:
            if not isinstance(v, str):
                raise _bad(
                    f"{dwhere}[{i}]", v, f"is a {_type_name(v)}, expected a string", "strings (a string key)"
                )
            vals.append(v)
    return Param(key, dist, tuple(vals), sql_type)


def _parse(data: Mapping[str, Any], *, text: str, sha: str, base_dir: str, path: str | None) -> Sweep:
    from .api import COLUMNS

    for k in data:
        if k not in _TOP_KEYS:
            raise _bad(
                str(k), data[k], f"is not a sweep-file key{_suggest(str(k), _TOP_KEYS)}", ", ".join(_TOP_KEYS)
            )
    base, label = _parse_base(data.get("base"), base_dir)

    sampling = data.get("sampling")
    if not isinstance(sampling, Mapping):
        raise _bad(
            "sampling",
            sampling,
            "is missing" if sampling is None else f"is a {_type_name(sampling)}, expected a table",
            '[sampling] with mode = "random" | "grid"',
        )
    for k in sampling:
        if k not in _SAMPLING_KEYS:
            raise _bad(
                f"sampling.{k}",
                sampling[k],
                f"is not a sampling key{_suggest(str(k), _SAMPLING_KEYS)}",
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
            "is missing or empty" if not vary else f"is a {_type_name(vary)}, expected a table",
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
        n_runs = int(n)

    metrics = data.get("metrics", {})
    if not isinstance(metrics, Mapping):
        raise _bad(
            "metrics", metrics, f"is a {_type_name(metrics)}, expected a table", ", ".join(_METRICS_KEYS)
        )
    for k in metrics:
        if k not in _METRICS_KEYS:
            raise _bad(
                f"metrics.{k}",
                metrics[k],
                f"is not a metrics key{_suggest(str(k), _METRICS_KEYS)}",
                ", ".join(_METRICS_KEYS),
            )
    every = metrics.get("timeseries_every_s", 0)
    if not _is_num(every) or not math.isfinite(float(every)) or every < 0:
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
                f"is not an output column{_suggest(str(c), COLUMNS)}",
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


# --------------------------------------------------------------------------------------------
# One chunk of runs (runs in this process or on a Dask worker)
# --------------------------------------------------------------------------------------------
def _timeseries_npz(raw: Mapping[str, Any], every_s: float, columns: Sequence[str]) -> bytes:
    """The run's rows at the first output time at or after each multiple of ``every_s`` (and the
    last row), the chosen columns, as the bytes of an ``.npz`` (one array per column)."""
    from .api import COLUMNS

    names = list(raw.get("columns") or COLUMNS)
    data = raw.get("data")
    arr = (
        np.zeros((0, len(names)))
        if data is None
        else np.asarray(data, dtype=np.float64).reshape(-1, len(names))
    )
    if len(arr):
        t = arr[:, 0]
        k = np.floor(t / every_s + 1e-9)
        keep = np.ones(len(t), dtype=bool)
        keep[1:] = k[1:] != k[:-1]
        keep[-1] = True
        arr = arr[keep]
    index = {c: i for i, c in enumerate(names)}
    buf = io.BytesIO()
    np.savez(buf, **{c: np.ascontiguousarray(arr[:, index[c]]) for c in columns if c in index})
    return buf.getvalue()


def _run_chunk(
    items: Sequence[tuple[int, str]],
    threads: int = 1,
    every_s: float = 0.0,
    columns: Sequence[str] = (),
) -> list[tuple[int, tuple[Any, ...], bytes | None]]:
    """Run one chunk of ``(run_id, spec_json)``: ``[(run_id, metrics + (status, error), npz)]``.

    This is the Dask task: only plain data goes in and out; the worker imports deploydyn and
    the core rebuilds each scenario from its JSON spec.
    """
    from . import _core

    full = every_s > 0
    raws = _core.simulate_batch([s for _, s in items], int(threads), full)
    if len(raws) != len(items):  # pragma: no cover - a core bug
        raise RuntimeError(f"simulate_batch returned {len(raws)} results for {len(items)} runs")
    out = []
    for (rid, _), raw in zip(items, raws, strict=True):
        summary = raw.get("summary") or {}
        blob = _timeseries_npz(raw, every_s, columns) if full else None
        out.append((int(rid), metrics_from_summary(summary), blob))
    return out


def _ignore_sigint() -> None:
    """Run on each LocalCluster worker (in its main thread): ignore SIGINT."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _worker_info() -> tuple[str, int]:
    """Run on each Dask worker: its deploydyn version and process id."""
    import deploydyn

    return deploydyn.__version__, os.getpid()


# --------------------------------------------------------------------------------------------
# Progress
# --------------------------------------------------------------------------------------------
def _hms(seconds: float) -> str:
    if not math.isfinite(seconds) or seconds < 0:
        return "--:--"
    s = int(round(seconds))
    h, rem = divmod(s, 3600)
    m, s = divmod(rem, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m:02d}:{s:02d}"


class Progress:
    """A progress bar with rate and ETA on a terminal, plain periodic lines otherwise."""

    def __init__(
        self,
        total: int,
        done: int,
        stream: TextIO | None,
        *,
        tty: bool | None = None,
        interval_s: float = 10.0,
    ) -> None:
        self.total = total
        self.start_done = done
        self.done = done
        self.stream = stream
        self.tty = bool(stream is not None and (stream.isatty() if tty is None else tty))
        self.interval = 0.1 if self.tty else interval_s
        self.t0 = time.perf_counter()
        self._last = -math.inf
        self._shown: int | None = None
        self._closed = False

    def restart_clock(self) -> None:
        """Measure the rate from now (after a cluster start-up)."""
        self.t0 = time.perf_counter()

    def _line(self) -> str:
        el = time.perf_counter() - self.t0
        ran = self.done - self.start_done
        rate = ran / el if el > 0 else 0.0
        left = self.total - self.done
        eta = left / rate if rate > 0 else math.inf
        pct = 100.0 * self.done / self.total if self.total else 100.0
        if self.tty:
            width = 24
            fill = int(width * self.done / self.total) if self.total else width
            bar = "#" * fill + "-" * (width - fill)
            return (
                f"\rsweep [{bar}] {self.done}/{self.total} {pct:5.1f}%  {rate:7.1f} runs/s  ETA {_hms(eta)} "
            )
        return (
            f"sweep progress: {self.done}/{self.total} runs ({pct:.1f}%), {rate:.1f} runs/s, "
            f"elapsed {_hms(el)}, ETA {_hms(eta)}\n"
        )

    def update(self, added: int) -> None:
        self.done += added
        if self.stream is None:
            return
        now = time.perf_counter()
        if now - self._last >= self.interval or self.done >= self.total:
            self._last = now
            self._shown = self.done
            self.stream.write(self._line())
            self.stream.flush()

    def close(self) -> None:
        if self._closed or self.stream is None:
            return
        self._closed = True
        if self._shown != self.done and self.done > self.start_done:
            self.stream.write(self._line())
        if self.tty and self._shown is not None:
            self.stream.write("\n")
        self.stream.flush()


# --------------------------------------------------------------------------------------------
# Executors
# --------------------------------------------------------------------------------------------
ChunkResult = list[tuple[int, tuple[Any, ...], "bytes | None"]]


def _check_stop(stop: threading.Event | None) -> None:
    if stop is not None and stop.is_set():
        raise SweepInterrupted(getattr(stop, "signum", None), None, 0, 0)


class _Local:
    """Chunks through ``_core.simulate_batch`` on one engine thread (Rayon over all cores);
    the calling thread writes the ledger while the next chunk runs."""

    def __init__(self, threads: int) -> None:
        self.threads = threads
        self.description = (
            f"local, {'all cores' if threads == 0 else f'{threads} thread' + ('s' if threads > 1 else '')}"
        )

    def run(
        self,
        chunks: Sequence[list[tuple[int, str]]],
        every_s: float,
        columns: Sequence[str],
        handle: Callable[[ChunkResult], None],
        stop: threading.Event | None,
    ) -> list[tuple[list[int], str]]:
        q: queue.Queue[tuple[str, Any]] = queue.Queue()
        halt = threading.Event()
        slots = threading.Semaphore(2)  # at most two finished chunks waiting for the ledger

        def work() -> None:
            try:
                for ch in chunks:
                    while not slots.acquire(timeout=0.1):
                        if halt.is_set():
                            return
                    if halt.is_set():
                        return
                    q.put(("chunk", _run_chunk(ch, self.threads, every_s, columns)))
            except BaseException as e:  # noqa: BLE001 - handed to the calling thread
                q.put(("error", e))
            q.put(("end", None))

        th = threading.Thread(target=work, name=_ENGINE_THREAD, daemon=True)
        th.start()
        try:
            while True:
                _check_stop(stop)
                try:
                    kind, val = q.get(timeout=0.1)
                except queue.Empty:
                    continue
                if kind == "end":
                    break
                if kind == "error":
                    raise val
                slots.release()
                handle(val)
        finally:
            halt.set()
        return []

    def close(self) -> None:
        pass


#: Settings of the LocalCluster of ``--dask-local`` (its workers inherit them): chunks are equal
#: and CPU-bound, so the statistical profiler, work stealing and fast system monitoring only take
#: CPU from the runs (about 7 % of a 2-core machine with the defaults, under 1 % with these).
_LOCAL_CLUSTER_CONFIG: dict[str, Any] = {
    "distributed.worker.profile.enabled": False,
    "distributed.scheduler.work-stealing": False,
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.admin.tick.interval": "500ms",
    "distributed.worker.memory.monitor-interval": "1s",
}


class _Dask:
    """Chunks as Dask tasks on a LocalCluster or an existing scheduler, gathered with
    ``as_completed``; a chunk on a lost worker is recomputed by Dask."""

    def __init__(
        self, *, n_local: int | None, scheduler: str | None, client: Any, threads: int, retries: int
    ) -> None:
        self.threads = threads  # core threads per task (0: all cores of the worker's machine)
        self.retries = retries
        self._cluster = None
        self._own_client = client is None
        self.client = client
        if client is not None:
            self.description = (
                f"Dask client {getattr(client, 'scheduler', None) and client.scheduler.address}"
            )
        elif n_local is not None:
            self.description = f"Dask LocalCluster, {n_local} worker processes"
        else:
            self.description = f"Dask scheduler {scheduler}"
        self._n_local = n_local
        self._scheduler = scheduler
        self._starter: threading.Thread | None = None
        self._start_error: BaseException | None = None

    def start_in_background(self) -> None:
        """Start the cluster / connect on a thread; :meth:`wait_started` joins it."""

        def go() -> None:
            try:
                self.start()
            except BaseException as e:  # noqa: BLE001 - re-raised by wait_started
                self._start_error = e

        self._starter = threading.Thread(target=go, name="deploydyn-dask-start", daemon=True)
        self._starter.start()

    def wait_started(self, stop: threading.Event | None) -> None:
        if self._starter is None:
            self.start()
        else:
            while self._starter.is_alive():
                _check_stop(stop)
                self._starter.join(0.1)
        if self._start_error is not None:
            raise self._start_error
        _check_stop(stop)

    def start(self) -> None:
        if self.client is not None:
            return
        try:
            import distributed
        except ImportError:
            raise SweepRuntimeError('Dask is not installed: pip install "dask[distributed]"') from None
        import logging

        if self._n_local is not None:
            import dask

            with dask.config.set(_LOCAL_CLUSTER_CONFIG):
                self._cluster = distributed.LocalCluster(
                    n_workers=self._n_local,
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    dashboard_address=":0",
                    silence_logs=logging.ERROR,
                )
            self.client = distributed.Client(self._cluster)
            # The worker processes share our terminal's process group: let Ctrl-C reach only
            # this process, which shuts the cluster down cleanly.
            self.client.run(_ignore_sigint)
        else:
            import dask

            timeout = dask.config.get("distributed.comm.timeouts.connect")
            try:
                self.client = distributed.Client(self._scheduler, timeout=timeout)
            except (OSError, TimeoutError) as e:
                raise SweepRuntimeError(
                    f"--scheduler {self._scheduler}: cannot connect within {timeout} ({type(e).__name__}: {e})"
                ) from None
        self._check_workers()

    def _check_workers(self) -> None:
        from . import __version__

        try:
            info = self.client.run(_worker_info)
        except Exception as e:  # noqa: BLE001 - a worker without deploydyn, or none at all
            raise SweepRuntimeError(
                f"the Dask workers cannot run deploydyn ({type(e).__name__}: {e})"
            ) from None
        if not info:
            raise SweepRuntimeError(f"{self.description}: no Dask workers")
        versions = {v for v, _ in info.values()}
        if versions != {__version__}:
            sys.stderr.write(
                f"deploydyn: warning: Dask workers run deploydyn {', '.join(sorted(versions))}, "
                f"this process {__version__}\n"
            )

    def worker_pids(self) -> dict[str, int]:
        return {addr: pid for addr, (_, pid) in self.client.run(_worker_info).items()}

    def run(
        self,
        chunks: Sequence[list[tuple[int, str]]],
        every_s: float,
        columns: Sequence[str],
        handle: Callable[[ChunkResult], None],
        stop: threading.Event | None,
    ) -> list[tuple[list[int], str]]:
        import uuid

        from distributed import as_completed

        client = self.client
        slots = sum(client.nthreads().values()) or 1
        window = max(4, 2 * slots + 2)
        token = uuid.uuid4().hex[:8]
        todo = iter(enumerate(chunks))
        pending: dict[Any, list[tuple[int, str]]] = {}
        ac = as_completed(with_results=True, raise_errors=False)
        lost: list[tuple[list[int], str]] = []

        def submit_next() -> None:
            nxt = next(todo, None)
            if nxt is None:
                return
            ci, ch = nxt
            fut = client.submit(
                _run_chunk,
                ch,
                self.threads,
                every_s,
                tuple(columns),
                key=f"deploydyn-sweep-{token}-chunk-{ci}",
                retries=self.retries,
                pure=False,
            )
            pending[fut.key] = ch
            ac.add(fut)

        try:
            for _ in range(window):
                submit_next()
            while ac.count():
                _check_stop(stop)
                if not ac.has_ready():
                    time.sleep(0.01)
                    continue
                for fut, res in ac.next_batch(block=False):
                    ch = pending.pop(fut.key, None)
                    if ch is None:
                        continue
                    if fut.status == "finished":
                        handle(res)
                    else:
                        err = res[1] if isinstance(res, tuple) and len(res) == 3 else res
                        lost.append(([rid for rid, _ in ch], f"{type(err).__name__}: {err}"))
                    fut.release()
                    submit_next()
        finally:
            if pending:
                try:
                    client.cancel(list(_futures_of(ac)), force=True)
                except Exception:  # noqa: BLE001 - shutting down anyway
                    pass
        return lost

    def close(self) -> None:
        if self._starter is not None and self._starter.is_alive():
            self._starter.join(60)  # a cluster half started cannot be stopped; let it finish
        if self._own_client and self.client is not None:
            try:
                self.client.close(timeout=10)
            except Exception:  # noqa: BLE001
                pass
        if self._cluster is not None:
            try:
                self._cluster.close(timeout=20)
            except Exception:  # noqa: BLE001
                pass


def _futures_of(ac: Any) -> list[Any]:
    with ac.lock:
        return list(ac.futures)


# --------------------------------------------------------------------------------------------
# run_sweep
# --------------------------------------------------------------------------------------------
@dataclasses.dataclass
class SweepReport:
    """What :func:`run_sweep` did."""

    ledger: Path
    planned: int
    skipped: int  # already in the ledger before this call
    ran: int  # runs computed and added by this call
    lost: int  # runs of chunks that did not complete (not in the ledger; a rerun retries them)
    status_counts: dict[str, int]
    wall_s: float
    executor: str
    lost_errors: list[str] = dataclasses.field(default_factory=list)

    @property
    def complete(self) -> bool:
        return sum(self.status_counts.values()) >= self.planned


def _positive_int(name: str, value: Any, minimum: int) -> int:
    if not isinstance(value, int) or isinstance(value, bool) or value < minimum:
        raise _bad(name, value, f"is not an integer >= {minimum}", f"an integer >= {minimum}")
    return int(value)


def _meta_for(sw: Sweep) -> dict[str, str]:
    from . import __version__

    return {
        "sweep_file": sw.text,
        "sweep_sha256": sw.sha256,
        "sweep_path": os.path.abspath(sw.path) if sw.path else "",
        "base": sw.base_label,
        "base_scenario_json": sw.base.to_json(),
        "deploydyn_version": __version__,
        "mode": sw.mode,
        "n_runs": str(sw.n_runs),
        "seed": str(sw.seed),
        "parameters": json.dumps([p.to_json() for p in sw.params]),
        "timeseries_every_s": repr(sw.timeseries_every_s),
        "timeseries_columns": json.dumps(list(sw.timeseries_columns)),
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }


def _existing(out: Path, sw: Sweep, restart: bool) -> tuple[dict[str, str] | None, set[int]]:
    """The existing ledger's meta and completed run_ids; refuses a ledger of another sweep."""
    if out.exists() and not out.is_dir():
        raise _bad("--out", str(out), "is not a directory", "a directory for the sweep ledger")
    try:
        meta = read_meta(out)
    except LedgerError as e:
        if restart:
            return None, set()
        raise SweepError("--out", message=f"--out: {e}; allowed: --restart to replace it") from None
    if meta is None or restart:
        return meta, set()
    lp = ledger_path(out)
    if meta.get("sweep_sha256") != sw.sha256:
        raise SweepError(
            "--out",
            message=f"--out {out}: {lp} was written from a different sweep file (sha256 "
            f"{meta.get('sweep_sha256', '')[:12]}, this file {sw.sha256[:12]}); allowed: the same "
            "sweep file to resume, or --restart to discard the ledger and start over",
        )
    if meta.get("base_scenario_json") != sw.base.to_json():
        raise SweepError(
            "--out",
            message=f"--out {out}: the base scenario {json.dumps(sw.base_label)} changed since {lp} was "
            "written; allowed: the same base to resume, or --restart to discard the ledger and start over",
        )
    from . import __version__

    if meta.get("deploydyn_version") not in (None, __version__):
        sys.stderr.write(
            f"deploydyn: warning: {lp} was written by deploydyn {meta.get('deploydyn_version')}, "
            f"this is {__version__}; resuming anyway\n"
        )
    con = Ledger.open(out)
    try:
        done = con.done_ids()
    finally:
        con.close()
    return meta, done


def _remove_ledger(out: Path) -> None:
    for suffix in ("", "-wal", "-shm", "-journal"):
        p = Path(str(ledger_path(out)) + suffix)
        if p.exists():
            p.unlink()
    ts = out / TIMESERIES_DIR
    if ts.is_dir():
        shutil.rmtree(ts)


def run_sweep(
    sweep: Sweep | str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    restart: bool = False,
    chunk: int = DEFAULT_CHUNK,
    threads: int | None = None,
    dask_local: int | None = None,
    scheduler: str | None = None,
    client: Any = None,
    retries: int = 3,
    stop: threading.Event | None = None,
    on_chunk: Callable[[int, int], None] | None = None,
    quiet: bool = False,
    stdout: TextIO | None = None,
    stderr: TextIO | None = None,
) -> SweepReport:
    """Run (or resume) a sweep into ``out/sweep.sqlite``.

    Local by default (``simulate_batch`` on ``threads`` cores, 0/None = all); ``dask_local=N``
    starts a LocalCluster of N worker processes, ``scheduler="tcp://host:port"`` connects to a
    running one, ``client=`` uses a ``distributed.Client`` you made. Each chunk of ``chunk`` runs
    is committed when it completes; runs already in the ledger are skipped. A ledger of another
    sweep file (or base scenario) is refused unless ``restart=True`` (which discards it).
    ``on_chunk(added, in_ledger)`` is called after each commit. Setting ``stop`` makes the call
    raise :class:`SweepInterrupted` within about 0.1 s, keeping every committed chunk.
    """
    t_start = time.perf_counter()
    out_s = stdout if stdout is not None else sys.stdout
    err_s = stderr if stderr is not None else sys.stderr
    say = (lambda s: (out_s.write(s + "\n"), out_s.flush())) if not quiet else (lambda s: None)

    sw = sweep if isinstance(sweep, Sweep) else Sweep.from_file(sweep)
    chunk = _positive_int("--chunk", chunk, 1)
    if threads is not None:
        threads = _positive_int("--threads", threads, 0)
    retries = _positive_int("retries", retries, 0)
    if sum(x is not None for x in (dask_local, scheduler, client)) > 1:
        raise SweepError(
            "--dask-local",
            message="--dask-local, --scheduler: give at most one; "
            "allowed: local (default), --dask-local N or --scheduler URL",
        )
    if dask_local is not None:
        dask_local = _positive_int("--dask-local", dask_local, 1)
    if scheduler is not None and not re.match(r"^([a-z][a-z0-9+]*://)?[^\s/]+(:\d+)?/?$", str(scheduler)):
        raise _bad("--scheduler", scheduler, "is not a scheduler address", "tcp://host:port")
    out = Path(out)

    samples = sw.sample()
    meta, done = _existing(out, sw, restart)
    todo = [rid for rid in range(sw.n_runs) if rid not in done]
    executor: _Local | _Dask
    if dask_local is None and scheduler is None and client is None:
        executor = _Local(0 if threads is None else threads)  # 0: all cores
    else:
        executor = _Dask(
            n_local=dask_local,
            scheduler=scheduler,
            client=client,
            threads=1 if threads is None else threads,
            retries=retries,
        )

    # The run plan, first.
    name = sw.path or "<sweep>"
    say(
        f"sweep {name}: {sw.mode} sampling, {sw.n_runs} runs"
        + (f", seed {sw.seed}" if sw.mode == "random" else "")
        + f", base {json.dumps(sw.base_label)} ({sw.base.get('simulation.method')}, "
        f"t_end {sw.base.get('simulation.t_end_s'):g} s)"
    )
    for line in sw.describe():
        say(line)
    lp = ledger_path(out)
    if restart and meta is not None:
        state = "existing ledger discarded (--restart)"
    elif meta is None:
        state = "new"
    else:
        state = f"resuming, {len(done)} of {sw.n_runs} runs already done"
    say(f"  ledger {lp}: {state}")
    n_chunks = -(-len(todo) // chunk)
    if todo:
        say(f"  {len(todo)} runs to run in {n_chunks} chunks of up to {chunk}: {executor.description}")
    else:
        say(f"  nothing to run: all {sw.n_runs} runs are in the ledger")

    if isinstance(executor, _Dask) and todo:
        executor.start_in_background()  # the cluster starts while the scenarios are validated
    try:
        specs = sw.specs(samples, todo, stop)  # every scenario validated before anything runs
    except BaseException:
        executor.close()
        raise

    try:
        if restart:
            _remove_ledger(out)
        if meta is not None and not restart:
            ledger = Ledger.open(out)
        else:
            ledger = Ledger.create(out, {p.key: p.sql_type for p in sw.params}, _meta_for(sw))
    except BaseException:
        executor.close()
        raise
    ts_dir = out / TIMESERIES_DIR
    if sw.timeseries_every_s > 0:
        ts_dir.mkdir(exist_ok=True)
    progress = Progress(sw.n_runs, len(done), None if quiet else err_s)
    state_box = {"added": 0}
    lost: list[tuple[list[int], str]] = []

    def handle(rows: ChunkResult) -> None:
        recs = []
        for rid, metrics, blob in rows:
            if blob is not None:
                target = ts_dir / f"run_{rid}.npz"
                tmp = ts_dir / f".run_{rid}.npz.tmp-{os.getpid()}"
                tmp.write_bytes(blob)
                os.replace(tmp, target)
            recs.append((rid, *samples[rid], *metrics))
        added = ledger.add_chunk(recs)
        state_box["added"] += added
        progress.update(len(rows))
        if on_chunk is not None:
            on_chunk(added, len(done) + state_box["added"])

    chunks = [specs[i : i + chunk] for i in range(0, len(specs), chunk)]
    try:
        if chunks:
            if isinstance(executor, _Dask):
                executor.wait_started(stop)
                progress.restart_clock()
            lost = executor.run(chunks, sw.timeseries_every_s, sw.timeseries_columns, handle, stop)
        progress.close()
    except SweepInterrupted as e:
        progress.close()
        raise SweepInterrupted(getattr(stop, "signum", None), lp, ledger.count(), sw.n_runs) from e
    finally:
        try:
            counts = ledger.status_counts()
        except Exception:  # noqa: BLE001 - reporting only
            counts = {}
        ledger.close()
        executor.close()
    lost_ids = [rid for ids, _ in lost for rid in ids]
    rep = SweepReport(
        ledger=lp,
        planned=sw.n_runs,
        skipped=len(done),
        ran=state_box["added"],
        lost=len(lost_ids),
        status_counts={str(k): int(v) for k, v in counts.items()},
        wall_s=time.perf_counter() - t_start,
        executor=executor.description,
        lost_errors=[m for _, m in lost],
    )
    return rep


def engine_busy() -> bool:
    """True while a local sweep's engine thread is still inside the core (after an interrupt)."""
    return any(t.name == _ENGINE_THREAD and t.is_alive() for t in threading.enumerate())


# --------------------------------------------------------------------------------------------
# Reading the ledger back
# --------------------------------------------------------------------------------------------
def _read_ledger(
    directory: str | os.PathLike[str],
) -> tuple[dict[str, str], list[str], list[tuple[Any, ...]], dict[str, str]]:
    import sqlite3

    d = Path(directory)
    try:
        meta = read_meta(d)
    except LedgerError as e:
        raise SweepError(str(d), message=str(e)) from None
    if meta is None:
        raise SweepError(
            str(d),
            message=f"{d}: no sweep ledger ({LEDGER_NAME}) here; allowed: a directory written by deploydyn sweep",
        )
    con = sqlite3.connect(f"file:{ledger_path(d)}?mode=ro", uri=True, timeout=30.0)
    try:
        cur = con.execute("SELECT * FROM runs ORDER BY run_id")
        names = [c[0] for c in cur.description]
        rows = cur.fetchall()
        types = {str(r[1]): str(r[2]).upper() for r in con.execute("PRAGMA table_info(runs)")}
    finally:
        con.close()
    return meta, names, rows, types


def load_sweep(directory: str | os.PathLike[str]) -> Any:
    """The ledger of a sweep as a pandas DataFrame, one row per run, sorted by ``run_id``.

    Columns: ``run_id`` (int64), the varied keys (float64, or string for a string key), the
    metrics (float64; ``rhs_evals`` Int64), ``status`` and ``error`` (string; error is <NA>
    when a run has no message). ``df.attrs`` holds the mode, the parameters and the sweep file.
    """
    import pandas as pd

    meta, names, rows, types = _read_ledger(directory)
    cols = list(zip(*rows, strict=True)) if rows else [() for _ in names]
    data: dict[str, Any] = {}
    for name, values in zip(names, cols, strict=True):
        t = types.get(name, "")
        if name == "run_id":
            data[name] = pd.Series(np.asarray(values, dtype=np.int64), dtype="int64")
        elif t == "INTEGER":
            data[name] = pd.Series(list(values), dtype="Int64")
        elif t == "REAL":
            data[name] = pd.Series(np.asarray([np.nan if v is None else v for v in values], dtype=np.float64))
        else:
            data[name] = pd.Series(list(values), dtype="string")
    df = pd.DataFrame(data, columns=names)
    df.attrs = {
        "mode": meta.get("mode", ""),
        "parameters": [p["key"] for p in json.loads(meta.get("parameters", "[]"))],
        "n_runs": int(meta.get("n_runs", "0") or 0),
        "deploydyn_version": meta.get("deploydyn_version", ""),
        "sweep_sha256": meta.get("sweep_sha256", ""),
    }
    return df


def load_timeseries(directory: str | os.PathLike[str], run_id: int) -> dict[str, np.ndarray]:
    """The decimated time series of one run (``DIR/timeseries/run_<id>.npz``): column -> array."""
    p = Path(directory) / TIMESERIES_DIR / f"run_{int(run_id)}.npz"
    if not p.is_file():
        raise SweepError(
            str(p),
            message=f"{p}: no time series for run {run_id} (metrics.timeseries_every_s = 0, or the run is not done)",
        )
    with np.load(p, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def export_sweep(
    directory: str | os.PathLike[str], fmt: str, output: str | os.PathLike[str] | None = None
) -> Path:
    """Write the ledger as ``csv`` or ``parquet`` (default ``DIR/sweep.csv|.parquet``)."""
    if fmt not in ("csv", "parquet"):
        raise _bad("--format", fmt, "is not an export format", "csv | parquet")
    df = load_sweep(directory)
    target = Path(output) if output is not None else Path(directory) / f"sweep.{fmt}"
    if target.is_dir():
        raise _bad("--output", str(target), "is a directory", "a file path")
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(f".{target.name}.tmp-{os.getpid()}")
    try:
        if fmt == "csv":
            df.to_csv(tmp, index=False)
        else:
            try:
                import pyarrow  # noqa: F401
            except ImportError:
                raise SweepRuntimeError("parquet export needs pyarrow: pip install pyarrow") from None
            df.to_parquet(tmp, index=False, engine="pyarrow")
        os.replace(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()
    return target


# --------------------------------------------------------------------------------------------
# sweep-plot
# --------------------------------------------------------------------------------------------
_STATUS_STYLE = {"ok": ("#1f77b4", "o"), "inaccurate": ("#ff7f0e", "s"), "failed": ("#d62728", "x")}


def pd_isna(v: Any) -> bool:
    import pandas as pd

    return bool(pd.isna(v))


def _group_colors(n: int) -> list[Any]:
    from matplotlib import colormaps

    if n <= 10:
        return [colormaps["tab10"](i) for i in range(n)]
    return [colormaps["viridis"](i / max(n - 1, 1)) for i in range(n)]


def _safe(name: str) -> str:
    return re.sub(r"[^\w.-]+", "_", name).strip("_")


def plot_sweep(
    directory: str | os.PathLike[str],
    x: str,
    y: str,
    z: str | None = None,
    *,
    agg: str = "mean",
    output: str | os.PathLike[str] | None = None,
) -> Path:
    """Draw one figure of a sweep and write it (PNG unless ``output`` ends in .svg or .pdf).

    * ``x`` a column, ``y`` a numeric column: a scatter of y against x, coloured by status, or
      by ``z`` (a numeric column) with a colour bar when ``z`` is given.
    * ``x`` and ``y`` both grid keys (``mode = "grid"``): a heatmap of ``z`` (required) over the
      grid; runs that share a cell (other keys varied too) are combined with ``agg``
      (mean | median | min | max).

    Default output: ``DIR/plot_<y>_vs_<x>.png`` (scatter), ``DIR/heatmap_<z>_<x>_<y>.png``.
    """
    df = load_sweep(directory)
    params = list(df.attrs.get("parameters", []))
    allowed_cols = ["run_id", *params, *METRICS]

    def col(opt: str, name: str | None) -> str | None:
        if name is None:
            return None
        c = canonical_key(name) if canonical_key(name) in df.columns else name
        if c not in allowed_cols:
            raise _bad(
                opt,
                name,
                f"is not a column of this sweep{_suggest(name, allowed_cols)}",
                ", ".join(allowed_cols),
            )
        return c

    cx, cy, cz = col("--x", x), col("--y", y), col("--z", z)
    assert cx is not None and cy is not None
    if agg not in ("mean", "median", "min", "max"):
        raise _bad("--agg", agg, "is not an aggregation", "mean | median | min | max")
    grid = df.attrs.get("mode") == "grid"
    heat = grid and cx in params and cy in params

    def numeric(c: str | None) -> bool:
        return c is not None and (df[c].dtype.kind in "fiu" or str(df[c].dtype) == "Int64")

    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.5, 5.2), dpi=120, layout="constrained")
    ax = fig.add_subplot()
    n = len(df)
    if heat:
        if cx == cy:
            raise _bad("--y", y, "is the same key as --x", "another grid key")
        if cz is None:
            raise SweepError(
                "--z",
                message=f"--z: is missing: --x {cx} and --y {cy} are both grid keys, so the plot is a heatmap "
                f"of --z METRIC; allowed: {', '.join(METRICS)}",
            )
        if not numeric(cz):
            raise _bad("--z", z, "is not a numeric column", ", ".join(METRICS))
        table = df.pivot_table(index=cy, columns=cx, values=cz, aggfunc=agg, dropna=False)
        vals = table.to_numpy(dtype=float)
        im = ax.imshow(vals, origin="lower", aspect="auto", cmap="viridis", interpolation="nearest")
        ax.set_xticks(
            range(table.shape[1]), [_fmt(v) for v in table.columns], rotation=45 if table.shape[1] > 8 else 0
        )
        ax.set_yticks(range(table.shape[0]), [_fmt(v) for v in table.index])
        if vals.size <= 150:
            finite = vals[np.isfinite(vals)]
            mid = float(np.mean([finite.min(), finite.max()])) if finite.size else 0.0
            for (i, j), v in np.ndenumerate(vals):
                if np.isfinite(v):
                    ax.text(
                        j,
                        i,
                        f"{v:.3g}",
                        ha="center",
                        va="center",
                        fontsize=7,
                        color="white" if v < mid else "black",
                    )
        cb = fig.colorbar(im, ax=ax)
        cb.set_label(cz + (f" ({agg})" if len(df) > vals.size else ""))
        ax.set_title(f"{cz} over the grid — {n} runs", fontsize=10)
        default = f"heatmap_{_safe(cz)}_{_safe(cx)}_{_safe(cy)}.png"
    else:
        if not numeric(cy):
            raise _bad(
                "--y", y, "is not a numeric column", ", ".join([*(p for p in params if numeric(p)), *METRICS])
            )
        groups = sorted(set(df[cz].dropna())) if cz is not None else []
        discrete = cz is not None and (not numeric(cz) or len(groups) <= 8)
        if cz is not None and not numeric(cz) and len(groups) > 12:
            raise _bad(
                "--z",
                z,
                f"is a text column with {len(groups)} values",
                "a numeric column, or a key with at most 12 values",
            )
        xs = df[cx]
        if numeric(cx):
            xv = xs.to_numpy(dtype=float, na_value=np.nan)
        else:
            cats = sorted(set(xs.dropna()))
            pos = {c: i for i, c in enumerate(cats)}
            xv = np.array([pos.get(v, np.nan) if isinstance(v, str) else np.nan for v in xs], dtype=float)
            ax.set_xticks(range(len(cats)), cats)
        yv = df[cy].to_numpy(dtype=float, na_value=np.nan)
        shown = np.isfinite(xv) & np.isfinite(yv)
        ms = 14 if n > 2000 else 22
        if discrete:
            zs = df[cz].to_numpy(dtype=object)
            shown &= np.array([not pd_isna(v) for v in zs])
            colors = _group_colors(len(groups))
            for g, color in zip(groups, colors, strict=True):
                m = shown & np.array([v == g for v in zs])
                ax.scatter(
                    xv[m], yv[m], s=ms, color=color, linewidths=0, label=f"{cz} = {_fmt(g)} ({int(m.sum())})"
                )
            ax.legend(loc="best", fontsize=8)
        elif cz is not None:
            zv = df[cz].to_numpy(dtype=float, na_value=np.nan)
            shown &= np.isfinite(zv)
            sc = ax.scatter(xv[shown], yv[shown], c=zv[shown], s=ms, cmap="viridis", linewidths=0)
            fig.colorbar(sc, ax=ax).set_label(cz)
        else:
            status = df["status"].astype(str).to_numpy()
            for st, (color, marker) in _STATUS_STYLE.items():
                m = shown & (status == st)
                if m.any():
                    ax.scatter(
                        xv[m],
                        yv[m],
                        s=ms,
                        c=color,
                        marker=marker,
                        label=f"{st} ({int(m.sum())})",
                        linewidths=0 if marker != "x" else 1.0,
                    )
            ax.legend(loc="best", fontsize=8)
        missing = int(n - shown.sum())
        note = f", {missing} without a value not shown" if missing else ""
        ax.set_title(f"{cy} vs {cx} — {n} runs ({df.attrs.get('mode', '')} sweep{note})", fontsize=10)
        ax.grid(True, alpha=0.35, linewidth=0.6)
        default = f"plot_{_safe(cy)}_vs_{_safe(cx)}" + (f"_by_{_safe(cz)}" if cz else "") + ".png"
    ax.set_xlabel(cx)
    ax.set_ylabel(cy)
    target = Path(output) if output is not None else Path(directory) / default
    fmt = target.suffix.lower().lstrip(".") or "png"
    if fmt not in ("png", "svg", "pdf"):
        raise _bad(
            "--output", str(target), "has an unknown image type", "a path ending in .png, .svg or .pdf"
        )
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(f".{target.name}.tmp-{os.getpid()}")
    try:
        fig.savefig(tmp, format=fmt, metadata={"Software": None} if fmt == "png" else None)
        os.replace(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()
    return target
