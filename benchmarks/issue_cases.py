#!/usr/bin/env python3
"""Benchmark cases of issues 9, 10 and 11 (part of `make bench`; benchmarks/run.py calls them).

    .venv/bin/python benchmarks/issue_cases.py                 # every case, prints the table
    .venv/bin/python benchmarks/issue_cases.py --case I9        # one case (I9 I10a I10b I10c I11a I11b I11c)
    .venv/bin/python benchmarks/issue_cases.py --ref01 DIR      # where the 0.1 package lives (default /tmp/ref01)

Cases (targets of the issues):
  I9    P2 (paper, RK4 h = 1 ms, 300 s, engine time) now against deploydyn 0.1, both in worker
        processes of this invocation (5 generations of fresh worker pairs, 5 alternated pairs
        each): current <= 1.03 x 0.1.
  I10a  examples/panels_then_ring.toml, RK4 h = 1 ms, t_end 300 s: <= 1.4 x the paper's engine time.
  I10b  the same with DOP853 rtol 1e-12 (atol 1e-14): <= 2 x the paper's DOP853 rtol 1e-12 time.
  I10c  one hinged panel on the rigid carrier, RK4 h = 1 ms, 300 s: <= 150 ns per RK4 step.
  I11a  the paper scenario with torque.gravity_gradient = true, RK4 h = 1 ms: <= 1.1 x torque-free.
  I11b  examples/gg_boom_capture.toml (20 orbits, DOP853 rtol 1e-10): engine <= 100 ms.
  I11c  benchmarks/capture_sweep.toml (1000 runs) through `deploydyn sweep`: wall <= 60 s on 2 cores.

Ratios "in the same invocation" are measured in pairs: the two scenarios run back to back, the
order alternating from pair to pair, so that the fast and slow phases of the shared machine hit
both alike; the target is judged on the ratio of the two medians, and the spread of the
per-pair ratios (interquartile range, min-max) says how noisy the comparison was. Variant timings
(not targets) split the cost of the new features, as a profile hint; `perf` profiles through
the binding are added when perf is installed.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
EXAMPLES = ROOT / "examples"
PANELS = EXAMPLES / "panels_then_ring.toml"
CAPTURE = EXAMPLES / "gg_boom_capture.toml"
SWEEP_FILE = HERE / "capture_sweep.toml"
DEFAULT_REF01 = Path(os.environ.get("DEPLOYDYN_REF01", "/tmp/ref01"))
MAKE_REF01 = ("git worktree add /tmp/v01 ea4d10d && cd /tmp/v01 && make build, then pass "
              "--ref01 /tmp/v01/python (or copy /tmp/v01/python/deploydyn to /tmp/ref01/)")
DEPLOYDYN_CLI = ROOT / ".venv" / "bin" / "deploydyn"
SELF = "benchmarks/issue_cases.py"

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import warnings

import deploydyn as dd

# the short smoke runs cut deployments off and stay below one orbit: expected, not news
warnings.filterwarnings("ignore", category=getattr(dd, "DeploydynWarning", UserWarning))

RK4_1MS = {"simulation.method": "rk4", "simulation.step_s": 0.001}
DOP_12 = {"simulation.method": "dop853", "simulation.rtol": 1e-12, "simulation.atol": 1e-14}


def log(msg: str) -> None:
    print(f"[bench {time.strftime('%H:%M:%S')}] {msg}", flush=True)


def median(xs: list[float]) -> float:
    return float(statistics.median(xs))


def quartiles(xs: list[float]) -> tuple[float, float]:
    if len(xs) < 4:
        return min(xs), max(xs)
    q = statistics.quantiles(xs, n=4, method="inclusive")
    return q[0], q[2]


def engine(sc: dd.Scenario) -> tuple[float, dict[str, Any]]:
    r = dd.simulate(sc)
    s = r.summary
    del r
    return float(s["engine_wall_s"]), s


def paired(run_a: Callable[[], float], run_b: Callable[[], float], pairs: int) -> dict[str, Any]:
    """`pairs` runs of a and of b, back to back, the order alternating (a b, b a, a b, ...)."""
    a, b = [], []
    for i in range(pairs):
        if i % 2 == 0:
            a.append(run_a())
            b.append(run_b())
        else:
            b.append(run_b())
            a.append(run_a())
    return pair_stats(a, b)


def pair_stats(a: list[float], b: list[float]) -> dict[str, Any]:
    """Medians, ratios and spreads of paired timings `a[i]`, `b[i]`."""
    pairs = len(a)
    ratios = [y / x for x, y in zip(a, b)]
    q1, q3 = quartiles(ratios)
    return {
        "pairs": pairs,
        "a_s": median(a), "b_s": median(b), "a_all_s": a, "b_all_s": b,
        "a_min_s": min(a), "b_min_s": min(b),
        "ratio": median(b) / median(a),
        "ratio_of_pairs_median": median(ratios), "ratio_q1": q1, "ratio_q3": q3,
        "ratio_min": min(ratios), "ratio_max": max(ratios),
        "spread_a": (max(a) - min(a)) / median(a), "spread_b": (max(b) - min(b)) / median(b),
    }


# ---- scenarios ------------------------------------------------------------------------------
def paper(t_end: float, changes: dict[str, Any] | None = None) -> dd.Scenario:
    ch = dict(changes or {})
    if t_end != 300.0:
        ch["simulation.t_end_s"] = t_end
    sc = dd.Scenario.paper()
    return sc.with_changes(ch) if ch else sc


def panels(t_end: float, changes: dict[str, Any] | None = None) -> dd.Scenario:
    """examples/panels_then_ring.toml (t_end 400 s in the file) with t_end set to `t_end`."""
    return dd.Scenario.from_toml(PANELS).with_changes({"simulation.t_end_s": t_end, **(changes or {})})


def panels_subset(t_end: float, names: list[str]) -> dd.Scenario:
    """The panels example keeping only the named bodies (same carrier, orbit, laws, RK4 1 ms)."""
    d = panels(t_end).to_dict()
    d["bodies"] = [b for b in d["bodies"] if b["name"] in names]
    return dd.Scenario.from_dict(d)


def capture(t_end: float | None = None) -> dd.Scenario:
    sc = dd.Scenario.from_toml(CAPTURE)
    return sc.with_changes({"simulation.t_end_s": t_end}) if t_end else sc


def rigid(t_end: float, changes: dict[str, Any] | None = None) -> dd.Scenario:
    """The paper's carrier with no carried body (RK4 1 ms, output every 0.1 s like the paper)."""
    return paper(t_end, {"antenna": None, "deployment": None, **(changes or {})})


# ---- I9: against 0.1 ------------------------------------------------------------------------
WORKER = r"""
import json, os, sys
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import deploydyn as dd
t_end = float(sys.argv[1])
sc = dd.Scenario.paper()
if t_end != 300.0:
    sc = sc.with_changes({"simulation.t_end_s": t_end})
# the paper's carrier without the antenna (a variant both versions accept)
scs = {"paper": sc, "rigid": sc.with_changes({"antenna": None})}
r = dd.simulate(sc)  # warm-up
fin = r.summary["final"]
print(json.dumps({"file": dd.__file__, "version": dd.__version__, "steps": r.summary["steps"],
                  "q": list(fin["q"]), "omega": list(fin["omega_rad_s"])}), flush=True)
for line in sys.stdin:
    r = dd.simulate(scs[line.strip()])
    print(repr(float(r.summary["engine_wall_s"])), flush=True)
"""


class Worker:
    """A Python process running the paper scenario once per request (engine time on stdout)."""

    def __init__(self, pythonpath: str | None, t_end: float):
        env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
        if pythonpath:
            env["PYTHONPATH"] = pythonpath
        self.p = subprocess.Popen([sys.executable, "-c", WORKER, repr(t_end)], stdin=subprocess.PIPE,
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=str(HERE))
        line = self.p.stdout.readline()
        if not line:
            raise RuntimeError(f"worker failed to start: {self.p.stderr.read().strip()[-400:]}")
        self.info = json.loads(line)

    def run(self, what: str = "paper") -> float:
        self.p.stdin.write(what + "\n")
        self.p.stdin.flush()
        return float(self.p.stdout.readline())

    def close(self) -> None:
        try:
            self.p.stdin.close()
            self.p.wait(timeout=30)
        except (OSError, subprocess.TimeoutExpired):
            self.p.kill()


def case_i9(smoke: bool, ref01: Path = DEFAULT_REF01) -> dict[str, Any]:
    out: dict[str, Any] = {"ref01": str(ref01)}
    if not (ref01 / "deploydyn" / "__init__.py").exists() or not list((ref01 / "deploydyn").glob("_core*")):
        out["skipped"] = f"0.1 build not available (no package with a compiled _core in {ref01}); produce it: {MAKE_REF01}"
        return out
    t_end = 10.0 if smoke else 300.0
    # Fresh worker processes per generation: a process's placement (core, stack and heap
    # alignment) shifts its speed by a few per cent for its whole life, so one pair of processes
    # measures that placement as much as the code. Five generations of five pairs average it out.
    gens, pairs = (1, 5) if smoke else (5, 5)
    a_all: list[float] = []
    b_all: list[float] = []
    ra_all: list[float] = []
    rb_all: list[float] = []
    for g in range(gens):
        old = new = None
        try:
            if g % 2 == 0:
                old, new = Worker(str(ref01), t_end), Worker(None, t_end)
            else:
                new, old = Worker(None, t_end), Worker(str(ref01), t_end)
            if g == 0:
                out["old_file"], out["new_file"] = old.info["file"], new.info["file"]
                out["old_version"], out["new_version"] = old.info["version"], new.info["version"]
                if not Path(old.info["file"]).resolve().is_relative_to(ref01.resolve()):
                    out["skipped"] = f"PYTHONPATH={ref01} imported deploydyn from {old.info['file']}, not the 0.1 copy"
                    return out
                if Path(new.info["file"]).resolve().is_relative_to(ref01.resolve()):
                    out["skipped"] = f"the current package resolved to the 0.1 copy ({new.info['file']})"
                    return out
                dq = max(abs(x - y) for x, y in zip(old.info["q"], new.info["q"]))
                dw = max(abs(x - y) for x, y in zip(old.info["omega"], new.info["omega"]))
                out["final_q_diff"], out["final_omega_diff"] = dq, dw
                out["steps"] = new.info["steps"]
            for _ in range(2):  # warm both
                old.run()
                new.run()
            r = paired(old.run, new.run, pairs)
            a_all += r["a_all_s"]
            b_all += r["b_all_s"]
            # variant (hint, no target): the carrier alone, no carried body
            r = paired(lambda: old.run("rigid"), lambda: new.run("rigid"), 3)
            ra_all += r["a_all_s"]
            rb_all += r["b_all_s"]
        except (OSError, RuntimeError, ValueError) as e:
            out["skipped"] = f"worker error: {e}"
            return out
        finally:
            for w in (old, new):
                if w is not None:
                    w.close()
    out.update(pair_stats(a_all, b_all))
    out["generations"] = gens
    out["rigid"] = pair_stats(ra_all, rb_all)
    return out


# ---- I10 ------------------------------------------------------------------------------------
def case_i10(smoke: bool) -> dict[str, Any]:
    t_end = 10.0 if smoke else 300.0
    pairs = 5 if smoke else 15
    out: dict[str, Any] = {"t_end_s": t_end}
    pa, pn = paper(t_end), panels(t_end)
    _, s = engine(pn)
    out["panels_summary"] = {k: s.get(k) for k in ("steps", "rhs_evals", "mass_props_evals", "status")}
    _, s = engine(pa)
    out["paper_steps"] = s["steps"]
    out["a"] = paired(lambda: engine(pa)[0], lambda: engine(pn)[0], pairs)
    pad, pnd = paper(t_end, DOP_12), panels(t_end, DOP_12)
    _, s = engine(pnd)
    out["panels_dop_summary"] = {k: s.get(k) for k in ("steps", "rhs_evals", "max_dKN_kgm2_s", "status")}
    _, s = engine(pad)
    out["paper_dop_summary"] = {k: s.get(k) for k in ("steps", "rhs_evals", "max_dKN_kgm2_s", "status")}
    out["b"] = paired(lambda: engine(pad)[0], lambda: engine(pnd)[0], 3 * pairs)
    # I10c and the variants (one run of each per round, rounds repeated)
    variants = {
        "rigid carrier, no body": rigid(t_end),
        "1 hinge (panel_px) [I10c]": panels_subset(t_end, ["panel_px"]),
        "2 hinges": panels_subset(t_end, ["panel_px", "panel_mx"]),
        "ring via [[bodies]] (law 60-360 s)": panels_subset(t_end, ["antenna"]),
        "ring + 1 hinge": panels_subset(t_end, ["panel_px", "antenna"]),
        "ring + 2 hinges (= I10a)": pn,
        "paper ([antenna], law 0-300 s)": pa,
    }
    rounds = 3 if smoke else 11
    times: dict[str, list[float]] = {k: [] for k in variants}
    steps: dict[str, int] = {}
    props: dict[str, int] = {}
    for _ in range(rounds):
        for k, sc in variants.items():
            e, s = engine(sc)
            times[k].append(e)
            steps[k] = int(s["steps"])
            props[k] = int(s.get("mass_props_evals") or 0)
    out["variants"] = [{"name": k, "engine_s": median(v), "engine_all_s": v, "steps": steps[k],
                        "mass_props_evals": props[k], "ns_per_step": median(v) / steps[k] * 1e9,
                        "spread": (max(v) - min(v)) / median(v)} for k, v in times.items()]
    h = next(v for v in out["variants"] if v["name"].startswith("1 hinge"))
    q1, q3 = quartiles([x / h["steps"] * 1e9 for x in h["engine_all_s"]])
    out["c"] = {"engine_s": h["engine_s"], "steps": h["steps"], "ns_per_step": h["ns_per_step"], "runs": rounds,
                "ns_q1": q1, "ns_q3": q3, "ns_min": min(h["engine_all_s"]) / h["steps"] * 1e9,
                "ns_max": max(h["engine_all_s"]) / h["steps"] * 1e9, "mass_props_evals": h["mass_props_evals"]}
    return out


# ---- I11 ------------------------------------------------------------------------------------
def case_i11a(smoke: bool) -> dict[str, Any]:
    t_end = 10.0 if smoke else 300.0
    pairs = 5 if smoke else 15
    pa, pg = paper(t_end), paper(t_end, {"torque.gravity_gradient": True})
    out: dict[str, Any] = {"t_end_s": t_end, "a": paired(lambda: engine(pa)[0], lambda: engine(pg)[0], pairs)}
    _, s = engine(pg)
    out["gg_summary"] = {k: s.get(k) for k in ("steps", "rhs_evals", "max_gg_torque_nm", "max_dKN_kgm2_s", "status")}
    # variants: the impulse state alone (a negligible constant torque switches it on), gravity
    # gradient on the rigid carrier
    variants = {
        "paper, torque-free": pa,
        "paper, constant torque 1e-30 N m (impulse state, no gravity gradient)":
            paper(t_end, {"torque.constant_body_nm": [1e-30, 0.0, 0.0]}),
        "paper, gravity gradient [I11a]": pg,
        "rigid carrier, torque-free": rigid(t_end),
        "rigid carrier, gravity gradient": rigid(t_end, {"torque.gravity_gradient": True}),
    }
    rounds = 3 if smoke else 9
    times: dict[str, list[float]] = {k: [] for k in variants}
    steps: dict[str, int] = {}
    props: dict[str, int] = {}
    for _ in range(rounds):
        for k, sc in variants.items():
            e, s = engine(sc)
            times[k].append(e)
            steps[k] = int(s["steps"])
            props[k] = int(s.get("mass_props_evals") or 0)
    out["variants"] = [{"name": k, "engine_s": median(v), "engine_all_s": v, "steps": steps[k],
                        "mass_props_evals": props[k], "ns_per_step": median(v) / steps[k] * 1e9,
                        "spread": (max(v) - min(v)) / median(v)} for k, v in times.items()]
    return out


def case_i11b(smoke: bool) -> dict[str, Any]:
    sc = capture(11640.0 if smoke else None)
    runs = 3 if smoke else 9
    eng, s = [], {}
    for _ in range(runs):
        e, s = engine(sc)
        eng.append(e)
    lib = s.get("libration") or {}
    return {"engine_s": median(eng), "engine_all_s": eng, "engine_min_s": min(eng), "runs": runs,
            "steps": s.get("steps"), "rhs_evals": s.get("rhs_evals"), "rejected_steps": s.get("rejected_steps"),
            "mass_props_evals": s.get("mass_props_evals"), "status": s.get("status"),
            "jacobi_rel_drift": s.get("jacobi_rel_drift"), "libration": lib.get("label", lib) if isinstance(lib, dict) else lib,
            "t_end_s": sc.get("simulation.t_end_s"), "spread": (max(eng) - min(eng)) / median(eng)}


def _smoke_sweep_file(d: Path) -> Path:
    """A 4-run copy of capture_sweep.toml over 2 orbits (smoke mode)."""
    base = d / "capture_base.toml"
    base.write_text(CAPTURE.read_text(encoding="utf-8").replace("t_end_s = 116040.0", "t_end_s = 11640.0"),
                    encoding="utf-8")
    f = d / "capture_sweep_smoke.toml"
    f.write_text('base = "capture_base.toml"\n[sampling]\nmode = "grid"\n[vary]\n'
                 '"initial.rate_rel_orbital_rad_s[0]" = { values = [-0.005, 0.005] }\n'
                 '"bodies.boom.length_m" = { values = [4.0, 8.0] }\n[metrics]\ntimeseries_every_s = 0\n',
                 encoding="utf-8")
    return f


def case_i11c(smoke: bool) -> dict[str, Any]:
    import sqlite3

    cli = [str(DEPLOYDYN_CLI)] if DEPLOYDYN_CLI.exists() else [sys.executable, "-m", "deploydyn"]
    reps = 1 if smoke else 3
    walls, cores, reported = [], [], []
    rows: list[tuple] = []
    with tempfile.TemporaryDirectory() as td:
        sweep = _smoke_sweep_file(Path(td)) if smoke else SWEEP_FILE
        for i in range(reps):
            out = Path(td) / f"out{i}"
            cmd = cli + ["sweep", str(sweep), "--out", str(out), "--quiet"]
            ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t = time.perf_counter()
            r = subprocess.run(cmd, capture_output=True, text=True, stdin=subprocess.DEVNULL, timeout=1800,
                               check=False)
            w = time.perf_counter() - t
            ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            if r.returncode != 0:
                return {"error": (r.stderr or r.stdout).strip()[-400:], "cmd": " ".join(cmd)}
            walls.append(w)
            cores.append((ru1.ru_utime + ru1.ru_stime - ru0.ru_utime - ru0.ru_stime) / w)
            con = sqlite3.connect(out / "sweep.sqlite")
            rows = con.execute("select status, engine_wall_s from runs").fetchall()
            con.close()
            reported.append(r.stdout.strip().splitlines()[-1] if r.stdout.strip() else "")
    eng = [float(e or 0.0) for _, e in rows]
    n_ok = sum(1 for st, _ in rows if st == "ok")
    return {"wall_s": median(walls), "walls_s": walls, "reps": reps, "cores_used": median(cores),
            "cores_all": cores, "n_runs": len(rows), "n_ok": n_ok, "engine_sum_s": sum(eng),
            "engine_median_ms": median(eng) * 1e3 if eng else float("nan"),
            "engine_max_ms": max(eng) * 1e3 if eng else float("nan"),
            "sweep_file": str(sweep.relative_to(ROOT)) if not smoke else "(smoke: 4-run copy)",
            "last_stdout": reported[-1] if reported else ""}


# ---- perf through the binding (profile hint) ------------------------------------------------
def perf_binding(scenarios: dict[str, dd.Scenario | tuple[str, str]], runs: int, top: int = 8) -> dict[str, Any]:
    """perf profile of `runs` runs of each scenario in a fresh interpreter; an entry (pythonpath,
    "paper") profiles Scenario.paper() of the package found on that path (the 0.1 build)."""
    perf = shutil.which("perf")
    if perf is None:
        return {"error": "perf is not installed"}
    from _common import parse_perf_report  # type: ignore[import-not-found]

    out: dict[str, Any] = {}
    with tempfile.TemporaryDirectory() as td:
        for name, sc in scenarios.items():
            env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
            if isinstance(sc, tuple):
                env["PYTHONPATH"] = sc[0]
                make, arg = "dd.Scenario.paper()", ""
            else:
                make, arg = "dd.Scenario.from_dict(json.loads(sys.argv[1]))", sc.to_json()
            code = f"import deploydyn as dd, json, sys\nsc = {make}\nfor _ in range({runs}): dd.simulate(sc)\n"
            data = Path(td) / "perf.data"
            r = subprocess.run([perf, "record", "-F", "5000", "-o", str(data), "--", sys.executable, "-c", code]
                               + ([arg] if arg else []), capture_output=True, text=True, timeout=300, check=False,
                               env=env)
            if r.returncode != 0:
                return {"error": f"perf record failed: {r.stderr.strip()[-300:]}"}
            rep = subprocess.run([perf, "report", "-i", str(data), "--no-children", "--stdio", "--sort", "dso,symbol"],
                                 capture_output=True, text=True, timeout=120, check=False)
            rows = [x for x in parse_perf_report(rep.stdout, 60) if x["dso"].startswith(("_core", "libm"))]
            out[name] = rows[:top]
    return out


# ---- all ------------------------------------------------------------------------------------
CASES = ("I9", "I10a", "I10b", "I10c", "I11a", "I11b", "I11c")


def run_all(smoke: bool, only: list[str] | None = None, ref01: Path = DEFAULT_REF01,
            between: Callable[[], None] | None = None, profile: bool = True) -> dict[str, Any]:
    """Every case; `between()` is called before each group (run.py samples P2 there)."""
    want = set(only or CASES)
    res: dict[str, Any] = {"smoke": smoke}

    def group(name: str, fn: Callable[[], Any]) -> Any:
        if between:
            between()
        log(f"{name} ... (load {os.getloadavg()[0]:.2f})")
        t = time.perf_counter()
        v = fn()
        log(f"{name} done in {time.perf_counter() - t:.1f} s (load {os.getloadavg()[0]:.2f})")
        return v

    if "I9" in want:
        res["i9"] = group("I9 current vs 0.1", lambda: case_i9(smoke, ref01))
    if want & {"I10a", "I10b", "I10c"}:
        res["i10"] = group("I10 panels then ring, hinge only", lambda: case_i10(smoke))
    if "I11a" in want:
        res["i11a"] = group("I11a gravity gradient on the paper", lambda: case_i11a(smoke))
    if "I11b" in want:
        res["i11b"] = group("I11b gg_boom_capture", lambda: case_i11b(smoke))
    if "I11c" in want:
        res["i11c"] = group("I11c 1000-run capture sweep", lambda: case_i11c(smoke))
    if profile and not smoke:
        t_end = 300.0
        ref = {"paper RK4, deploydyn 0.1 (I9)": (str(ref01), "paper")} if "skipped" not in res.get("i9", {"skipped": 1}) else {}
        res["perf"] = group("perf of the new cases", lambda: perf_binding({
            **ref,
            "paper RK4, current (I9)": paper(t_end),
            "panels_then_ring RK4 (I10a)": panels(t_end),
            "paper + gravity gradient RK4 (I11a)": paper(t_end, {"torque.gravity_gradient": True}),
            "1 hinge RK4 (I10c)": panels_subset(t_end, ["panel_px"]),
        }, 4))
    return res


# ---- report ---------------------------------------------------------------------------------
def _ms(s: float) -> str:
    return f"{s * 1e3:.3f} ms" if s < 0.01 else f"{s * 1e3:.1f} ms"


def _pair_text(p: dict[str, Any]) -> str:
    return (f"ratio of medians {p['ratio']:.3f} (per-pair ratios: median {p['ratio_of_pairs_median']:.3f}, "
            f"IQR {p['ratio_q1']:.3f}–{p['ratio_q3']:.3f}, range {p['ratio_min']:.3f}–{p['ratio_max']:.3f}; "
            f"{p['pairs']} pairs)")


def rows(res: dict[str, Any]) -> list[dict[str, Any]]:
    """Target rows: id, case, target, measured, met (True/False/None), miss (hint), cmd."""
    smoke = res.get("smoke", False)
    crit = {r["name"]: r["est_ns"] for r in (res.get("criterion") or {}).get("rows", [])}
    t: list[dict[str, Any]] = []

    def cr(*names: str) -> str:
        if not all(n in crit for n in names):
            return ""
        return "criterion: " + ", ".join(f"`{n}` {crit[n]:.0f} ns" for n in names) + ". "
    i9 = res.get("i9")
    if i9 is not None:
        cmd = f".venv/bin/python {SELF} --case I9 --ref01 {i9['ref01']}"
        if "skipped" in i9:
            t.append(dict(id="I9", case="P2 now vs deploydyn 0.1 (paper, RK4 h = 1 ms, 300 s, engine)",
                          target="current ≤ 1.03 × 0.1", measured=f"skipped: {i9['skipped']}", met=None, cmd=cmd))
        else:
            t.append(dict(id="I9", case="P2 now vs deploydyn 0.1 (paper, RK4 h = 1 ms, 300 s, engine)",
                          target="current ≤ 1.03 × 0.1",
                          measured=(f"current {_ms(i9['b_s'])} vs 0.1 {_ms(i9['a_s'])}: " + _pair_text(i9)),
                          met=i9["ratio"] <= 1.03, cmd=cmd,
                          miss=(f"fastest runs: current {_ms(i9['b_min_s'])}, 0.1 {_ms(i9['a_min_s'])} "
                                f"(ratio {i9['b_min_s'] / i9['a_min_s']:.3f}); both builds give the same final state "
                                f"to {i9['final_q_diff']:.1e} (q) / {i9['final_omega_diff']:.1e} rad/s, so the "
                                "difference is per-step cost. " + rigid_compare(i9) + perf_compare(res))))
    i10 = res.get("i10")
    if i10 is not None:
        a, b, c = i10["a"], i10["b"], i10["c"]
        vs = {v["name"]: v for v in i10["variants"]}
        rig = vs["rigid carrier, no body"]["ns_per_step"]
        one = vs["1 hinge (panel_px) [I10c]"]["ns_per_step"]
        two = vs["2 hinges"]["ns_per_step"]
        ring = vs["ring via [[bodies]] (law 60-360 s)"]["ns_per_step"]
        full = vs["ring + 2 hinges (= I10a)"]["ns_per_step"]
        hint = (f"per RK4 step (variant table below): rigid carrier {rig:.0f} ns, 1 hinge {one:.0f} ns, 2 hinges "
                f"{two:.0f} ns, [[bodies]] ring alone {ring:.0f} ns, ring + 2 hinges {full:.0f} ns: the two "
                f"hinges add {full - ring:.0f} ns per step to the ring "
                f"({(full - ring) / 2:.0f} ns each, against {one - rig:.0f} ns for one hinge on the bare carrier), "
                "although the panels move for only 20 of the 300 s. "
                + cr("mass_props_hinge", "mass_props_ring")
                + "(one evaluation of a moving panel against the ring's closed forms).")
        cmd = f".venv/bin/python {SELF} --case I10a"
        t.append(dict(id="I10a", case="examples/panels_then_ring.toml, RK4 h = 1 ms, t_end 300 s (engine)",
                      target="≤ 1.4 × paper RK4 h = 1 ms (same invocation)",
                      measured=f"{_ms(a['b_s'])} vs paper {_ms(a['a_s'])}: " + _pair_text(a),
                      met=a["ratio"] <= 1.4, miss=hint, cmd=cmd))
        t.append(dict(id="I10b", case="examples/panels_then_ring.toml, DOP853 rtol 1e-12, t_end 300 s (engine)",
                      target="≤ 2 × paper DOP853 rtol 1e-12 (same invocation)",
                      measured=(f"{_ms(b['b_s'])} ({i10['panels_dop_summary']['rhs_evals']} RHS evaluations) vs paper "
                                f"{_ms(b['a_s'])} ({i10['paper_dop_summary']['rhs_evals']}): " + _pair_text(b)),
                      met=b["ratio"] <= 2.0, cmd=f".venv/bin/python {SELF} --case I10b",
                      miss=(f"RHS evaluations {i10['panels_dop_summary']['rhs_evals']} vs "
                            f"{i10['paper_dop_summary']['rhs_evals']} (ratio "
                            f"{i10['panels_dop_summary']['rhs_evals'] / i10['paper_dop_summary']['rhs_evals']:.2f}): "
                            "the rest of the ratio is cost per evaluation. " + hint)))
        t.append(dict(id="I10c", case="one hinged panel (panel_px), rigid carrier, RK4 h = 1 ms, 300 s",
                      target="≤ 150 ns per RK4 step (engine_wall_s / steps)",
                      measured=(f"{c['ns_per_step']:.0f} ns per step ({_ms(c['engine_s'])}, {c['steps']} steps; "
                                f"IQR {c['ns_q1']:.0f}–{c['ns_q3']:.0f} ns, range {c['ns_min']:.0f}–{c['ns_max']:.0f} ns, "
                                f"{c['runs']} runs; {c['mass_props_evals']} mass-property evaluations)"),
                      met=c["ns_per_step"] <= 150.0, cmd=f".venv/bin/python {SELF} --case I10c",
                      miss=(f"the bare carrier takes {rig:.0f} ns per step in the same rounds, so the hinge costs "
                            f"{one - rig:.0f} ns per step averaged over the run (it moves for 20 of the 300 s; "
                            "criterion's `mass_props_hinge` / `rk4_step_hinge_only` below isolate its moving phase).")))
    i11a = res.get("i11a")
    if i11a is not None:
        a = i11a["a"]
        vs = {v["name"]: v for v in i11a["variants"]}
        free = vs["paper, torque-free"]["ns_per_step"]
        imp = vs["paper, constant torque 1e-30 N m (impulse state, no gravity gradient)"]["ns_per_step"]
        gg = vs["paper, gravity gradient [I11a]"]["ns_per_step"]
        rfree = vs["rigid carrier, torque-free"]["ns_per_step"]
        rgg = vs["rigid carrier, gravity gradient"]["ns_per_step"]
        t.append(dict(id="I11a", case="paper with torque.gravity_gradient = true, RK4 h = 1 ms, 300 s (engine)",
                      target="≤ 1.1 × torque-free (same invocation)",
                      measured=f"{_ms(a['b_s'])} vs torque-free {_ms(a['a_s'])}: " + _pair_text(a),
                      met=a["ratio"] <= 1.1, cmd=f".venv/bin/python {SELF} --case I11a",
                      miss=(f"per RK4 step: torque-free {free:.0f} ns; gravity gradient alone {gg:.0f} ns "
                            f"(+{gg - free:.0f}: its own right-hand side, `GravityGradientOnly`, an AVX2 kernel like the "
                            "torque-free one when the CPU has AVX2; the torque 3ω_o²ẑ×(Θẑ), the impulse's ω×P_B and RK4 "
                            f"on 10 instead of 7 components); a negligible constant torque {imp:.0f} ns (+{imp - free:.0f}: "
                            "the general torqued right-hand side, portable code with the torque list and the impulse); "
                            f"on the rigid carrier {rfree:.0f} → {rgg:.0f} ns (+{rgg - rfree:.0f}). "
                            + cr("rhs_distinct_times", "rhs_paper_gg_distinct_times", "rhs_paper_gg_only_distinct_times",
                                 "rhs_avx2_distinct_times", "rhs_paper_gg_only_avx2_distinct_times")
                            + "(one RHS evaluation of the paper at a new time: torque-free, gravity gradient + impulse through "
                            "the general path and through its own, and the AVX2 kernels of the torque-free and the "
                            "gravity-gradient right-hand sides).")))
    i11b = res.get("i11b")
    if i11b is not None:
        t.append(dict(id="I11b", case=f"examples/gg_boom_capture.toml (20 orbits, t_end {i11b['t_end_s']:g} s, DOP853 rtol 1e-10)",
                      target="engine ≤ 100 ms",
                      measured=(f"{_ms(i11b['engine_s'])} ({i11b['steps']} steps, {i11b['rhs_evals']} RHS evaluations, "
                                f"status {i11b['status']}; runs {_ms(min(i11b['engine_all_s']))}–{_ms(max(i11b['engine_all_s']))}, "
                                f"{i11b['runs']} runs)"),
                      met=i11b["engine_s"] <= 0.100, cmd=f".venv/bin/python {SELF} --case I11b",
                      miss=(f"{i11b['engine_s'] / max(i11b['rhs_evals'] or 1, 1) * 1e9:.0f} ns per RHS evaluation")))
    i11c = res.get("i11c")
    if i11c is not None:
        cmd = ".venv/bin/deploydyn sweep benchmarks/capture_sweep.toml --out DIR --quiet (wall clock, process start to exit)"
        if "error" in i11c:
            t.append(dict(id="I11c", case="1000-run capture sweep", target="≤ 60 s on 2 cores",
                          measured=f"error: {i11c['error']}", met=False, cmd=cmd))
        else:
            t.append(dict(id="I11c", case=f"capture sweep, {i11c['n_runs']} runs ({i11c['sweep_file']}: 40 tumble rates × 25 boom lengths)",
                          target="≤ 60 s wall on 2 cores",
                          measured=(f"{i11c['wall_s']:.1f} s (runs " + ", ".join(f"{w:.1f}" for w in i11c["walls_s"])
                                    + f" s; {i11c['n_ok']} ok; engine time summed over the runs {i11c['engine_sum_s']:.1f} s, "
                                    f"per run median {i11c['engine_median_ms']:.1f} ms, max {i11c['engine_max_ms']:.0f} ms; "
                                    f"{i11c['cores_used']:.2f} cores in use)"),
                          met=i11c["wall_s"] <= 60.0, cmd=cmd,
                          miss=(f"the sweep used {i11c['cores_used']:.2f} cores on average (CPU time of the command / "
                                "wall; the per-run engine times are wall-clock and include the time the threads "
                                "waited for a core), so the machine's other work (load average in the machine "
                                "table) took the rest; a single run of the base scenario is I11b.")))
    if smoke:
        for r in t:
            r["met"] = "smoke"
    return t


def rigid_compare(i9: dict[str, Any]) -> str:
    rg = i9.get("rigid")
    if not rg:
        return ""
    n = i9.get("steps") or 300000
    return (f"Variant without the antenna (the carrier alone, same workers, {rg['pairs']} pairs): current "
            f"{_ms(rg['b_s'])} vs 0.1 {_ms(rg['a_s'])}, ratio {rg['ratio']:.3f} (IQR {rg['ratio_q1']:.3f}–"
            f"{rg['ratio_q3']:.3f}); with the ring the current build spends "
            f"{(i9['b_s'] - i9['a_s']) / n * 1e9:.0f} ns more per RK4 step (medians; fastest runs "
            f"{(i9['b_min_s'] - i9['a_min_s']) / n * 1e9:.0f} ns), i.e. about "
            f"{(i9['b_min_s'] - i9['a_min_s']) / (2 * n) * 1e9:.0f} ns per mass-property evaluation (2 per step) "
            f"against {(rg['b_min_s'] - rg['a_min_s']) / n * 1e9:+.0f} ns per step without it"
            + (": the regression is in the carried-body path (the `Bodies` list and `Body` enum dispatch, the "
               "generic `Law`), not in the integrator or the rigid-body equations. " if rg["ratio"] <= 1.05 else
               "; the carrier alone is slower too, so part of the regression is in the integrator loop or the "
               "rigid-body equations (see the profiles below). "))


def perf_compare(res: dict[str, Any]) -> str:
    pr = res.get("perf") or {}
    old, new = pr.get("paper RK4, deploydyn 0.1 (I9)"), pr.get("paper RK4, current (I9)")
    if not old or not new:
        return "See the variant tables and profiles below."

    def top(rws: list[dict[str, Any]]) -> str:
        return ", ".join(f"`{_brief(r['symbol'])}` {r['pct']:.0f} %" for r in rws[:6])

    return f"perf of the paper run (% of the process's samples): 0.1 {top(old)}; current {top(new)}."


def variants_md(res: dict[str, Any]) -> list[str]:
    L: list[str] = []
    for key, title in (("i10", "Issue 10 variants (RK4 h = 1 ms, t_end {:g} s; the panels example's bodies, one "
                               "run of each per round, rounds repeated; profile hint, no target)"),
                       ("i11a", "Issue 11 variants (RK4 h = 1 ms, t_end {:g} s; profile hint, no target)")):
        v = (res.get(key) or {}).get("variants")
        if not v:
            continue
        title = title.format(res[key].get("t_end_s", 300.0))
        L += [f"{title}:", "", "| variant | engine (median) | ns per RK4 step | mass-property evaluations | runs spread |",
              "|---|---|---|---|---|"]
        for x in v:
            L.append(f"| {x['name']} | {_ms(x['engine_s'])} | {x['ns_per_step']:.0f} | {x.get('mass_props_evals', '—')} | "
                     f"{x['spread'] * 100:.0f} % |")
        L.append("")
    pr = res.get("perf")
    if pr and "error" not in pr:
        L += ["Profiles through the binding (`perf record -F 5000 -- python -c '<4 runs of the scenario>'`, "
              "`perf report --no-children --sort dso,symbol`; engine and libm symbols only, % of all samples "
              "of the process):", ""]
        for name, rws in pr.items():
            L.append(f"- {name}: " + "; ".join(f"{r['pct']:.1f} % `{_brief(r['symbol'])}`" for r in rws))
        L.append("")
    elif pr:
        L += [f"Profiles: {pr['error']}.", ""]
    return L


def _brief(sym: str) -> str:
    from _common import brief  # type: ignore[import-not-found]

    return brief(sym).replace("|", "\\|")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", action="append", choices=CASES, help="run only these cases (repeatable)")
    ap.add_argument("--smoke", action="store_true", help="tiny sizes (numbers mean nothing)")
    ap.add_argument("--ref01", type=Path, default=DEFAULT_REF01, help="directory holding the 0.1 deploydyn package")
    ap.add_argument("--json", type=Path, default=None, help="also write the raw numbers here")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(HERE))
    res = run_all(args.smoke, args.case, args.ref01, profile=args.case is None)
    if args.json:
        args.json.write_text(json.dumps(res, indent=1, default=str), encoding="utf-8")
    print("| # | case | target | measured | met |")
    print("|---|---|---|---|---|")
    for r in rows(res):
        if args.case and r["id"] not in args.case:
            continue
        met = {True: "yes", False: "**no**", None: "not measured", "smoke": "n/a"}[r["met"]]
        print(f"| {r['id']} | {r['case']} | {r['target']} | {r['measured']} | {met} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
