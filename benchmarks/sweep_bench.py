"""Sweep benchmark: a 10 000-run random sweep of the paper scenario (DOP853, rtol = 1e-10,
summaries only, initial relative rates uniform in +-0.05 rad/s per axis), run end to end by
the command line, locally and through ``--dask-local 2``.

    .venv/bin/python benchmarks/sweep_bench.py            # 10 000 runs, once each
    .venv/bin/python benchmarks/sweep_bench.py --n 500 --repeat 3 --json out.json

Reports the wall time of each command (process start to exit: plan, validation of every
scenario, cluster start-up for Dask, the runs, the ledger), the time run_sweep reports itself,
and the Dask overhead in % of the local time. Targets (issue 6): local <= 120 s on the 2-core
machine, Dask overhead <= 20 %. Both ledgers are checked to hold the same results.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BASE = '[simulation]\nmethod = "dop853"\nrtol = 1e-10\n'
SWEEP = """\
base = "base.toml"
[sampling]
mode = "random"
n = {n}
seed = 1
[vary]
"initial.rate_rel_orbital_rad_s[0]" = {{ uniform = [-0.05, 0.05] }}
"initial.rate_rel_orbital_rad_s[1]" = {{ uniform = [-0.05, 0.05] }}
"initial.rate_rel_orbital_rad_s[2]" = {{ uniform = [-0.05, 0.05] }}
[metrics]
timeseries_every_s = 0
"""


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _command() -> list[str]:
    """``python -m deploydyn sweep`` when deploydyn.cli has the sweep commands, else deploydyn.cli.sweep."""
    probe = subprocess.run(
        [sys.executable, "-m", "deploydyn", "sweep", "--help"], capture_output=True, text=True, timeout=60
    )
    if probe.returncode == 0:
        return [sys.executable, "-m", "deploydyn", "sweep"]
    return [sys.executable, "-m", "deploydyn.cli.sweep", "sweep"]


def _run(cmd: list[str]) -> tuple[float, float]:
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, stdin=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"sweep failed ({r.returncode}): {' '.join(cmd)}\n{r.stderr}")
    m = re.search(r"this call ran (\d+) in ([0-9.]+) s", r.stdout)
    return wall, float(m.group(2)) if m else float("nan")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=10_000, help="runs in the sweep (default 10000)")
    ap.add_argument("--repeat", type=int, default=1, help="repetitions; the median is reported")
    ap.add_argument("--workers", type=int, default=2, help="Dask LocalCluster worker processes (default 2)")
    ap.add_argument("--json", default=None, metavar="PATH", help="also write the numbers as JSON")
    args = ap.parse_args(argv)

    import deploydyn as dd
    from deploydyn.sweeps import load_sweep

    cmd0 = _command()
    walls: dict[str, list[float]] = {"local": [], "dask": []}
    inner: dict[str, list[float]] = {"local": [], "dask": []}
    with tempfile.TemporaryDirectory(prefix="deploydyn-sweep-bench-") as tmp:
        d = Path(tmp)
        (d / "base.toml").write_text(BASE)
        (d / "sweep.toml").write_text(SWEEP.format(n=args.n))
        for i in range(args.repeat):
            for kind, extra in (("local", []), ("dask", ["--dask-local", str(args.workers)])):
                out = d / f"{kind}-{i}"
                w, s = _run([*cmd0, str(d / "sweep.toml"), "--out", str(out), *extra])
                walls[kind].append(w)
                inner[kind].append(s)
                print(
                    f"  {kind:5s} run {i + 1}/{args.repeat}: {w:.2f} s wall ({s:.2f} s in run_sweep)",
                    flush=True,
                )
        a = load_sweep(d / "local-0")
        b = load_sweep(d / "dask-0")
        cols = [c for c in a.columns if c != "engine_wall_s"]
        same = bool(a[cols].equals(b[cols]))
        ok = int((a["status"] == "ok").sum())
        engine = float(a["engine_wall_s"].sum())

    local, dask = statistics.median(walls["local"]), statistics.median(walls["dask"])
    overhead = 100.0 * (dask - local) / local
    res = {
        "n_runs": args.n,
        "repeat": args.repeat,
        "local_wall_s": local,
        "dask_local_wall_s": dask,
        "dask_overhead_pct": overhead,
        "local_run_sweep_s": statistics.median(inner["local"]),
        "dask_run_sweep_s": statistics.median(inner["dask"]),
        "engine_cpu_s_sum": engine,
        "runs_ok": ok,
        "ledgers_identical": same,
        "workers": args.workers,
        "cpu": _cpu_model(),
        "cores": os.cpu_count(),
        "deploydyn": dd.__version__,
        "command": " ".join(Path(c).name if i == 0 else c for i, c in enumerate(cmd0)),
    }
    try:
        import dask as dask_mod

        res["dask"] = dask_mod.__version__
    except ImportError:  # pragma: no cover
        pass
    print()
    print(f"| case ({args.n} runs, DOP853 rtol 1e-10, summaries only) | wall [s] | target |")
    print("|---|---|---|")
    print(f"| `deploydyn sweep` local ({os.cpu_count()} cores, {res['cpu']}) | {local:.2f} | <= 120 s |")
    print(f"| `deploydyn sweep --dask-local {args.workers}` | {dask:.2f} | overhead <= 20 % |")
    print(f"| Dask overhead | {overhead:+.1f} % | <= 20 % |")
    print()
    print(
        f"engine time summed over runs {engine:.2f} s; {ok}/{args.n} runs ok; "
        f"ledgers identical (except engine wall time): {same}"
    )
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2) + "\n")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
