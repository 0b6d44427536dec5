"""Optional dependencies: each feature names the extra that installs it.

``pip install deploydyn`` installs the engine, the API and the CLI (numpy, tomli-w); figures,
the report, Dask, Parquet, data frames and analysis come with extras. A feature whose extra is
missing raises :class:`MissingExtraError`, which the CLI prints as one line with exit code 2.
"""

from __future__ import annotations

import importlib
import importlib.util
from types import ModuleType

#: feature module -> (extra, what it is for)
EXTRAS: dict[str, tuple[str, str]] = {
    "matplotlib": ("plot", "figures"),
    "plotly": ("report", "the HTML report"),
    "dask": ("dask", "Dask sweeps"),
    "distributed": ("dask", "Dask sweeps"),
    "pyarrow": ("parquet", "Parquet files"),
    "pandas": ("data", "data frames"),
    "xarray": ("data", "xarray datasets"),
    "h5netcdf": ("data", "NetCDF files"),
    "scipy": ("analysis", "sampling, analysis and design"),
    "SALib": ("analysis", "sensitivity analysis"),
    "czml3": ("export", "CZML export"),
    "cma": ("design", "programme design"),
    "pymoo": ("design", "programme design"),
}


class MissingExtraError(ImportError):
    """A feature needs an optional dependency that is not installed (also
    ``deploydyn.errors.MissingExtraError``)."""

    def __init__(self, feature: str, extra: str) -> None:
        self.feature = feature
        self.extra = extra
        super().__init__(f"{feature} needs the '{extra}' extra: pip install 'deploydyn[{extra}]'")


def available(module: str) -> bool:
    """True when ``module`` can be imported (without importing it)."""
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def need(module: str, feature: str | None = None) -> ModuleType:
    """Import ``module`` or raise :class:`MissingExtraError` naming the extra to install."""
    try:
        return importlib.import_module(module)
    except ImportError:
        extra, what = EXTRAS.get(module.split(".")[0], ("all", module))
        raise MissingExtraError(feature or what, extra) from None
