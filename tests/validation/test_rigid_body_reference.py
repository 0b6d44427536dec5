"""Evidence: with no [antenna] the spacecraft is a torque-free rigid body; the simulator (DOP853,
rtol 1e-12, atol 1e-14, 1000 s, output every 1 s) against exact solutions written here.

(a) asymmetric bodies against the Jacobi-elliptic solution (refmodel.JacobiTop, Landau & Lifshitz
    §37, scipy.special.ellipj / ellipkinc), polhodes about the major and the minor axis, one close
    to the separatrix (k² = 0.96);
(b) an axisymmetric body against its closed form (ω_z constant, transverse part turning at
    λ = (J_z − J_t)/J_t ω_z) and its attitude against the closed-form motion
    R_NB(t) = Rot(ĥ, |H| t / J_t) R_NB(0) Rz(−λ t), built through the orbit (O→N matrix with
    columns v̂, ĥ, r̂; R_NB = C_NO R(Λ)).

The simulator's ω is the absolute rate in B; the scenario sets the rate relative to O, so
ω(0) = rate_rel + ω_o · (second row of R(Λ0)), checked first. Tolerances: the issue's 1e-9
relative (measured ≤ 6.6e-13 on ω, 3.3e-13 on the attitude matrix, 8e-14 on K_N).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from . import refmodel as R

T_END = 1000.0


def rigid_scenario(base: dict, inertia, rate_rel, angles_deg=(0.0, 0.0, 0.0), **orbit) -> dict:
    changes = {
        "antenna": None,
        "deployment": None,
        "spacecraft.inertia_kgm2": list(map(float, inertia)),
        "initial.rate_rel_orbital_rad_s": list(map(float, rate_rel)),
        "initial.krylov_angles_deg": list(map(float, angles_deg)),
        "simulation.method": "dop853",
        "simulation.rtol": 1e-12,
        "simulation.atol": 1e-14,
        "simulation.t_end_s": T_END,
        "simulation.output_step_s": 1.0,
        "simulation.step_s": 0.01,
    }
    changes.update({f"orbit.{k}": v for k, v in orbit.items()})
    return R.with_changes(base, changes)


def columns(c, *names):
    return np.column_stack([c[n] for n in names])


def initial_rate_check(d: dict, c) -> np.ndarray:
    """ω(0) from the output against rate_rel + ω_o (second row of R(Λ0)), Λ0 from the angles."""
    w0 = columns(c, "wx_rad_s", "wy_rad_s", "wz_rad_s")[0]
    a = [math.radians(x) for x in d["initial"]["krylov_angles_deg"]]
    r0 = R.ry(a[1]) @ R.rx(a[0]) @ R.rz(a[2])
    want = np.array(d["initial"]["rate_rel_orbital_rad_s"]) + R.orbit_rate(d["orbit"]["altitude_m"]) * r0[1]
    assert np.abs(w0 - want).max() <= 1e-16 + 1e-15 * np.abs(want).max()
    return w0


CASES = [
    # inertia, rate relative to O [rad/s], initial Krylov angles [deg]
    ([4.0, 5.0, 6.0], [0.3, 0.1, 0.2], (0.0, 0.0, 0.0)),  # polhode about the minor axis, k² = 0.69
    ([4.0, 5.0, 6.0], [0.05, 0.1, 0.3], (10.0, 20.0, 30.0)),  # about the major axis, k² = 0.063
    ([6.0, 4.0, 5.0], [0.2, -0.25, 0.1], (-40.0, 100.0, -170.0)),  # permuted axes, k² = 0.96
]


@pytest.mark.parametrize("inertia,rate_rel,angles", CASES)
def test_asymmetric_body_matches_jacobi_elliptic_solution(paper_dict, inertia, rate_rel, angles):
    """ω(t) in body axes against the Jacobi-elliptic solution through ω(0):
    max_t |ω_sim − ω_ref| / |ω(0)| ≤ 1e-9 over 1000 s (5–15 periods of the polhode; measured
    1.4e-13, 1.7e-13, 6.6e-13).
    Also |K_N(t) − K_N(0)| ≤ 1e-12 |K_N| (total angular momentum fixed in N)."""
    d = rigid_scenario(paper_dict, inertia, rate_rel, angles)
    summary, c = R.simulate(d)
    assert summary["status"] == "ok"
    assert c["t_s"][-1] == T_END
    w0 = initial_rate_check(d, c)
    ref = R.JacobiTop(inertia, w0)
    assert T_END / ref.period > 5  # several polhode periods
    w = columns(c, "wx_rad_s", "wy_rad_s", "wz_rad_s")
    err = np.abs(w - ref.omega(c["t_s"])).max() / np.linalg.norm(w0)
    assert err <= 1e-9, err
    kn = columns(c, "KNx_kgm2_s", "KNy_kgm2_s", "KNz_kgm2_s")
    assert np.abs(kn - kn[0]).max() <= 1e-12 * np.linalg.norm(kn[0])
    # K_N(0) is R_NB(0) J ω(0), built here from the orbit and the attitude
    o = d["orbit"]
    q0 = columns(c, "q0", "q1", "q2", "q3")[0]
    c_no = R.dcm_no(0.0, o["altitude_m"], math.radians(o["inclination_deg"]), math.radians(o["raan_deg"]),
                    math.radians(o["arg_latitude_deg"]))
    h_n = c_no @ R.dcm_from_quat(q0) @ (np.diag(inertia) @ w0)
    assert np.abs(kn[0] - h_n).max() <= 1e-14 * np.linalg.norm(h_n)


def test_jacobi_reference_satisfies_euler_equations():
    """Self-check of the reference: the elliptic solution satisfies J ω̇ + ω × J ω = 0 (ω̇ by a
    central difference, h = 1e-4 s: O(h²) ≈ 1e-9) and keeps 2T and |H|² (1e-13)."""
    for inertia, w0, _ in CASES:
        J = np.array(inertia)
        ref = R.JacobiTop(J, w0)
        t = np.linspace(0.0, 300.0, 61)
        h = 1e-4
        w = ref.omega(t)
        wd = (ref.omega(t + h) - ref.omega(t - h)) / (2 * h)
        resid = J * wd + np.cross(w, J * w)
        assert np.abs(resid).max() <= 1e-8 * np.abs(J * wd).max()
        assert np.allclose(w[0], w0, rtol=0, atol=1e-15)
        assert np.allclose((J * w * w).sum(axis=1), ref.E2, rtol=1e-13, atol=0)
        assert np.allclose(((J * w) ** 2).sum(axis=1), ref.H2, rtol=1e-13, atol=0)


def test_axisymmetric_body_rate_and_attitude_match_closed_form(paper_dict):
    """J = diag(5, 5, 8), a tilted initial attitude and an orbit with Ω = 30°, u0 = 45°.
    ω against ω_z = const, ω_x + iω_y = (ω_x0 + iω_y0) e^{iλt}: ≤ 1e-9 of |ω(0)| (measured 4e-14).
    K_N columns constant: ≤ 1e-12 of |K_N| (measured 1e-14). Attitude: R_NB = C_NO(t) R(Λ(t)) from
    the output against Rot(ĥ, |H| t/J_t) R_NB(0) Rz(−λt): max entry difference ≤ 1e-9 (measured
    3.3e-13 over 1000 s, about 22 body-spin and 5 precession turns)."""
    jt, jz = 5.0, 8.0
    d = rigid_scenario(paper_dict, [jt, jt, jz], [0.05, -0.03, 0.2], (10.0, -35.0, 60.0),
                       raan_deg=30.0, arg_latitude_deg=45.0)
    summary, c = R.simulate(d)
    assert summary["status"] == "ok"
    t = c["t_s"]
    w0 = initial_rate_check(d, c)
    w = columns(c, "wx_rad_s", "wy_rad_s", "wz_rad_s")
    assert np.abs(w - R.axisymmetric_omega(jt, jz, w0, t)).max() <= 1e-9 * np.linalg.norm(w0)
    kn = columns(c, "KNx_kgm2_s", "KNy_kgm2_s", "KNz_kgm2_s")
    assert np.abs(kn - kn[0]).max() <= 1e-12 * np.linalg.norm(kn[0])

    o = d["orbit"]
    orbit = (o["altitude_m"], math.radians(o["inclination_deg"]), math.radians(o["raan_deg"]),
             math.radians(o["arg_latitude_deg"]))
    q = columns(c, "q0", "q1", "q2", "q3")
    r_nb0 = R.dcm_no(0.0, *orbit) @ R.dcm_from_quat(q[0])
    h_n = r_nb0 @ (np.diag([jt, jt, jz]) @ w0)
    h = np.linalg.norm(h_n)
    assert np.abs(kn[0] - h_n).max() <= 1e-14 * h
    lam = (jz - jt) / jt * w0[2]
    assert (h / jt) * T_END / (2 * math.pi) > 4 and abs(lam) * T_END / (2 * math.pi) > 4
    worst = 0.0
    for k in range(len(t)):
        r_ref = R.rot_axis(h_n / h, h / jt * t[k]) @ r_nb0 @ R.rz(-lam * t[k])
        r_sim = R.dcm_no(t[k], *orbit) @ R.dcm_from_quat(q[k] / np.linalg.norm(q[k]))
        worst = max(worst, float(np.abs(r_ref - r_sim).max()))
    assert worst <= 1e-9, worst
