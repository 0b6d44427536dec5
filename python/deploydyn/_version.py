"""The package version, read once from the core (``deploydyn.__version__`` re-exports it).

Modules that write the version into their outputs import it from here, not from the package
``__init__``, so that no module of the package imports the package itself.
"""

from __future__ import annotations

from . import _core

__all__ = ["__version__"]

__version__: str = _core.version()
