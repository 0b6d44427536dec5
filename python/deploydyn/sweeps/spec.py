"""Sweep files: parsing and validation of a sweep TOML, its run plan and its sampling.

A sweep file names a base scenario, how to sample the varied keys and what to keep::

    base = "paper"                    # "paper" or a scenario TOML, relative to this file
    [sampling]
    mode = "random"                   # random | grid | lhs | sobol | halton | saltelli | morris
    n = 1000                          # runs (saltelli: base samples, morris: trajectories)
    seed = 1
    [vary]                            # key paths (deploydyn.keypath), [i] picks a vector component
    "initial.rate_rel_orbital_rad_s[0]" = { uniform = [-0.05, 0.05] }
    "initial.rate_rel_orbital_rad_s[1]" = { normal = [0.0, 0.01] }
    "antenna.tape_linear_density_kg_m" = { truncnormal = [0.148, 0.01, 0.13, 0.16] }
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

from .. import keypath
from .._extras import need
from .._util import a_type, fmt_value, is_number, nesting_depth, suggest
from ..config import Scenario
from ..errors import ConfigError, SweepError, SweepInterrupted
from .ledger import PLAN_DEFAULTS, TIMESERIES_DIR, plan_record
from ..results import COLUMNS

__all__ = [
    "CUBE_MODES",
    "MAX_DEPTH",
    "MAX_FILE_BYTES",
    "MAX_RUNS",
    "MODES",
    "PLAN_MODES",
    "Param",
    "Sweep",
    "canonical_key",
    "runs_of",
    "unit_design",
]

#: Most runs one sweep file may plan (their specs are held in memory, about 1 kB each).
MAX_RUNS = 1_000_000
#: Largest sweep (and base scenario) file read, in bytes (16 MiB): ``/dev/zero`` or a huge file
#: is refused instead of being read until memory runs out.
MAX_FILE_BYTES = 16 * 1024 * 1024
#: Deepest nesting of tables and arrays accepted in a sweep file (a scenario needs 4).
MAX_DEPTH = 32

_TOP_KEYS = ("base", "sampling", "vary", "metrics")
_SAMPLING_KEYS = ("mode", "n", "seed", "calc_second_order", "levels")
_METRICS_KEYS = ("timeseries_every_s", "timeseries_columns")
_DISTS = ("uniform", "normal", "values", "truncnormal", "normal_vec")
#: Sampling modes. "random": independent draws per key; "grid": the product of values lists;
#: "lhs" | "sobol" | "halton": SciPy ``stats.qmc`` designs in the unit cube mapped through each
#: distribution's inverse CDF; "saltelli" | "morris": SALib sample plans for
#: ``deploydyn sweep-sensitivity`` (see :mod:`deploydyn.sweeps.sensitivity`).
MODES = ("random", "grid", "lhs", "sobol", "halton", "saltelli", "morris")
#: The modes whose runs are the rows of a unit-cube design (one column per varied key).
CUBE_MODES = ("lhs", "sobol", "halton", "saltelli", "morris")
#: The modes whose plan ``deploydyn sweep-sensitivity`` analyses.
PLAN_MODES = ("saltelli", "morris")


def _bad(key: str, value: Any, problem: str, allowed: str = "") -> SweepError:
    return SweepError(key, value, problem, allowed)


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
    if data is None or nesting_depth(data, MAX_DEPTH) > MAX_DEPTH:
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


def _quiet_warnings() -> Any:
    """A context in which SciPy's and SALib's "n is not a power of 2" warnings stay silent (the
    plan line says so instead)."""
    import warnings

    ctx = warnings.catch_warnings()
    ctx.__enter__()
    warnings.simplefilter("ignore", UserWarning)
    return ctx


def unit_design(
    mode: str, n: int, d: int, seed: int, *, calc_second_order: bool = True, levels: int = 4
) -> np.ndarray:
    """The design of a cube mode in the unit cube: shape (runs, d), every entry in (0, 1).

    ``lhs``: ``scipy.stats.qmc.LatinHypercube`` (scrambled: one point per stratum of width 1/n
    in every dimension, at a random place in it); ``sobol``: scrambled ``qmc.Sobol``
    (``random_base2`` when n is a power of 2); ``halton``: scrambled ``qmc.Halton``; all seeded
    with ``rng=seed``. ``saltelli``: ``SALib.sample.sobol.sample(problem, n,
    calc_second_order=..., scramble=True, seed=seed)``, n(2d+2) rows (n(d+2) without second
    order). ``morris``: ``SALib.sample.morris.sample(problem, n, num_levels=levels, seed=seed)``,
    n(d+1) rows, its grid level k/(levels-1) taken as the probability (k + 0.5)/levels, the centre
    of the k-th of ``levels`` equal-probability strata (so that unbounded distributions stay finite).
    """
    if mode in ("lhs", "sobol", "halton"):
        qmc = need("scipy.stats.qmc", f"{mode} sampling")
        ctx = _quiet_warnings()
        try:
            if mode == "lhs":
                u = qmc.LatinHypercube(d, scramble=True, rng=seed).random(n)
            elif mode == "halton":
                u = qmc.Halton(d, scramble=True, rng=seed).random(n)
            else:
                eng = qmc.Sobol(d, scramble=True, rng=seed)
                u = eng.random_base2(n.bit_length() - 1) if n & (n - 1) == 0 else eng.random(n)
        finally:
            ctx.__exit__(None, None, None)
        return np.asarray(u, dtype=np.float64)
    problem = {"num_vars": d, "names": [f"x{i}" for i in range(d)], "bounds": [[0.0, 1.0]] * d}
    if mode == "saltelli":
        salib_sobol = need("SALib.sample.sobol", "saltelli sampling")
        ctx = _quiet_warnings()
        try:
            u = salib_sobol.sample(problem, n, calc_second_order=calc_second_order, scramble=True, seed=seed)
        finally:
            ctx.__exit__(None, None, None)
        return np.asarray(u, dtype=np.float64)
    if mode == "morris":
        salib_morris = need("SALib.sample.morris", "morris sampling")
        ctx = _quiet_warnings()
        try:
            g = salib_morris.sample(problem, n, num_levels=levels, seed=seed)
        finally:
            ctx.__exit__(None, None, None)
        k = np.rint(np.asarray(g, dtype=np.float64) * (levels - 1))
        return (k + 0.5) / levels
    raise ValueError(f"{mode} sampling has no unit-cube design")


def runs_of(mode: str, n: int, d: int, calc_second_order: bool = True) -> int:
    """Runs of a cube-mode plan of ``n`` (base samples for saltelli, trajectories for morris)."""
    if mode == "saltelli":
        return n * (2 * d + 2 if calc_second_order else d + 2)
    if mode == "morris":
        return n * (d + 1)
    return n



# --------------------------------------------------------------------------------------------
# The sweep file
# --------------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Param:
    """One varied key (one dimension of the sampling): ``dist`` is "uniform" (args lo, hi),
    "normal" (mean, std), "truncnormal" (mean, std, lo, hi) or "values" (the values).

    A whole-vector dispersion (``{ normal_vec = [means, stds] }``) is one "normal" Param per
    component, keyed ``key[i]``, with ``group`` the vector's key.
    """

    key: str
    dist: str
    args: tuple[Any, ...]
    sql_type: str  # "REAL" | "TEXT"
    group: str | None = None

    def describe(self) -> str:
        a = [fmt_value(x) for x in self.args[:8]]
        if self.dist == "uniform":
            return f"uniform [{a[0]}, {a[1]})"
        if self.dist == "normal":
            tail = f" (component of normal_vec {self.group})" if self.group else ""
            return f"normal mean {a[0]}, std {a[1]}{tail}"
        if self.dist == "truncnormal":
            return f"truncnormal mean {a[0]}, std {a[1]} on [{a[2]}, {a[3]}]"
        shown = ", ".join(a) + (", ..." if len(self.args) > 8 else "")
        return f"values [{shown}] ({len(self.args)})"

    def to_json(self) -> dict[str, Any]:
        d = {"key": self.key, "dist": self.dist, "args": list(self.args), "type": self.sql_type}
        if self.group is not None:
            d["group"] = self.group
        return d

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> Param:
        """The Param of one entry of a ledger's ``parameters`` meta (:meth:`to_json`)."""
        return cls(str(d["key"]), str(d["dist"]), tuple(d["args"]), str(d.get("type", "REAL")), d.get("group"))

    def ppf(self, u: Sequence[float] | np.ndarray) -> list[Any]:
        """The values at probabilities ``u`` in [0, 1): the inverse CDF of the distribution
        (``values``: the value of index ``floor(u * len)``, a uniform choice)."""
        uu = np.asarray(u, dtype=np.float64)
        if self.dist == "values":
            idx = np.minimum((uu * len(self.args)).astype(np.int64), len(self.args) - 1)
            return [self.args[int(i)] for i in np.maximum(idx, 0)]
        if self.dist == "uniform":
            lo, hi = self.args
            return [float(x) for x in np.minimum(lo + uu * (hi - lo), np.nextafter(hi, lo))]
        stats = need("scipy", f"{self.dist} sampling").stats
        if self.dist == "normal":
            x = stats.norm.ppf(uu, loc=self.args[0], scale=self.args[1])
        else:
            mean, sd, lo, hi = self.args
            x = np.clip(stats.truncnorm.ppf(uu, (lo - mean) / sd, (hi - mean) / sd, loc=mean, scale=sd), lo, hi)
        return [float(v) for v in x]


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
    calc_second_order: bool = True  # saltelli: second-order indices (N(2D+2) runs, else N(D+2))
    levels: int = 4  # morris: grid levels
    n_base: int = 0  # saltelli: base samples N; morris: trajectories; else the runs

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

    @property
    def plan(self) -> dict[str, Any] | None:
        """The sample plan of a saltelli or morris sweep (recorded in the ledger's
        ``sample_plan`` meta, so that the analysis regenerates the same design); None otherwise."""
        if self.mode not in PLAN_MODES:
            return None
        return plan_record(
            self.mode,
            {"n": self.n_base, "seed": self.seed, "calc_second_order": self.calc_second_order, "levels": self.levels},
            self.keys,
        )

    def unit_sample(self) -> np.ndarray:
        """The design of a cube mode in the unit cube, shape (runs, keys), in plan order: what
        :meth:`sample` maps through each key's inverse CDF (see :func:`unit_design`)."""
        if self.mode not in CUBE_MODES:
            raise ValueError(f"{self.mode} sampling has no unit-cube design")
        return unit_design(self.mode, self.n_base, len(self.params), self.seed,
                           calc_second_order=self.calc_second_order, levels=self.levels)

    def sample(self) -> list[tuple[Any, ...]]:
        """The value of every varied key for every run, in plan order (``run_id`` = index).

        Grid mode: the cartesian product of the ``values`` lists, in file order, the last key
        varying fastest. Random mode: each key draws from its own NumPy Generator seeded with
        ``SeedSequence(seed, spawn_key=(crc32(key),))``, so a key's draws do not depend on the
        other keys, on their order or on ``n`` (run k is the same for any n > k). Cube modes
        (lhs, sobol, halton, saltelli, morris): row k of :meth:`unit_sample` through each key's
        inverse CDF (:meth:`Param.ppf`; column j is the j-th key in file order).
        """
        if self.mode == "grid":
            return [tuple(r) for r in itertools.product(*(p.args for p in self.params))]
        if self.mode in CUBE_MODES:
            u = self.unit_sample()
            design = [p.ppf(u[:, j]) for j, p in enumerate(self.params)]
            for p, col in zip(self.params, design, strict=True):
                if p.dist != "values":
                    bad = next((x for x in col if not math.isfinite(x)), None)
                    if bad is not None:  # pragma: no cover - designs stay inside (0, 1)
                        raise _bad(f"vary.{json.dumps(p.key)}", bad, "drew a value that is not finite", "narrower bounds")
            return list(zip(*design, strict=True))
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
            elif p.dist == "truncnormal":
                cols.append(p.ppf(rng.random(n)))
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
        """The run plan's parameter lines (and the design of a cube mode)."""
        width = max([len(k) for k in self.keys] + [10])
        lines = []
        d = len(self.params)
        n = self.n_base
        pow2 = n & (n - 1) == 0
        if self.mode in ("lhs", "sobol", "halton"):
            name = {"lhs": "Latin hypercube", "sobol": "Sobol' sequence", "halton": "Halton sequence"}[self.mode]
            note = "" if self.mode != "sobol" or pow2 else " (n is not a power of 2: the balance properties do not hold)"
            lines.append(f"  design: scrambled {name} (scipy.stats.qmc), {n} points in {d} dimensions, seed {self.seed}{note}")
        elif self.mode == "saltelli":
            order = "with" if self.calc_second_order else "without"
            note = "" if pow2 else " (N is not a power of 2: convergence is slower)"
            lines.append(
                f"  design: Saltelli/Sobol' (SALib), N = {n} base samples x (D = {d}), {order} second order "
                f"-> {self.n_runs} runs, seed {self.seed}{note}; analyse with deploydyn sweep-sensitivity --method sobol"
            )
        elif self.mode == "morris":
            lines.append(
                f"  design: Morris (SALib), {n} trajectories x ({d} + 1), {self.levels} levels -> {self.n_runs} runs, "
                f"seed {self.seed}; analyse with deploydyn sweep-sensitivity --method morris"
            )
        lines += [f"  {p.key:<{width}}  {p.describe()}" for p in self.params]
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
            f"is {a_type(value)}, expected a string",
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
    if data is None or nesting_depth(data, MAX_DEPTH) > MAX_DEPTH:
        raise SweepError(
            "base",
            message=f"{where}: {p}: nests tables or arrays deeper than {MAX_DEPTH} levels; "
            f"allowed: at most {MAX_DEPTH} levels (a scenario needs 4)",
        )
    try:
        # file=True: a base file that leaves out the carrier warns as `deploydyn run` does (the CLI says it)
        return Scenario.from_dict(data, base_dir=os.path.dirname(os.path.abspath(p)), file=True), value
    except ConfigError as e:
        raise SweepError("base", message=f"{where}: {e.message}") from None


def _numbers(dwhere: str, arg: Any, count: int, what: str) -> list[float]:
    if not isinstance(arg, list) or len(arg) != count or not all(is_number(x) for x in arg):
        raise _bad(dwhere, arg, f"is not {what}", f"an array of {count} finite numbers {what}")
    vals = [float(x) for x in arg]
    if not all(math.isfinite(x) for x in vals):
        raise _bad(dwhere, arg, "is not finite", f"an array of {count} finite numbers {what}")
    return vals


def _uniform_args(dwhere: str, a: float, b: float) -> None:
    if not a < b:
        raise _bad(dwhere, [a, b], "needs lo < hi", "[lo, hi] with lo < hi")
    if not math.isfinite(b - a):
        raise _bad(dwhere, [a, b], "is wider than double range (hi - lo overflows)", "[lo, hi] with hi - lo <= 1.7e308")


def _normal_args(dwhere: str, a: float, b: float) -> None:
    if not b > 0:
        raise _bad(dwhere, [a, b], "needs std > 0", "[mean, std] with std > 0")
    if not math.isfinite(abs(a) + 40.0 * b):
        raise _bad(dwhere, [a, b], "can draw values beyond double range", "[mean, std] with |mean| + 40 std <= 1.7e308")


def _parse_param(raw_key: Any, spec: Any, base: Scenario, mode: str, known: Sequence[str]) -> list[Param]:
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
    vec_spec = isinstance(spec, Mapping) and "normal_vec" in spec
    if isinstance(current, list) and not vec_spec:
        eg = f"{key}[0]"
        raise _bad(
            where,
            raw_key,
            f"is an array of {len(current)} values: vary one component at a time, or the whole vector",
            f'an index, e.g. "{eg}", or {{ normal_vec = [[means], [stds]] }}',
        )
    if isinstance(current, list):
        sql_type = "VECTOR"
    elif is_number(current):
        sql_type = "REAL"
    elif isinstance(current, str):
        sql_type = "TEXT"
    else:
        raise _bad(
            where,
            raw_key,
            f"is {a_type(current)} key, which cannot be varied",
            "a number or a string key",
        )
    allowed_tables = (
        "{ uniform = [lo, hi] }, { normal = [mean, std] }, { truncnormal = [mean, std, lo, hi] } "
        "or { values = [v1, v2, ...] }"
    )
    if mode == "grid":
        allowed_tables = (
            "{ values = [v1, v2, ...] } (grid mode runs the cartesian product of the values lists)"
        )
    if sql_type == "TEXT":
        allowed_tables = '{ values = ["a", "b", ...] } (a string key)'
    if not isinstance(spec, Mapping):
        raise _bad(where, spec, f"is {a_type(spec)}, expected a table", allowed_tables)
    given = [k for k in spec if k in _DISTS]
    for k in spec:
        if k not in _DISTS:
            raise _bad(
                f"{where}.{k}",
                spec[k],
                f"is not a distribution{suggest(str(k), _DISTS)}",
                " | ".join(_DISTS),
            )
    if len(given) != 1:
        raise _bad(where, dict(spec), "must give exactly one distribution", allowed_tables)
    dist = given[0]
    arg = spec[dist]
    dwhere = f"{where}.{dist}"
    if dist == "normal_vec":
        if mode == "grid":
            raise _bad(dwhere, arg, "is a normal_vec distribution, not allowed in grid mode", allowed_tables)
        if sql_type != "VECTOR":
            eg = "{ normal = [mean, std] }" if sql_type == "REAL" else allowed_tables
            raise _bad(dwhere, arg, "is a whole-vector dispersion for a key that is not a vector", eg)
        m = len(current)
        if not all(is_number(c) for c in current):
            raise _bad(
                where, raw_key, "is not a vector of numbers (a matrix?)", "a vector key, e.g. initial.rate_rel_orbital_rad_s"
            )
        shape = f"[[{m} means], [{m} stds]]"
        if not isinstance(arg, list) or len(arg) != 2:
            raise _bad(dwhere, arg, f"is not {shape}", f"two arrays of {m} finite numbers: the means and the stds")
        means = _numbers(f"{dwhere}[0]", arg[0], m, f"(the {m} means)")
        sds = _numbers(f"{dwhere}[1]", arg[1], m, f"(the {m} stds)")
        out = []
        for i, (mu, sd) in enumerate(zip(means, sds, strict=True)):
            _normal_args(f"{dwhere}[1][{i}]", mu, sd)
            out.append(Param(f"{key}[{i}]", "normal", (mu, sd), "REAL", group=key))
        return out
    if dist in ("uniform", "normal", "truncnormal"):
        if mode == "grid":
            raise _bad(dwhere, arg, f"is a {dist} distribution, not allowed in grid mode", allowed_tables)
        if sql_type == "TEXT":
            raise _bad(dwhere, arg, f"is a {dist} distribution for a string key", allowed_tables)
        what = {"uniform": "[lo, hi]", "normal": "[mean, std]", "truncnormal": "[mean, std, lo, hi]"}[dist]
        vals = _numbers(dwhere, arg, 4 if dist == "truncnormal" else 2, what)
        a, b = vals[0], vals[1]
        if dist == "uniform":
            _uniform_args(dwhere, a, b)
        if dist in ("normal", "truncnormal"):
            _normal_args(dwhere, a, b)
        if dist == "truncnormal":
            lo, hi = vals[2], vals[3]
            if not lo < hi:
                raise _bad(dwhere, arg, "needs lo < hi", "[mean, std, lo, hi] with lo < hi")
            if not (lo - a) / b < 37.0 or not (hi - a) / b > -37.0:
                raise _bad(
                    dwhere, arg, "has its bounds more than 37 std from the mean on one side (no probability left)",
                    "[mean, std, lo, hi] with lo < mean + 37 std and hi > mean - 37 std",
                )
        return [Param(key, dist, tuple(vals), sql_type)]
    if not isinstance(arg, list) or not arg:
        raise _bad(dwhere, arg, "is not a non-empty array", "an array of one or more values")
    if sql_type == "VECTOR":  # pragma: no cover - refused above
        raise _bad(dwhere, arg, "is a values list for a vector key", "an index, or normal_vec")
    out_vals: list[Any] = []
    for i, v in enumerate(arg):
        if sql_type == "REAL":
            if not is_number(v) or not math.isfinite(float(v)):
                raise _bad(
                    f"{dwhere}[{i}]",
                    v,
                    f"is {a_type(v)}, expected a finite number",
                    "finite numbers (a numeric key)",
                )
            out_vals.append(float(v))
        else:
            if not isinstance(v, str):
                raise _bad(
                    f"{dwhere}[{i}]", v, f"is {a_type(v)}, expected a string", "strings (a string key)"
                )
            out_vals.append(v)
    return [Param(key, dist, tuple(out_vals), sql_type)]


def _anchor_files(p: Param, base_dir: str) -> Param:
    """A varied table path (``bodies.X.file``, ``bodies.X.law.file``) made absolute against the
    sweep file's folder, as the base scenario's own paths are against the base's."""
    if p.sql_type != "TEXT" or not p.key.endswith(".file"):
        return p
    args = tuple(v if os.path.isabs(v) else os.path.abspath(os.path.join(base_dir, v)) for v in p.args)
    return dataclasses.replace(p, args=args)


def varied_files(sw: Sweep) -> list[tuple[str, str]]:
    """``(key, path)`` of every table file a sweep's ``values`` lists name."""
    return [(p.key, v) for p in sw.params if p.sql_type == "TEXT" and p.key.endswith(".file") for v in p.args]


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
            "is missing" if sampling is None else f"is {a_type(sampling)}, expected a table",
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
    if mode not in MODES:
        raise _bad(
            "sampling.mode",
            mode,
            "is missing" if mode is None else "is not a sampling mode",
            " | ".join(json.dumps(m) for m in MODES),
        )
    seed = sampling.get("seed", PLAN_DEFAULTS["seed"])
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise _bad("sampling.seed", seed, "is not an integer >= 0", "an integer >= 0")
    n = sampling.get("n")
    n_what = {"saltelli": "the number of base samples N", "morris": "the number of trajectories"}.get(
        mode, "the number of runs"
    )
    if mode != "grid":
        if n is None:
            raise SweepError(
                "sampling.n",
                message=f"sampling.n: is missing; allowed: {n_what}, an integer >= 1 ({mode} mode)",
            )
        if not isinstance(n, int) or isinstance(n, bool) or not 1 <= n <= MAX_RUNS:
            raise _bad(
                "sampling.n",
                n,
                "is not an integer in 1..MAX_RUNS".replace("MAX_RUNS", str(MAX_RUNS)),
                f"an integer from 1 to {MAX_RUNS} ({n_what})",
            )
        if mode == "morris" and n < 2:
            raise _bad("sampling.n", n, "is fewer than 2 trajectories", "an integer >= 2 (morris: trajectories)")
    elif n is not None:
        raise _bad(
            "sampling.n",
            n,
            "is only for random mode and the sampled modes",
            "no n in grid mode: the grid runs the cartesian product of the values lists",
        )
    cso = sampling.get("calc_second_order", PLAN_DEFAULTS["calc_second_order"])
    if "calc_second_order" in sampling and mode != "saltelli":
        raise _bad("sampling.calc_second_order", cso, f"is only for saltelli mode, not {mode}", "no calc_second_order")
    if not isinstance(cso, bool):
        raise _bad("sampling.calc_second_order", cso, "is not a boolean", "true (N(2D+2) runs) | false (N(D+2) runs)")
    levels = sampling.get("levels", PLAN_DEFAULTS["levels"])
    if "levels" in sampling and mode != "morris":
        raise _bad("sampling.levels", levels, f"is only for morris mode, not {mode}", "no levels")
    if not isinstance(levels, int) or isinstance(levels, bool) or not 2 <= levels <= 1000 or levels % 2:
        raise _bad("sampling.levels", levels, "is not an even integer in 2..1000", "an even integer >= 2, e.g. 4")

    vary = data.get("vary")
    if not isinstance(vary, Mapping) or not vary:
        raise _bad(
            "vary",
            vary,
            "is missing or empty" if not vary else f"is {a_type(vary)}, expected a table",
            '[vary] with at least one "table.key" = { ... } entry',
        )
    known = _scenario_keys(base) + [k for k in _scenario_keys(Scenario.paper()) if k.startswith("antenna.")]
    params: list[Param] = []
    seen: dict[str, str] = {}
    for raw_key, spec in vary.items():
        for p in map(lambda q: _anchor_files(q, base_dir), _parse_param(raw_key, spec, base, mode, known)):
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
        n_runs = runs_of(mode, int(n), len(params), cso)  # type: ignore[arg-type]  # checked above
        if n_runs > MAX_RUNS:
            raise _bad(
                "sampling.n",
                n,
                f"plans {n_runs} runs ({mode}, {len(params)} keys), more than the limit of {MAX_RUNS}",
                "a smaller n",
            )
    # an extra that is missing is said now, before anything is created
    if mode in ("lhs", "sobol", "halton") or (mode != "random" and any(p.dist != "values" for p in params)):
        need("scipy", f"{mode} sampling")
    if any(p.dist == "truncnormal" for p in params):
        need("scipy", "truncnormal sampling")
    if mode in PLAN_MODES:
        need("SALib", f"{mode} sampling")

    metrics = data.get("metrics", {})
    if not isinstance(metrics, Mapping):
        raise _bad(
            "metrics", metrics, f"is {a_type(metrics)}, expected a table", ", ".join(_METRICS_KEYS)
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
        calc_second_order=cso,
        levels=int(levels),
        n_base=n_runs if mode == "grid" else int(n),  # type: ignore[arg-type]
    )
