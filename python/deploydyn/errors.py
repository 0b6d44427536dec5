"""The package's exception types, in one module that imports no other module of the package
except the helpers, so that every layer (key paths, scenarios, sweeps) can raise them.

They are re-exported where they were first defined: ``deploydyn.ConfigError`` and
``deploydyn.config.ConfigError``; ``deploydyn.sweeps.SweepError``, ``SweepRuntimeError`` and
``SweepInterrupted``. :class:`MissingExtraError` is defined beside the optional imports that raise
it (``deploydyn._extras``, below every other module) and re-exported here.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from ._extras import MissingExtraError
from ._util import one_line, short_repr

__all__ = ["ConfigError", "DeploydynWarning", "MissingExtraError", "SimulationError", "SweepError", "SweepInterrupted", "SweepRuntimeError"]

_NO_VALUE = object()


class ConfigError(ValueError):
    """An invalid scenario value.

    The message is one line, ``<key.path>: <value!r> <problem>; allowed: <what>``; the key path
    is also available as :attr:`key` (and the offending value as :attr:`value`).
    """

    def __init__(
        self,
        key: str,
        value: Any = _NO_VALUE,
        problem: str = "",
        allowed: str = "",
        *,
        message: str | None = None,
    ) -> None:
        self.key = key
        self.value = None if value is _NO_VALUE else value
        self.problem = problem
        self.allowed = allowed
        if message is None:
            parts = [f"{key}:"]
            if value is not _NO_VALUE:
                parts.append(short_repr(value))
            if problem:
                parts.append(problem)
            message = " ".join(parts)
            if allowed:
                message += f"; allowed: {allowed}"
        self.message = one_line(message)
        super().__init__(self.message)

    @classmethod
    def from_core(cls, key: str, value_text: str, problem: str, allowed: str) -> ConfigError:
        """The error of the Rust core's structured ``CoreError::Config`` (the binding calls
        this): the value arrives already formatted, so it is shown verbatim."""
        err = cls(key, message=f"{key}: {value_text} {problem}" + (f"; allowed: {allowed}" if allowed else ""))
        err.value = value_text
        err.problem = problem
        err.allowed = allowed
        return err

    @classmethod
    def from_message(cls, message: str) -> ConfigError:
        """Wrap a ``"key.path: ..."`` message (e.g. a ``ValueError`` from the Rust core)."""
        text = one_line(message)
        m = re.match(r"^([A-Za-z_][\w.\[\]]*):\s", text)
        key = m.group(1) if m else "scenario"
        return cls(key, message=text)

    def __reduce__(self):  # keep the exception picklable (multiprocessing, pytest-xdist)
        return (_rebuild_config_error, (self.key, self.message))


def _rebuild_config_error(key: str, message: str) -> ConfigError:
    return ConfigError(key, message=message)


class DeploydynWarning(UserWarning):
    """A run did what was asked, but probably not what was meant (the message names the key)."""


class SimulationError(RuntimeError):
    """The engine refused or could not start a run for a reason other than invalid input."""


class SweepError(ConfigError):
    """Bad sweep input (a sweep-file value, an option, a generated scenario): one line naming
    the key, the value and what is allowed. The CLI exits with code 2."""


class SweepRuntimeError(RuntimeError):
    """The sweep could not be carried out (Dask scheduler unreachable, workers without
    deploydyn, chunks lost). The CLI exits with code 1."""

    def __init__(self, message: str) -> None:
        super().__init__(one_line(message))


class SweepInterrupted(Exception):
    """Raised by :func:`run_sweep` when its ``stop`` event is set (the CLI's SIGINT/SIGTERM)."""

    def __init__(self, signum: int | None, ledger: Path | None, in_ledger: int, planned: int) -> None:
        super().__init__("sweep interrupted")
        self.signum = signum
        self.ledger = ledger
        self.in_ledger = in_ledger
        self.planned = planned
