"""deploydyn: attitude motion of a spacecraft while a ring antenna unwinds from a tape drum.

    import deploydyn as dd
    res = dd.simulate(dd.Scenario.paper())
    print(res.summary["turn_deg"], res["wy_rad_s"][-1])

The engine is the Rust extension ``deploydyn._core``; this package adds the scenario schema and
its validation (:class:`Scenario`, :class:`ConfigError`), the API (:func:`simulate`,
:func:`simulate_batch`, :class:`Result`), result files (:func:`load_results`), sweep ledgers (:func:`load_sweep`) and the figures
(``deploydyn.plots``, which imports matplotlib only when used).
"""

from __future__ import annotations

from ._version import __version__
from .api import simulate, simulate_batch
from .config import ConfigError, Scenario
from .design import DesignResult, design
from .errors import DeploydynWarning, SimulationError
from .io import ResultsError, load_results
from .results import COLUMNS, Result
from .sweeps import load_sweep

__all__ = [
    "COLUMNS",
    "ConfigError",
    "DesignResult",
    "DeploydynWarning",
    "Result",
    "ResultsError",
    "Scenario",
    "SimulationError",
    "__version__",
    "design",
    "load_results",
    "load_sweep",
    "simulate",
    "simulate_batch",
]
