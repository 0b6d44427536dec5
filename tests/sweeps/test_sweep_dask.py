"""Sweeps on Dask: a real LocalCluster of 2 worker processes on loopback.

A worker killed mid-sweep loses its chunk, Dask recomputes it elsewhere, and every run_id is in
the ledger exactly once with the same results as a local sweep; SIGINT on the CLI with
``--dask-local 2`` exits 130, shuts the workers down, and a rerun completes the ledger.
"""

from __future__ import annotations

import logging
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import psutil
from deploydyn.sweeps import load_timeseries, run_sweep
from distributed import Client, LocalCluster
from test_sweeps import BASE_RK4, interrupt_and_resume, issue_sweep, ledger_rows, same_results, sweep_cli


def local_cluster(n: int = 2) -> LocalCluster:
    return LocalCluster(
        n_workers=n,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=":0",
        silence_logs=logging.ERROR,
    )


def test_killed_worker_chunk_is_recomputed_without_duplicates(tmp_path: Path) -> None:
    p = issue_sweep(tmp_path, n=160, base=BASE_RK4)
    with local_cluster() as cluster, Client(cluster) as client:
        pids = client.run(os.getpid)
        assert len(pids) == 2 and os.getpid() not in pids.values()
        killed: list[tuple[int, list]] = []

        def kill_a_busy_worker(added: int, in_ledger: int) -> None:
            if killed:
                return
            busy = {a: ks for a, ks in client.processing().items() if ks and a in pids}
            addr = next(iter(busy)) if busy else next(iter(pids))
            os.kill(pids[addr], signal.SIGKILL)
            killed.append((pids[addr], list(busy.get(addr, []))))

        rep = run_sweep(p, tmp_path / "dask", client=client, chunk=4, on_chunk=kill_a_busy_worker, quiet=True)
        assert killed and killed[0][1], "the killed worker had no chunk in progress"
        pid = killed[0][0]
        assert not psutil.pid_exists(pid) or psutil.Process(pid).status() == psutil.STATUS_ZOMBIE
        assert rep.lost == 0 and rep.ran == 160 and rep.complete

    con = sqlite3.connect(tmp_path / "dask" / "sweep.sqlite")
    ids = [r[0] for r in con.execute("SELECT run_id FROM runs ORDER BY run_id")]
    dups = con.execute("SELECT run_id FROM runs GROUP BY run_id HAVING COUNT(*) > 1").fetchall()
    con.close()
    assert ids == list(range(160)) and dups == []
    run_sweep(p, tmp_path / "local", quiet=True)
    same_results(ledger_rows(tmp_path / "dask"), ledger_rows(tmp_path / "local"))


def test_dask_local_cli_sigint_shuts_down_and_resumes(tmp_path: Path) -> None:
    def workers(proc: subprocess.Popen) -> list[psutil.Process]:
        kids = psutil.Process(proc.pid).children(recursive=True)
        assert len([k for k in kids if "spawn_main" in " ".join(k.cmdline())]) >= 2
        return kids

    def gone(kids: list[psutil.Process]) -> None:
        _, alive = psutil.wait_procs(kids, timeout=15)
        assert alive == [], f"worker processes left behind: {alive}"

    interrupt_and_resume(tmp_path, ["--dask-local", "2"], before_sigint=workers, after_exit=gone)


def test_scheduler_option_uses_an_existing_cluster(tmp_path: Path) -> None:
    """--scheduler: the CLI connects to a cluster it did not start; the time series made on the
    workers come back and are written next to the ledger."""
    p = issue_sweep(tmp_path, n=24, every=50)
    with local_cluster() as cluster:
        r = sweep_cli(
            "sweep",
            str(p),
            "--out",
            str(tmp_path / "remote"),
            "--scheduler",
            cluster.scheduler_address,
            "--chunk",
            "5",
        )
        assert r.returncode == 0, r.stderr
        assert f"Dask scheduler {cluster.scheduler_address}" in r.stdout
        assert "sweep: 24 of 24 runs" in r.stdout
    run_sweep(p, tmp_path / "local", quiet=True)
    same_results(ledger_rows(tmp_path / "remote"), ledger_rows(tmp_path / "local"))
    for rid in (0, 23):
        a, b = load_timeseries(tmp_path / "remote", rid), load_timeseries(tmp_path / "local", rid)
        assert list(a) == list(b) and len(a["t_s"]) == 9  # t = 0, 50, ..., 400
        for c in a:
            np.testing.assert_array_equal(a[c], b[c])


def test_unreachable_scheduler_is_a_one_line_error(tmp_path: Path) -> None:
    import socket

    with socket.socket() as s:  # a loopback port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    env = dict(os.environ, DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT="1s")
    t0 = time.monotonic()
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "deploydyn",
            "sweep",
            str(issue_sweep(tmp_path, n=4)),
            "--out",
            str(tmp_path / "o"),
            "--scheduler",
            f"tcp://127.0.0.1:{port}",
        ],
        capture_output=True,
        text=True,
        timeout=60,
        env=env,
        stdin=subprocess.DEVNULL,
    )
    assert r.returncode == 1, r.stderr
    assert f"--scheduler tcp://127.0.0.1:{port}: cannot connect" in r.stderr
    assert r.stderr.strip().splitlines()[-1].startswith("deploydyn: error:")
    assert time.monotonic() - t0 < 30


def test_dask_local_sizes_the_default_chunks_to_its_workers(tmp_path: Path) -> None:
    """Issue 20, section 2: 10 runs on ``dask_local=2`` used to be one chunk of 10 on one worker
    (the default chunk is 100); now the default chunks give both workers runs. An explicit
    ``chunk`` is kept. The rows equal a local run's."""
    import io

    p = issue_sweep(tmp_path, n=10, base=BASE_RK4)
    out = io.StringIO()
    rep = run_sweep(p, tmp_path / "dask", dask_local=2, stdout=out)
    assert rep.ran == 10 and rep.complete
    assert "10 runs to run in 2 chunks of up to 5" in out.getvalue(), out.getvalue()
    out2 = io.StringIO()
    run_sweep(p, tmp_path / "dask_one", dask_local=2, chunk=100, stdout=out2)
    assert "10 runs to run in 1 chunks of up to 100" in out2.getvalue(), out2.getvalue()
    run_sweep(p, tmp_path / "local", quiet=True)
    same_results(ledger_rows(tmp_path / "dask"), ledger_rows(tmp_path / "local"))
