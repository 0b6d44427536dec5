"""Evidence: the paper scenario (built-in, RK4 h = 0.001 s, 300 s, output every 0.1 s) reproduces
each claim of docs/model.md "What the paper reports, reproduced". One run per module (≈ 0.15 s of engine time).

Measured values (docs/validation.md): max dKN 4.2e-13 kg m²/s; turns roll +24.4°, pitch −334.9°,
yaw −29.1° (excursions roll −25.6…+38.8°, yaw −29.1…+41.8°); Θ_yy 16.5 → 5921 kg m² (x358;
Θ_xx x293, Θ_zz x241); final |ω_i| ≤ 5.6e-6 rad/s (peaks 0.030, 0.074, 0.0039 rad/s); final
attitude 48.4° from O with |ω| = 0.0059 ω_o; peak |K_r| 27.87 kg m²/s at t = 256.7 s.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from . import refmodel as R


@pytest.fixture(scope="module")
def run(paper_dict):
    assert paper_dict["simulation"]["method"] == "rk4" and paper_dict["simulation"]["step_s"] == 0.001
    assert paper_dict["simulation"]["t_end_s"] == 300.0 and "antenna" in paper_dict
    summary, c = R.simulate(paper_dict)
    assert summary["status"] == "ok"
    assert c["t_s"][0] == 0.0 and c["t_s"][-1] == 300.0 and len(c["t_s"]) == 3001
    return summary, c


def test_momentum_error_within_paper_figure(run):
    """Total angular momentum in N: max |K_N(t) − K_N(0)| ≤ 4e-10 kg m²/s, the paper's figure
    (measured 4.2e-13); the summary agrees with the dKN column."""
    summary, c = run
    assert c["dKN_kgm2_s"].max() <= 4e-10
    assert summary["max_dKN_kgm2_s"] == pytest.approx(c["dKN_kgm2_s"].max(), rel=0, abs=1e-300)


def test_almost_full_turn_about_y(run):
    """"During deployment the spacecraft makes almost a full turn about y": the unwrapped pitch
    changes by 300°–360° in magnitude (measured −334.9°)."""
    _, c = run
    turn = c["pitch_deg"][-1] - c["pitch_deg"][0]
    assert 300.0 <= abs(turn) <= 360.0, turn


def test_roll_and_yaw_stay_comparatively_small(run):
    """"Turns about x and z stay comparatively small": both the net turns and the largest
    excursions of roll and yaw stay below 1/5 of the pitch turn (measured: turns 24.4° and
    −29.1°, excursions ≤ 41.8°, against 334.9°/5 = 67°)."""
    _, c = run
    pitch_turn = abs(c["pitch_deg"][-1] - c["pitch_deg"][0])
    for k in ("roll_deg", "yaw_deg"):
        assert abs(c[k][-1] - c[k][0]) < pitch_turn / 5, k
        assert np.abs(c[k] - c[k][0]).max() < pitch_turn / 5, k


def test_theta_yy_grows_the_most(run):
    """"Θ_yy grows the most": of the diagonal of Θ^C, Θ_yy has both the largest absolute growth
    (measured +5904 against +1569 and +4335 kg m²) and the largest final/initial ratio (x358
    against x293 and x241). Θ_yy is the moment about the ring's axis, ≈ 2 x the transverse ones
    for a large ring."""
    _, c = run
    diag = {k: c[k] for k in ("Jxx_kgm2", "Jyy_kgm2", "Jzz_kgm2")}
    growth = {k: v[-1] - v[0] for k, v in diag.items()}
    ratio = {k: v[-1] / v[0] for k, v in diag.items()}
    assert max(growth, key=growth.get) == "Jyy_kgm2", growth
    assert max(ratio, key=ratio.get) == "Jyy_kgm2", ratio
    assert all(np.all(np.diff(v) >= -1e-9 * v[-1]) for v in diag.values())  # monotone growth


def test_initial_rate_is_the_orbital_rate(run, paper_dict):
    """"ω_y(0) equals the orbital rate": ω(0) = (0, ω_o, 0) with ω_o = sqrt(μ_E / (R_E + 600 km)³)
    computed here; |ω_y(0) − ω_o| ≤ 1e-15 rad/s (measured 0), ω_x(0) = ω_z(0) = 0."""
    _, c = run
    wo = R.orbit_rate(paper_dict["orbit"]["altitude_m"])
    assert abs(c["wy_rad_s"][0] - wo) <= 1e-15
    assert c["wx_rad_s"][0] == 0.0 and c["wz_rad_s"][0] == 0.0


def test_rates_practically_zero_after_deployment(run):
    """"After deployment every rate component is practically zero": at t = 300 s each |ω_i| is
    below 2e-5 rad/s (≈ 3x the measured 5.6e-6) and below 1e-3 of that component's peak during
    the deployment (peaks 0.030, 0.074, 0.0039 rad/s). The pre-deployment angular momentum
    (|K_N| ≈ 0.018 kg m²/s) is spread over a ≈ 300x larger inertia."""
    _, c = run
    for k in ("wx_rad_s", "wy_rad_s", "wz_rad_s"):
        assert abs(c[k][-1]) < 2e-5, k
        assert abs(c[k][-1]) < 1e-3 * np.abs(c[k]).max(), k


def test_orbital_orientation_is_lost(run, paper_dict):
    """"The orbital orientation is lost": the final attitude is far from the initial one (rotation
    angle of Λ(300 s) from O above 30°, measured 48.4°) and B no longer turns with O: the final
    |ω| is below 2% of the orbital rate (measured 0.59%), so the rate relative to O,
    ω − ω_O^B, is ≈ −ω_O^B (magnitude 0.98–1.02 ω_o) instead of the initial zero."""
    _, c = run
    q = np.array([c[k][-1] for k in ("q0", "q1", "q2", "q3")])
    q /= np.linalg.norm(q)
    angle = math.degrees(2 * math.acos(min(1.0, abs(q[0]))))
    assert angle > 30.0, angle
    wo = R.orbit_rate(paper_dict["orbit"]["altitude_m"])
    w = np.array([c[k][-1] for k in ("wx_rad_s", "wy_rad_s", "wz_rad_s")])
    assert np.linalg.norm(w) < 0.02 * wo
    w_rel = w - wo * R.dcm_from_quat(q)[1]
    assert 0.98 * wo <= np.linalg.norm(w_rel) <= 1.02 * wo


def test_peak_relative_momentum_near_28(run):
    """|K_r| of the moving parts: the paper says it exceeds 35 kg m²/s; our derivation with a
    constant drum speed gives a peak near 28 (docs/model.md "Differences from the paper", row 11: an open question, not forced). Asserted:
    peak |K_r^C| in [26, 30] kg m²/s (measured 27.87 at t = 256.7 s, just after the closing ramp
    starts), equal to the summary's max_Kr_kgm2_s."""
    summary, c = run
    kr = np.linalg.norm(np.column_stack([c["Krx_kgm2_s"], c["Kry_kgm2_s"], c["Krz_kgm2_s"]]), axis=1)
    assert 26.0 <= kr.max() <= 30.0, kr.max()
    assert summary["max_Kr_kgm2_s"] == pytest.approx(kr.max(), rel=1e-15)
