"""Issue 14, the sweep items: concurrent drivers (1), bad sweep input (5), thread counts (6),
I/O faults of the ledger (7), unreachable schedulers (8), NULL metrics of zero-row runs (9).

Each test is an attempt that broke a promise of deploydyn 0.1; docs/robustness.md has a row
for each with the message observed now.
"""

from __future__ import annotations

import os
import random
import resource
import shutil
import signal
import socket
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import deploydyn as dd
import pytest
from conftest import run_cli
from deploydyn.sweeps.ledger import (
    LOCK_NAME,
    METRICS,
    LedgerIOError,
    SweepLock,
    metrics_from_summary,
)
from deploydyn.sweeps import Sweep, SweepError, load_sweep, run_sweep

#: The RK4 base of the sweep tests: a few ms a run, so 100-run sweeps overlap in time.
BASE_RK4 = dd.Scenario.paper().with_changes({"simulation.step_s": 0.01}).to_toml()
BASE_FAST = dd.Scenario.paper().with_changes({"simulation.method": "dop853", "simulation.rtol": 1e-8}).to_toml()

SWEEP = """\
base = "base.toml"
[sampling]
mode = "random"
n = {n}
seed = 1
[vary]
"initial.rate_rel_orbital_rad_s[0]" = {{ uniform = [-0.05, 0.05] }}
[metrics]
timeseries_every_s = {every}
"""


def make_sweep(tmp: Path, n: int = 20, every: float = 0, base: str = BASE_FAST, name: str = "sweep.toml") -> Path:
    (tmp / "base.toml").write_text(base)
    p = tmp / name
    p.write_text(SWEEP.format(n=n, every=every))
    return p


def popen(*args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "deploydyn", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        stdin=subprocess.DEVNULL,
        text=True,
        env={**os.environ, "MPLBACKEND": "Agg"},
        **kw,
    )


def one_error_line(stderr: str, code_seen: int, code: int, *fragments: str) -> str:
    lines = stderr.strip().splitlines()
    assert code_seen == code, stderr
    assert len(lines) == 1 and lines[0].startswith("deploydyn: error: "), stderr
    for f in fragments:
        assert f in lines[0], (f, lines[0])
    return lines[0]


def rows_on_disk(directory: Path) -> int:
    con = sqlite3.connect(f"file:{directory / 'sweep.sqlite'}?mode=ro", uri=True)
    try:
        return int(con.execute("SELECT COUNT(*) FROM runs").fetchone()[0])
    finally:
        con.close()


# --------------------------------------------------------------------------------------------
# 1. Two drivers on one --out
# --------------------------------------------------------------------------------------------
RACE_TRIALS = 20


def test_two_simultaneous_drivers_never_lose_the_ledger(tmp_path: Path) -> None:
    """20 trials, each two drivers started together on the same fresh --out. On every trial:
    each driver either completes the sweep (exit 0, "100 of 100 runs", and the file then holds
    100 rows) or is refused at once with the one-line lock message (exit 2); at least one
    completes; no traceback; the ledger on disk holds all 100 runs; no lock file is left."""
    p = make_sweep(tmp_path, n=100, base=BASE_RK4)
    outcomes = {"ran": 0, "refused": 0}
    for trial in range(RACE_TRIALS):
        out = tmp_path / f"out{trial}"
        a = popen("sweep", str(p), "--out", str(out), "--chunk", "10")
        time.sleep(random.uniform(0.0, 0.05))
        b = popen("sweep", str(p), "--out", str(out), "--chunk", "10")
        results = [(pr, *pr.communicate(timeout=120)) for pr in (a, b)]
        completed = 0
        for pr, stdout, stderr in results:
            assert "Traceback" not in stderr, (trial, stderr)
            if pr.returncode == 0:
                assert "sweep: 100 of 100 runs" in stdout, (trial, stdout)
                completed += 1
                outcomes["ran"] += 1
            else:
                one_error_line(stderr, pr.returncode, 2, "is in use by another deploydyn sweep", "; allowed:")
                outcomes["refused"] += 1
        assert completed >= 1, trial
        assert rows_on_disk(out) == 100, trial
        left = {x.name for x in out.iterdir()}
        assert "sweep.sqlite" in left and left <= {"sweep.sqlite", "sweep.sqlite-wal", "sweep.sqlite-shm"}, trial
    assert outcomes["ran"] + outcomes["refused"] == 2 * RACE_TRIALS
    print(f"race: {outcomes}")
    assert outcomes["refused"] >= RACE_TRIALS // 2  # the drivers did overlap, most of the time


def test_a_held_lock_refuses_a_second_driver_at_once_and_a_dead_holder_does_not(tmp_path: Path) -> None:
    p = make_sweep(tmp_path, n=10)
    out = tmp_path / "out"
    lock = SweepLock.acquire(out)
    try:
        t0 = time.monotonic()
        r = run_cli("sweep", str(p), "--out", str(out))
        assert time.monotonic() - t0 < 10
        line = one_error_line(r.stderr, r.returncode, 2, f"pid {os.getpid()}", "in use")
        assert str(out) in line
        assert not (out / "sweep.sqlite").exists()
        with pytest.raises(SweepError, match="in use by another deploydyn sweep"):
            run_sweep(p, out, quiet=True)
    finally:
        lock.release()
    # a driver killed with SIGKILL leaves its lock file; the kernel dropped the lock with it
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from deploydyn.sweeps.ledger import SweepLock; "
         f"SweepLock.acquire({str(out)!r}); print('held', flush=True); time.sleep(60)"],
        stdout=subprocess.PIPE, text=True,
    )
    assert holder.stdout.readline().strip() == "held"
    holder.kill()
    holder.wait()
    holder.stdout.close()
    assert (out / LOCK_NAME).exists()  # stale file, no lock
    rep = run_sweep(p, out, quiet=True)
    assert rep.complete and not (out / LOCK_NAME).exists()


# --------------------------------------------------------------------------------------------
# 5. Bad sweep input: one line, exit 2, nothing created
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ('base = "paper"\n[sampling]\nmode = "random"\nn = 4\n[vary]\n"initial.rate_rel_orbital_rad_s[0]" = '
         "{ uniform = [-1e308, 1e308] }\n", "hi - lo overflows"),
        ('base = "paper"\n[sampling]\nmode = "random"\nn = 4\n[vary]\n"initial.rate_rel_orbital_rad_s[0]" = '
         "{ normal = [0.0, 1e307] }\n", "beyond double range"),
        ("x = " + "[" * 100_000 + "]" * 100_000 + "\n", "deeper than 32 levels"),
        ("a" + ".a" * 5000 + " = 1\n", "deeper than 32 levels"),
        ('base = "paper"\n[sampling]\nmode = "random"\nn = 4\n[vary' + ".a" * 5000 + "]\nx = 1\n",
         "deeper than 32 levels"),
    ],
    ids=["uniform-overflow", "normal-overflow", "100000-brackets", "5000-part-dotted-key", "5000-part-table"],
)
def test_absurd_sweep_files_are_one_line_exit_2(tmp_path: Path, text: str, fragment: str) -> None:
    p = tmp_path / "s.toml"
    p.write_text(text)
    r = run_cli("sweep", str(p), "--out", str(tmp_path / "o"))
    one_error_line(r.stderr, r.returncode, 2, fragment, "; allowed:")
    assert not (tmp_path / "o").exists()


def test_absurd_base_files_are_one_line_exit_2(tmp_path: Path) -> None:
    sweep = '[sampling]\nmode = "random"\nn = 4\n[vary]\n"spacecraft.mass_kg" = { uniform = [50, 60] }\n'
    cases = {
        "deep.toml": ("x = " + "[" * 100_000 + "]" * 100_000 + "\n", "deeper than 32 levels"),
        "dotted.toml": ("a" + ".a" * 5000 + " = 1\n", "deeper than 32 levels"),
        "/dev/zero": (None, "is not a regular file"),
    }
    for name, (content, fragment) in cases.items():
        if content is not None:
            (tmp_path / name).write_text(content)
        p = tmp_path / "s.toml"
        p.write_text(f"base = {str(name)!r}\n" + sweep)
        r = run_cli("sweep", str(p), "--out", str(tmp_path / "o"))
        one_error_line(r.stderr, r.returncode, 2, "base = ", fragment, "; allowed:")
        assert not (tmp_path / "o").exists()


def test_a_sweep_file_that_is_a_device_or_huge_is_refused_without_reading_it(tmp_path: Path) -> None:
    t0 = time.monotonic()
    r = run_cli("sweep", "/dev/zero", "--out", str(tmp_path / "o"))
    one_error_line(r.stderr, r.returncode, 2, "/dev/zero: is not a regular file", "; allowed:")
    big = tmp_path / "big.toml"
    with open(big, "wb") as fh:
        fh.truncate(17 * 1024 * 1024)  # sparse: 17 MiB of NUL
    r = run_cli("sweep", str(big), "--out", str(tmp_path / "o"))
    one_error_line(r.stderr, r.returncode, 2, "is larger than 16777216 bytes", "at most 16 MiB")
    assert time.monotonic() - t0 < 20 and not (tmp_path / "o").exists()


@pytest.mark.parametrize("url", ["foo://", "inproc://", "inproc://x", "tls://127.0.0.1:8786", "ucx://h:1",
                                 "tcp://h:99999", "tcp:///x"])
def test_unsupported_scheduler_addresses_are_one_line_exit_2_and_create_nothing(tmp_path: Path, url: str) -> None:
    p = make_sweep(tmp_path, n=4)
    r = run_cli("sweep", str(p), "--out", str(tmp_path / "o"), "--scheduler", url)
    one_error_line(r.stderr, r.returncode, 2, "--scheduler", "; allowed: tcp://host:port")
    assert not (tmp_path / "o").exists()


# --------------------------------------------------------------------------------------------
# 6. Thread counts
# --------------------------------------------------------------------------------------------
def test_simulate_batch_with_absurd_threads_is_capped_and_quick(fast: dd.Scenario) -> None:
    t0 = time.monotonic()
    with pytest.warns(dd.DeploydynWarning, match="more than the"):
        out = dd.simulate_batch([fast] * 4, threads=10**5)
    assert time.monotonic() - t0 < 10
    assert [s["status"] for s in out] == ["ok"] * 4


def test_sweep_threads_above_the_cpus_warn_and_above_the_limit_are_refused(tmp_path: Path) -> None:
    p = make_sweep(tmp_path, n=8)
    t0 = time.monotonic()
    r = run_cli("sweep", str(p), "--out", str(tmp_path / "a"), "--threads", "1000")
    assert r.returncode == 0, r.stderr
    assert f"deploydyn: warning: --threads 1000 is more than the {os.cpu_count()} CPUs; using {os.cpu_count()}" in r.stderr
    assert time.monotonic() - t0 < 30
    r = run_cli("sweep", str(p), "--out", str(tmp_path / "b"), "--threads", "100000")
    one_error_line(r.stderr, r.returncode, 2, "--threads: 100000 is more than 1024 threads", "; allowed:")
    assert not (tmp_path / "b").exists()


# --------------------------------------------------------------------------------------------
# 7. I/O faults of the ledger
# --------------------------------------------------------------------------------------------
def _limit_file_size(nbytes: int):
    def go() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # writes past the limit fail with EFBIG
        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, nbytes))

    return go


def _assert_fault_kept_the_ledger(out: Path, proc_stderr: str, code: int, committed_before: int | None) -> None:
    line = one_error_line(proc_stderr, code, 1, str(out))
    assert "cannot write" in line or "cannot create" in line, line
    leftovers = [str(x) for x in out.rglob("*") if ".tmp-" in x.name]
    assert leftovers == []
    n = rows_on_disk(out)
    assert n % 10 == 0  # whole chunks only
    if committed_before is not None:
        assert n >= committed_before
    df = load_sweep(out)  # readable, consistent
    assert len(df) == n
    if (out / "timeseries").is_dir():
        ts = sorted(int(x.stem.split("_")[1]) for x in (out / "timeseries").glob("run_*.npz"))
        assert ts == sorted(df["run_id"].tolist())  # no time series of a chunk the ledger lacks


@pytest.mark.parametrize(
    ("n", "every", "limit", "fragment"),
    [(3000, 0, 60_000, "cannot write the ledger"), (400, 1.0, 50_000, "cannot write the time series")],
    ids=["ledger-grows-past-the-limit", "time-series-past-the-limit"],
)
def test_a_file_size_limit_mid_sweep_is_one_line_exit_1_and_keeps_the_ledger(
    tmp_path: Path, n: int, every: float, limit: int, fragment: str
) -> None:
    p = make_sweep(tmp_path, n=n, every=every)
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "deploydyn", "sweep", str(p), "--out", str(out), "--chunk", "10", "--quiet"],
        capture_output=True, text=True, timeout=300, preexec_fn=_limit_file_size(limit),
        env={**os.environ, "MPLBACKEND": "Agg"}, stdin=subprocess.DEVNULL,
    )
    assert fragment in proc.stderr, proc.stderr
    assert proc.returncode != -signal.SIGABRT and proc.returncode != 134
    _assert_fault_kept_the_ledger(out, proc.stderr, proc.returncode, None)


@pytest.fixture
def small_tmpfs(tmp_path: Path):
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=600k", "tmpfs", str(mnt)], capture_output=True)
    if r.returncode != 0:
        pytest.skip("cannot mount a small tmpfs here (needs root)")
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], capture_output=True)


def test_a_full_disk_mid_sweep_is_one_line_exit_1_and_keeps_the_ledger(tmp_path: Path, small_tmpfs: Path) -> None:
    p = make_sweep(tmp_path, n=400, every=1.0)
    out = small_tmpfs / "out"
    r = run_cli("sweep", str(p), "--out", str(out), "--chunk", "10", "--quiet", timeout=300)
    assert r.returncode != 134
    _assert_fault_kept_the_ledger(out, r.stderr, r.returncode, None)
    assert "No space left on device" in r.stderr or "full" in r.stderr


def _damage(path: Path) -> None:
    data = bytearray(path.read_bytes())
    page = 4096
    assert len(data) >= 3 * page
    rnd = random.Random(14)
    for off in range(page * 2, len(data)):  # every page but the first two (header, meta)
        data[off] = rnd.randrange(256)
    path.write_bytes(bytes(data))


def test_a_damaged_ledger_is_one_line_exit_1_in_sweep_export_and_load(tmp_path: Path) -> None:
    p = make_sweep(tmp_path, n=300)
    out = tmp_path / "out"
    run_sweep(p, out, quiet=True)
    _damage(out / "sweep.sqlite")
    before = (out / "sweep.sqlite").read_bytes()
    r = run_cli("sweep", str(p), "--out", str(out))
    one_error_line(r.stderr, r.returncode, 1, str(out / "sweep.sqlite"), "malformed")
    r = run_cli("sweep-export", str(out), "--format", "csv")
    one_error_line(r.stderr, r.returncode, 1, str(out / "sweep.sqlite"), "malformed")
    r = run_cli("sweep-plot", str(out), "--x", "initial.rate_rel_orbital_rad_s[0]", "--y", "max_omega_rad_s")
    one_error_line(r.stderr, r.returncode, 1, str(out / "sweep.sqlite"), "malformed")
    with pytest.raises(LedgerIOError, match="malformed"):
        load_sweep(out)
    assert (out / "sweep.sqlite").read_bytes() == before
    assert not (out / "sweep.csv").exists()


def test_an_immutable_ledger_is_one_line_exit_1_and_unchanged(tmp_path: Path) -> None:
    p = make_sweep(tmp_path, n=30)
    out = tmp_path / "out"
    run_sweep(p, out, quiet=True)
    with sqlite3.connect(out / "sweep.sqlite") as con:  # drop the last 10 rows: work to resume
        con.execute("DELETE FROM runs WHERE run_id >= 20")
    con.close()
    before = (out / "sweep.sqlite").read_bytes()
    if shutil.which("chattr") is None or subprocess.run(["chattr", "+i", str(out / "sweep.sqlite")]).returncode:
        pytest.skip("chattr +i is not available here")
    try:
        r = run_cli("sweep", str(p), "--out", str(out))
        one_error_line(r.stderr, r.returncode, 1, str(out / "sweep.sqlite"))
        assert (out / "sweep.sqlite").read_bytes() == before
        assert len(load_sweep(out)) == 20
        r = run_cli("sweep-export", str(out), "--format", "csv", "--output", str(tmp_path / "x.csv"))
        assert r.returncode == 0, r.stderr
    finally:
        subprocess.run(["chattr", "-i", str(out / "sweep.sqlite")])
    assert [x.name for x in out.iterdir() if ".tmp-" in x.name] == []


# --------------------------------------------------------------------------------------------
# 8. Unreachable schedulers
# --------------------------------------------------------------------------------------------
def test_a_refused_scheduler_connection_fails_in_under_a_second(tmp_path: Path) -> None:
    p = make_sweep(tmp_path, n=4)
    t0 = time.monotonic()
    proc = popen("sweep", str(p), "--out", str(tmp_path / "o"), "--scheduler", "tcp://127.0.0.1:1")
    _, stderr = proc.communicate(timeout=60)
    # the import of deploydyn and distributed comes first: time the connection from the message
    one_error_line(stderr, proc.returncode, 1, "--scheduler tcp://127.0.0.1:1", "connection refused")
    assert time.monotonic() - t0 < 10
    assert not (tmp_path / "o").exists()
    # the connection itself: the probe alone
    from deploydyn.sweeps.executors import _probe

    t0 = time.monotonic()
    with pytest.raises(dd.sweeps.SweepRuntimeError, match="connection refused"):
        _probe("tcp://127.0.0.1:1")
    assert time.monotonic() - t0 < 1.0


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_while_connecting_acts_within_half_a_second(tmp_path: Path, sig: int) -> None:
    p = make_sweep(tmp_path, n=4)
    with socket.socket() as listener:  # accepts the TCP connection, never answers the handshake
        listener.bind(("127.0.0.1", 0))
        listener.listen(8)
        port = listener.getsockname()[1]
        proc = popen("sweep", str(p), "--out", str(tmp_path / "o"), "--scheduler", f"tcp://127.0.0.1:{port}")
        try:
            time.sleep(4.0)  # imports done, the Client is waiting for the scheduler's answer
            assert proc.poll() is None, proc.communicate()
            t0 = time.monotonic()
            proc.send_signal(sig)
            _, stderr = proc.communicate(timeout=30)
            waited = time.monotonic() - t0
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    assert proc.returncode == 128 + sig, stderr
    assert stderr.strip().splitlines() == [f"deploydyn: sweep interrupted by {signal.Signals(sig).name}; nothing written"]
    assert waited < 0.5
    assert not (tmp_path / "o").exists()


# --------------------------------------------------------------------------------------------
# 9. Failed zero-row runs are NULL in the ledger
# --------------------------------------------------------------------------------------------
def test_a_failed_run_without_rows_has_null_metrics() -> None:
    # what the core reports for a run that fails at t = 0 (accumulators still at zero)
    summary = {
        "status": "failed", "message": "right-hand side failed at t = 0 s: ...", "t_fail_s": 0.0,
        "n_rows": 0, "rhs_evals": 1, "engine_wall_s": 1e-5, "max_omega_rad_s": 0.0,
        "max_dKN_kgm2_s": 0.0, "max_Kr_kgm2_s": 0.0, "turn_deg": [0.0, 0.0, 0.0],
        "final": {"t_s": 0.0, "q": [1, 0, 0, 0], "krylov_deg": [0.0, 0.0, 0.0], "omega_rad_s": [0.0, 0.0, 0.0]},
    }
    got = metrics_from_summary(summary)
    assert got[: len(METRICS)] == (None,) * len(METRICS)
    assert got[len(METRICS):] == ("failed", "right-hand side failed at t = 0 s: ...")
    # an invalid scenario reported by simulate_batch (no n_rows at all) is NULL too
    assert metrics_from_summary({"status": "failed", "message": "x"})[: len(METRICS)] == (None,) * len(METRICS)
    # a failed run with rows keeps the values of its rows
    with_rows = {**summary, "n_rows": 3, "max_omega_rad_s": 0.5}
    assert metrics_from_summary(with_rows)[METRICS.index("max_omega_rad_s")] == 0.5


def test_zero_row_failures_reach_the_ledger_as_null(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from deploydyn import _core

    real = _core.simulate_batch

    def failing_at_t0(specs, threads=0, full=False, *a):
        out = real(specs, threads, full, *a)
        for r in out[::2]:  # every other run fails before its first row
            s = r["summary"]
            s.update(status="failed", message="state became non-finite near t = 0 s", n_rows=0,
                     max_omega_rad_s=0.0, max_dKN_kgm2_s=0.0, max_Kr_kgm2_s=0.0)
        return out

    monkeypatch.setattr(_core, "simulate_batch", failing_at_t0)
    p = make_sweep(tmp_path, n=10)
    rep = run_sweep(p, tmp_path / "o", quiet=True)
    assert rep.status_counts == {"failed": 5, "ok": 5}
    df = load_sweep(tmp_path / "o")
    failed = df[df["status"] == "failed"]
    for m in METRICS:
        assert failed[m].isna().all(), m
    assert df[df["status"] == "ok"]["max_omega_rad_s"].notna().all()
    assert Sweep.from_file(p).n_runs == 10


# --------------------------------------------------------------------------------------------
# 10. Every bad-input message of the sweep commands says what is allowed
# --------------------------------------------------------------------------------------------
def test_every_bad_input_message_of_the_sweep_commands_says_what_is_allowed(tmp_path: Path) -> None:
    p = make_sweep(tmp_path, n=6)
    done = tmp_path / "done"
    run_sweep(p, done, quiet=True)
    (tmp_path / "empty").mkdir()
    (tmp_path / "foreign").mkdir()
    (tmp_path / "foreign" / "sweep.sqlite").write_text("not a database")
    (tmp_path / "bad.toml").write_text("x = [")
    other = make_sweep(tmp_path, n=7, name="other.toml")
    cases = [
        ("sweep-export", str(tmp_path / "empty"), "--format", "csv"),
        ("sweep-export", str(tmp_path / "foreign"), "--format", "csv"),
        ("sweep-export", str(done), "--format", "csv", "--output", str(done)),
        ("sweep-plot", str(done), "--x", "nokey", "--y", "max_omega_rad_s"),
        ("sweep", str(p), "--out", str(tmp_path / "o"), "--chunk", "0"),
        ("sweep", str(p), "--out", str(tmp_path / "o"), "--dask-local", "0"),
        ("sweep", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o")),
        ("sweep", str(tmp_path / "bad.toml"), "--out", str(tmp_path / "o")),
        ("sweep", str(p), "--out", str(p)),
        ("sweep", str(p), "--out", str(tmp_path / "foreign")),
        ("sweep", str(other), "--out", str(done)),
    ]
    for args in cases:
        r = run_cli(*args)
        one_error_line(r.stderr, r.returncode, 2, "; allowed:")
    with pytest.raises(SweepError, match="; allowed:"):
        dd.sweeps.load_timeseries(done, 3)
