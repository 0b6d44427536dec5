"""Evidence: the closed forms' analytic time derivatives against 8th-order central finite
differences of the closed forms themselves (`mass_props` at t ± kh, k = 1..4).

Stencil weights (4/5, −1/5, 4/105, −1/280)/h, h = 0.02 s: truncation O(h⁸ f⁽⁹⁾) and round-off
≈ ε·max|f|/h are both far below 1e-7 of the derivative at the sampled times (measured worst
relative error 1.4e-9, on Θ̇^C). Sampled: 25 times in [5, 295] s, at least 1 s (> 4h) from the
law's breakpoints 0, 50, 250, 300 s, where ψ̈ (septic: ψ⁽⁵⁾) jumps; both ramp shapes.

Criterion per quantity: max|FD − analytic| ≤ 1e-7 · max|analytic| + 10 ε max|f| / h. The second
term (the round-off floor of the difference quotient) only matters where the analytic value is
exactly zero (ψ̈ on the coast); docs/validation.md lists the measured plain relative errors.
"""

from __future__ import annotations

import numpy as np
import pytest

import deploydyn._core as core

from . import refmodel as R

H = 0.02
STENCIL = [(1, 4 / 5), (2, -1 / 5), (3, 4 / 105), (4, -1 / 280)]
EPS = np.finfo(float).eps
BREAKPOINTS = (0.0, 50.0, 250.0, 300.0)
TIMES = [t for t in np.linspace(5.0, 295.0, 27) if min(abs(t - b) for b in BREAKPOINTS) > 1.0]

# (group, function, its derivative)
PAIRS = [
    ("tape", "inertia_kgm2", "inertia_dot_kgm2_s"),
    ("tape", "first_moment_kgm", "first_moment_dot_kgm_s"),
    ("tape", "first_moment_dot_kgm_s", "first_moment_ddot_kgm_s2"),
    ("tape", "h_rel_kgm2_s", "h_rel_dot_kgm2_s2"),
    ("system", "theta_kgm2", "theta_dot_kgm2_s"),
    ("system", "kr_kgm2_s", "kr_dot_kgm2_s2"),
    ("system", "r_c_m", "v_c_m_s"),
    ("system", "v_c_m_s", "a_c_m_s2"),
]


def central_difference(values: dict[int, np.ndarray]) -> np.ndarray:
    return sum(c * (values[k] - values[-k]) for k, c in STENCIL) / H


def check(name, num, ana, fmax, t):
    err = float(np.abs(num - ana).max())
    bound = 1e-7 * float(np.abs(ana).max()) + 10 * EPS * fmax / H
    assert err <= bound, f"{name} at t={t}: |FD − analytic| = {err:.3e} > {bound:.3e}"
    return err / max(float(np.abs(ana).max()), 1e-300)


def test_sampling_is_clear_of_breakpoints():
    """Sanity of the sampling: 20+ times, every stencil clear of a breakpoint."""
    assert len(TIMES) >= 20
    assert all(min(abs(t - b) for b in BREAKPOINTS) > 4 * H for t in TIMES)


@pytest.mark.parametrize("shape", ["septic", "cycloidal"])
def test_mass_property_derivatives_match_finite_differences(paper_dict, shape):
    """Tape (about C1): inertia_dot, first_moment_dot, first_moment_ddot, h_rel_dot; system (about
    C): theta_dot, kr_dot, v_c (= d r_C/dt), a_c (= d v_C/dt) — all against the 8th-order central
    difference of the corresponding closed form; relative 1e-7 (see module docstring)."""
    js = R.spec_json(R.with_changes(paper_dict, {"deployment.ramp_shape": shape}))
    worst = {}
    for t in TIMES:
        mp = {k: core.mass_props(js, t + k * H) for k in range(-4, 5)}
        for grp, f, df in PAIRS:
            vals = {k: np.asarray(mp[k][grp][f]) for k in mp}
            fmax = max(float(np.abs(v).max()) for v in vals.values())
            rel = check(df, central_difference(vals), np.asarray(mp[0][grp][df]), fmax, t)
            worst[df] = max(worst.get(df, 0.0), rel)
    assert set(worst) == {p[2] for p in PAIRS}


@pytest.mark.parametrize("shape", ["septic", "cycloidal"])
def test_drum_law_derivatives_match_finite_differences(paper_dict, shape):
    """The drum law ψ(t): ψ̇ against the 8th-order difference of ψ and ψ̈ against that of ψ̇
    ("psi" jet of mass_props); relative 1e-7 with the round-off floor for ψ̈ = 0 on the coast.
    Also the reference law here (refmodel.Tape.psi) against the same differences, so the
    comparison is not circular."""
    d = R.with_changes(paper_dict, {"deployment.ramp_shape": shape})
    js, tape = R.spec_json(d), R.Tape.from_scenario(d)
    for t in TIMES:
        jets = {k: core.mass_props(js, t + k * H)["psi"] for k in range(-4, 5)}
        for order in (0, 1):
            vals = {k: np.asarray(jets[k][order]) for k in jets}
            fmax = max(abs(float(v)) for v in vals.values())
            num = central_difference(vals)
            check(f"psi d{order + 1}", num, np.asarray(jets[0][order + 1]), fmax, t)
            check(f"ref psi d{order + 1}", num, np.asarray(tape.psi(t)[order + 1]), fmax, t)
