"""Evidence: the closed-form mass properties of the tape (docs/model.md "The ring-antenna deployer": eqs. 12, 23 and the first
moment) against the tape discretised into material points and summed directly.

Reference (refmodel.spiral_points / ring_points): the wound tape on the real Archimedean spiral
ρ = κφ, φ ∈ [φ_B, φ_e], turning with the drum (v = ψ̇ ŷ × (p − D)); the ring as a full circle with
its material velocity field Ȯ' + ṙ_k e(α) + (2π − α) ṙ_k t(α); every centreline point spread over
the cross-section (3 Gauss points across the thickness δ with the annulus weight (ρ + ζ)/ρ, 3 across
the width b). Composite Gauss–Legendre (8 nodes per π/8 of spiral, per π/16 of ring): refining it
changes nothing above 1e-12 relative, so every difference below is the model's, not the
quadrature's. The drum law and the geometry (φ_A by Brent's method, ψ, φ_e, s, r_k, r_L and their
rates) are recomputed from the scenario numbers. The carrier is 55 kg at C1 with J = diag(4, 4, 6),
at rest in B; the drum's own spin adds J_d ψ̇ ŷ.

The measured numbers are in docs/validation.md; tolerances are about 3x the measured maxima.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import deploydyn._core as core

from . import refmodel as R

#: 25 times through the paper deployment (0–300 s), dense in both ramps (0–50 s, 250–300 s).
TIMES = [0.0, 3.0, 8.0, 15.0, 25.0, 35.0, 45.0, 50.0, 55.0, 75.0, 100.0, 125.0, 150.0, 175.0,
         200.0, 225.0, 245.0, 250.0, 255.0, 265.0, 275.0, 285.0, 292.0, 297.0, 300.0]
CARRIER_J = np.diag([4.0, 4.0, 6.0])


def rel_max(a, b) -> float:
    """max |a − b| / max |b| (matrices and vectors)."""
    a, b = np.asarray(a), np.asarray(b)
    scale = np.abs(b).max()
    return float(np.abs(a - b).max() / scale) if scale > 0 else float(np.abs(a - b).max())


@pytest.fixture(scope="module")
def samples(paper_dict, paper_tape):
    js = R.spec_json(paper_dict)
    out = []
    for t in TIMES:
        mp = core.mass_props(js, t)
        q = R.system_by_quadrature(paper_tape, t, paper_dict["spacecraft"]["mass_kg"], CARRIER_J)
        out.append((t, mp, q, paper_tape.state(t)))
    return out


def test_drum_law_and_spiral_jets_match_independent_computation(paper_dict, paper_tape):
    """ψ, s, r_k, r_L (value, d/dt, d²/dt²), m_ring, m_drum, φ_e and the constants φ_A, φ_B, κ, Ψ
    returned by the core against the law and spiral recomputed here (φ_A by Brent's method on
    F(φ_A) − F(φ_B) = 2πR_k). Tolerance 1e-12 x (1 + |x|): both are the same closed forms
    evaluated in double precision (measured 7e-13 on ψ ≈ 359 rad)."""
    js = R.spec_json(paper_dict)
    tp = paper_tape
    mp = core.mass_props(js, 0.0)
    for key, mine in [("phi_a", tp.phi_a), ("phi_b", tp.phi_b), ("kappa", tp.kappa), ("total_turn_rad", tp.Psi)]:
        assert mp[key] == pytest.approx(mine, rel=1e-14, abs=0), key
    # the derived numbers of docs/model.md "The paper's numerical example"
    assert tp.phi_b == pytest.approx(628.3185, abs=1e-4)
    assert tp.phi_a - tp.phi_b == pytest.approx(365.14, abs=0.01)
    assert tp.Psi == pytest.approx(358.857, abs=1e-3)
    assert tp.V == pytest.approx(1.4354, abs=1e-4)
    assert tp.mu * tp.L == pytest.approx(13.95, abs=0.01)
    for shape in ("septic", "cycloidal"):
        d = R.with_changes(paper_dict, {"deployment.ramp_shape": shape})
        js, tape = R.spec_json(d), R.Tape.from_scenario(d)
        for t in TIMES + [-5.0, 12.345, 287.65, 310.0]:
            mp, st = core.mass_props(js, t), tape.state(t)
            for key in ("psi", "s", "rk", "rL"):
                for got, want in zip(mp[key], st[key]):
                    assert abs(got - want) <= 1e-12 * (1 + abs(want)), (shape, t, key, got, want)
            assert abs(mp["phi_e"] - st["phi_e"]) <= 1e-12 * st["phi_e"]
            s = st["s"]
            for got, want in zip(mp["m_ring"], [tape.mu * x for x in s]):
                assert abs(got - want) <= 1e-12 * (1 + abs(want))
            m_drum = [tape.mu * (tape.L - s[0]), -tape.mu * s[1], -tape.mu * s[2]]
            for got, want in zip(mp["m_drum"], m_drum):
                assert abs(got - want) <= 1e-12 * (1 + abs(want))
    # the end states: all tape in the ring at R_k, drum down to its core
    st = paper_tape.state(300.0)
    assert st["rk"][0] == pytest.approx(15.0, abs=1e-9) and st["rL"][0] == pytest.approx(0.2, abs=1e-12)


def test_quadrature_reference_is_materially_consistent(paper_tape):
    """Self-check of the reference: the tape is a closed material system, so the central
    difference (h = 1e-4 s) of the summed first moment and inertia about C1 must equal the summed
    momentum Σ m v and Σ m (2 p·v E − v pᵀ − p vᵀ) of the same material points. Checks that the
    spiral and ring velocity fields are the time derivatives of their position fields (including
    the transfer of tape from the spiral at A into the ring). Tolerance 1e-6 of the largest entry:
    O(h²) truncation; measured ≤ 1.1e-7."""
    h = 1e-4
    for t in (12.0, 25.0, 100.0, 190.0, 260.0, 280.0):
        a = (R.spiral_points(paper_tape, t + h) + R.ring_points(paper_tape, t + h))
        b = (R.spiral_points(paper_tape, t - h) + R.ring_points(paper_tape, t - h))
        c = (R.spiral_points(paper_tape, t) + R.ring_points(paper_tape, t))
        assert rel_max((a.first_moment - b.first_moment) / (2 * h), c.momentum) < 1e-6, t
        assert rel_max((a.inertia() - b.inertia()) / (2 * h), c.inertia_dot()) < 1e-6, t


def test_tape_mass_first_moment_and_inertia_about_c1_against_quadrature(samples):
    """Tape mass, first moment Σ m r' and inertia tensor about C1: closed forms (mass_props
    "tape") against the direct sums. Mass: 1e-13 relative (measured 1e-15). First moment and
    inertia: relative to their largest entry, ≤ 4e-3 and ≤ 3.5e-3 (measured 1.24e-3 and 1.09e-3,
    largest early in the deployment when most tape is on the drum): the hollow-cylinder
    idealisation of the wound part (radii r0, r_L at D) against the real spiral, whose
    partial turns are unbalanced (|ΔS| ≤ 0.0195 kg m, i.e. about μ r_L²; asserted ≤ 0.06)."""
    for t, mp, q, _ in samples:
        tape = mp["tape"]
        assert q["tape"].mass == pytest.approx(tape["mass_kg"], rel=1e-13)
        assert rel_max(q["tape"].first_moment, tape["first_moment_kgm"]) < 4e-3, t
        assert np.abs(q["tape"].first_moment - tape["first_moment_kgm"]).max() < 0.06, t
        assert rel_max(q["tape"].inertia(), tape["inertia_kgm2"]) < 3.5e-3, t
    # at the end the whole tape is the ring, which the closed form describes exactly
    t, mp, q, _ = samples[-1]
    assert rel_max(q["tape"].inertia(), mp["tape"]["inertia_kgm2"]) < 1e-12


def test_tape_relative_angular_momentum_about_c1_against_quadrature(samples):
    """K_r^{C1} of the tape (closed form, eq. 23 corrected, with J_d ψ̇) against
    Σ m p × v + J_d ψ̇ ŷ for the paper geometry: |difference| ≤ 0.03 kg m²/s (measured max 0.0088,
    against |K_r| up to 27; relative to |K_r| it is largest early, 5.9e-3). What remains is the
    moment D × P_sp of the spiral's rotating imbalance (its steady momentum's moment is in the
    closed form; see the next tests and docs/validation.md)."""
    for t, mp, q, _ in samples:
        k_cf = np.asarray(mp["tape"]["h_rel_kgm2_s"])
        k_q = q["tape"].h_rel() + q["spin"]
        if t in (0.0, 300.0):  # drum at rest
            assert np.abs(k_cf).max() == 0.0 and np.abs(k_q).max() < 1e-15
            continue
        assert np.linalg.norm(k_q - k_cf) < 0.03, t


def test_ring_and_drum_angular_momentum_terms_match_quadrature(paper_dict):
    """The ring and drum terms of K_r^{C1} in isolation: with the drum centre on the x axis,
    D = (1, 0, 0), the spiral's steady momentum −μ ṡ r_L x̂ has no moment about C1, and after
    removing the moment D × P_sp of the spiral's rotating imbalance the closed form must match the
    direct sum to 1e-4 of |K_r| (measured 1.4e-5 here and, for D = (1, 0.2, 0.2), after removing
    the whole D × P_sp: the spiral's Σ m ρ² against the hollow cylinder's m_dl (r0² + r_L²)/2;
    the ring's sum matches its terms to 1e-7)."""
    d = R.with_changes(paper_dict, {"antenna.drum_center_m": [1.0, 0.0, 0.0]})
    js, tape = R.spec_json(d), R.Tape.from_scenario(d)
    for t in TIMES[1:-1]:
        mp = core.mass_props(js, t)
        sp, rg = R.spiral_points(tape, t), R.ring_points(tape, t)
        spin = np.array([0.0, tape.Jd * tape.state(t)["psi"][1], 0.0])
        k_q = sp.h_rel() + rg.h_rel() + spin - np.cross(tape.D, sp.momentum)
        k_cf = np.asarray(mp["tape"]["h_rel_kgm2_s"])
        assert np.linalg.norm(k_q - k_cf) <= 1e-4 * np.linalg.norm(k_cf), t


def test_ring_material_momentum_differs_from_closed_form_first_moment_rate_by_mu_sdot_rl(samples, paper_tape):
    """docs/model.md "The ring-antenna deployer", velocity of the centre of mass: d/dt of the closed-form first moment m_dl D + m_kl O' differs from the ring's
    material momentum m_kl (2ṙ_k − ṙ_L) x̂ by μ ṡ r_L along x. The summed ring momentum (reference)
    minus first_moment_dot_kgm_s must be μ ṡ r_L x̂, with ṡ, r_L from the reference law: relative
    1e-5 (measured 3.4e-6 at t = 3 s, falling with r_k: the sections' turning across the thickness
    adds O(δ²/r_k²) to the centreline momentum)."""
    for t, mp, q, st in samples:
        d = q["ring"].momentum - np.asarray(mp["tape"]["first_moment_dot_kgm_s"])
        musr = paper_tape.mu * st["s"][1] * st["rL"][0]
        assert abs(d[0] - musr) <= 1e-5 * musr + 1e-15, t
        assert abs(d[1]) <= 1e-15 and abs(d[2]) <= 1e-9 * musr + 1e-15, t


def _revolution_means(tape, mp_json, t_start, n=32):
    """Means over one drum revolution (uniform samples of the coast, ψ̇ = V) of the differences
    reference − closed form of the tape momentum and of K_r^{C1}, and of μ ṡ r_L."""
    period = 2 * math.pi / tape.V
    dp, dk, musr = [], [], []
    for t in t_start + period * (np.arange(n) + 0.5) / n:
        mp = core.mass_props(mp_json, t)
        sp, rg = R.spiral_points(tape, t), R.ring_points(tape, t)
        st = tape.state(t)
        spin = np.array([0.0, tape.Jd * st["psi"][1], 0.0])
        dp.append(sp.momentum + rg.momentum - np.asarray(mp["tape"]["first_moment_dot_kgm_s"]))
        dk.append(sp.h_rel() + rg.h_rel() + spin - np.asarray(mp["tape"]["h_rel_kgm2_s"]))
        musr.append(tape.mu * st["s"][1] * st["rL"][0])
    return np.mean(dp, axis=0), np.max(np.linalg.norm(dp, axis=1)), np.mean(dk, axis=0), float(np.mean(musr))


@pytest.mark.parametrize("t_start", [100.0, 200.0])
def test_first_moment_rate_equals_real_tape_momentum_on_average(paper_dict, paper_tape, t_start):
    """The v_C question. The whole real tape (spiral + ring) is a closed material system, so its
    momentum is exactly d/dt of its first moment; the closed form's first moment differs from the
    real one by a bounded, drum-periodic imbalance of the spiral (|ΔS| ≤ 0.02 kg m). Hence, over
    one drum revolution in the coast, the mean of (Σ_spiral+ring m v − first_moment_dot_kgm_s)
    vanishes: the real spiral carries the steady momentum −μ ṡ r_L x̂ that closes the gap between
    the ring's momentum and the closed-form derivative, and v_C = d/dt(Σ m r')/M (the core's choice)
    is the right one. Tolerance: mean ≤ 1% of μ ṡ r_L (measured 0.23% and 0.27%; the residual is the slow
    drift of the imbalance). The instantaneous residual is a rotating imbalance of amplitude
    ≈ 0.0085 kg m/s (about half of μ ṡ r_L), bounded here by 0.02."""
    mean_dp, amp_dp, _, musr = _revolution_means(paper_tape, R.spec_json(paper_dict), t_start)
    assert np.linalg.norm(mean_dp) <= 0.01 * musr, (mean_dp, musr)
    assert amp_dp < 0.02


@pytest.mark.parametrize("t_start", [100.0, 200.0])
def test_relative_angular_momentum_has_no_steady_bias_against_real_spiral(paper_dict, paper_tape, t_start):
    """Consistency of K_r^{C1} with the v_C choice. The real spiral's steady momentum −μ ṡ r_L x̂
    (previous test), which the core keeps in v_C, has the moment D × (−μ ṡ r_L x̂) =
    μ ṡ r_L (0, −a_z, a_y) about C1; the closed-form K_r^{C1} (eq. 23) leaves it out. Over one drum
    revolution the mean of (reference − closed form) K_r^{C1} should vanish like the momentum's
    does; tolerance 2% of μ ṡ r_L |(a_z, a_y)| (the residual after adding the term is 0.56% and
    0.84% for the two revolutions).

    This test found the omission (the mean difference equalled μ ṡ r_L (0, −a_z, a_y) to 1%,
    3.3e-3 kg m²/s at t = 100 s); the core now adds the term (mass/ring.rs, props_from_state) and
    the residual is 0.75% of it."""
    _, _, mean_dk, musr = _revolution_means(paper_tape, R.spec_json(paper_dict), t_start)
    ax, ay, az = paper_tape.D
    scale = musr * math.hypot(az, ay)
    assert np.linalg.norm(mean_dk) <= 0.02 * scale, (
        f"steady bias {mean_dk} vs predicted μṡr_L(0,−a_z,a_y) = {musr * np.array([0, -az, ay])}"
    )


def test_system_theta_and_kr_about_c_against_quadrature(samples):
    """System level (mass_props "system"): Θ^C and K_r^C about the moving centre of mass C against
    the direct sums about C of the carrier (55 kg at C1, J = diag(4,4,6)), the drum spin and all
    tape points (r_C, v_C from the sums themselves).

    Θ^C relative to its norm: ≤ 3e-3 (measured 1.0e-3, early in the deployment). K_r^C relative
    to its norm: ≤ 1.5e-2 (measured 4.7e-3 at t = 25 s, where |K_r^C| = 0.71 kg m²/s); absolute
    ≤ 0.045 kg m²/s (measured 0.0145, i.e. 5e-4 of the peak 27.9). The K_r^C difference is the
    spiral's rotating imbalance P_sp, through the lever arm r_C (up to 3.6 m when the ring is large). v_C: the
    sums' Σ m v / M against v_c_m_s, ≤ 4e-4 m/s (measured 1.24e-4 = 0.0085 kg m/s / 68.95 kg)."""
    for t, mp, q, _ in samples:
        sy = mp["system"]
        th_cf, kr_cf = np.asarray(sy["theta_kgm2"]), np.asarray(sy["kr_kgm2_s"])
        assert sy["mass_kg"] == pytest.approx(q["M"], rel=1e-13)
        assert np.linalg.norm(q["theta_c"] - th_cf) <= 3e-3 * np.linalg.norm(th_cf), t
        assert np.linalg.norm(q["r_c"] - np.asarray(sy["r_c_m"])) < 1e-3, t
        assert np.linalg.norm(q["v_c"] - np.asarray(sy["v_c_m_s"])) < 4e-4, t
        if t in (0.0, 300.0):
            assert np.abs(kr_cf).max() == 0.0 and np.abs(q["kr_c"]).max() < 1e-15
            continue
        assert np.linalg.norm(q["kr_c"] - kr_cf) <= 1.5e-2 * np.linalg.norm(kr_cf), t
        assert np.linalg.norm(q["kr_c"] - kr_cf) < 0.045, t
