"""Print the measured errors quoted in docs/validation.md.

    .venv/bin/python -m tests.validation.measure

(not collected by pytest; the assertions live in the test_*.py files next to it).
"""

from __future__ import annotations

import math

import numpy as np

import deploydyn._core as core

from . import refmodel as R
from . import test_convergence_order as conv
from . import test_derivatives as der
from . import test_krylov as kry
from . import test_rigid_body_reference as rig
from . import test_tape_quadrature as tq


def line(name: str, value) -> None:
    print(f"  {name:<58s} {value}")


def tape_quadrature(paper: dict) -> None:
    print("test_tape_quadrature")
    tape = R.Tape.from_scenario(paper)
    js = R.spec_json(paper)
    J = np.diag([4.0, 4.0, 6.0])
    worst = dict(jet=0.0, mass=0.0, S=0.0, S_abs=0.0, I=0.0, K_abs=0.0, K_rel=0.0, K_expl=0.0, ring=0.0,
                 th=0.0, kc_rel=0.0, kc_abs=0.0, vc=0.0, rc=0.0, kc_rel_t=0.0)
    for t in tq.TIMES:
        mp, st = core.mass_props(js, t), tape.state(t)
        q = R.system_by_quadrature(tape, t, 55.0, J)
        for k in ("psi", "s", "rk", "rL"):
            worst["jet"] = max(worst["jet"], max(abs(a - b) / (1 + abs(b)) for a, b in zip(mp[k], st[k])))
        tp, sy = mp["tape"], mp["system"]
        worst["mass"] = max(worst["mass"], abs(q["tape"].mass - tp["mass_kg"]) / tp["mass_kg"])
        worst["S"] = max(worst["S"], tq.rel_max(q["tape"].first_moment, tp["first_moment_kgm"]))
        worst["S_abs"] = max(worst["S_abs"], float(np.abs(q["tape"].first_moment - tp["first_moment_kgm"]).max()))
        worst["I"] = max(worst["I"], tq.rel_max(q["tape"].inertia(), tp["inertia_kgm2"]))
        th = np.asarray(sy["theta_kgm2"])
        worst["th"] = max(worst["th"], float(np.linalg.norm(q["theta_c"] - th) / np.linalg.norm(th)))
        worst["vc"] = max(worst["vc"], float(np.linalg.norm(q["v_c"] - np.asarray(sy["v_c_m_s"]))))
        worst["rc"] = max(worst["rc"], float(np.linalg.norm(q["r_c"] - np.asarray(sy["r_c_m"]))))
        musr = tape.mu * st["s"][1] * st["rL"][0]
        if musr > 0:
            d = q["ring"].momentum - np.asarray(tp["first_moment_dot_kgm_s"])
            worst["ring"] = max(worst["ring"], abs(d[0] - musr) / musr)
        k_cf = np.asarray(tp["h_rel_kgm2_s"])
        k_q = q["tape"].h_rel() + q["spin"]
        if np.linalg.norm(k_cf) > 0:
            worst["K_abs"] = max(worst["K_abs"], float(np.linalg.norm(k_q - k_cf)))
            worst["K_rel"] = max(worst["K_rel"], float(np.linalg.norm(k_q - k_cf) / np.linalg.norm(k_cf)))
            expl = k_q - np.cross(tape.D, q["spiral"].momentum)
            worst["K_expl"] = max(worst["K_expl"], float(np.linalg.norm(expl - k_cf) / np.linalg.norm(k_cf)))
            kc = np.asarray(sy["kr_kgm2_s"])
            r = float(np.linalg.norm(q["kr_c"] - kc) / np.linalg.norm(kc))
            if r > worst["kc_rel"]:
                worst["kc_rel"], worst["kc_rel_t"] = r, t
            worst["kc_abs"] = max(worst["kc_abs"], float(np.linalg.norm(q["kr_c"] - kc)))
    line("jets psi/s/rk/rL vs own law, max |d|/(1+|x|)", f"{worst['jet']:.1e}")
    line("tape mass, relative", f"{worst['mass']:.1e}")
    line("tape first moment, rel to max entry / abs [kg m]", f"{worst['S']:.2e} / {worst['S_abs']:.2e}")
    line("tape inertia about C1, rel to max entry", f"{worst['I']:.2e}")
    line("tape K_r^C1 abs [kg m2/s] / rel to |K_r|", f"{worst['K_abs']:.2e} / {worst['K_rel']:.2e}")
    line("tape K_r^C1 after removing D x P_sp, rel", f"{worst['K_expl']:.2e}")
    line("ring momentum - dS/dt vs mu sdot rL, rel", f"{worst['ring']:.1e}")
    line("system Theta^C, rel (norm)", f"{worst['th']:.2e}")
    line("system K_r^C rel (norm) / at t / abs", f"{worst['kc_rel']:.2e} / {worst['kc_rel_t']} s / {worst['kc_abs']:.2e}")
    line("system r_C abs [m], v_C abs [m/s]", f"{worst['rc']:.2e}, {worst['vc']:.2e}")
    # D on the x axis
    d0 = R.with_changes(paper, {"antenna.drum_center_m": [1.0, 0.0, 0.0]})
    js0, tape0 = R.spec_json(d0), R.Tape.from_scenario(d0)
    w = 0.0
    for t in tq.TIMES[1:-1]:
        mp = core.mass_props(js0, t)
        sp, rg = R.spiral_points(tape0, t), R.ring_points(tape0, t)
        spin = np.array([0.0, tape0.Jd * tape0.state(t)["psi"][1], 0.0])
        k_q = sp.h_rel() + rg.h_rel() + spin - np.cross(tape0.D, sp.momentum)
        k_cf = np.asarray(mp["tape"]["h_rel_kgm2_s"])
        w = max(w, float(np.linalg.norm(k_q - k_cf) / np.linalg.norm(k_cf)))
    line("D=(1,0,0): K_r^C1 - D x P_sp vs closed form, rel", f"{w:.2e}")
    for t0 in (100.0, 200.0):
        mean_dp, amp_dp, mean_dk, musr = tq._revolution_means(tape, js, t0)
        ax, ay, az = tape.D
        pred = musr * np.array([0.0, -az, ay])
        line(f"rev. mean from {t0:.0f} s: |mean dP|/(mu sdot rL), amp dP", f"{np.linalg.norm(mean_dp) / musr:.2e}, {amp_dp:.4f} kg m/s")
        line("   mean dK_r^C1 [kg m2/s]", np.array2string(mean_dk, precision=4))
        line("   predicted mu sdot rL (0,-a_z,a_y)", np.array2string(pred, precision=4))
        line("   |mean dK - predicted| / |predicted|", f"{np.linalg.norm(mean_dk - pred) / np.linalg.norm(pred):.2e}")


def derivatives(paper: dict) -> None:
    print("test_derivatives (h = %.3g s, %d times)" % (der.H, len(der.TIMES)))
    for shape in ("septic", "cycloidal"):
        js = R.spec_json(R.with_changes(paper, {"deployment.ramp_shape": shape}))
        worst = {}
        for t in der.TIMES:
            mp = {k: core.mass_props(js, t + k * der.H) for k in range(-4, 5)}
            for grp, f, df in der.PAIRS:
                num = der.central_difference({k: np.asarray(mp[k][grp][f]) for k in mp})
                ana = np.asarray(mp[0][grp][df])
                worst[df] = max(worst.get(df, 0.0), float(np.abs(num - ana).max() / np.abs(ana).max()))
            for o in (0, 1):
                num = der.central_difference({k: np.asarray(mp[k]["psi"][o]) for k in mp})
                ana = mp[0]["psi"][o + 1]
                key = f"psi d{o + 1}"
                val = abs(num - ana) / abs(ana) if ana != 0 else abs(num - ana)
                worst[key] = max(worst.get(key, 0.0), float(val))
        line(shape, ", ".join(f"{k} {v:.1e}" for k, v in worst.items()))


def rigid(paper: dict) -> None:
    print("test_rigid_body_reference")
    for inertia, rate, ang in rig.CASES:
        d = rig.rigid_scenario(paper, inertia, rate, ang)
        s, c = R.simulate(d)
        w = rig.columns(c, "wx_rad_s", "wy_rad_s", "wz_rad_s")
        ref = R.JacobiTop(inertia, w[0])
        err = np.abs(w - ref.omega(c["t_s"])).max() / np.linalg.norm(w[0])
        kn = rig.columns(c, "KNx_kgm2_s", "KNy_kgm2_s", "KNz_kgm2_s")
        line(f"J={inertia} k2={ref.m:.3f}: omega rel, KN rel, steps",
             f"{err:.1e}, {np.abs(kn - kn[0]).max() / np.linalg.norm(kn[0]):.1e}, {s['steps']}")
    jt, jz = 5.0, 8.0
    d = rig.rigid_scenario(paper, [jt, jt, jz], [0.05, -0.03, 0.2], (10.0, -35.0, 60.0), raan_deg=30.0,
                           arg_latitude_deg=45.0)
    s, c = R.simulate(d)
    t = c["t_s"]
    w = rig.columns(c, "wx_rad_s", "wy_rad_s", "wz_rad_s")
    kn = rig.columns(c, "KNx_kgm2_s", "KNy_kgm2_s", "KNz_kgm2_s")
    o = d["orbit"]
    orbit = (o["altitude_m"], math.radians(o["inclination_deg"]), math.radians(o["raan_deg"]),
             math.radians(o["arg_latitude_deg"]))
    q = rig.columns(c, "q0", "q1", "q2", "q3")
    r0 = R.dcm_no(0.0, *orbit) @ R.dcm_from_quat(q[0])
    h_n = r0 @ (np.diag([jt, jt, jz]) @ w[0])
    h = np.linalg.norm(h_n)
    lam = (jz - jt) / jt * w[0][2]
    att = max(float(np.abs(R.rot_axis(h_n / h, h / jt * tk) @ r0 @ R.rz(-lam * tk)
                           - R.dcm_no(tk, *orbit) @ R.dcm_from_quat(qk / np.linalg.norm(qk))).max())
              for tk, qk in zip(t, q))
    line("axisymmetric: omega rel, KN rel, attitude max entry",
         f"{np.abs(w - R.axisymmetric_omega(jt, jz, w[0], t)).max() / np.linalg.norm(w[0]):.1e}, "
         f"{np.abs(kn - kn[0]).max() / h:.1e}, {att:.1e}")


def convergence(paper: dict) -> None:
    print("test_convergence_order")
    for shape in ("septic", "cycloidal"):
        d = conv.smooth_case(paper, shape)
        _, ref = conv.final_state(conv.dop853(d, 1e-13, 1e-16))
        errs = []
        for h in (0.04, 0.02, 0.01, 0.005):
            _, y = conv.final_state(R.with_changes(d, {"simulation.method": "rk4", "simulation.step_s": h}))
            errs.append(float(np.abs(y - ref).max()))
        orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
        line(f"{shape}: RK4 errors", ", ".join(f"{e:.2e}" for e in errs) + "; orders " +
             ", ".join(f"{o:.3f}" for o in orders))
        tols, e2, n2 = [1e-7, 1e-9, 1e-11], [], []
        for tol in tols:
            s, y = conv.final_state(conv.dop853(d, tol, 1e-3 * tol))
            e2.append(float(np.abs(y - ref).max()))
            n2.append(s["steps"])
        lt = np.log(tols)
        line(f"{shape}: DOP853 errors / steps", ", ".join(f"{e:.2e}" for e in e2) + f" / {n2}; slopes "
             f"{np.polyfit(lt, np.log(e2), 1)[0]:.3f}, {np.polyfit(lt, np.log(n2), 1)[0]:.3f}")


def krylov() -> None:
    print("test_krylov")
    m1 = m2 = m3 = rt = rtc = 0.0
    for roll, pitch, yaw in kry.random_angles(kry.N_RANDOM):
        ref = kry.product_mnp(roll, pitch, yaw)
        q = np.array(core.krylov_to_quat(roll, pitch, yaw))
        m1 = max(m1, float(np.abs(kry.closed_form_lambda(roll, pitch, yaw) - ref).max()))
        m2 = max(m2, float(np.abs(q - ref).max()))
        m3 = max(m3, float(np.abs(R.dcm_from_quat(q) - R.ry(pitch) @ R.rx(roll) @ R.rz(yaw)).max()))
        back = np.array(core.quat_to_krylov(list(q)))
        dd = np.abs((back - [roll, pitch, yaw] + math.pi) % (2 * math.pi) - math.pi).max()
        rt, rtc = max(rt, float(dd)), max(rtc, float(dd * math.cos(roll)))
    line("closed form vs MNP, core vs MNP, R vs RyRxRz", f"{m1:.1e}, {m2:.1e}, {m3:.1e}")
    line("round trip max |d|, max |d| cos(roll)", f"{rt:.1e}, {rtc:.1e}")


def paper_claims(paper: dict) -> None:
    print("test_paper_claims")
    s, c = R.simulate(paper)
    wo = R.orbit_rate(paper["orbit"]["altitude_m"])
    line("engine_wall_s, max dKN", f"{s['engine_wall_s']:.3f} s, {c['dKN_kgm2_s'].max():.2e}")
    turns = [c[k][-1] - c[k][0] for k in ("roll_deg", "pitch_deg", "yaw_deg")]
    line("turns roll/pitch/yaw [deg]", ", ".join(f"{x:.2f}" for x in turns))
    line("max excursion roll/yaw [deg]", f"{np.abs(c['roll_deg']).max():.2f}, {np.abs(c['yaw_deg']).max():.2f}")
    for k in ("Jxx_kgm2", "Jyy_kgm2", "Jzz_kgm2"):
        line(f"{k} initial -> final (x ratio)", f"{c[k][0]:.2f} -> {c[k][-1]:.1f} (x{c[k][-1] / c[k][0]:.1f})")
    line("wy(0) - omega_o", f"{c['wy_rad_s'][0] - wo:.1e}")
    line("final |w_i|, peaks", ", ".join(f"{abs(c[k][-1]):.2e}" for k in ("wx_rad_s", "wy_rad_s", "wz_rad_s")) +
         " / " + ", ".join(f"{np.abs(c[k]).max():.4f}" for k in ("wx_rad_s", "wy_rad_s", "wz_rad_s")))
    q = np.array([c[k][-1] for k in ("q0", "q1", "q2", "q3")])
    q /= np.linalg.norm(q)
    w = np.array([c[k][-1] for k in ("wx_rad_s", "wy_rad_s", "wz_rad_s")])
    line("final angle from O [deg], |w|/omega_o", f"{math.degrees(2 * math.acos(abs(q[0]))):.2f}, {np.linalg.norm(w) / wo:.4f}")
    kr = np.linalg.norm(np.column_stack([c["Krx_kgm2_s"], c["Kry_kgm2_s"], c["Krz_kgm2_s"]]), axis=1)
    line("peak |K_r| [kg m2/s] at t", f"{kr.max():.3f} at {c['t_s'][kr.argmax()]:.1f} s")


def main() -> None:
    paper = R.paper_dict()
    tape_quadrature(paper)
    derivatives(paper)
    rigid(paper)
    convergence(paper)
    krylov()
    paper_claims(paper)


if __name__ == "__main__":
    main()
