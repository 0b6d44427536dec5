"""B15 of the 0.2 robustness report, the design part: ``[robust] n = 100000`` (the documented
maximum) with ``popsize = 4`` made 400 000 scenario dicts per batch and ended after 169 s at
3.6 GB with a MemoryError traceback. A batch is now run in chunks of at most
``MAX_BATCH_RUNS`` scenarios, each reduced to numbers before the next is made, and an
out-of-memory in ``deploydyn design`` is one line.

The scenarios are a 2 s hinge panel (a few ms a run); the chunk is made small here so that the
bound is visible with a few hundred runs instead of 400 000.
"""

from __future__ import annotations

import gc
import io
from contextlib import redirect_stderr
from pathlib import Path
from typing import Any

from conftest import hinge_base_toml

import deploydyn as dd
import pytest
from deploydyn.cli import main
from deploydyn.design import design
from deploydyn.design import search

BASE = hinge_base_toml(
    """start_s = 0.2
duration_s = 1.0
ramp_s = 0.2""",
    """method = "dop853"
rtol = 1e-6
t_end_s = 2.0
output_step_s = 0.5""",
    paper_carrier=False,
)

N = 23  # dispersions per candidate (not a multiple of the chunk: chunks split candidates)
POP = 4
BUDGET = 8


def _spec(tmp: Path, statistic: str = "p95") -> dict[str, Any]:
    (tmp / "base.toml").write_text(BASE)
    return {
        "base": str(tmp / "base.toml"),
        "free": {"bodies.panel.law.duration_s": {"bounds": [0.5, 1.5]},
                 "bodies.panel.law.ramp_s": {"bounds": [0.05, 0.25]}},
        "objective": {"minimize": "max_omega_rad_s"},
        "constraints": {"final.omega_rad_s[2]": {"max": 1.0}},
        "robust": {"n": N, "statistic": statistic, "seed": 2,
                   "vary": {"bodies.panel.mass_kg": {"uniform": [1.5, 2.5]}}},
        "optimizer": {"method": "cmaes", "budget": BUDGET, "popsize": POP, "seed": 5},
    }


def _live_scenarios() -> int:
    return sum(1 for o in gc.get_objects() if type(o) is dd.Scenario)


def _recording(monkeypatch: pytest.MonkeyPatch) -> list[tuple[int, int]]:
    """Record, for every call of the local runner, the batch size and the Scenario objects alive."""
    seen: list[tuple[int, int]] = []
    real = search._LocalRunner.run

    def run(self: Any, scenarios: Any) -> Any:
        seen.append((len(scenarios), _live_scenarios()))
        return real(self, scenarios)

    monkeypatch.setattr(search._LocalRunner, "run", run)
    return seen


@pytest.mark.parametrize("chunk", [5, 23, 46])
def test_a_robust_batch_holds_at_most_a_chunk_of_scenarios(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                           chunk: int) -> None:
    spec = _spec(tmp_path)
    whole = design(spec, threads=1)  # one chunk per batch (POP * N < MAX_BATCH_RUNS)
    assert search.MAX_BATCH_RUNS >= POP * N
    seen = _recording(monkeypatch)
    monkeypatch.setattr(search, "MAX_BATCH_RUNS", chunk)
    gc.collect()
    before = _live_scenarios()
    res = design(spec, threads=1)
    sizes = [n for n, _ in seen[1:]]  # seen[0] is the baseline's single run that checks the names
    assert seen[0][0] == 1
    assert max(sizes) == chunk and sum(sizes) == N * (1 + BUDGET)  # the baseline and 8 candidates
    # what is alive while a chunk runs: the chunk, the design's base and what the caller holds
    assert max(alive for _, alive in seen[1:]) <= before + chunk + 2, seen
    # the chunks give the same records as one call on the whole batch
    assert res.runs == whole.runs == N * (1 + BUDGET)
    assert [r.objectives for r in res.records] == [r.objectives for r in whole.records]
    assert [r.constraints for r in res.records] == [r.constraints for r in whole.records]
    assert res.best == whole.best and res.best_objective == whole.best_objective


def test_failed_runs_in_a_split_candidate_fail_it_once(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A candidate whose runs straddle two chunks, some of which fail, is one failed record that
    counts every failed run of all its chunks."""
    spec = _spec(tmp_path, statistic="mean")
    monkeypatch.setattr(search, "MAX_BATCH_RUNS", 7)
    real = search._LocalRunner.run
    calls = {"n": 0}

    def run(self: Any, scenarios: Any) -> Any:
        out = real(self, scenarios)
        calls["n"] += 1
        if calls["n"] >= 2:  # after the names check: every third run fails
            for i, s in enumerate(out):
                if i % 3 == 0:
                    s["status"], s["message"] = "failed", "injected"
        return out

    monkeypatch.setattr(search._LocalRunner, "run", run)
    res = design(spec, threads=1)
    # every evaluate() call starts its own chunks: run j of a batch is failed when (j % 7) % 3 == 0
    expected = []
    for batch in range(BUDGET // POP):
        for c in range(POP):
            expected.append(sum(1 for j in range(c * N, (c + 1) * N) if (j % 7) % 3 == 0))
    assert [r.n_failed for r in res.records] == expected
    assert all(r.status == "failed" and r.score == search.FAILED for r in res.records)
    assert [r.message for r in res.records] == [f"{k} of {N} runs failed: injected" for k in expected]


def test_out_of_memory_in_the_cli_is_one_line(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    spec = _spec(tmp_path)
    import tomli_w

    toml = tmp_path / "d.toml"
    toml.write_text(tomli_w.dumps(spec))

    def oom(*a: Any, **k: Any) -> Any:
        raise MemoryError

    monkeypatch.setattr(search, "design", oom)
    buf = io.StringIO()
    with redirect_stderr(buf):
        code = main(["design", str(toml), "--out", str(tmp_path / "o"), "--quiet"])
    text = buf.getvalue()
    assert code == 1, text
    assert text.count("\n") == 1 and "Traceback" not in text, text
    assert text.startswith(f"deploydyn: error: {toml}: out of memory while running the design; allowed: a smaller "
                           "robust.n, optimizer.popsize"), text
    assert not (tmp_path / "o").exists()
