"""The outcome of one run: :class:`Result` (time-major arrays, the summary, the scenario) and
its CSV form.

Every module that reads or writes results (the API, result files, AEM, figures, the report)
imports the type from here; ``deploydyn.Result`` and ``deploydyn.api.Result`` re-export it.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from . import _core
from .config import Scenario

__all__ = ["COLUMNS", "Result", "write_csv"]

#: The output columns, in order (the header of ``timeseries.csv``); defined once, in the core
#: (``deploydyn_core::sim::COLUMNS``). The tests compare it with the contract of the issue.
COLUMNS: tuple[str, ...] = tuple(_core.COLUMNS)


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
        write_csv(self, path)

    def __repr__(self) -> str:
        return (
            f"Result(status={self.status!r}, rows={len(self)}, "
            f"t_end={float(self.t[-1]) if len(self) else float('nan'):g} s, nfev={self.nfev})"
        )


def write_csv(result: Result, path: str | os.PathLike[str]) -> None:
    """One row per output time, the contract header, every value with repr precision."""
    data = result.data
    with open(path, "w", encoding="ascii", newline="\n") as fh:
        fh.write(",".join(result.columns) + "\n")
        chunk = 4096
        for start in range(0, data.shape[0], chunk):
            rows = data[start : start + chunk].tolist()
            fh.write("".join(",".join(map(repr, row)) + "\n" for row in rows))
