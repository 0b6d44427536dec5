"""Evidence: RK4 converges with order 4 and DOP853 behaves as an 8th-order adaptive method on a
smooth deploying case.

Case: the paper scenario with the whole deployment compressed into 20 s (ramps 10 s, no coast,
deployment from t = 0, t_end = 20 s, output every 1 s): the drum turns at up to 35.9 rad/s and
|K_r| peaks near 500 kg m²/s, so the truncation error is far above round-off over the RK4
steps used. (With the paper's 300 s the RK4 error at h = 0.005 s is ≈ 3e-14, at the reference's
own accuracy, and the observed order is meaningless.) The RK4 steps 0.04 … 0.005 s divide the
ramp time, so steps land on the law's breakpoints; DOP853 steps onto them by construction.

Reference: DOP853 with rtol 1e-13, atol 1e-16 (it differs from rtol 1e-14 by ≈ 1e-14).
Error = max over the 7 state components (Λ, ω) at t_end.
"""

from __future__ import annotations

import numpy as np
import pytest

from . import refmodel as R

STATE = ["q0", "q1", "q2", "q3", "wx_rad_s", "wy_rad_s", "wz_rad_s"]


def smooth_case(base: dict, shape: str) -> dict:
    return R.with_changes(base, {
        "deployment.start_s": 0.0,
        "deployment.duration_s": 20.0,
        "deployment.ramp_s": 10.0,
        "deployment.ramp_shape": shape,
        "simulation.t_end_s": 20.0,
        "simulation.output_step_s": 1.0,
    })


def final_state(d: dict) -> tuple[dict, np.ndarray]:
    summary, c = R.simulate(d)
    assert summary["status"] == "ok", summary["message"]
    assert c["t_s"][-1] == d["simulation"]["t_end_s"]
    return summary, np.array([c[k][-1] for k in STATE])


def dop853(d: dict, rtol: float, atol: float) -> dict:
    return R.with_changes(d, {"simulation.method": "dop853", "simulation.rtol": rtol, "simulation.atol": atol,
                              "simulation.step_s": 1e-3})


@pytest.fixture(scope="module", params=["septic", "cycloidal"])
def case(request, paper_dict):
    d = smooth_case(paper_dict, request.param)
    _, ref = final_state(dop853(d, 1e-13, 1e-16))
    return d, ref


def test_rk4_observed_order_is_four(case):
    """RK4 with h ∈ {0.04, 0.02, 0.01, 0.005} s: observed order log2(e(h)/e(h/2)) in 4 ± 0.3 for
    each halving (measured 3.997–4.018, errors 2.6e-9 … 4.2e-13), and the error at the smallest
    step well above the reference's accuracy (> 1e-13)."""
    d, ref = case
    steps = [0.04, 0.02, 0.01, 0.005]
    errs = []
    for h in steps:
        summary, y = final_state(R.with_changes(d, {"simulation.method": "rk4", "simulation.step_s": h}))
        assert summary["steps"] == round(20.0 / h)
        errs.append(float(np.abs(y - ref).max()))
    assert errs[-1] > 1e-13
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(np.abs(orders - 4.0) <= 0.3), (errs, orders)


def test_dop853_error_scales_with_tolerance_and_steps_like_eighth_root(case):
    """DOP853 at rtol ∈ {1e-7, 1e-9, 1e-11} (atol = 1e-3 rtol): the error at t_end tracks the
    tolerance (least-squares slope of log error vs log rtol in [0.7, 1.3], measured 0.92 / 1.06;
    each error within [1e-3, 1e2] x rtol) and the number of accepted steps grows like
    rtol^(−1/8) (slope of log steps vs log rtol in [−0.2, −0.08], measured −0.107 / −0.105):
    an 8th-order method needs 10^(2/8) = 1.78x the steps per 100x accuracy."""
    d, ref = case
    tols = [1e-7, 1e-9, 1e-11]
    errs, steps = [], []
    for tol in tols:
        summary, y = final_state(dop853(d, tol, 1e-3 * tol))
        errs.append(float(np.abs(y - ref).max()))
        steps.append(summary["steps"])
    lt = np.log(tols)
    slope_err = np.polyfit(lt, np.log(errs), 1)[0]
    slope_steps = np.polyfit(lt, np.log(steps), 1)[0]
    assert 0.7 <= slope_err <= 1.3, (errs, slope_err)
    assert all(1e-3 * tol <= e <= 1e2 * tol for e, tol in zip(errs, tols)), errs
    assert -0.2 <= slope_steps <= -0.08, (steps, slope_steps)
