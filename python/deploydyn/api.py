"""Python API: run scenarios and hold their results.

    import deploydyn as dd
    res = dd.simulate(dd.Scenario.paper())
    res.t, res["wy_rad_s"], res.summary["max_dKN_kgm2_s"]

Arrays are time-major: ``res.data`` has shape (n_rows, n_columns), one row per output time.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from . import _core
from .config import DEFAULT_MAX_ROWS, ConfigError, Scenario

__all__ = ["COLUMNS", "Result", "simulate", "simulate_batch", "as_scenario"]

#: The output columns, in order (the header of ``timeseries.csv``); defined once, in the core
#: (``deploydyn_core::sim::COLUMNS``). The tests compare it with the contract of the issue.
COLUMNS: tuple[str, ...] = tuple(_core.COLUMNS)


def as_scenario(scenario: Scenario | Mapping[str, Any] | str | os.PathLike[str]) -> Scenario:
    """Coerce a Scenario, a dict (``Scenario.from_dict``) or a TOML path (``from_toml``)."""
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, Mapping):
        return Scenario.from_dict(scenario)
    if isinstance(scenario, (str, os.PathLike)):
        return Scenario.from_toml(scenario)
    raise TypeError(
        f"expected a Scenario, a dict or a path to a TOML file, got {type(scenario).__name__}"
    )


def _clean(v: Any) -> Any:
    """JSON-safe copy: numpy scalars and arrays to Python, non-finite floats to None."""
    t = type(v)
    # exact-type fast paths first (the core returns plain Python objects; ABC checks are slow)
    if t is float:
        return v if math.isfinite(v) else None
    if t is dict:
        return {str(k): _clean(x) for k, x in v.items()}
    if t is list or t is tuple:
        return [_clean(x) for x in v]
    if v is None or t is int or t is str or t is bool:
        return v
    if isinstance(v, Mapping):
        return {str(k): _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    if isinstance(v, np.ndarray):
        return _clean(v.tolist())
    if isinstance(v, np.generic):
        return _clean(v.item())
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def _summary(
    core_summary: Mapping[str, Any],
    scenario: Scenario | None,
    n_rows: int | None,
    scenario_json: str | None = None,
) -> dict:
    """summary.json: version and status first, then the core's fields, then the scenario
    (decoded from ``scenario_json`` when the caller already has it)."""
    from . import __version__

    core = _clean(dict(core_summary))
    out: dict[str, Any] = {
        "deploydyn_version": __version__,
        "status": core.pop("status", "failed"),
        "message": core.pop("message", None),
    }
    out.update(core)
    if n_rows is not None:
        out["n_rows"] = int(n_rows)
        out["columns"] = list(COLUMNS)
    if scenario_json is not None:
        out["scenario"] = json.loads(scenario_json)
    else:
        out["scenario"] = scenario.to_dict() if scenario is not None else None
    return out


class Result:
    """The outcome of one run.

    Attributes: ``t`` (output times, s), ``data`` (n_rows x n_columns, float64), ``columns``,
    ``summary`` (the ``summary.json`` fields), ``scenario``, ``status`` ("ok" | "inaccurate" |
    "failed"), ``success``, ``message``, ``nfev``. ``res["wy_rad_s"]`` gives one column.
    """

    def __init__(
        self,
        columns: Iterable[str],
        data: Any,
        summary: Mapping[str, Any],
        scenario: Scenario | None,
    ) -> None:
        self._columns = tuple(columns)
        arr = np.asarray(data, dtype=np.float64)
        if arr.ndim != 2 or arr.shape[1] != len(self._columns):
            arr = arr.reshape(-1, len(self._columns)) if arr.size else np.zeros((0, len(self._columns)))
        arr.setflags(write=False)
        self._data = arr
        self._index = {c: i for i, c in enumerate(self._columns)}
        self._summary = dict(summary)
        self._scenario = scenario

    # -- arrays ----------------------------------------------------------------------------
    @property
    def columns(self) -> list[str]:
        return list(self._columns)

    @property
    def data(self) -> np.ndarray:
        """All outputs, shape (n_rows, n_columns), read-only."""
        return self._data

    @property
    def t(self) -> np.ndarray:
        """Output times [s]."""
        return self._data[:, 0]

    def __getitem__(self, column: str) -> np.ndarray:
        try:
            return self._data[:, self._index[column]]
        except KeyError:
            import difflib

            close = difflib.get_close_matches(str(column), self._columns, n=1)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            raise KeyError(f"no column {column!r}{hint}") from None

    def __contains__(self, column: object) -> bool:
        return column in self._index

    def __len__(self) -> int:
        return int(self._data.shape[0])

    def keys(self) -> list[str]:
        return self.columns

    # -- run information -------------------------------------------------------------------
    @property
    def summary(self) -> dict[str, Any]:
        return self._summary

    @property
    def scenario(self) -> Scenario | None:
        return self._scenario

    @property
    def status(self) -> str:
        return str(self._summary.get("status", "failed"))

    @property
    def success(self) -> bool:
        """True when the integration reached t_end_s (status "ok" or "inaccurate")."""
        return self.status in ("ok", "inaccurate")

    @property
    def message(self) -> str | None:
        return self._summary.get("message")

    @property
    def nfev(self) -> int:
        """Number of right-hand-side evaluations."""
        return int(self._summary.get("rhs_evals") or 0)

    # -- output ----------------------------------------------------------------------------
    def to_csv(self, path: str | os.PathLike[str]) -> None:
        """Write ``timeseries.csv`` (header = columns, full double precision)."""
        from .io import write_csv

        write_csv(self, path)

    def __repr__(self) -> str:
        return (
            f"Result(status={self.status!r}, rows={len(self)}, "
            f"t_end={float(self.t[-1]) if len(self) else float('nan'):g} s, nfev={self.nfev})"
        )


def _result(raw: Mapping[str, Any], scenario: Scenario | None) -> Result:
    columns = list(raw.get("columns") or COLUMNS)
    data = raw.get("data")
    if data is None:
        data = np.zeros((0, len(columns)))
    data = np.asarray(data, dtype=np.float64)
    summary = _summary(raw.get("summary") or {}, scenario, data.shape[0])
    return Result(columns, data, summary, scenario)


def simulate(
    scenario: Scenario | Mapping[str, Any] | str | os.PathLike[str],
    *,
    max_rows: int = DEFAULT_MAX_ROWS,
) -> Result:
    """Run one scenario (a Scenario, a dict or a TOML path) and return its :class:`Result`.

    Invalid input raises :class:`deploydyn.ConfigError` before anything runs. Numerical trouble
    is not an exception: the result has ``status == "failed"``, the reason in ``message`` and
    the rows computed up to the failure.
    """
    sc = as_scenario(scenario)
    sc.check_limits(max_rows)
    try:
        raw = _core.simulate(sc.to_json())
    except ValueError as e:
        raise ConfigError.from_message(str(e)) from None
    return _result(raw, sc)


def _failed_summary(message: str, scenario: Scenario | None) -> dict[str, Any]:
    s = _summary({"status": "failed", "message": message}, scenario, None)
    return s


def simulate_batch(
    scenarios: Iterable[Scenario | Mapping[str, Any] | str | os.PathLike[str]],
    threads: int | None = None,
    full: bool = False,
    *,
    max_rows: int = DEFAULT_MAX_ROWS,
) -> list[Any]:
    """Run many scenarios in parallel in the Rust core (the GIL is released).

    Returns, in input order, summary dicts (``full=False``) or :class:`Result` objects
    (``full=True``). A run that fails, or a scenario that is invalid, gives an entry with
    ``status == "failed"`` and the error in ``message``; nothing is raised for it.
    """
    threads = 0 if threads is None else int(threads)  # 0: the core uses every core
    if threads < 0:
        raise ValueError(f"threads: {threads!r} must be >= 0 (0 or None: all cores)")
    prepared: list[tuple[Scenario | None, int | None, str | None]] = []
    specs: list[str] = []
    for item in scenarios:
        sc: Scenario | None = None
        try:
            sc = as_scenario(item)
            sc.check_limits(max_rows)
        except (ConfigError, TypeError) as e:
            prepared.append((sc, None, str(e)))
            continue
        prepared.append((sc, len(specs), None))
        specs.append(sc.to_json())
    raws = _core.simulate_batch(specs, threads, bool(full)) if specs else []
    out: list[Any] = []
    for i, (sc, j, err) in enumerate(prepared):
        if j is None:
            summary = _failed_summary(err or "invalid scenario", sc)
            entry: Any = Result(COLUMNS, np.zeros((0, len(COLUMNS))), summary, sc) if full else summary
        else:
            raw = raws[j]
            if full:
                entry = _result(raw, sc)
            else:
                summ = raw.get("summary") or {}
                entry = _summary(summ, sc, None, specs[j])
        if isinstance(entry, dict):
            entry["index"] = i
        else:
            entry.summary["index"] = i
        out.append(entry)
    return out
