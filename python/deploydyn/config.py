"""Scenario configuration: the TOML schema, its validation and the resolved scenario.

The Rust core is the single source of the default values: :meth:`Scenario.paper` loads
``deploydyn._core.paper_scenario_json()``. This module owns the *user-facing* checks: every value
is checked for type, finiteness and physical meaning, and a bad one raises :class:`ConfigError`
whose one-line message names the key path, the value and what is allowed::

    spacecraft.mass_kg: -1.0 must be > 0; allowed: a finite number > 0 [kg]

A scenario without an ``[antenna]`` table is a rigid body with fixed geometry; its
``[deployment]`` table is then ignored (still validated, and filled from the paper scenario).
"""

from __future__ import annotations

import copy
import datetime as _dt
import functools
import json
import math
import os
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from . import keypath
from ._util import fmt_num as _fmt_num
from ._util import is_number as _is_number
from ._util import suggest as _suggest
from ._util import type_name as _type_name
from .errors import ConfigError
from .keypath import parse_set_value  # noqa: F401 - re-exported (deploydyn.config.parse_set_value)

__all__ = [
    "ConfigError",
    "Scenario",
    "DEFAULT_MAX_ROWS",
    "MAX_RK4_STEPS",
    "SCHEMA",
    "TABLES",
    "outer_winding_radius_m",
    "output_rows",
    "winding",
]

#: Default limit on the number of output rows of one run (``--max-rows`` / ``max_rows=``).
DEFAULT_MAX_ROWS = 10_000_000
#: Limit on the number of fixed steps of one RK4 run.
MAX_RK4_STEPS = 2_000_000_000

_SYMMETRY_RTOL = 1e-9  # relative tolerance of the symmetry check of a full inertia tensor
_TRIANGLE_RTOL = 1e-12  # relative slack allowed in the triangle inequalities (flat bodies)


# The error type (ConfigError) is in deploydyn.errors; it is re-exported here.


# --------------------------------------------------------------------------------------------
# The schema
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Key:
    """One scenario key: its kind, its allowed range, its unit and a one-line description."""

    kind: str  # "float" | "vec3" | "inertia" | "str" | "enum" | "epoch"
    unit: str = ""
    doc: str = ""
    gt: float | None = None  # value > gt
    ge: float | None = None  # value >= ge
    le: float | None = None  # value <= le
    choices: tuple[str, ...] = ()
    extra: str = ""  # cross-key condition, described in the allowed text (checked elsewhere)

    def range_text(self) -> str:
        bits = []
        if self.gt is not None:
            bits.append(f"> {_fmt_num(self.gt)}")
        if self.ge is not None:
            bits.append(f">= {_fmt_num(self.ge)}")
        if self.le is not None:
            bits.append(f"<= {_fmt_num(self.le)}")
        return " and ".join(bits)

    def allowed(self) -> str:
        unit = f" [{self.unit}]" if self.unit else ""
        if self.kind == "float":
            rng = self.range_text()
            text = "a finite number" + (f" {rng}" if rng else "") + unit
        elif self.kind == "vec3":
            text = "an array of 3 finite numbers" + unit
        elif self.kind == "inertia":
            text = (
                "3 principal moments > 0 satisfying the triangle inequalities, or a symmetric "
                "positive-definite 3x3 nested list" + unit
            )
        elif self.kind == "enum":
            text = " | ".join(f'"{c}"' for c in self.choices)
        elif self.kind == "epoch":
            text = 'an ISO 8601 date-time string, e.g. "2026-01-01T00:00:00"'
        else:
            text = "a string"
        if self.extra:
            text += f", {self.extra}"
        return text

    def range_doc(self) -> str:
        """Allowed range for the README table."""
        if self.kind == "float":
            rng = self.range_text() or "finite"
            return rng + (f"; {self.extra}" if self.extra else "")
        if self.kind == "vec3":
            return "3 finite numbers"
        if self.kind == "inertia":
            return "3 moments > 0 (triangle ineq.) or 3x3 SPD"
        if self.kind == "enum":
            return " \\| ".join(f'"{c}"' for c in self.choices)
        if self.kind == "epoch":
            return "ISO 8601"
        return "string"


#: Table name -> key name -> :class:`Key`. Order is the order of ``to_toml``.
SCHEMA: dict[str, dict[str, Key]] = {
    "spacecraft": {
        "mass_kg": Key("float", "kg", "carrier mass (bus + drum, without tape)", gt=0),
        "inertia_kgm2": Key(
            "inertia", "kg m^2", "carrier inertia about C1: principal moments or a 3x3 tensor"
        ),
        "name": Key("str", "", "object name written to outputs"),
        "id": Key("str", "", "object identifier written to outputs"),
    },
    "antenna": {
        "tape_linear_density_kg_m": Key("float", "kg/m", "tape mass per length", gt=0),
        "tape_thickness_m": Key(
            "float", "m", "tape thickness", gt=0, extra="< antenna.drum_core_radius_m"
        ),
        "tape_width_m": Key("float", "m", "tape width (drum length)", gt=0),
        "ring_radius_m": Key(
            "float",
            "m",
            "radius of the deployed ring",
            gt=0,
            extra="> the drum's outer winding radius at start",
        ),
        "drum_core_radius_m": Key("float", "m", "radius of the empty drum core", gt=0),
        "drum_inertia_kgm2": Key("float", "kg m^2", "drum's own moment about its axis", ge=0),
        "drum_center_m": Key("vec3", "m", "drum centre D in B axes (drum axis along y)"),
    },
    "deployment": {
        "start_s": Key("float", "s", "start time of the unwinding", ge=0),
        "duration_s": Key("float", "s", "duration of the unwinding", gt=0),
        "ramp_s": Key(
            "float", "s", "opening and closing ramp time", gt=0, extra="<= deployment.duration_s/2"
        ),
        "ramp_shape": Key("enum", "", "ramp law of the drum speed", choices=("septic", "cycloidal")),
    },
    "orbit": {
        "altitude_m": Key("float", "m", "altitude of the circular orbit", gt=0),
        "inclination_deg": Key("float", "deg", "orbit inclination", ge=0, le=180),
        "raan_deg": Key("float", "deg", "right ascension of the ascending node"),
        "arg_latitude_deg": Key("float", "deg", "argument of latitude at t = 0"),
    },
    "initial": {
        "krylov_angles_deg": Key("vec3", "deg", "roll, pitch, yaw of B relative to O"),
        "rate_rel_orbital_rad_s": Key(
            "vec3", "rad/s", "omega minus the orbital rate, B axes"
        ),
    },
    "simulation": {
        "t_end_s": Key("float", "s", "end time (output from 0 to t_end_s inclusive)", gt=0),
        "method": Key("enum", "", "integrator", choices=("rk4", "dop853")),
        "step_s": Key(
            "float", "s", "RK4 step; initial step for DOP853", gt=0, extra="<= simulation.output_step_s"
        ),
        "rtol": Key("float", "", "DOP853 relative tolerance", gt=0),
        "atol": Key("float", "", "DOP853 absolute tolerance", gt=0),
        "output_step_s": Key(
            "float", "s", "output sampling interval", gt=0, extra="<= simulation.t_end_s"
        ),
        "max_step_s": Key("float", "s", "DOP853 maximum step", gt=0),
        "norm_gain_per_s": Key(
            "float",
            "1/s",
            "quaternion norm-correction gain k",
            ge=0,
            extra="norm_gain_per_s*step_s < 2 for rk4",
        ),
        "epoch_utc": Key("epoch", "UTC", "epoch of t = 0 (metadata)"),
        "accuracy_rel_threshold": Key(
            "float",
            "",
            "max dKN relative to max(|Kr|, |KN|) above which a run is flagged inaccurate",
            gt=0,
        ),
    },
    "torque": {
        "constant_body_nm": Key("vec3", "N m", "constant external torque about C, B axes"),
    },
}
TABLES: tuple[str, ...] = tuple(SCHEMA)

# --------------------------------------------------------------------------------------------
# Value checks
# --------------------------------------------------------------------------------------------
def _as_list(v: Any) -> list | None:
    """A list for list-likes (list, tuple, numpy array); None otherwise."""
    if isinstance(v, (list, tuple)):
        return list(v)
    tolist = getattr(v, "tolist", None)
    if tolist is not None and getattr(v, "ndim", 0) >= 1:
        return list(tolist())
    return None


def _check_float(path: str, v: Any, spec: Key) -> float:
    allowed = spec.allowed()
    if not _is_number(v):
        raise ConfigError(path, v, f"is a {_type_name(v)}, expected a number", allowed)
    f = float(v)
    if not math.isfinite(f):
        raise ConfigError(path, v, "is not finite", allowed)
    if spec.gt is not None and not f > spec.gt:
        raise ConfigError(path, v, f"must be > {_fmt_num(spec.gt)}", allowed)
    if spec.ge is not None and not f >= spec.ge:
        raise ConfigError(path, v, f"must be >= {_fmt_num(spec.ge)}", allowed)
    if spec.le is not None and not f <= spec.le:
        raise ConfigError(path, v, f"must be <= {_fmt_num(spec.le)}", allowed)
    return f


def _check_vec(path: str, v: Any, allowed: str, n: int = 3) -> list[float]:
    items = _as_list(v)
    if items is None or isinstance(v, str):
        raise ConfigError(path, v, f"is a {_type_name(v)}, expected an array of {n} numbers", allowed)
    if len(items) != n:
        raise ConfigError(
            path, v, f"is an array of {len(items)} values, expected an array of {n} numbers", allowed
        )
    out = []
    for i, x in enumerate(items):
        p = f"{path}[{i}]"
        if not _is_number(x):
            raise ConfigError(p, x, f"is a {_type_name(x)}, expected a number", allowed)
        f = float(x)
        if not math.isfinite(f):
            raise ConfigError(p, x, "is not finite", allowed)
        out.append(f)
    return out


def _eig_sym3(a: list[list[float]]) -> list[float]:
    """Eigenvalues of a symmetric 3x3 matrix (ascending)."""
    import numpy as np

    return [float(x) for x in np.linalg.eigvalsh(np.asarray(a, dtype=float))]


def _check_triangle(path: str, v: Any, moments: Sequence[float], allowed: str, what: str) -> None:
    a, b, c = moments
    total = abs(a) + abs(b) + abs(c)
    for name, m, o1, o2 in (("first", a, b, c), ("second", b, a, c), ("third", c, a, b)):
        if m > o1 + o2 + _TRIANGLE_RTOL * total:
            raise ConfigError(
                path,
                v,
                f"violates the triangle inequality: the {name} {what} {m!r} exceeds the sum of "
                f"the other two ({o1 + o2!r})",
                allowed,
            )


def _check_inertia(path: str, v: Any, spec: Key) -> list[float] | list[list[float]]:
    allowed = spec.allowed()
    items = _as_list(v)
    if items is None or isinstance(v, str):
        raise ConfigError(
            path, v, f"is a {_type_name(v)}, expected an array of 3 numbers or a 3x3 nested list", allowed
        )
    if len(items) == 3 and all(_as_list(r) is not None and not isinstance(r, str) for r in items):
        rows = [_check_vec(f"{path}[{i}]", r, allowed) for i, r in enumerate(items)]
        scale = max(abs(x) for r in rows for x in r)
        for i in range(3):
            for j in range(i + 1, 3):
                if abs(rows[i][j] - rows[j][i]) > _SYMMETRY_RTOL * scale:
                    raise ConfigError(
                        path,
                        v,
                        f"is not symmetric: [{i}][{j}]={rows[i][j]!r} but [{j}][{i}]={rows[j][i]!r} "
                        f"(relative tolerance {_SYMMETRY_RTOL:g})",
                        allowed,
                    )
        sym = [[0.5 * (rows[i][j] + rows[j][i]) for j in range(3)] for i in range(3)]
        eig = _eig_sym3(sym)
        if not eig[0] > 0.0 or not math.isfinite(eig[0]):
            raise ConfigError(
                path, v, f"is not positive definite (eigenvalues {eig!r})", allowed
            )
        _check_triangle(path, v, eig, allowed, "principal moment")
        return [list(r) for r in rows]
    if any(_as_list(r) is not None and not isinstance(r, str) for r in items):
        raise ConfigError(
            path, v, "is neither an array of 3 numbers nor a 3x3 nested list", allowed
        )
    moments = _check_vec(path, v, allowed)
    for i, m in enumerate(moments):
        if not m > 0.0:
            raise ConfigError(f"{path}[{i}]", items[i], "must be > 0", allowed)
    _check_triangle(path, v, moments, allowed, "moment")
    return moments


def _check_value(path: str, v: Any, spec: Key) -> Any:
    if spec.kind == "float":
        return _check_float(path, v, spec)
    if spec.kind == "vec3":
        return _check_vec(path, v, spec.allowed())
    if spec.kind == "inertia":
        return _check_inertia(path, v, spec)
    if spec.kind == "enum":
        if not isinstance(v, str):
            raise ConfigError(path, v, f"is a {_type_name(v)}, expected a string", spec.allowed())
        if v not in spec.choices:
            hint = _suggest(v.lower(), spec.choices)
            raise ConfigError(path, v, f"is not a known choice{hint}", spec.allowed())
        return v
    if spec.kind == "epoch":
        if isinstance(v, (_dt.datetime, _dt.date)):
            return v.isoformat()
        if not isinstance(v, str):
            raise ConfigError(path, v, f"is a {_type_name(v)}, expected a string", spec.allowed())
        try:
            _dt.datetime.fromisoformat(v)
        except ValueError:
            raise ConfigError(path, v, "is not an ISO 8601 date-time", spec.allowed()) from None
        return v
    # plain string
    if not isinstance(v, str):
        raise ConfigError(path, v, f"is a {_type_name(v)}, expected a string", spec.allowed())
    return v


def _check_generic(path: str, v: Any, default: Any) -> Any:
    """A key the core knows but this schema does not: check it has the default's type."""
    if _is_number(default):
        return _check_float(path, v, Key("float"))
    if isinstance(default, str):
        return _check_value(path, v, Key("str"))
    if isinstance(default, bool):
        if not isinstance(v, bool):
            raise ConfigError(path, v, f"is a {_type_name(v)}, expected a boolean", "true | false")
        return v
    if isinstance(default, list) and len(default) == 3 and all(_is_number(x) for x in default):
        return _check_vec(path, v, "an array of 3 finite numbers")
    return copy.deepcopy(v)


# --------------------------------------------------------------------------------------------
# Derived quantities used by the checks
# --------------------------------------------------------------------------------------------
def _spiral_arc(phi: float, kappa: float) -> float:
    """F(phi) = (kappa/2)(phi sqrt(1+phi^2) + asinh(phi)), arc length of rho = kappa phi."""
    sq = math.sqrt(1.0 + phi * phi)
    return 0.5 * kappa * (phi * sq + math.log(phi + sq))


#: Thinnest tape, relative to the drum core radius, whose spiral is resolved in double precision.
MIN_THICKNESS_RATIO = 1e-9


def winding(thickness_m: float, core_radius_m: float, tape_length_m: float) -> tuple[float, float, float]:
    """``(kappa, phi_B, phi_A)`` of ``tape_length_m`` of tape wound on a drum core (eq. 9).

    kappa = thickness/(2 pi), phi_B = r0/kappa, and phi_A solves F(phi_A) - F(phi_B) = L by
    Newton's method safeguarded by bisection on [phi_B, phi_B + L/kappa] (the core's method).
    Raises ``OverflowError`` when the geometry is beyond double precision.
    """
    try:
        kappa = thickness_m / (2.0 * math.pi)
        phi_b = core_radius_m / kappa
        target = _spiral_arc(phi_b, kappa) + tape_length_m
        lo, hi = phi_b, phi_b + tape_length_m / kappa
        if not (math.isfinite(target) and math.isfinite(hi)):
            raise OverflowError
        if not (_spiral_arc(lo, kappa) - target <= 0.0 <= _spiral_arc(hi, kappa) - target):
            raise OverflowError
        phi = min(max(math.sqrt(phi_b * phi_b + 2.0 * tape_length_m / kappa), lo), hi)
        for _ in range(200):
            g = _spiral_arc(phi, kappa) - target
            if g > 0.0:
                hi = phi
            else:
                lo = phi
            nxt = phi - g / (kappa * math.sqrt(1.0 + phi * phi))
            if not (lo < nxt < hi):
                nxt = 0.5 * (lo + hi)
            if abs(nxt - phi) <= 4.0 * 2.220446049250313e-16 * max(abs(phi), 1.0):
                phi = nxt
                break
            phi = nxt
        if not math.isfinite(kappa * phi):
            raise OverflowError
        return kappa, phi_b, phi
    except (ZeroDivisionError, ValueError):
        raise OverflowError from None


def outer_winding_radius_m(thickness_m: float, core_radius_m: float, tape_length_m: float) -> float:
    """Radius kappa*phi_A of the outermost winding of ``tape_length_m`` of tape on the drum."""
    kappa, _, phi_a = winding(thickness_m, core_radius_m, tape_length_m)
    return kappa * phi_a


def output_rows(t_end_s: float, output_step_s: float) -> int:
    """Number of output rows, t = 0, output_step_s, ..., t_end_s inclusive."""
    n = t_end_s / output_step_s
    return int(max(1.0, math.ceil(n * (1.0 - 1e-9)))) + 1  # the core's rule (scenario.rs)


# --------------------------------------------------------------------------------------------
# The paper scenario (defaults) from the core
# --------------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=1)
def _paper_json() -> str:
    from . import _core

    return _core.paper_scenario_json()


def _paper_dict() -> dict[str, Any]:
    return json.loads(_paper_json())


def _known_keys(table: str, paper: Mapping[str, Any]) -> list[str]:
    """Keys of a table: the schema's keys the core knows, then any further keys of the core."""
    core = paper.get(table)
    schema = list(SCHEMA.get(table, {}))
    if not isinstance(core, Mapping):
        return schema
    keys = [k for k in schema if k in core]
    keys += [k for k in core if k not in SCHEMA.get(table, {})]
    return keys


def _known_tables(paper: Mapping[str, Any]) -> list[str]:
    tables = [t for t in SCHEMA if t in paper or t in ("antenna", "deployment")]
    tables += [t for t in paper if t not in SCHEMA]
    return tables


# --------------------------------------------------------------------------------------------
# Resolution and validation
# --------------------------------------------------------------------------------------------
def _resolve(user: Any) -> dict[str, Any]:
    if not isinstance(user, Mapping):
        raise ConfigError("scenario", user, f"is a {_type_name(user)}, expected a table", "a table of tables")
    paper = _paper_dict()
    tables = _known_tables(paper)
    for t in user:
        if not isinstance(t, str) or t not in tables:
            raise ConfigError(
                str(t), user[t], f"is not a known table{_suggest(str(t), tables)}", ", ".join(tables)
            )
    out: dict[str, Any] = {}
    rigid = user.get("antenna") is None
    for table in tables:
        given = user.get(table)
        if table == "antenna" and rigid:
            out["antenna"] = None
            continue
        if given is None:
            given = {}
        if not isinstance(given, Mapping):
            raise ConfigError(table, given, f"is a {_type_name(given)}, expected a table", "a table of keys")
        keys = _known_keys(table, paper)
        for k in given:
            if not isinstance(k, str) or k not in keys:
                raise ConfigError(
                    f"{table}.{k}",
                    given[k],
                    f"is not a known key{_suggest(str(k), keys)}",
                    ", ".join(keys),
                )
        defaults = paper.get(table) or {}
        resolved: dict[str, Any] = {}
        for k in keys:
            path = f"{table}.{k}"
            if k in given:
                v = given[k]
            elif k in defaults:
                v = defaults[k]
            else:  # pragma: no cover - the core lacks a default it should have
                raise ConfigError(path, message=f"{path}: missing and the core has no default")
            spec = SCHEMA.get(table, {}).get(k)
            resolved[k] = _check_value(path, v, spec) if spec else _check_generic(path, v, defaults.get(k))
        out[table] = resolved
    _cross_checks(out)
    return out


def _cross_checks(sc: Mapping[str, Any]) -> None:
    ant = sc.get("antenna")
    if ant:
        th, r0 = ant["tape_thickness_m"], ant["drum_core_radius_m"]
        if not th < r0:
            raise ConfigError(
                "antenna.tape_thickness_m",
                th,
                f"is not thinner than antenna.drum_core_radius_m ({r0!r})",
                f"0 < tape_thickness_m < drum_core_radius_m = {r0!r} m",
            )
        if not th >= MIN_THICKNESS_RATIO * r0:
            raise ConfigError(
                "antenna.tape_thickness_m",
                th,
                f"is too thin against antenna.drum_core_radius_m ({r0!r}) to be resolved in double precision",
                f"{MIN_THICKNESS_RATIO:g} x drum_core_radius_m <= tape_thickness_m < drum_core_radius_m",
            )
        rk = ant["ring_radius_m"]
        length = 2.0 * math.pi * rk
        try:
            kappa, phi_b, phi_a = winding(th, r0, length)
        except OverflowError:
            raise ConfigError(
                "antenna.ring_radius_m",
                rk,
                f"with antenna.drum_core_radius_m = {r0!r} and tape_thickness_m = {th!r} puts the "
                "stowed tape beyond double precision",
                "a ring and a drum of physical size",
            ) from None
        r_out = kappa * phi_a
        if not rk > r_out:
            raise ConfigError(
                "antenna.ring_radius_m",
                rk,
                f"is not larger than the drum's outer winding radius at start ({r_out:.6g} m for "
                f"{2.0 * math.pi * rk:.6g} m of tape)",
                f"ring_radius_m > {r_out:.6g} m",
            )
        if not phi_a - phi_b - 2.0 * math.pi > 0.0:
            raise ConfigError(
                "antenna.ring_radius_m",
                rk,
                "gives less than one turn of tape on the drum",
                "a ring longer than one winding of the drum",
            )
    dep = sc.get("deployment")
    if dep:
        if not dep["ramp_s"] <= 0.5 * dep["duration_s"]:
            raise ConfigError(
                "deployment.ramp_s",
                dep["ramp_s"],
                f"exceeds half of deployment.duration_s ({dep['duration_s']!r})",
                f"0 < ramp_s <= {0.5 * dep['duration_s']!r} s",
            )
    sim = sc["simulation"]
    if not sim["output_step_s"] <= sim["t_end_s"]:
        raise ConfigError(
            "simulation.output_step_s",
            sim["output_step_s"],
            f"exceeds simulation.t_end_s ({sim['t_end_s']!r})",
            f"0 < output_step_s <= {sim['t_end_s']!r} s",
        )
    if not sim["step_s"] <= sim["output_step_s"]:
        raise ConfigError(
            "simulation.step_s",
            sim["step_s"],
            f"exceeds simulation.output_step_s ({sim['output_step_s']!r})",
            f"0 < step_s <= {sim['output_step_s']!r} s",
        )
    k = sim.get("norm_gain_per_s")
    if k is not None and sim["method"] == "rk4" and not k * sim["step_s"] < 2.0:
        raise ConfigError(
            "simulation.norm_gain_per_s",
            k,
            f"times simulation.step_s ({sim['step_s']!r}) is {k * sim['step_s']!r}, unstable for rk4",
            f"0 <= norm_gain_per_s < {2.0 / sim['step_s']!r} 1/s (k*h < 2)",
        )


def _check_limits(sc: Mapping[str, Any], max_rows: int) -> None:
    sim = sc["simulation"]
    rows = output_rows(sim["t_end_s"], sim["output_step_s"])
    if rows > max_rows:
        raise ConfigError(
            "simulation.output_step_s",
            sim["output_step_s"],
            f"gives {rows} output rows over t_end_s={sim['t_end_s']!r} s, more than the limit of "
            f"{max_rows} rows",
            f"at most {max_rows} rows (raise the limit with --max-rows / max_rows=)",
        )
    if sim["method"] == "rk4":
        steps = sim["t_end_s"] / sim["step_s"]
        if steps > MAX_RK4_STEPS:
            raise ConfigError(
                "simulation.step_s",
                sim["step_s"],
                f"gives {steps:.4g} RK4 steps over t_end_s={sim['t_end_s']!r} s, more than the limit "
                f"of {MAX_RK4_STEPS:.0e} steps",
                f"step_s >= {sim['t_end_s'] / MAX_RK4_STEPS:.3g} s, or method = \"dop853\"",
            )


# Dotted paths for get / with_changes / --set are parsed and applied by deploydyn.keypath.


# --------------------------------------------------------------------------------------------
# Scenario
# --------------------------------------------------------------------------------------------
def _toml_value(v: Any) -> str:
    """One TOML value on one line (arrays inline, floats with repr precision)."""
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    import tomli_w

    return tomli_w.dumps({"v": v}).strip()[len("v = ") :]


class Scenario:
    """A validated, fully resolved scenario (immutable: the changing methods return new ones)."""

    __slots__ = ("_d",)

    def __init__(self, resolved: dict[str, Any], *, _validated: bool = False) -> None:
        self._d = resolved if _validated else _resolve(resolved)

    # -- constructors ----------------------------------------------------------------------
    @classmethod
    def paper(cls) -> Scenario:
        """The built-in paper scenario (its values come from the Rust core)."""
        return cls.from_dict(_paper_dict())

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Scenario:
        """Validate ``d`` (missing keys and tables filled from the paper scenario, except
        ``antenna``: without it the spacecraft is a rigid body)."""
        return cls(_resolve(d), _validated=True)

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> Scenario:
        p = os.fspath(path)
        try:
            with open(p, "rb") as fh:
                data = tomllib.load(fh)
        except FileNotFoundError:
            raise ConfigError(p, message=f"{p}: scenario file not found") from None
        except IsADirectoryError:
            raise ConfigError(p, message=f"{p}: is a directory, expected a scenario TOML file") from None
        except OSError as e:
            raise ConfigError(p, message=f"{p}: cannot read ({e.strerror or e})") from None
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
            raise ConfigError(p, message=f"{p}: invalid TOML ({e})") from None
        return cls.from_dict(data)

    @classmethod
    def from_toml_str(cls, text: str) -> Scenario:
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise ConfigError("scenario", message=f"scenario: invalid TOML ({e})") from None
        return cls.from_dict(data)

    # -- views -----------------------------------------------------------------------------
    @property
    def rigid(self) -> bool:
        """True when there is no antenna (fixed geometry)."""
        return self._d.get("antenna") is None

    def to_dict(self) -> dict[str, Any]:
        """The resolved scenario: every table and key (``antenna`` is None for a rigid body)."""
        return copy.deepcopy(self._d)

    def to_json(self) -> str:
        """The resolved scenario as JSON, the input of ``deploydyn._core``."""
        return json.dumps(self._d, allow_nan=False)

    def to_toml(self, *, comments: bool = True) -> str:
        """The resolved scenario as TOML (round-trips through :meth:`from_toml`)."""
        lines = ["# deploydyn scenario (SI units; the unit of each key is in its name)"]
        if self.rigid:
            lines.append("# no [antenna] table: a rigid body with fixed geometry ([deployment] is ignored)")
        for table, body in self._d.items():
            if body is None:
                continue
            lines.append("")
            lines.append(f"[{table}]")
            for k, v in body.items():
                entry = f"{k} = {_toml_value(v)}"
                spec = SCHEMA.get(table, {}).get(k)
                if comments and spec is not None:
                    note = spec.doc
                    if spec.unit:
                        note = f"[{spec.unit}] {note}"
                    if spec.kind == "enum":
                        note += " (" + " | ".join(f'"{c}"' for c in spec.choices) + ")"
                    entry = f"{entry:<40} # {note}"
                lines.append(entry)
        return "\n".join(lines) + "\n"

    def get(self, path: str) -> Any:
        """Value at a dotted path, e.g. ``sc.get("simulation.method")``."""
        return copy.deepcopy(keypath.get(self._d, path))

    def __getitem__(self, table: str) -> Any:
        return copy.deepcopy(self._d[table])

    # -- changes ---------------------------------------------------------------------------
    def with_changes(self, changes: Mapping[str, Any] | None = None, /, **kw: Any) -> Scenario:
        """A new scenario with dotted-path overrides, validated like any other input::

            sc.with_changes({"simulation.method": "dop853",
                             "initial.rate_rel_orbital_rad_s[1]": 0.01})

        A whole table can be replaced (``{"antenna": None}`` makes a rigid body).
        """
        d = copy.deepcopy(self._d)
        items = dict(changes or {})
        items.update(kw)
        for path, value in items.items():
            keypath.assign(d, path, value)
        return Scenario.from_dict(d)

    def check_limits(self, max_rows: int = DEFAULT_MAX_ROWS) -> None:
        """Refuse runaway runs: too many output rows or RK4 steps (raises ConfigError)."""
        _check_limits(self._d, int(max_rows))

    @property
    def n_rows(self) -> int:
        sim = self._d["simulation"]
        return output_rows(sim["t_end_s"], sim["output_step_s"])

    # -- dunder ----------------------------------------------------------------------------
    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Scenario):
            return NotImplemented
        return self._d == other._d

    def __hash__(self) -> int:
        return hash(self.to_json())

    def __repr__(self) -> str:
        sim = self._d["simulation"]
        kind = "rigid body" if self.rigid else "ring antenna"
        return f"Scenario({kind}, method={sim['method']!r}, t_end_s={sim['t_end_s']!r})"

    def __getstate__(self) -> dict[str, Any]:
        return {"d": self._d}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self._d = state["d"]
