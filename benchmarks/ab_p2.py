"""P2 A/B in one invocation: the paper scenario (RK4 h = 1 ms, 300 s, output every 0.1 s) engine
time of an earlier build against the repository's, each in its own worker process, alternating
run by run (the order swapping every pair), so both see the same phases of the machine.

    .venv/bin/python benchmarks/ab_p2.py --before DIR [--pairs 25]

DIR holds an earlier build of the package (a copy of python/deploydyn with its compiled
_core*.so, e.g. made with `make build` on the earlier commit). Prints both medians, the ratio of
the medians and the spread of the per-pair ratios (the noise of the comparison).
"""
import argparse
import json
import os
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))

WORKER = r'''
import sys, json, deploydyn as dd
sc = dd.Scenario.paper()
for line in sys.stdin:
    r = dd.simulate(sc)
    print(json.dumps(r.summary["engine_wall_s"]), flush=True)
'''
ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
ap.add_argument("--before", required=True, help="directory holding the earlier build's deploydyn package")
ap.add_argument("--pairs", type=int, default=25)
args = ap.parse_args()


def start(pythonpath):
    env = dict(os.environ, PYTHONPATH=pythonpath)
    return subprocess.Popen([sys.executable, "-c", WORKER], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            text=True, env=env, cwd=os.path.dirname(HERE))


old, new = start(os.path.abspath(args.before)), start(os.path.join(os.path.dirname(HERE), "python"))


def one(p):
    p.stdin.write("go\n")
    p.stdin.flush()
    return float(p.stdout.readline())


one(old)
one(new)  # warm-up
a, b = [], []
n = args.pairs
for i in range(n):
    if i % 2:
        b.append(one(new)); a.append(one(old))
    else:
        a.append(one(old)); b.append(one(new))
ratios = sorted(y / x for x, y in zip(a, b))
print(f"before median {statistics.median(a)*1e3:.1f} ms, after median {statistics.median(b)*1e3:.1f} ms, "
      f"ratio of medians {statistics.median(b)/statistics.median(a):.3f} (pairs: median {statistics.median(ratios):.3f}, "
      f"range {ratios[0]:.3f}-{ratios[-1]:.3f}; {n} pairs)")
