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

__all__ = ["COLUMNS", "Result", "dcm_from_quat", "split_unit", "write_csv", "write_csv_table"]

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
        massprops: tuple[Iterable[str], Any] | None = None,
    ) -> None:
        self._massprops: tuple[tuple[str, ...], np.ndarray] | None = None
        if massprops is not None:
            mcols = tuple(massprops[0])
            marr = np.asarray(massprops[1], dtype=np.float64).reshape(-1, len(mcols))
            marr.setflags(write=False)
            self._massprops = (mcols, marr)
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

    @property
    def massprops(self) -> tuple[list[str], np.ndarray] | None:
        """The system mass-property history ``(columns, data)`` (``MASSPROPS_COLUMNS``: mass,
        r_C, Θ^C, dΘ^C/dt, K_r^C, dK_r^C/dt at the output times), when the run kept it
        (``simulate(..., massprops=True)``), else None."""
        if self._massprops is None:
            return None
        return list(self._massprops[0]), self._massprops[1]

    # -- output ----------------------------------------------------------------------------
    def to_csv(self, path: str | os.PathLike[str]) -> None:
        """Write ``timeseries.csv`` (header = columns, full double precision)."""
        write_csv(self, path)

    def to_pandas(self, kind: str = "timeseries") -> Any:
        """A pandas DataFrame indexed by time ``t_s`` with the unit-suffixed columns:
        ``kind="timeseries"`` (every column of ``timeseries.csv``) or ``"massprops"`` (the system
        mass-property table; run with ``massprops=True``). Needs the ``data`` extra."""
        from ._extras import need

        pd = need("pandas", "Result.to_pandas")
        cols, data = self._table(kind)
        df = pd.DataFrame(np.array(data[:, 1:]), columns=list(cols[1:]), index=pd.Index(np.array(data[:, 0]), name="t_s"))
        df.attrs["status"] = self.status
        return df

    def to_xarray(self, kind: str = "timeseries") -> Any:
        """An xarray Dataset with a ``time`` coordinate [s] and one variable per column, each
        with its ``units`` attribute (from the column's suffix); the scenario and the summary
        are JSON attributes. Needs the ``data`` extra."""
        import json

        from ._extras import need

        xr = need("xarray", "Result.to_xarray")
        cols, data = self._table(kind)
        t = np.array(data[:, 0])
        variables = {}
        for j, c in enumerate(cols[1:], start=1):
            name, unit = split_unit(c)
            variables[c] = ("time", np.array(data[:, j]), {"units": unit, "long_name": name})
        ds = xr.Dataset(variables, coords={"time": ("time", t, {"units": "s", "long_name": "time since epoch_utc"})})
        ds.attrs["deploydyn_version"] = str(self._summary.get("deploydyn_version", ""))
        ds.attrs["status"] = self.status
        ds.attrs["summary_json"] = json.dumps({k: v for k, v in self._summary.items() if k != "scenario"})
        ds.attrs["scenario_json"] = json.dumps(self._scenario.to_dict() if self._scenario is not None else None)
        return ds

    def _table(self, kind: str) -> tuple[tuple[str, ...], np.ndarray]:
        if kind == "timeseries":
            return self._columns, self._data
        if kind == "massprops":
            if self._massprops is None:
                raise ValueError("kind: 'massprops' is not in this result; allowed: run with simulate(..., massprops=True)")
            return self._massprops
        raise ValueError(f"kind: {kind!r} is not a table; allowed: 'timeseries' | 'massprops'")

    def _repr_html_(self) -> str:
        import html

        s = self._summary
        turn = s.get("turn_deg") or []
        rows = [
            ("status", s.get("status")),
            ("rows × columns", f"{len(self)} × {len(self._columns)}"),
            ("t_end [s]", f"{float(self.t[-1]):g}" if len(self) else "—"),
            ("turn roll, pitch, yaw [deg]", ", ".join(f"{float(x):.3f}" for x in turn) if turn else "—"),
            ("max |ω| [rad/s]", _g(s.get("max_omega_rad_s"))),
            ("max dKN [kg m²/s]", _g(s.get("max_dKN_kgm2_s"))),
            ("bodies", ", ".join(sorted(s.get("bodies") or {})) or "none"),
            ("engine [ms]", _g(1e3 * s["engine_wall_s"]) if isinstance(s.get("engine_wall_s"), (int, float)) else "—"),
        ]
        if s.get("warnings"):
            rows.append(("warnings", "; ".join(map(str, s["warnings"]))))
        body = "".join(f"<tr><th style='text-align:left'>{html.escape(k)}</th><td>{html.escape(str(v))}</td></tr>" for k, v in rows)
        return f"<table><caption>deploydyn Result</caption>{body}</table>"

    def __repr__(self) -> str:
        return (
            f"Result(status={self.status!r}, rows={len(self)}, "
            f"t_end={float(self.t[-1]) if len(self) else float('nan'):g} s, nfev={self.nfev})"
        )


_UNITS = (
    ("_kgm2_s2", "kg m2 s-2"), ("_kgm2_s", "kg m2 s-1"), ("_kgm2", "kg m2"), ("_kgm", "kg m"),
    ("_rad_s", "rad s-1"), ("_rad", "rad"), ("_deg", "degree"), ("_nm", "N m"), ("_kg", "kg"),
    ("_m", "m"), ("_s", "s"), ("_j", "J"),
)  # fmt: skip


def split_unit(column: str) -> tuple[str, str]:
    """``("wx", "rad s-1")`` for ``"wx_rad_s"`` (UDUNITS spelling); ``(column, "1")`` when the
    name carries no unit (quaternions, progress)."""
    for suffix, unit in _UNITS:
        if column.endswith(suffix) and len(column) > len(suffix):
            return column[: -len(suffix)], unit
    return column, "1"


def _g(v: Any) -> str:
    return f"{float(v):.4g}" if isinstance(v, (int, float)) and not isinstance(v, bool) else "—"


def write_csv(result: Result, path: str | os.PathLike[str]) -> None:
    """One row per output time, the contract header, every value with repr precision."""
    write_csv_table(result.columns, result.data, path)


def write_csv_table(columns: Iterable[str], data: np.ndarray, path: str | os.PathLike[str]) -> None:
    """A header line of ``columns``, then one line per row of ``data``, each value as ``repr``
    (the shortest text that reads back to the same binary64)."""
    with open(path, "w", encoding="ascii", newline="\n") as fh:
        fh.write(",".join(columns) + "\n")
        chunk = 4096
        for start in range(0, data.shape[0], chunk):
            rows = data[start : start + chunk].tolist()
            fh.write("".join(",".join(map(repr, row)) + "\n" for row in rows))


# --------------------------------------------------------------------------------------------
# Rotation matrices of quaternions (numpy, vectorised, scalar first; for drawing and checks)
# --------------------------------------------------------------------------------------------
def dcm_from_quat(q: np.ndarray) -> np.ndarray:
    """``R(q)`` of (..., 4) unit quaternions taking A into B: ``v_A = R v_B`` (docs/model.md, "Attitude in closed form")."""
    q = np.asarray(q, dtype=np.float64)
    l0, l1, l2, l3 = np.moveaxis(q, -1, 0)
    r = np.empty(q.shape[:-1] + (3, 3))
    r[..., 0, 0] = 1.0 - 2.0 * (l2 * l2 + l3 * l3)
    r[..., 0, 1] = 2.0 * (l1 * l2 - l0 * l3)
    r[..., 0, 2] = 2.0 * (l1 * l3 + l0 * l2)
    r[..., 1, 0] = 2.0 * (l1 * l2 + l0 * l3)
    r[..., 1, 1] = 1.0 - 2.0 * (l1 * l1 + l3 * l3)
    r[..., 1, 2] = 2.0 * (l2 * l3 - l0 * l1)
    r[..., 2, 0] = 2.0 * (l1 * l3 - l0 * l2)
    r[..., 2, 1] = 2.0 * (l2 * l3 + l0 * l1)
    r[..., 2, 2] = 1.0 - 2.0 * (l1 * l1 + l2 * l2)
    return r
