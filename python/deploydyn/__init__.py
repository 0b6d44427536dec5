"""deploydyn: attitude motion of a spacecraft while parts of it deploy.

Ring antennas unwound from a tape drum, tape booms, hinged panels, slides and tabulated bodies,
any number of them, each by its own programme.

    import deploydyn as dd
    res = dd.simulate(dd.Scenario.paper())
    print(res.summary["turn_deg"], res["wy_rad_s"][-1])

The engine is the Rust extension ``deploydyn._core``; this package adds the scenario schema and
its validation (:class:`Scenario`, :class:`ConfigError`), the API (:func:`simulate`,
:func:`simulate_batch`, :class:`Result`), result files (:func:`load_results`), sweep ledgers (:func:`load_sweep`) and the figures
(``deploydyn.plots``, which imports matplotlib only when used).
"""

from __future__ import annotations

import sys as _sys

_argv0 = (getattr(_sys, "argv", None) or [""])[0]  # an embedding interpreter may have no argv
if _argv0 == "-m" or _argv0.endswith(("/deploydyn", "\\deploydyn.exe")):
    # Run as the command (``python -m deploydyn``: Python documents argv[0] as "-m" while the
    # module is being located; or the console script): until cli.main installs its handlers, a
    # Ctrl-C is one line and exit 130, not a traceback out of the import machinery.
    from ._startsig import install as _install

    _install()

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover
    from ._version import __version__
    from .api import simulate, simulate_batch
    from .config import ConfigError, Scenario
    from .design import DesignResult, design
    from .errors import DeploydynWarning, SimulationError
    from .io import ResultsError, load_results
    from .results import COLUMNS, Result
    from .sweeps import load_sweep

#: Name -> submodule. Imported on first use (PEP 562), so that ``python -m deploydyn`` and the
#: console script reach ``cli.main`` (which installs the signal handlers) before numpy and the
#: core are loaded: a Ctrl-C in the first 0.15 s is then one line, not a traceback.
_LAZY = {
    "__version__": "_version",
    "simulate": "api",
    "simulate_batch": "api",
    "ConfigError": "config",
    "Scenario": "config",
    "DesignResult": "design",
    "design": "design",
    "DeploydynWarning": "errors",
    "SimulationError": "errors",
    "ResultsError": "io",
    "load_results": "io",
    "COLUMNS": "results",
    "Result": "results",
    "load_sweep": "sweeps",
}


def __getattr__(name: str):
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module 'deploydyn' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(f".{mod}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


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
