"""Python API: run scenarios and hold their results.

    import deploydyn as dd
    res = dd.simulate(dd.Scenario.paper())
    res.t, res["wy_rad_s"], res.summary["max_dKN_kgm2_s"]

Arrays are time-major: ``res.data`` has shape (n_rows, n_columns), one row per output time.
:class:`Result` and :data:`COLUMNS` are defined in :mod:`deploydyn.results` (re-exported here).
"""

from __future__ import annotations

import json
import math
import os
import warnings
from collections.abc import Callable, Iterable, Mapping
from typing import Any

import numpy as np

from . import _core
from ._version import __version__
from .config import DEFAULT_MAX_ROWS, ConfigError, Scenario, check_int_arg, check_max_rows
from .errors import DeploydynWarning
from .results import COLUMNS, Result

__all__ = ["COLUMNS", "Result", "simulate", "simulate_batch", "as_scenario"]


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
    columns: list[str] | None = None,
) -> dict:
    """summary.json: version and status first, then the core's fields, then the scenario
    (decoded from ``scenario_json`` when the caller already has it)."""
    core = _clean(dict(core_summary))
    out: dict[str, Any] = {
        "deploydyn_version": __version__,
        "status": core.pop("status", "failed"),
        "message": core.pop("message", None),
    }
    out.update(core)
    notes = scenario.input_warnings if scenario is not None else []
    if notes:  # Python's own (the carrier a scenario file leaves out) before the core's
        out["warnings"] = notes + list(out.get("warnings") or [])
    if n_rows is not None:
        out["n_rows"] = int(n_rows)
        out["columns"] = list(columns) if columns is not None else list(COLUMNS)
    if scenario_json is not None:
        out["scenario"] = json.loads(scenario_json)
    else:
        out["scenario"] = scenario.to_dict() if scenario is not None else None
    return out


def _result(raw: Mapping[str, Any], scenario: Scenario | None) -> Result:
    columns = list(raw.get("columns") or COLUMNS)
    data = raw.get("data")
    if data is None:
        data = np.zeros((0, len(columns)))
    data = np.asarray(data, dtype=np.float64)
    summary = _summary(raw.get("summary") or {}, scenario, data.shape[0], columns=columns)
    mp = (raw["massprops_columns"], raw["massprops"]) if "massprops" in raw else None
    return Result(columns, data, summary, scenario, massprops=mp)


def simulate(
    scenario: Scenario | Mapping[str, Any] | str | os.PathLike[str],
    *,
    max_rows: int = DEFAULT_MAX_ROWS,
    warn: bool = True,
    massprops: bool = False,
    progress: Callable[[float], Any] | None = None,
    method: str | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    t_end_s: float | None = None,
    step_s: float | None = None,
    output_step_s: float | None = None,
    max_step_s: float | None = None,
) -> Result:
    """Run one scenario (a Scenario, a dict or a TOML path) and return its :class:`Result`.

    Invalid input raises :class:`deploydyn.ConfigError` before anything runs. What the run
    finds allowed but probably unintended (a programme cut off by ``t_end_s``, one that never
    starts, an RK4 step too coarse) is a :class:`DeploydynWarning` (``warn=False`` keeps them
    only in ``summary["warnings"]``); Ctrl-C stops the run with ``KeyboardInterrupt``.
    Keyword overrides of ``[simulation]`` as in ``solve_ivp``: ``method``, ``rtol``, ``atol``,
    ``t_end_s``, ``step_s``, ``output_step_s``, ``max_step_s`` (validated like any change).
    ``progress(t_s)`` is called every 50 ms with the simulated time reached.
    ``massprops=True`` also keeps the system mass-property table (``Result.massprops``,
    ``to_pandas(kind="massprops")``). Numerical trouble
    is not an exception: the result has ``status == "failed"``, the reason in ``message`` and
    the rows computed up to the failure.
    """
    max_rows = check_max_rows(max_rows)
    sc = as_scenario(scenario)
    over = {
        f"simulation.{k}": v
        for k, v in (
            ("method", method), ("rtol", rtol), ("atol", atol), ("t_end_s", t_end_s), ("step_s", step_s),
            ("output_step_s", output_step_s), ("max_step_s", max_step_s),
        )
        if v is not None
    }  # fmt: skip
    if over:
        sc = sc.with_changes(over)
    raw = _core.simulate(sc.to_json(), max_rows, bool(massprops), progress)  # ConfigError / KeyboardInterrupt
    res = _result(raw, sc)
    if warn:
        for w in res.summary.get("warnings") or []:
            warnings.warn(w, DeploydynWarning, stacklevel=2)
    return res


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
    # 0: the core uses every core
    threads = 0 if threads is None else check_int_arg("threads", threads, 0, None, "an integer >= 0 (0 or None: all cores)")
    max_rows = check_max_rows(max_rows)
    cpus = os.cpu_count() or 1
    if threads > cpus:
        warnings.warn(
            f"simulate_batch: threads={threads} is more than the {cpus} CPUs; using {cpus}",
            DeploydynWarning,
            stacklevel=2,
        )
        threads = cpus
    prepared: list[tuple[Scenario | None, int | None, str | None]] = []
    specs: list[str] = []
    for item in scenarios:
        sc: Scenario | None = None
        try:
            sc = as_scenario(item)
        except (ConfigError, TypeError) as e:
            prepared.append((sc, None, str(e)))
            continue
        prepared.append((sc, len(specs), None))
        specs.append(sc.to_json())
    raws = _core.simulate_batch(specs, threads, bool(full), max_rows) if specs else []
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
