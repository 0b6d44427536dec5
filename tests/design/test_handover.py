"""Issue 20, section 1: a design for a target held, and the hand-over metrics in Python."""

from __future__ import annotations

from pathlib import Path

import pytest

import deploydyn as dd
from deploydyn.design.spec import DesignSpec
from deploydyn.sweeps.ledger import METRICS

EX = Path(__file__).resolve().parents[2] / "examples"


def _spec(**objective: object) -> dict:
    return {
        "base": "paper",
        "set": {"simulation.t_end_s": 400.0, "simulation.method": "dop853", "simulation.step_s": 0.5, "simulation.output_step_s": 10.0},
        "free": {"deployment.duration_s": {"bounds": [200.0, 300.0]}},
        "objective": {"minimize": "max_attitude_error_deg", **objective},
        "optimizer": {"method": "nelder-mead", "budget": 4, "seed": 1},
    }


def test_window_s_sets_the_scenarios_target_window() -> None:
    sp = DesignSpec.from_dict(_spec(target_krylov_deg=[0.0, 0.0, 0.0], window_s=50.0))
    out = sp.base.to_dict()["output"]
    assert out["target_window_s"] == 50.0 and out["target_krylov_deg"] == [0.0, 0.0, 0.0]
    s = dd.simulate(sp.base, warn=False).summary
    # over the last 50 s the largest error is at least the error at the end (one of its points)
    assert s["max_attitude_error_deg"] >= s["final_attitude_error_deg"] - 1e-12
    assert s["target_window_s"] == 50.0 and s["target_window_samples"] == 101  # 350..400 s every 0.5 s
    assert s["final_rate_rel_orbital_rad_s"] > 0.0


@pytest.mark.parametrize(
    ("objective", "match"),
    [
        ({"window_s": 50.0}, r"objective.window_s: 50.0 has no effect without objective.target_krylov_deg"),
        ({"target_krylov_deg": [0, 0, 0], "window_s": "long"}, r"objective.window_s: 'long' is a string"),
        ({"target_krylov_deg": [0, 0, 0], "window_s": 500.0}, r"objective.window_s: .*target_window_s <= simulation.t_end_s"),
    ],
)
def test_a_bad_window_is_one_line(objective: dict, match: str) -> None:
    with pytest.raises(dd.ConfigError, match=match):
        DesignSpec.from_dict(_spec(**objective))


def test_the_sweep_ledger_records_the_hand_over_metrics() -> None:
    assert {"max_attitude_error_deg", "final_rate_rel_orbital_rad_s"} <= set(METRICS)


def test_the_shipped_design_holds_its_target_over_a_window() -> None:
    sp = DesignSpec.from_file(EX / "design_sequence.toml")
    assert sp.base.to_dict()["output"]["target_window_s"] == 100.0
    text = (EX / "design_sequence.toml").read_text()
    assert 'minimize = "max_attitude_error_deg"' in text and "hand-over" in text


def test_the_hand_over_metrics_are_objectives_and_constraints() -> None:
    from deploydyn.design import design

    spec = _spec(target_krylov_deg=[0.0, 0.0, 0.0], window_s=50.0)
    spec["constraints"] = {"final_rate_rel_orbital_rad_s": {"max": 1.0}}
    res = design(spec, out=None, quiet=True, compare=False, figures=False)
    assert res.feasible and res.evaluations == 4
    rerun = dd.simulate(res.best_scenario, warn=False).summary
    assert rerun["max_attitude_error_deg"] == pytest.approx(res.best_objective, abs=1e-9)
    (c,) = res.constraints
    assert c["value"] == pytest.approx(rerun["final_rate_rel_orbital_rad_s"], abs=1e-15)
