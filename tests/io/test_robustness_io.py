"""Issue 14, the result-directory items: a signal during the --force swap (2), failed runs
without rows (3), absurd inputs of `run`, `plot`, `report` and `load_results` (5), and the
smaller ones (10): debris of killed runs, over-long --out names, --force on foreign
directories, inconsistent result files.
"""

from __future__ import annotations

import json
import os
import random
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import deploydyn as dd
import numpy as np
import pytest
from conftest import FAST, debris, run_cli
from deploydyn.io import (
    OutputExistsError,
    ResultsError,
    check_output_dir,
    load_results,
    write_results,
)
from deploydyn.results import Result


def _sets(changes: dict) -> list[str]:
    out = []
    for k, v in changes.items():
        out += ["--set", f"{k}={json.dumps(v)}"]
    return out


def one_error_line(proc: subprocess.CompletedProcess, code: int, *fragments: str) -> str:
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == code, proc.stderr
    assert len(lines) == 1 and lines[0].startswith("deploydyn: error: "), proc.stderr
    for f in fragments:
        assert f in lines[0], (f, lines[0])
    return lines[0]


@pytest.fixture(scope="module")
def result_a() -> dd.Result:
    return dd.simulate(dd.Scenario.paper().with_changes(FAST))


@pytest.fixture(scope="module")
def result_b() -> dd.Result:
    return dd.simulate(dd.Scenario.paper().with_changes({**FAST, "deployment.duration_s": 16.0}))


def t_end_at(d: Path) -> float:
    """The deployment duration of the result in ``d``: 20 s (old, FAST) or 16 s (new)."""
    return json.loads((d / "summary.json").read_text())["scenario"]["deployment"]["duration_s"]


# --------------------------------------------------------------------------------------------
# 2. A signal during the --force swap
# --------------------------------------------------------------------------------------------
class _Sig(BaseException):
    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def _swap_calls() -> list[str]:
    return ["os.replace", "os.rename", "shutil.rmtree", "os.rmdir"]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_at_every_step_of_the_force_swap_leaves_old_or_new_and_no_debris(
    tmp_path: Path, result_a: dd.Result, result_b: dd.Result, monkeypatch: pytest.MonkeyPatch, sig: int
) -> None:
    """The signal is sent from another thread (as when the kernel gives it to a core thread)
    right before each file-system call of write_results, one trial per call: 3 calls for the
    first write, then every call of the replacing write. On every trial the target holds the
    old or the new result, nothing named .DIR.* remains, and the exception says which."""
    import deploydyn.io.results_dir as dio

    def handler(signum, frame):
        raise _Sig(signum)

    old_handler = signal.signal(sig, handler)
    try:
        calls: list[int] = [0]
        fire_at: list[int | None] = [None]
        originals = {"os.replace": os.replace, "os.rename": os.rename, "shutil.rmtree": shutil.rmtree,
                     "os.rmdir": os.rmdir}

        def hooked(name):
            real = originals[name]

            def f(*a, **k):
                calls[0] += 1
                if fire_at[0] is not None and calls[0] == fire_at[0]:
                    t = threading.Thread(target=os.kill, args=(os.getpid(), sig))
                    t.start()
                    t.join()
                    time.sleep(0.02)  # a handler that is not deferred runs here, on the main thread
                return real(*a, **k)

            return f

        monkeypatch.setattr(dio.os, "replace", hooked("os.replace"))
        monkeypatch.setattr(dio.os, "rename", hooked("os.rename"))
        monkeypatch.setattr(dio.shutil, "rmtree", hooked("shutil.rmtree"))
        monkeypatch.setattr(dio.os, "rmdir", hooked("os.rmdir"))
        # count the calls of one replacing write
        probe = tmp_path / "probe" / "out"
        write_results(result_a, probe, figures=False, report=False)
        calls[0] = 0
        write_results(result_b, probe, force=True, figures=False, report=False)
        n_calls = calls[0]
        assert n_calls >= 3
        trials = 0
        for k in range(1, n_calls + 1):
            parent = tmp_path / f"t{k}"
            out = parent / "out"
            fire_at[0] = None
            write_results(result_a, out, figures=False, report=False)
            calls[0] = 0
            fire_at[0] = k
            raised = None
            try:
                write_results(result_b, out, force=True, figures=False, report=False)
            except _Sig as e:
                raised = e
            finally:
                fire_at[0] = None
            trials += 1
            assert raised is not None, f"call {k}: the signal was lost"
            assert debris(parent) == [], (k, debris(parent))
            assert sorted(p.name for p in parent.iterdir()) == ["out"], k
            got = t_end_at(out)
            new_in_place = getattr(raised, "result_dir", None)
            if new_in_place is not None:
                assert got == 16.0 and Path(new_in_place) == out, k
            else:
                assert got == 20.0, k
            load_results(out)  # complete, whichever it is
        assert trials == n_calls
        print(f"swap: {n_calls} calls, one trial each")
    finally:
        signal.signal(sig, old_handler)


SWAP_TRIALS = 24


def _start_run(out: Path, t_end: float) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "deploydyn", "run", "--out", str(out), "--force", "--quiet",
         *_sets({**FAST, "deployment.duration_s": t_end})],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )


def _signal_during_force_runs(tmp_path: Path, check_message: bool) -> dict[str, int]:
    """SWAP_TRIALS runs of `run --force` over an old result, each sent SIGINT or SIGTERM at a
    random moment of its life (import, run, writing, the swap, the end). Asserted on every
    trial: exit 0 or 128+signal; DIR holds the old result or the new one, complete; no .DIR.*
    debris; with ``check_message``, the message names what is in DIR."""
    rnd = random.Random(1402)
    parent = tmp_path / "swap"
    parent.mkdir()
    out = parent / "out"
    assert run_cli("run", "--out", str(out), "--quiet", *_sets(FAST)).returncode == 0
    t0 = time.monotonic()
    p = _start_run(out, 16.0)
    p.communicate(timeout=120)
    life = time.monotonic() - t0
    seen = {"old": 0, "new": 0}
    for trial in range(SWAP_TRIALS):
        before = t_end_at(out)
        want_new = 16.0 if before == 20.0 else 20.0
        sig = rnd.choice([signal.SIGINT, signal.SIGTERM])
        p = _start_run(out, want_new)
        time.sleep(rnd.uniform(0.3, 1.1) * life)
        p.send_signal(sig)
        _, stderr = p.communicate(timeout=120)
        # exit 0, or 128 + signal; or killed by the signal itself when it lands while the
        # interpreter starts or shuts down (no handler of ours is installed then)
        assert p.returncode in (0, 128 + sig, -sig), (trial, p.returncode, stderr)
        if check_message:  # a handler that raises inside a weakref callback is ignored (deploydyn.cli)
            assert "Traceback" not in stderr, (trial, stderr)
        assert debris(parent) == [], (trial, debris(parent))
        got = t_end_at(out)
        assert got in (before, want_new), trial
        load_results(out)
        seen["new" if got == want_new else "old"] += 1
        if check_message and p.returncode == 128 + sig:
            line = stderr.strip().splitlines()[-1]
            if got == want_new:
                assert "nothing written" not in line and str(out) in line, (trial, line)
            else:
                assert "nothing written" in line or "unchanged" in line, (trial, line)
    return seen


def test_signals_at_random_moments_of_run_force_leave_old_or_new_and_no_debris(tmp_path: Path) -> None:
    seen = _signal_during_force_runs(tmp_path, check_message=False)
    print(f"signals during run --force: {seen}")
    assert seen["old"] + seen["new"] == SWAP_TRIALS


def test_signals_at_random_moments_of_run_force_are_reported_right(tmp_path: Path) -> None:
    _signal_during_force_runs(tmp_path, check_message=True)


def test_the_interrupt_message_says_which_result_is_in_dir(tmp_path: Path, result_a, result_b, monkeypatch) -> None:
    # deterministic: the signal lands between the two renames of the swap
    parent = tmp_path / "p"
    out = parent / "out"
    write_results(result_a, out, figures=False, report=False)
    import deploydyn.io.results_dir as dio

    real_replace = os.replace

    def replace(a, b):
        real_replace(a, b)
        if Path(a) == out:  # the old result was just moved aside
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.02)

    monkeypatch.setattr(dio.os, "replace", replace)
    from deploydyn import cli
    from deploydyn.cli import run as cli_run

    monkeypatch.setattr(cli_run, "_run_engine", lambda *a, **k: result_b)
    import io as _io

    err = _io.StringIO()
    monkeypatch.setattr(sys, "stderr", err)
    code = cli.main(["run", "--out", str(out), "--force", "--quiet", "--no-figures", "--no-report"])
    assert code == 130
    assert t_end_at(out) == 16.0 and debris(parent) == []
    assert "nothing written" not in err.getvalue() and str(out) in err.getvalue()


# --------------------------------------------------------------------------------------------
# 3. Absurd magnitudes are bad input; a run without rows keeps its summary
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("setting", "fragment"),
    [
        ("antenna.drum_center_m=[1e7,0,0]", "antenna.drum_center_m[0]: 10000000.0 exceeds 100000.0"),
        ("spacecraft.inertia_kgm2=[1e300,1e300,1e300]", "has entries above 1e12"),
        ("antenna.tape_linear_density_kg_m=1e300", "must be <= 1000"),
        ("spacecraft.mass_kg=1e10", "must be <= 1000000000"),
    ],
)
def test_physically_absurd_magnitudes_are_refused_by_validation(tmp_path: Path, setting: str, fragment: str) -> None:
    out = tmp_path / "o"
    one_error_line(run_cli("run", "--out", str(out), "--set", setting), 2, fragment, "; allowed:")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("key", ["simulation.step_s", "simulation.max_step_s"])
def test_dop853_with_a_1e300_step_is_bad_input(tmp_path: Path, key: str) -> None:
    out = tmp_path / "o"
    proc = run_cli("run", "--out", str(out), "--set", "simulation.method='dop853'", "--set", f"{key}=1e-300")
    one_error_line(proc, 2, key, "too small to advance time", "; allowed:")
    assert list(tmp_path.iterdir()) == []


def _zero_row_failure(scenario: dd.Scenario) -> Result:
    """What the core returns for a run that fails before its first row."""
    from deploydyn.api import _summary

    summary = _summary(
        {"status": "failed", "message": "right-hand side failed at t = 0 s: system inertia tensor is "
         "not positive definite (or not finite) at t = 0 s", "t_fail_s": 0.0, "n_rows": 0},
        scenario, 0, columns=list(dd.COLUMNS),
    )
    return Result(dd.COLUMNS, np.zeros((0, len(dd.COLUMNS))), summary, scenario)


def test_a_failed_run_without_rows_writes_its_summary_and_no_aem_or_figures(tmp_path: Path) -> None:
    res = _zero_row_failure(dd.Scenario.paper().with_changes(FAST))
    out = tmp_path / "z"
    write_results(res, out)  # figures, AEM and report asked for
    assert sorted(p.name for p in out.iterdir()) == ["summary.json", "timeseries.csv"]
    assert json.loads((out / "summary.json").read_text())["status"] == "failed"
    back = load_results(out)
    assert back.status == "failed" and len(back) == 0
    assert debris(tmp_path) == []
    from deploydyn.io import skipped_outputs

    assert skipped_outputs(res) == ["attitude.aem", "figures", "report.html"]


def test_report_and_plot_on_a_result_without_rows_are_one_line(tmp_path: Path) -> None:
    out = tmp_path / "z"
    write_results(_zero_row_failure(dd.Scenario.paper().with_changes(FAST)), out)
    for cmd in (["report", str(out)], ["plot", str(out)]):
        one_error_line(run_cli(*cmd), 2, "has no rows", "failed at t = 0", "; allowed:")
    assert sorted(p.name for p in out.iterdir()) == ["summary.json", "timeseries.csv"]


# --------------------------------------------------------------------------------------------
# 5. Absurd inputs of run / plot / report / load_results
# --------------------------------------------------------------------------------------------
def test_a_401_digit_integer_is_one_line_exit_2(tmp_path: Path) -> None:
    big = "1" + "0" * 400
    (tmp_path / "s.toml").write_text(f"[spacecraft]\nmass_kg = {big}\n")
    for args in (["run", str(tmp_path / "s.toml")], ["run", "--set", f"spacecraft.mass_kg={big}"]):
        one_error_line(run_cli(*args, "--out", str(tmp_path / "o")), 2, "too large for a double", "; allowed:")
    assert not (tmp_path / "o").exists()


def test_deep_nesting_and_endless_files_are_one_line_exit_2(tmp_path: Path) -> None:
    (tmp_path / "deep.toml").write_text("x = " + "[" * 100_000 + "]" * 100_000 + "\n")
    (tmp_path / "dotted.toml").write_text("a" + ".a" * 5000 + " = 1\n")
    for f in ("deep.toml", "dotted.toml"):
        one_error_line(run_cli("run", str(tmp_path / f), "--out", str(tmp_path / "o")), 2, "levels", "; allowed:")
    one_error_line(run_cli("run", "--set", "spacecraft.mass_kg=" + "[" * 100_000, "--out", str(tmp_path / "o")), 2)
    t0 = time.monotonic()
    one_error_line(run_cli("run", "/dev/zero", "--out", str(tmp_path / "o")), 2, "/dev/zero", "; allowed:")
    assert time.monotonic() - t0 < 20
    assert not (tmp_path / "o").exists()


def _saved_result(tmp_path: Path, result: dd.Result) -> Path:
    out = tmp_path / "r"
    write_results(result, out, figures=False, aem=False, report=False)
    return out


def test_a_deeply_nested_or_huge_summary_is_refused_by_load_plot_and_report(tmp_path: Path, result_a) -> None:
    out = _saved_result(tmp_path, result_a)
    s = out / "summary.json"
    good = s.read_text()
    s.write_text('{"deploydyn_version": "0.1", "x": ' + "[" * 100_000 + "]" * 100_000 + "}")
    with pytest.raises(ResultsError, match="deeper than 64 levels"):
        load_results(out)
    for cmd in ("plot", "report"):
        one_error_line(run_cli(cmd, str(out)), 2, "summary.json", "deeper than 64 levels", "; allowed:")
    with open(s, "wb") as fh:
        fh.truncate(65 * 1024 * 1024)  # sparse
    with pytest.raises(ResultsError, match="larger than"):
        load_results(out)
    s.write_text(good)
    load_results(out)


# --------------------------------------------------------------------------------------------
# 10. Smaller ones
# --------------------------------------------------------------------------------------------
def test_debris_of_a_killed_run_is_removed_by_the_next_run_into_the_same_parent(tmp_path: Path) -> None:
    parent = tmp_path / "p"
    parent.mkdir()
    for sig in (signal.SIGKILL, signal.SIGHUP):
        proc = subprocess.Popen(
            [sys.executable, "-c",
             "import os, sys, time; from pathlib import Path; from deploydyn.io import tmp_dir_for; "
             f"t = tmp_dir_for(Path({str(parent / 'a')!r})); t.mkdir(); (t / 'timeseries.csv').write_text('x'); "
             "print('ready', flush=True); time.sleep(60)"],
            stdout=subprocess.PIPE, text=True,
        )
        assert proc.stdout.readline().strip() == "ready"
        proc.send_signal(sig)
        proc.wait()
        proc.stdout.close()
    (parent / f".keep.tmp-{os.getpid()}").mkdir()  # a live writer's: kept
    (parent / ".other.tmp-999999999").mkdir()
    (parent / ".other.tmp-999999999" / "sub").mkdir()  # not a result's layout: kept
    assert len(debris(parent)) == 4
    r = run_cli("run", "--out", str(parent / "b"), "--quiet", "--no-figures", *_sets(FAST))
    assert r.returncode == 0, r.stderr
    assert debris(parent) == [f".keep.tmp-{os.getpid()}", ".other.tmp-999999999"]


def test_an_out_name_too_long_for_the_temporary_directory_is_refused_before_the_run(tmp_path: Path) -> None:
    name = "x" * 250
    t0 = time.monotonic()
    proc = run_cli("run", "--out", str(tmp_path / name), *_sets({"simulation.t_end_s": 300.0}))
    one_error_line(proc, 2, "too long for the temporary directory", "at most 242 bytes")
    assert time.monotonic() - t0 < 10  # refused before the 300 s paper run
    assert list(tmp_path.iterdir()) == []
    check_output_dir(tmp_path / ("y" * 242))


def test_force_replaces_only_an_empty_directory_or_a_result(tmp_path: Path, result_a) -> None:
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "thesis.tex").write_text("keep")
    with pytest.raises(OutputExistsError, match="not a deploydyn result directory"):
        write_results(result_a, mine, force=True, figures=False)
    one_error_line(run_cli("run", "--out", str(mine), "--force", *_sets(FAST)), 2, "not a deploydyn result", "; allowed:")
    assert (mine / "thesis.tex").read_text() == "keep"
    f = tmp_path / "file"
    f.write_text("data")
    link = tmp_path / "link"
    link.symlink_to(mine)
    for target, what in ((f, "a file"), (link, "a symbolic link"), (Path("/dev/null"), "not a directory")):
        with pytest.raises(OutputExistsError, match=what):
            check_output_dir(target, force=True)
    assert f.read_text() == "data" and link.is_symlink() and Path("/dev/null").exists()
    res = tmp_path / "res"
    write_results(result_a, res, figures=False)
    write_results(result_a, res, force=True, figures=False)  # a result: replaced
    load_results(res)
    assert debris(tmp_path) == []


def test_load_results_rejects_bad_times_and_unknown_statuses(tmp_path: Path, result_a) -> None:
    out = _saved_result(tmp_path, result_a)
    csv = out / "timeseries.csv"
    good = csv.read_text().splitlines()
    rows = good[1:]

    def with_time(i: int, t: str) -> None:
        r = list(rows)
        cells = r[i].split(",")
        cells[0] = t
        r[i] = ",".join(cells)
        csv.write_text("\n".join([good[0], *r]) + "\n")

    with_time(5, "0.5")
    with pytest.raises(ResultsError, match="strictly increasing"):
        load_results(out)
    with_time(5, "inf")
    with pytest.raises(ResultsError, match="finite times"):
        load_results(out)
    with_time(5, "nan")
    with pytest.raises(ResultsError, match="finite times"):
        load_results(out)
    csv.write_text("\n".join(good) + "\n")
    s = out / "summary.json"
    d = json.loads(s.read_text())
    d["status"] = "splendid"
    s.write_text(json.dumps(d))
    with pytest.raises(ResultsError, match="status 'splendid'; allowed"):
        load_results(out)
    one_error_line(run_cli("report", str(out)), 2, "status 'splendid'")


def test_a_scenario_cannot_be_changed_through_its_state() -> None:
    sc = dd.Scenario.paper()
    state = sc.__getstate__()
    try:
        state["d"]["spacecraft"]["mass_kg"] = -5.0
    except (TypeError, KeyError):
        pass
    assert sc.get("spacecraft.mass_kg") == 55.0
    import pickle

    assert pickle.loads(pickle.dumps(sc)) == sc


def _interpreter_startup_s() -> float:
    """1.5 x the slowest of three starts of this interpreter up to locating the package (what
    runpy does before deploydyn's first line runs): a signal before then lands in Python's own
    start, which no package can handle."""
    code = "import runpy, contextlib, functools, re, importlib.util; importlib.util.find_spec('deploydyn')"
    ts = []
    for _ in range(3):
        t = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], check=True)
        ts.append(time.perf_counter() - t)
    return 1.5 * max(ts)


def test_ctrl_c_right_at_start_prints_one_line_not_a_traceback(tmp_path: Path) -> None:
    """Ctrl-C at any moment from the interpreter's start to 0.2 s into deploydyn: one line, exit
    130, never a traceback nor a kill by the signal (-2). The delays start after Python's own
    start-up up to locating the package (about 30-50 ms here), which no package can handle."""
    floor = _interpreter_startup_s()
    for delay in (floor + d for d in (0.0, 0.02, 0.05, 0.08, 0.12, 0.17)):
        p = subprocess.Popen(
            [sys.executable, "-m", "deploydyn", "run", "--out", str(tmp_path / "o")],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True,
        )
        time.sleep(delay)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=60)
        assert "Traceback" not in err, (delay, err)
        assert p.returncode == 130, (delay, err)
