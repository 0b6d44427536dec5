"""Parameter sweeps: the sweep file (:mod:`deploydyn.sweeps.spec`), the run loop
(:mod:`deploydyn.sweeps.run`), its executors (:mod:`deploydyn.sweeps.executors`, local or Dask),
the results ledger (:mod:`deploydyn.sweeps.ledger`), the plots (:mod:`deploydyn.sweeps.plots`) and
the sensitivity analysis (:mod:`deploydyn.sweeps.sensitivity`).

What the run loop's module offers is re-exported here (``deploydyn.sweeps.run_sweep``,
``load_sweep``, ``load_timeseries``, ``plot_sweep``, ``export_sweep``, ...).
"""

from __future__ import annotations

from ..config import ConfigError, Scenario
from ..errors import SweepError, SweepInterrupted, SweepRuntimeError
from .executors import engine_busy
from .ledger import LEDGER_NAME, METRICS, LedgerError, load_sweep, load_timeseries, metrics_from_summary
from .plots import plot_sweep
from .run import DEFAULT_CHUNK, SweepReport, export_sweep, run_sweep
from .spec import MAX_RUNS, Param, Sweep, canonical_key

__all__ = [
    "DEFAULT_CHUNK",
    "LEDGER_NAME",
    "MAX_RUNS",
    "METRICS",
    "ConfigError",
    "LedgerError",
    "Param",
    "Scenario",
    "Sweep",
    "SweepError",
    "SweepInterrupted",
    "SweepReport",
    "SweepRuntimeError",
    "canonical_key",
    "engine_busy",
    "export_sweep",
    "load_sweep",
    "load_timeseries",
    "metrics_from_summary",
    "plot_sweep",
    "run_sweep",
]
