"""Run every shipped example (scenario runs, sweeps, designs) with the deploydyn found first on
PYTHONPATH into OUT, or compare two such directories: every column of every CSV bit for bit,
every summary value, every ledger row (creation times excepted).

  PYTHONPATH=<an earlier build> .venv/bin/python tools/compare_examples.py run /tmp/before
  .venv/bin/python tools/compare_examples.py run /tmp/after
  .venv/bin/python tools/compare_examples.py compare /tmp/before /tmp/after

Used to show a restructuring changes no output (about 5 minutes per run on 2 cores).
"""
import json, os, subprocess, sys, glob, sqlite3
import numpy as np

EX = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "examples")
RUNS = ["paper", "gg_boom", "gg_boom_capture", "panels_then_ring", "table_truss"]
SWEEPS = ["sweep", "capture_sweep"]
DESIGNS = ["design_known_optimum", "design_sequence"]

def sh(args, **kw):
    r = subprocess.run([sys.executable, "-m", "deploydyn", *args], capture_output=True, text=True, **kw)
    return r.returncode, r.stdout, r.stderr

def run(out):
    os.makedirs(out, exist_ok=True)
    for name in RUNS:
        src = [] if name == "paper" else [f"{EX}/{name}.toml"]
        rc, o, e = sh(["run", *src, "--out", f"{out}/{name}", "--force", "--quiet", "--no-figures", "--no-report"])
        print(name, rc, e.strip()[:300])
    for name in SWEEPS:
        rc, o, e = sh(["sweep", f"{EX}/{name}.toml", "--out", f"{out}/{name}"])
        print(name, rc, e.strip()[-300:])
    for name in DESIGNS:
        rc, o, e = sh(["design", f"{EX}/{name}.toml", "--out", f"{out}/{name}"])
        print(name, rc, e.strip()[-300:])

def load_csv(p):
    with open(p) as f:
        head = f.readline().strip().split(",")
    data = np.loadtxt(p, delimiter=",", skiprows=1, ndmin=2)
    return head, data

def cmp_dir(a, b):
    diffs = []
    for pa in sorted(glob.glob(f"{a}/**/*", recursive=True)):
        rel = os.path.relpath(pa, a)
        pb = os.path.join(b, rel)
        if os.path.isdir(pa):
            continue
        if not os.path.exists(pb):
            diffs.append(f"{rel}: missing after"); continue
        if pa.endswith(".csv"):
            ha, da = load_csv(pa); hb, db = load_csv(pb)
            if ha != hb:
                diffs.append(f"{rel}: columns differ {set(ha)^set(hb)}"); continue
            if da.shape != db.shape:
                diffs.append(f"{rel}: shape {da.shape} vs {db.shape}"); continue
            neq = ~((da == db) | (np.isnan(da) & np.isnan(db)))
            for j in np.nonzero(neq.any(axis=0))[0]:
                d = np.nanmax(np.abs(da[:, j] - db[:, j]))
                diffs.append(f"{rel}: column {ha[j]} differs in {neq[:, j].sum()} rows, max |d| = {d:.3e}")
        elif pa.endswith("summary.json"):
            sa, sb = json.load(open(pa)), json.load(open(pb))
            for k in ("engine_wall_s", "wall_s", "deploydyn_version", "created_utc", "timing"):
                sa.pop(k, None); sb.pop(k, None)
            def flat(d, p=""):
                out = {}
                if isinstance(d, dict):
                    for k, v in d.items(): out.update(flat(v, f"{p}.{k}"))
                elif isinstance(d, list):
                    for i, v in enumerate(d): out.update(flat(v, f"{p}[{i}]"))
                else: out[p] = d
                return out
            fa, fb = flat(sa), flat(sb)
            for k in sorted(set(fa) | set(fb)):
                if "wall" in k or "time_s" in k or k.endswith("_utc"): continue
                if fa.get(k) != fb.get(k):
                    diffs.append(f"{rel}: {k}: {fa.get(k)!r} -> {fb.get(k)!r}")
        elif pa.endswith(".sqlite"):
            ca, cb = sqlite3.connect(pa), sqlite3.connect(pb)
            tabs = [r[0] for r in ca.execute("select name from sqlite_master where type='table'")]
            for t in tabs:
                ra = ca.execute(f"select * from {t} order by rowid").fetchall()
                try:
                    rb = cb.execute(f"select * from {t} order by rowid").fetchall()
                except Exception as ex:
                    diffs.append(f"{rel}:{t}: {ex}"); continue
                cols = [d[1] for d in ca.execute(f"pragma table_info({t})")]
                if len(ra) != len(rb):
                    diffs.append(f"{rel}:{t}: {len(ra)} vs {len(rb)} rows"); continue
                bad = {}
                for x, y in zip(ra, rb):
                    for c, u, v in zip(cols, x, y):
                        if u != v and not any(s in c for s in ("wall", "time", "created", "host", "pid", "version", "utc")):
                            bad.setdefault(c, 0); bad[c] += 1
                for c, n in bad.items():
                    diffs.append(f"{rel}:{t}.{c}: {n} rows differ")
    return diffs

if __name__ == "__main__":
    if sys.argv[1] == "run":
        run(sys.argv[2])
    else:
        d = cmp_dir(sys.argv[2], sys.argv[3])
        print("\n".join(d) if d else "identical")
        print(f"{len(d)} differences")
