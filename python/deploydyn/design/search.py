"""Programme design: search deployment programmes (laws, durations, ramps, start times, order)
for the least attitude disturbance, under constraints, optionally robust to dispersions.

    import deploydyn as dd
    from deploydyn.design import design
    res = design("examples/design_sequence.toml", out="out/design")
    res.best, res.best_objective, res.best_scenario

The design file is described in ``docs/design.md`` (parsed by :mod:`deploydyn.design.spec`).
Every candidate is a scenario run by :func:`deploydyn.simulate_batch` (locally, all cores) or by
Dask workers, in batches of one optimiser generation; every evaluation is one row of the SQLite
ledger ``DIR/design.sqlite`` (WAL, keyed by a hash of the candidate, committed per batch), so a
design that is killed resumes where it stopped: the optimisers are deterministic for their seed,
a rerun asks the same candidates, finds them in the ledger and simulates only the new ones.

Optimisers come from libraries: CMA-ES (``cma``), differential evolution and Nelder–Mead
(SciPy), NSGA-II (``pymoo``). They work in the unit box of the continuous free keys; each
combination of categorical choices is searched on its own share of the budget.
Constraints: a candidate that violates one ranks behind every feasible candidate, and among
infeasible candidates the smaller total relative violation ranks first (a penalty of
``1e9 * (1 + violation)``; a failed run scores ``1e12``). NSGA-II takes the constraints directly.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import re
import sqlite3
import sys
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import keypath
from .._version import __version__
from ..config import Scenario, check_int_arg, fingerprint_change, input_fingerprint
from .spec import Combo, DesignSpec
from .._extras import need
from .._util import is_number
from ..errors import ConfigError, SweepInterrupted
from ..sweeps.executors import DaskExecutor
from .engine import Stopped as _Stopped
from .engine import on_engine_thread
from ..sweeps.ledger import SweepLock, _fault, _reader, connect, io_faults, remove_files

__all__ = ["LEDGER_NAME", "DesignInterrupted", "DesignResult", "design"]

LEDGER_NAME = "design.sqlite"
#: The advisory lock of a running design on its directory (the sweep's :class:`SweepLock`).
LOCK_NAME = ".design.lock"
#: Score of an infeasible candidate: INFEASIBLE * (1 + total relative violation).
INFEASIBLE = 1e9
#: Score of a candidate whose run failed (or whose objective is not a number).
FAILED = 1e12
_SCHEMA_VERSION = 1
#: The note of a design whose CMA-ES search had one continuous coordinate (docs/design.md).
CMAES_1D_NOTE = ("CMA-ES is not defined in one dimension (cma): the one free coordinate was searched in two, "
                 "the second a dummy coordinate that no candidate uses")


class DesignInterrupted(Exception):
    """The ``stop`` event was set (SIGINT/SIGTERM in the CLI); the ledger keeps every batch.
    ``evaluations`` is None when the ledger was not yet written; ``outputs``: the phase that
    was stopped wrote the outputs (the previous ones are left as they were)."""

    def __init__(self, ledger: Path | None, evaluations: int | None, outputs: bool = False) -> None:
        super().__init__("design interrupted")
        self.ledger = ledger
        self.evaluations = evaluations
        self.outputs = outputs


class _Budget(Exception):
    pass


# --------------------------------------------------------------------------------------------
# Evaluation records and the ledger
# --------------------------------------------------------------------------------------------
@dataclass
class Record:
    """One evaluated candidate."""

    hash: str
    combo: int
    values: dict[str, Any]
    status: str  # "ok" | "infeasible" | "failed"
    objectives: list[float]
    constraints: list[float]
    violation: float
    score: float  # what the single-objective optimisers minimise
    message: str | None = None
    n_failed: int = 0
    seq: int = -1

    @property
    def feasible(self) -> bool:
        return self.status == "ok"

    @property
    def objective(self) -> float:
        return self.objectives[0] if self.objectives else math.nan


def _candidate_hash(combo: int, values: Mapping[str, Any]) -> str:
    text = json.dumps({"combo": combo, "values": values}, sort_keys=True, allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _damaged(path: Path, e: BaseException) -> ConfigError:
    return ConfigError(
        str(path),
        message=f"{path}: is not a readable deploydyn design ledger ({_fault(e)}); allowed: a ledger written by "
        "deploydyn design, or --restart (restart=True) to discard it",
    )


@contextlib.contextmanager
def _ledger_faults(path: Path, doing: str) -> Iterator[None]:
    """The sweep ledger's one-line faults (:func:`deploydyn.sweeps.ledger.io_faults`: a full
    disk, a read-only or unreadable file: :class:`LedgerIOError`, exit 1) and, for a file that
    is not a design ledger or is damaged (garbage, truncated pages, a row that does not decode),
    a :class:`ConfigError` (exit 2) that names the file and offers ``--restart``."""
    with io_faults(path, doing):
        try:
            yield
        except ConfigError:
            raise
        except sqlite3.OperationalError as e:
            if "no such table" in str(e) or "no such column" in str(e):
                raise _damaged(path, e) from None
            raise
        except sqlite3.DatabaseError as e:  # not a database, malformed pages
            raise _damaged(path, e) from None
        except (ValueError, TypeError, KeyError, IndexError) as e:  # a row or a meta value that does not decode
            raise _damaged(path, e) from None


def _check_ledger_file(path: Path) -> None:
    """An existing ``design.sqlite`` is a regular file holding the design's tables (read
    through the sweep's reader, which leaves no ``-wal``/``-shm`` behind)."""
    if not (path.exists() or path.is_symlink()):
        return
    if not path.is_file():
        raise ConfigError(
            str(path),
            message=f"{path}: is not a file; allowed: a design ledger written by deploydyn design, or --restart "
            "(restart=True) to discard it",
        )
    with _ledger_faults(path, "read the ledger"):
        con = _reader(path)
        try:
            con.execute("SELECT key, value FROM meta").fetchall()
            con.execute("SELECT hash, seq, combo, vals, status, objectives, constraints, violation, score, message, "
                        "n_failed FROM evals LIMIT 0")
        finally:
            con.close()


class Ledger:
    """``DIR/design.sqlite``: one row per evaluation, keyed by the candidate's hash (opened and
    removed like the sweep's ledger, :mod:`deploydyn.sweeps.ledger`; its tables are its own).
    Faults are one line (:func:`_ledger_faults`)."""

    def __init__(self, path: Path, sha256: str, restart: bool) -> None:
        self.path = path
        self.db: Any = None
        with _ledger_faults(path, "open the ledger"):
            self._open(path, sha256, restart)

    def _open(self, path: Path, sha256: str, restart: bool) -> None:
        if restart and (path.exists() or path.is_symlink()):
            remove_files(path)
        if str(path) != ":memory:":
            _check_ledger_file(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        self.db = connect(path, check_same_thread=False)  # the sweep ledger's connection (WAL)
        self.db.execute("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT)")
        self.db.execute(
            "CREATE TABLE IF NOT EXISTS evals (hash TEXT PRIMARY KEY, seq INTEGER UNIQUE, combo INTEGER, "
            "vals TEXT, status TEXT, objectives TEXT, constraints TEXT, violation REAL, score REAL, "
            "message TEXT, n_failed INTEGER)"
        )
        meta = dict(self.db.execute("SELECT key, value FROM meta").fetchall())
        if meta and meta.get("design_sha256") != sha256:
            self.db.close()
            raise ConfigError(
                str(path),
                message=f"{path}: holds a design from another design file (sha256 {str(meta.get('design_sha256'))[:12]}...); "
                "allowed: the same design file, or --restart (restart=True) to discard the ledger",
            )
        if not meta:
            with self.db:
                self.db.executemany(
                    "INSERT INTO meta VALUES (?, ?)",
                    [("design_sha256", sha256), ("schema_version", str(_SCHEMA_VERSION)), ("deploydyn_version", __version__)],
                )
        self._seq = int(self.db.execute("SELECT COALESCE(MAX(seq), -1) FROM evals").fetchone()[0]) + 1

    def __len__(self) -> int:
        with _ledger_faults(self.path, "read the ledger"):
            return int(self.db.execute("SELECT COUNT(*) FROM evals").fetchone()[0])

    def get(self, hashes: Sequence[str]) -> dict[str, Record]:
        out: dict[str, Record] = {}
        hs = list(dict.fromkeys(hashes))
        with _ledger_faults(self.path, "read the ledger"):
            for i in range(0, len(hs), 500):
                part = hs[i : i + 500]
                q = "SELECT * FROM evals WHERE hash IN ({})".format(",".join("?" * len(part)))
                for row in self.db.execute(q, part):
                    out[row[0]] = _row_record(row)
        return out

    def put(self, records: Sequence[Record]) -> None:
        rows = []
        for r in records:
            r.seq = self._seq
            self._seq += 1
            rows.append(
                (r.hash, r.seq, r.combo, json.dumps(r.values), r.status, json.dumps(_nan_none(r.objectives)),
                 json.dumps(_nan_none(r.constraints)), _finite(r.violation), r.score, r.message, r.n_failed)
            )
        with _ledger_faults(self.path, "write the ledger"), self.db:
            self.db.executemany("INSERT OR IGNORE INTO evals VALUES (?,?,?,?,?,?,?,?,?,?,?)", rows)

    def all(self) -> list[Record]:
        with _ledger_faults(self.path, "read the ledger"):
            return [_row_record(r) for r in self.db.execute("SELECT * FROM evals ORDER BY seq")]

    def meta_json(self, key: str) -> Any:
        with _ledger_faults(self.path, "read the ledger"):
            row = self.db.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
            return None if row is None else json.loads(row[0])

    def set_meta_json(self, key: str, value: Any) -> None:
        with _ledger_faults(self.path, "write the ledger"), self.db:
            self.db.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)", (key, json.dumps(value, default=str)))

    def close(self) -> None:
        """Close, leaving the ledger as one file: the WAL is checkpointed into it first (as the
        sweep's ledger does), so no ``-wal``/``-shm`` stays unless the disk refuses the pages."""
        if self.db is None:
            return
        try:
            try:
                self.db.execute("PRAGMA busy_timeout = 200")
                self.db.execute("PRAGMA wal_checkpoint(TRUNCATE)")
            except sqlite3.Error:
                pass
            self.db.close()
        except sqlite3.Error:  # pragma: no cover
            pass
        self.db = None


def design_inputs(sp: DesignSpec) -> dict[str, Any]:
    """The fingerprint of what the design's runs read besides the design file
    (:func:`deploydyn.config.input_fingerprint`): the base with ``[set]`` and the target, every
    combination's base, and the content of every table file they (and ``[robust]`` values) name."""
    extra = []
    for d in sp.robust.vary if sp.robust is not None else ():
        if d.dist == "values" and d.key.endswith(".file"):
            extra += [(d.key, v) for v in d.args if isinstance(v, str)]
    return input_fingerprint([sp.base, *(c.base for c in sp.combos())], extra)


def check_inputs(ledger: Ledger, sp: DesignSpec) -> None:
    """Record the design's inputs in a new ledger; refuse to resume one whose inputs changed
    (a changed base scenario, ``[set]`` or table file would mix two physics, and the reported
    optimum would not be what ``best.toml`` gives)."""
    now = design_inputs(sp)
    try:
        old = ledger.meta_json("inputs")
        fresh = old is None and len(ledger) == 0 and ledger.meta_json("baseline_summary") is None
    except ValueError:
        old, fresh = "damaged", False
    if fresh:
        ledger.set_meta_json("inputs", now)
        return
    change = fingerprint_change(old, now)
    if change is not None:
        ledger.close()
        raise ConfigError(
            str(ledger.path),
            message=f"{ledger.path}: holds a design of other inputs ({change} since it was written); allowed: "
            "the same base scenario, [set] and table files to resume, or --restart (restart=True) to discard the ledger",
        )


def _nan_none(xs: Sequence[float]) -> list[float | None]:
    return [x if math.isfinite(x) else None for x in xs]


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None


def _row_record(row: Sequence[Any]) -> Record:
    h, seq, combo, vals, status, objs, cons, viol, score, msg, nf = row
    f = lambda xs: [math.nan if x is None else float(x) for x in json.loads(xs)]
    values = json.loads(vals)
    if not isinstance(values, dict) or not isinstance(combo, int) or status not in ("ok", "infeasible", "failed"):
        raise ValueError(f"the evaluation row {seq!r} is not one the design wrote")
    return Record(h, int(combo), values, status, f(objs), f(cons),
                  math.inf if viol is None else float(viol), float(score), msg, int(nf), int(seq))


# --------------------------------------------------------------------------------------------
# Runners: simulate_batch locally or on Dask
# --------------------------------------------------------------------------------------------
def _strip(summary: dict[str, Any]) -> dict[str, Any]:
    summary.pop("scenario", None)
    summary.pop("columns", None)
    return summary


def remote_batch(spec_jsons: Sequence[str], threads: int = 1) -> list[dict[str, Any]]:
    """Run resolved scenarios (JSON) on a Dask worker; summaries in input order."""
    from ..api import simulate_batch

    scs = [Scenario(json.loads(s), _validated=True) for s in spec_jsons]
    return [_strip(s) for s in simulate_batch(scs, threads=threads)]


class _LocalRunner:
    def __init__(self, threads: int | None, stop: threading.Event | None = None) -> None:
        self.threads = threads
        self.stop = stop
        self.label = f"local, {threads or os.cpu_count()} threads"

    def run(self, scenarios: Sequence[Scenario]) -> list[dict[str, Any]]:
        from ..api import simulate_batch

        sums = on_engine_thread(lambda: simulate_batch(scenarios, threads=self.threads), self.stop)
        return [_strip(s) for s in sums]

    def close(self) -> None:
        pass


class _DaskRunner:
    """Candidates as Dask tasks; the cluster is started (or the scheduler reached, failing fast
    on a refused port) and closed by the sweep's Dask executor
    (:class:`deploydyn.sweeps.executors.DaskExecutor`), on a thread while ``stop`` is watched."""

    def __init__(self, dask_local: int | None, scheduler: str | None, stop: threading.Event | None = None) -> None:
        n_local = None if scheduler is not None else int(dask_local or 1)
        self.stop = stop
        self.executor = DaskExecutor(n_local=n_local, scheduler=scheduler, client=None, threads=1, retries=0)
        try:
            self.executor.start_in_background()
            self.executor.wait_started(stop)
        except SweepInterrupted:
            self.executor.close()
            raise _Stopped from None
        except BaseException:
            self.executor.close()
            raise
        self.client = self.executor.client
        if scheduler is not None:
            self.label = f"Dask scheduler {scheduler}"
        else:
            self.label = f"Dask LocalCluster of {dask_local} workers"
        self.workers = max(1, len(self.client.scheduler_info().get("workers", {})) or int(dask_local or 1))

    def run(self, scenarios: Sequence[Scenario]) -> list[dict[str, Any]]:
        specs = [s.to_json() for s in scenarios]
        k = max(1, min(len(specs), self.workers * 2))
        size = -(-len(specs) // k)
        chunks = [specs[i : i + size] for i in range(0, len(specs), size)]
        futs = self.client.map(remote_batch, chunks, pure=False)
        try:
            while not all(f.done() for f in futs):  # answer stop within 0.05 s, as the sweep's executor does
                if self.stop is not None and self.stop.is_set():
                    raise _Stopped
                time.sleep(0.05)
            out: list[dict[str, Any]] = []
            for part in self.client.gather(futs):
                out.extend(part)
        except BaseException:
            try:
                self.client.cancel(futs, force=True)
            except Exception:  # noqa: BLE001 - stopping anyway
                pass
            raise
        return out

    def close(self) -> None:
        self.executor.close()


# --------------------------------------------------------------------------------------------
# Evaluating candidates
# --------------------------------------------------------------------------------------------
_SEG = re.compile(r"([A-Za-z_]\w*)((?:\[\d+\])*)")


#: Numeric summary fields that are null in a run that has no value for them (a run that did not
#: fail has no ``t_fail_s``); every other null field (``message``) is not a number.
_NULLABLE = ("t_fail_s", "jacobi_rel_drift")


def _field(summary: Mapping[str, Any], name: str) -> Any:
    """The raw field ``name`` of a summary (KeyError when there is none)."""
    v: Any = summary
    try:
        for part in name.split("."):
            m = _SEG.fullmatch(part)
            if m is None:
                raise KeyError(name)
            v = v[m.group(1)]
            for i in re.findall(r"\[(\d+)\]", m.group(2)):
                v = v[int(i)]
    except (KeyError, IndexError, TypeError):
        raise KeyError(name) from None
    return v


def _metric(summary: Mapping[str, Any], name: str) -> float:
    """The numeric field ``name`` (``final.krylov_deg[1]``, ``turn_deg[0]``) of a summary."""
    v = _field(summary, name)
    if isinstance(v, bool):
        return float(v)
    if v is None:
        return math.nan
    if not isinstance(v, (int, float)):
        raise KeyError(name)
    return float(v)


#: The most scenarios a design runs in one call of its runner (B15 of the 0.2 robustness report):
#: a batch of popsize candidates x robust.n dispersions (up to 100 000 x 100 000) is run in chunks
#: of this many, each reduced to its numbers before the next is made. A scenario and its summary
#: are a few kB each: a chunk holds some tens of MB, enough to keep every core and Dask worker busy.
MAX_BATCH_RUNS = 4096


@dataclass
class _Runs:
    """What the runs of one candidate have given so far: each term's values, the failures."""

    per_term: list[list[float]]
    n: int = 0
    n_failed: int = 0
    message: str | None = None


class _Evaluator:
    def __init__(self, spec: DesignSpec, runner: Any, ledger: Ledger, stop: threading.Event | None,
                 on_batch: Callable[[], None]) -> None:
        self.spec = spec
        self.runner = runner
        self.ledger = ledger
        self.stop = stop
        self.on_batch = on_batch
        self.draws = spec.robust.draws() if spec.robust is not None else None
        self.terms = list(spec.objectives) + [c.term for c in spec.constraints]
        self.asked = 0  # candidates the optimisers asked for (the budget)
        self.simulated = 0  # candidates simulated by this call (not found in the ledger)
        self.runs = 0  # scenarios run by this call
        self.records: list[Record] = []  # in the order asked (duplicates included)
        self.sim_wall = 0.0

    # the scenarios of one candidate: nominal, or one per dispersion (made one at a time, as the
    # chunks of a batch take them)
    def _scenarios(self, combo: Combo, values: Mapping[str, Any]) -> Iterator[Scenario]:
        d = combo.scenario_dict(values)
        if self.draws is None:
            yield Scenario(d, _validated=True)  # every rule is checked again by the core
            return
        js = json.dumps(d)
        for disp in self.draws:
            dd_ = json.loads(js)
            for k, v in disp.items():
                keypath.assign(dd_, k, v)
            yield Scenario(dd_, _validated=True)

    def _add(self, acc: _Runs, sc: Scenario, s: Mapping[str, Any]) -> None:
        """Reduce one run of a candidate to the values of its terms (the scenario and the
        summary are then dropped)."""
        acc.n += 1
        if s.get("status") == "failed":
            acc.n_failed += 1
            acc.message = acc.message or str(s.get("message"))
            return
        for j, t in enumerate(self.terms):
            env: dict[str, float] = {}
            try:
                for name in t.metrics:
                    env[name] = _metric(s, name)
            except KeyError as e:
                acc.n_failed += 1
                acc.message = acc.message or f"the summary has no numeric field {e.args[0]}"
                break
            d = sc._d
            for name in t.keys:
                v = keypath.get(d, name)
                env[name] = float(v) if isinstance(v, (int, float)) else math.nan
            acc.per_term[j].append(t.expr.evaluate(env))

    def _record(self, h: str, combo: Combo, values: dict[str, Any], acc: _Runs) -> Record:
        per_term, n_failed = acc.per_term, acc.n_failed
        n_obj = len(self.spec.objectives)
        if n_failed:
            nan = [math.nan] * len(self.terms)
            return Record(h, combo.index, values, "failed", nan[:n_obj], nan[n_obj:], math.inf, FAILED,
                          f"{n_failed} of {acc.n} runs failed: {acc.message}", n_failed)
        red = [self.spec.robust.reduce(v) if self.spec.robust is not None else v[0] for v in per_term]
        objs, cons = red[:n_obj], red[n_obj:]
        viol = sum(c.violation(v) for c, v in zip(self.spec.constraints, cons, strict=True))
        if not all(math.isfinite(o) for o in objs):
            return Record(h, combo.index, values, "failed", objs, cons, viol, FAILED, "the objective is not a number")
        if viol > 0:
            return Record(h, combo.index, values, "infeasible", objs, cons, viol, INFEASIBLE * (1.0 + min(viol, 1e3)))
        return Record(h, combo.index, values, "ok", objs, cons, 0.0, objs[0])

    def _run(self, combo: Combo, todo: Mapping[str, dict[str, Any]]) -> tuple[list[Record], int]:
        """Simulate the candidates ``todo`` (hash -> values): their scenarios (one each, or
        ``robust.n`` each) go to the runner in chunks of at most :data:`MAX_BATCH_RUNS`; each
        chunk is reduced to numbers before the next one is made, and a candidate whose runs are
        all in becomes its record, so that a batch of popsize x robust.n runs holds at most a
        chunk of scenarios and summaries (B15). The chunks keep the order of the whole batch:
        the records are those of one call on every run."""
        per = 1 if self.draws is None else len(self.draws)
        accs: dict[str, _Runs] = {}
        done: dict[str, Record] = {}
        chunk: list[tuple[str, Scenario]] = []
        runs = 0

        def flush() -> None:
            nonlocal runs
            try:
                sums = self.runner.run([sc for _, sc in chunk])
            except _Stopped:  # the batch is abandoned: the ledger keeps every finished one
                raise DesignInterrupted(self.ledger.path, len(self.ledger)) from None
            for (h, sc), s in zip(chunk, sums, strict=True):
                acc = accs[h]
                self._add(acc, sc, s)
                if acc.n == per:
                    done[h] = self._record(h, combo, todo[h], acc)
                    del accs[h]
            runs += len(chunk)
            chunk.clear()

        for h, v in todo.items():
            accs[h] = _Runs([[] for _ in self.terms])
            for sc in self._scenarios(combo, v):
                chunk.append((h, sc))
                if len(chunk) >= MAX_BATCH_RUNS:
                    flush()
        if chunk:
            flush()
        return [done[h] for h in todo], runs

    def evaluate(self, combo: Combo, points: Sequence[Sequence[float]] | None = None,
                 values_list: Sequence[dict[str, Any]] | None = None, count: bool = True) -> list[Record]:
        if self.stop is not None and self.stop.is_set():
            raise DesignInterrupted(self.ledger.path, len(self.ledger))
        if values_list is None:
            values_list = [combo.values(u) for u in (points or [])]
        if count:
            room = self.spec.budget - self.asked
            if room <= 0:
                raise _Budget
            values_list = list(values_list)[:room]
            self.asked += len(values_list)
        hashes = [_candidate_hash(combo.index, v) for v in values_list]
        known = self.ledger.get(hashes)
        todo: dict[str, dict[str, Any]] = {}
        for h, v in zip(hashes, values_list, strict=True):
            if h not in known and h not in todo:
                todo[h] = v
        if todo:
            t0 = time.perf_counter()
            new, runs = self._run(combo, todo)
            self.sim_wall += time.perf_counter() - t0
            self.ledger.put(new)
            self.simulated += len(new)
            self.runs += runs
            known.update({r.hash: r for r in new})
        out = [known[h] for h in hashes]
        if count:
            self.records.extend(out)
        self.on_batch()
        return out


# --------------------------------------------------------------------------------------------
# The optimisers (from libraries; they see the unit box of a combination)
# --------------------------------------------------------------------------------------------
def _x0(spec: DesignSpec, combo: Combo) -> list[float]:
    cur = {}
    for f in combo.free:
        try:
            cur[f.key] = spec.base.get(f.key)
        except (KeyError, IndexError, TypeError, ConfigError):
            pass
    inside = all(
        isinstance(cur.get(f.key), (int, float)) and f.lo <= cur[f.key] <= f.hi for f in combo.free if f.kind == "real"
    )
    return combo.unit(cur) if inside else [0.5] * len(combo.dims)


def _run_cmaes(spec: DesignSpec, combo: Combo, ev: _Evaluator, budget: int) -> None:
    import warnings

    need("cma", "design with method = \"cmaes\"")
    import cma

    d = len(combo.dims)
    # cma does not define CMA-ES in one dimension (it warns, then its IPOP restart fails with
    # "not yet initialized (dimension needed)"): one free coordinate is searched in 2-D, the
    # second a dummy that no candidate uses (equal candidates hash equal: no extra simulation)
    pad = 1 if d == 1 else 0
    pop = spec.popsize or (4 + int(3 * math.log(d + pad)))
    x0 = _x0(spec, combo) + [0.5] * pad
    rng = np.random.default_rng(np.random.SeedSequence(spec.seed, spawn_key=(combo.index,)))
    start = ev.asked
    restart = 0
    while ev.asked - start < budget:
        opts = {"bounds": [0.0, 1.0], "popsize": pop, "seed": int(spec.seed + 7919 * restart + 104729 * combo.index) % (2**31 - 1) + 1,
                "verbose": -9, "maxfevals": budget - (ev.asked - start), "tolx": 1e-10, "tolfun": 1e-14,
                "tolflatfitness": 10}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            es = cma.CMAEvolutionStrategy(x0, spec.sigma0, opts)
            while not es.stop() and ev.asked - start < budget:
                X = es.ask()
                left = budget - (ev.asked - start)
                recs = ev.evaluate(combo, [list(x)[:d] for x in X[:left]])
                if len(recs) < len(X):
                    return
                es.tell(X, [r.score for r in recs])
        restart += 1
        pop *= 2  # IPOP: restart from a random point with twice the population
        x0 = list(rng.uniform(0.0, 1.0, d + pad))


def _run_de(spec: DesignSpec, combo: Combo, ev: _Evaluator, budget: int) -> None:
    need("scipy", "design with method = \"de\"")
    from scipy.optimize import differential_evolution

    d = len(combo.dims)
    mult = max(1, (spec.popsize or 15 * d) // d)
    size = mult * d
    maxiter = max(0, budget // size - 1)

    def f(X: np.ndarray) -> np.ndarray:
        pts = [list(X[:, j]) for j in range(X.shape[1])]
        recs = ev.evaluate(combo, pts)
        out = np.full(len(pts), FAILED * 10)
        out[: len(recs)] = [r.score for r in recs]
        return out

    if budget < size:  # too small for a population: sample it once
        ev.evaluate(combo, list(np.random.default_rng(spec.seed).uniform(0, 1, (budget, d))))
        return
    differential_evolution(f, [(0.0, 1.0)] * d, popsize=mult, maxiter=maxiter, seed=spec.seed + combo.index,
                           vectorized=True, updating="deferred", polish=False, init="latinhypercube")


def _run_nelder_mead(spec: DesignSpec, combo: Combo, ev: _Evaluator, budget: int) -> None:
    need("scipy", "design with method = \"nelder-mead\"")
    from scipy.optimize import minimize

    start = ev.asked

    def f(x: np.ndarray) -> float:
        if ev.asked - start >= budget:
            raise _Budget
        return ev.evaluate(combo, [list(x)])[0].score

    try:
        minimize(f, np.asarray(_x0(spec, combo)), method="Nelder-Mead", bounds=[(0.0, 1.0)] * len(combo.dims),
                 options={"maxfev": budget, "xatol": 1e-9, "fatol": 1e-14, "adaptive": len(combo.dims) > 3})
    except _Budget:
        pass


def _run_nsga2(spec: DesignSpec, combo: Combo, ev: _Evaluator, budget: int) -> None:
    need("pymoo", "design with method = \"nsga2\"")
    try:  # pymoo prints a note when its compiled modules are missing; the pure-Python ones are used
        from pymoo.config import Config

        Config.warnings["not_compiled"] = False
    except (ImportError, AttributeError, KeyError, TypeError):  # pragma: no cover - other pymoo versions
        Config = None
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem
    from pymoo.optimize import minimize

    n_obj = len(spec.objectives)
    n_con = len(spec.constraints)

    class _P(Problem):
        def __init__(self) -> None:
            super().__init__(n_var=len(combo.dims), n_obj=n_obj, n_ieq_constr=n_con, xl=0.0, xu=1.0)

        def _evaluate(self, X: np.ndarray, out: dict[str, Any], *a: Any, **k: Any) -> None:
            recs = ev.evaluate(combo, [list(x) for x in X])
            F = np.full((len(X), n_obj), FAILED)
            G = np.full((len(X), n_con), FAILED)
            for i, r in enumerate(recs):
                if r.status != "failed":
                    F[i] = r.objectives
                    for j, c in enumerate(spec.constraints):
                        v = r.constraints[j]
                        g = -math.inf
                        if c.max is not None:
                            g = max(g, v - c.max)
                        if c.min is not None:
                            g = max(g, c.min - v)
                        G[i, j] = g
            out["F"] = F
            if n_con:
                out["G"] = G

    pop = spec.popsize or 40
    if budget < pop:
        pop = max(2, budget)
    minimize(_P(), NSGA2(pop_size=pop), ("n_eval", budget), seed=spec.seed + combo.index, verbose=False)


_METHODS: dict[str, Callable[[DesignSpec, Combo, _Evaluator, int], None]] = {
    "cmaes": _run_cmaes, "de": _run_de, "nelder-mead": _run_nelder_mead, "nsga2": _run_nsga2,
}  # fmt: skip


# --------------------------------------------------------------------------------------------
# Result
# --------------------------------------------------------------------------------------------
@dataclass
class DesignResult:
    """What a design found (also written as ``design.json``)."""

    spec: DesignSpec
    best: dict[str, Any]
    best_objective: float
    feasible: bool
    constraints: list[dict[str, Any]]
    evaluations: int
    simulations: int
    runs: int
    wall_s: float
    history: list[dict[str, Any]]
    baseline: dict[str, Any]
    best_record: Record | None
    records: list[Record] = field(repr=False, default_factory=list)
    pareto: list[dict[str, Any]] = field(default_factory=list)
    out: Path | None = None
    message: str = ""
    runner: str = ""
    sim_wall_s: float = 0.0
    #: The optimum is the base scenario itself: no candidate of the search did better.
    best_is_baseline: bool = False
    #: Notes on how the search ran (also in design.json and printed by the CLI).
    notes: list[str] = field(default_factory=list)

    @property
    def best_scenario(self) -> Scenario:
        """The base with the optimum applied (what ``best.toml`` holds), validated."""
        if self.best_record is None:
            raise ValueError("no candidate was evaluated")
        if self.best_record.combo < 0:  # the baseline
            return self.spec.base
        combo = self.spec.combos()[self.best_record.combo]
        return Scenario.from_dict(combo.scenario_dict(self.best_record.values))

    def to_json(self) -> dict[str, Any]:
        obj = self.best_objective
        return {
            "deploydyn_version": __version__,
            "design_file": self.spec.path,
            "design_sha256": self.spec.sha256,
            "method": self.spec.method,
            "seed": self.spec.seed,
            "budget": self.spec.budget,
            "objective": [t.text for t in self.spec.objectives],
            "feasible": self.feasible,
            "message": self.message,
            "best": self.best,
            "best_objective": obj if math.isfinite(obj) else None,
            "best_objectives": _nan_none(self.best_record.objectives) if self.best_record else None,
            "best_is_baseline": self.best_is_baseline,
            "notes": self.notes,
            "constraints": self.constraints,
            "baseline": self.baseline,
            "evaluations": self.evaluations,
            "simulations": self.simulations,
            "runs": self.runs,
            "wall_s": self.wall_s,
            "simulate_wall_s": self.sim_wall_s,
            "runner": self.runner,
            "history": self.history,
            "pareto": self.pareto,
        }


def _pareto(records: Sequence[Record]) -> list[Record]:
    ok = [r for r in records if r.feasible]
    if not ok:
        return []
    F = np.array([r.objectives for r in ok])
    keep = []
    for i in range(len(ok)):
        dom = np.all(F <= F[i], axis=1) & np.any(F < F[i], axis=1)
        if not dom.any():
            keep.append(i)
    # one point per distinct objective vector, sorted by the first objective
    seen, out = set(), []
    for i in sorted(keep, key=lambda i: tuple(F[i])):
        t = tuple(F[i])
        if t not in seen:
            seen.add(t)
            out.append(ok[i])
    return out


def _best(records: Sequence[Record]) -> Record | None:
    best = None
    for r in records:
        if best is None:
            best = r
            continue
        if r.feasible and (not best.feasible or r.objective < best.objective) or not r.feasible and not best.feasible and r.status != "failed" and (
            best.status == "failed" or r.violation < best.violation
        ):
            best = r
    return best


def _constraint_report(spec: DesignSpec, r: Record | None) -> list[dict[str, Any]]:
    out = []
    for j, c in enumerate(spec.constraints):
        v = r.constraints[j] if r is not None and j < len(r.constraints) else math.nan
        out.append({"quantity": c.term.text, "max": c.max, "min": c.min, "value": v if math.isfinite(v) else None,
                    "satisfied": bool(math.isfinite(v) and c.violation(v) == 0.0)})
    return out


# --------------------------------------------------------------------------------------------
# design()
# --------------------------------------------------------------------------------------------
def _check_metrics(spec: DesignSpec, summary: Mapping[str, Any] | None) -> None:
    """Every scenario key of the objective and constraints is a number of the base, and every
    metric name a numeric field of the baseline's summary (not checked when it is None: the
    baseline run failed)."""
    from .._util import suggest

    fields: list[str] = []

    def walk(v: Any, p: str) -> None:
        if isinstance(v, Mapping):
            for k, x in v.items():
                walk(x, f"{p}.{k}" if p else str(k))
        elif isinstance(v, list) and v and all(isinstance(x, (int, float)) for x in v):
            fields.extend(f"{p}[{i}]" for i in range(len(v)))
        elif isinstance(v, (int, float)) or v is None:
            fields.append(p)

    if summary is not None:
        walk({k: v for k, v in summary.items() if k not in ("scenario", "columns", "index")}, "")
    allowed = ("numeric summary.json fields (e.g. max_omega_rad_s, final.krylov_deg[1], bodies.NAME.peak_rate) "
               "or numeric keys of the base scenario")
    base_d = spec.base.to_dict()
    for where, terms in (("objective.minimize", spec.objectives), ("constraints", [c.term for c in spec.constraints])):
        for t in terms:
            for name in t.keys:  # a scenario key in an expression is a number of the base (not a string or a vector)
                v = _safe_get(spec.base, name)
                if v is None:
                    try:
                        v = keypath.get(base_d, name)
                    except (KeyError, IndexError, TypeError, ConfigError):
                        v = 0.0  # a law key the base does not have yet (knots of a septic law)
                if not is_number(v):
                    raise ConfigError(where, message=_not_a_number(where, t.text, name, v, allowed))
            for name in t.metrics:
                if summary is None:
                    break
                try:
                    raw = _field(summary, name)
                    if isinstance(raw, (list, tuple, Mapping, str)) or (raw is None and name.rsplit(".", 1)[-1] not in _NULLABLE):
                        raise ConfigError(where, message=_not_a_number(where, t.text, name, raw, allowed))
                    _metric(summary, name)
                except KeyError:
                    hint = ""
                    if name == "final_attitude_error_deg" and spec.target_krylov_deg is None:
                        hint = " (set [objective] target_krylov_deg to get it)"
                    if name == "max_attitude_error_deg":
                        hint = " (set [objective] target_krylov_deg and window_s to get it)"
                    raise ConfigError(
                        where,
                        message=f"{where}: {t.text!r}: {name!r} is neither a metric nor a scenario key{hint}"
                        f"{suggest(name, fields)}; allowed: numeric summary.json fields (e.g. max_omega_rad_s, "
                        "final.krylov_deg[1], bodies.NAME.peak_rate) or keys of the base scenario",
                    ) from None


def _not_a_number(where: str, text: str, name: str, v: Any, allowed: str) -> str:
    from .._util import a_type, short_repr

    if isinstance(v, (list, tuple)):
        what = f"is a vector of {len(v)} values, not a number"
        allowed = f"one entry, e.g. {name}[0]; {allowed}"
    elif v is None:
        what = "is null in the baseline's summary (a text field such as message), not a number"
    else:
        what = f"is {a_type(v)} ({short_repr(v, 40)}), not a number"
    return f"{where}: {text!r}: {name!r} {what}; allowed: {allowed}"


def _progress_printer(ev: _Evaluator, spec: DesignSpec, t0: float, quiet: bool) -> Callable[..., None]:
    state = {"last": 0.0}

    def show(final: bool = False) -> None:
        if quiet:
            return
        now = time.perf_counter()
        if not final and now - state["last"] < 1.0:
            return
        state["last"] = now
        b = _best(ev.records)
        best = "none yet"
        if b is not None:
            tag = "" if b.feasible else f" (infeasible, violation {b.violation:.3g})" if b.status != "failed" else " (failed)"
            best = f"{b.objective:.6g}{tag}"
        el = now - t0
        frac = ev.asked / spec.budget if spec.budget else 1.0
        eta = f", ETA {el * (1 - frac) / frac:.0f} s" if 0 < frac < 1 else ""
        print(f"design: {ev.asked}/{spec.budget} evaluations, best {best}, {el:.1f} s{eta}", flush=True)

    return show


def design(
    spec: DesignSpec | str | os.PathLike[str] | Mapping[str, Any],
    out: str | os.PathLike[str] | None = None,
    *,
    restart: bool = False,
    threads: int | None = None,
    dask_local: int | None = None,
    scheduler: str | None = None,
    stop: threading.Event | None = None,
    quiet: bool = True,
    compare: bool = True,
    figures: bool = True,
) -> DesignResult:
    """Run a design file (a path, a dict of its content, or a :class:`DesignSpec`).

    With ``out`` the ledger, ``design.json``, ``best.toml``, ``convergence.png`` and
    ``compare/`` (``pareto.csv``, ``pareto.png`` and ``pareto/`` for a list objective) are
    written there; without it the ledger is kept in memory. Invalid input raises
    :class:`ConfigError` before anything runs; ``stop`` set between batches raises
    :class:`DesignInterrupted` (the ledger keeps every finished batch).
    """
    t0 = time.perf_counter()
    if threads is not None:  # a float or a string was taken silently (B21)
        threads = check_int_arg("threads", threads, 0, None, "an integer >= 0 (0 or None: all cores)")
    if isinstance(spec, DesignSpec):
        sp = spec
    elif isinstance(spec, Mapping):
        sp = DesignSpec.from_dict(spec)
    else:
        sp = DesignSpec.from_file(spec)
    outdir = None
    if out is not None:
        if not os.fspath(out).strip():
            raise ConfigError("--out", os.fspath(out), "is empty", "a directory path for the ledger and the outputs")
        outdir = Path(out)
        if (outdir.exists() or outdir.is_symlink()) and not outdir.is_dir():
            raise ConfigError(str(outdir), message=f"--out {outdir}: is not a directory; allowed: a directory for the "
                              "ledger and the outputs")
    # one design per directory at a time: the sweep's lock (refused at once, in one line)
    lock = SweepLock.acquire(outdir, "--out", name=LOCK_NAME, what="design") if outdir is not None else None
    try:
        return _design_locked(sp, outdir, t0, restart=restart, threads=threads, dask_local=dask_local,
                              scheduler=scheduler, stop=stop, quiet=quiet, compare=compare, figures=figures)
    finally:
        if lock is not None:
            lock.release(remove_dir=True)  # the directory only if this call made it and left it empty


def _design_locked(sp: DesignSpec, outdir: Path | None, t0: float, *, restart: bool, threads: int | None,
                   dask_local: int | None, scheduler: str | None, stop: threading.Event | None, quiet: bool,
                   compare: bool, figures: bool) -> DesignResult:
    """The design, once this call holds the directory's lock. Nothing is written before every
    input is checked: an existing ledger is opened (and refused when it is another design's or
    damaged), the baseline run checks the metric names, and only then is a new ledger made."""
    lp = outdir / LEDGER_NAME if outdir is not None else Path(":memory:")
    ledger: Ledger | None = None
    runner: Any = None
    created = False  # the ledger was made by this call

    def interrupted() -> DesignInterrupted:
        return DesignInterrupted(None if ledger is None else lp, None if ledger is None else len(ledger))

    try:
        if outdir is not None and not restart and (lp.exists() or lp.is_symlink()):
            ledger = Ledger(lp, sp.sha256, False)  # resume: the same design file, an intact ledger
            check_inputs(ledger, sp)  # B2: and the same base, [set] and table contents
        try:
            if dask_local is None and scheduler is None:
                runner = _LocalRunner(threads, stop)
            else:
                runner = _DaskRunner(dask_local, scheduler, stop)
        except _Stopped:
            raise interrupted() from None
        if not quiet:
            print(f"design: {sp.path or 'design'} -> {outdir or '(in memory)'}")
            for line in sp.describe():
                print(line)
            n_in = len(ledger) if ledger is not None else 0
            print(f"  runs on {runner.label}; {n_in} evaluations already in the ledger", flush=True)
        # the baseline: the base scenario itself, run once to check the metric names (its
        # summary is kept in the ledger), then evaluated like a candidate (not in the budget)
        s = ledger.meta_json("baseline_summary") if ledger is not None else None
        if not isinstance(s, dict):
            try:
                s = runner.run([sp.base])[0]
            except _Stopped:
                raise interrupted() from None
        _check_metrics(sp, s if s.get("status") != "failed" else None)
        if ledger is None:
            created = outdir is not None
            ledger = Ledger(lp, sp.sha256, restart)
            check_inputs(ledger, sp)  # a new ledger records its inputs
        if ledger.meta_json("baseline_summary") is None:
            ledger.set_meta_json("baseline_summary", s)
        # every input is checked: the base file's warnings, once on stderr (as `deploydyn run`)
        dispersed = [d.key for d in sp.robust.vary] if sp.robust is not None else []
        for w in sp.base.base_warnings(sp.base_label, [f.key for f in sp.free] + dispersed):
            sys.stderr.write(f"deploydyn: warning: {w}\n")
        sys.stderr.flush()
        ev = _Evaluator(sp, runner, ledger, stop, lambda: None)
        show = _progress_printer(ev, sp, t0, quiet)
        ev.on_batch = show
        base_combo = Combo(-1, {}, sp.base.to_dict(), (), ())
        base_rec = ev.evaluate(base_combo, values_list=[{}], count=False)[0]
        combos = sp.combos()
        share = [sp.budget // len(combos) + (1 if i < sp.budget % len(combos) else 0) for i in range(len(combos))]
        for combo, b in zip(combos, share, strict=True):
            if b <= 0:
                continue
            try:
                if not combo.dims:
                    ev.evaluate(combo, [[]])
                else:
                    _METHODS[sp.method](sp, combo, ev, b)
            except _Budget:
                pass
        show(True)
        wall = time.perf_counter() - t0
        res = _result(sp, ev, base_rec, wall, runner.label)
        if sp.method == "cmaes" and any(len(c.dims) == 1 for c in combos):
            res.notes.append(CMAES_1D_NOTE)
        n_ledger = len(ledger)
    except BaseException as e:
        if created and ledger is not None:  # a ledger made now that holds no evaluation is no ledger
            try:
                empty = len(ledger) == 0
            except (ConfigError, RuntimeError):
                empty = False
            if empty:
                ledger.close()
                with contextlib.suppress(OSError):
                    remove_files(lp)
                if isinstance(e, DesignInterrupted):
                    raise DesignInterrupted(None, None) from None  # nothing written
        raise
    finally:
        if runner is not None:
            runner.close()
        if ledger is not None:
            ledger.close()
    if outdir is not None:
        res.out = outdir
        from .output import write_outputs

        if stop is not None and stop.is_set():
            raise DesignInterrupted(lp, n_ledger, outputs=True)
        write_outputs(res, outdir, compare=compare, figures=figures, stop=stop,
                      interrupted=lambda: DesignInterrupted(lp, n_ledger, outputs=True))
    return res


def _result(sp: DesignSpec, ev: _Evaluator, base_rec: Record, wall: float, label: str) -> DesignResult:
    recs = ev.records
    b = _best(recs)
    hist, best_so_far = [], math.inf
    for i, r in enumerate(recs):
        if r.feasible and r.objective < best_so_far:
            best_so_far = r.objective
        hist.append({"evaluation": i + 1, "objective": r.objective if r.feasible else None, "status": r.status,
                     "best": best_so_far if math.isfinite(best_so_far) else None})
    feasible = b is not None and b.feasible
    if b is None:
        msg = "no candidate was evaluated"
    elif feasible:
        msg = f"best objective {b.objective:.9g} after {len(recs)} evaluations"
    else:
        worst = [c for c in _constraint_report(sp, b) if not c["satisfied"]]
        what = "; ".join(
            f"{c['quantity']} = {c['value'] if c['value'] is not None else 'n/a'} "
            f"(allowed {'<= ' + format(c['max'], 'g') if c['max'] is not None else ''}"
            f"{' and ' if c['max'] is not None and c['min'] is not None else ''}"
            f"{'>= ' + format(c['min'], 'g') if c['min'] is not None else ''})"
            for c in worst
        ) or (b.message or "every run failed")
        msg = (f"infeasible: none of the {len(recs)} candidates satisfies the constraints; "
               f"the least violating has {what}")
    pareto = []
    if sp.pareto:
        for r in _pareto(recs):
            pareto.append({"values": r.values, "objectives": r.objectives, "hash": r.hash, "combo": r.combo})
    baseline = {
        "values": {f.key: _safe_get(sp.base, f.key) for f in sp.free},
        "objective": base_rec.objective if math.isfinite(base_rec.objective) else None,
        "objectives": _nan_none(base_rec.objectives),
        "status": base_rec.status,
        "constraints": _constraint_report(sp, base_rec),
    }
    best = dict(b.values) if b else {}
    notes: list[str] = []
    at_base = False
    if (not sp.pareto and base_rec.feasible and math.isfinite(base_rec.objective) and _base_in_box(sp)
            and (b is None or not b.feasible or base_rec.objective <= b.objective)):
        # the baseline is a candidate too: the search did not beat it, so it is the optimum
        found = (f"the search's best feasible candidate has {b.objective:.9g}" if b is not None and b.feasible
                 else "no candidate of the search satisfies the constraints")
        notes.append(f"the optimum is the baseline (the base scenario, objective {base_rec.objective:.9g}): {found}")
        b, at_base, feasible = base_rec, True, True
        best = {f.key: v for f in sp.free if (v := _safe_get(sp.base, f.key)) is not None}
        msg = f"best objective {b.objective:.9g} after {len(recs)} evaluations: the baseline, which no candidate beat"
    return DesignResult(
        spec=sp, best=best, best_objective=b.objective if b else math.nan, feasible=feasible,
        constraints=_constraint_report(sp, b), evaluations=len(recs), simulations=ev.simulated, runs=ev.runs,
        wall_s=wall, history=hist, baseline=baseline, best_record=b, records=list(recs), pareto=pareto,
        message=msg, runner=label, sim_wall_s=ev.sim_wall, best_is_baseline=at_base, notes=notes,
    )


def _base_in_box(sp: DesignSpec) -> bool:
    """The base's values of the free keys lie inside the design space (bounds, choices), so
    that the baseline is one of its candidates. A law key the base's law shape does not take
    (knots of a septic law) does not count."""
    from .spec import SHAPE_KEYS, _law_of

    d = sp.base.to_dict()
    for f in sp.free:
        v = _safe_get(sp.base, f.key)
        if v is None:
            law = _law_of(f.key)
            if law is not None:
                try:
                    shape = keypath.get(d, law[0]).get("shape", "septic")
                except (KeyError, IndexError, TypeError, AttributeError, ConfigError):
                    return False
                if law[1] not in SHAPE_KEYS.get(shape, ()) and law[1] != "start_s":
                    continue
            return False
        if f.kind == "choice":
            if v not in f.choices:
                return False
        elif f.kind == "vector":
            if not (isinstance(v, list) and len(v) == f.n and all(is_number(x) and f.lo <= x <= f.hi for x in v)):
                return False
        elif not (is_number(v) and f.lo <= v <= f.hi):
            return False
    return True


def _safe_get(sc: Scenario, key: str) -> Any:
    try:
        return sc.get(key)
    except (KeyError, IndexError, TypeError, ConfigError):
        return None


if __name__ == "__main__":  # pragma: no cover
    sys.exit("use: python -m deploydyn.cli.design DESIGN.toml --out DIR")
