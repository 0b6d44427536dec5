"""Plain NumPy/SciPy baseline of the deploydyn ring-antenna model (what a user would write alone).

Written from docs/model.md (the ring deployer, the deployment law, the equations of motion), independently of the Rust core (nothing here calls
deploydyn): closed-form tape mass properties with hand-derived time derivatives, the corrected
Euler equations about the system centre of mass, quaternion kinematics relative to the orbital
frame with the norm correction, integrated with ``scipy.integrate.solve_ivp(method="DOP853")``.

Modelling choices, the same as the core's (so the two can be compared to the integrator
tolerance): the velocity of the centre of mass is d/dt of the closed-form first moment
``m_dl D + m_kl O'``, and, consistently, K_r about C1 includes the moment of the wound spiral's
steady momentum ``-mu*sdot*r_L x`` (it turns with its outer end held at A):
``D x (-mu sdot r_L x) = mu sdot r_L (0, -a_z, a_y)`` (docs/model.md, difference 13; the paper's
eq. 23 omits it, ``spiral_momentum=False`` gives that variant); the integration is split at the deployment law's breakpoints (t0 + tau,
t0 + T - tau, t0 + T), where the core's DOP853 also stops; the maximum step is
``simulation.max_step_s`` and the first step ``simulation.step_s``; the solution is sampled on
the same output grid (every ``output_step_s``).

    python benchmarks/baseline_scipy.py            # paper scenario, rtol 1e-12, prints JSON
    python benchmarks/baseline_scipy.py --check    # derivative self-check by finite differences
"""

from __future__ import annotations

import argparse
import json
import math
import time
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

MU_EARTH = 3.986004418e14
R_EARTH = 6378137.0
TAU = 2.0 * math.pi

#: The paper's numerical example (docs/model.md, "The paper's numerical example").
PAPER: dict[str, Any] = {
    "spacecraft": {"mass_kg": 55.0, "inertia_kgm2": [4.0, 4.0, 6.0]},
    "antenna": {
        "tape_linear_density_kg_m": 0.148,
        "tape_thickness_m": 0.002,
        "tape_width_m": 0.05,
        "ring_radius_m": 15.0,
        "drum_core_radius_m": 0.2,
        "drum_inertia_kgm2": 0.01,
        "drum_center_m": [1.0, 0.2, 0.2],
    },
    "deployment": {"start_s": 0.0, "duration_s": 300.0, "ramp_s": 50.0, "ramp_shape": "septic"},
    "orbit": {"altitude_m": 600e3, "inclination_deg": math.degrees(1.0), "raan_deg": 0.0, "arg_latitude_deg": 0.0},
    "initial": {"krylov_angles_deg": [0.0, 0.0, 0.0], "rate_rel_orbital_rad_s": [0.0, 0.0, 0.0]},
    "simulation": {
        "t_end_s": 300.0,
        "step_s": 0.001,
        "output_step_s": 0.1,
        "norm_gain_per_s": 1.0,
        "max_step_s": 10.0,
    },
}


# ---- helpers --------------------------------------------------------------------------------
def spiral_F(kappa: float, phi: float) -> float:
    """Arc length of the spiral rho = kappa*phi from phi = 0 (eq. 8)."""
    return 0.5 * kappa * (phi * math.sqrt(1.0 + phi * phi) + math.asinh(phi))


def ramp(shape: str, u: float) -> tuple[float, float, float]:
    """(G, g, g') of the ramp shape at u in [0, 1]."""
    if shape == "septic":
        G = 7 * u**5 - 14 * u**6 + 10 * u**7 - 2.5 * u**8
        g = 35 * u**4 - 84 * u**5 + 70 * u**6 - 20 * u**7
        gp = 140 * u**3 * (1 - u) ** 3
    elif shape == "cycloidal":
        G = u * u / 2 - (1 - math.cos(TAU * u)) / (TAU * TAU)
        g = u - math.sin(TAU * u) / TAU
        gp = 1 - math.cos(TAU * u)
    else:
        raise ValueError(shape)
    return G, g, gp


def quat_mul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product, scalar first."""
    p0, pv = p[0], p[1:]
    q0, qv = q[0], q[1:]
    return np.concatenate(([p0 * q0 - pv @ qv], p0 * qv + q0 * pv + np.cross(pv, qv)))


def dcm(q: np.ndarray) -> np.ndarray:
    """R(Lambda): v_O = R v_B (docs/model.md, "Attitude in closed form")."""
    l0, l1, l2, l3 = q
    return np.array(
        [
            [1 - 2 * (l2 * l2 + l3 * l3), 2 * (l1 * l2 - l0 * l3), 2 * (l1 * l3 + l0 * l2)],
            [2 * (l1 * l2 + l0 * l3), 1 - 2 * (l1 * l1 + l3 * l3), 2 * (l2 * l3 - l0 * l1)],
            [2 * (l1 * l3 - l0 * l2), 2 * (l2 * l3 + l0 * l1), 1 - 2 * (l1 * l1 + l2 * l2)],
        ]
    )


def krylov_to_quat(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Lambda = M o N o P (pitch about y, then roll about x, then yaw about z)."""
    m = np.array([math.cos(pitch / 2), 0, math.sin(pitch / 2), 0])
    n = np.array([math.cos(roll / 2), math.sin(roll / 2), 0, 0])
    p = np.array([math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)])
    return quat_mul(quat_mul(m, n), p)


def quat_angle(q: np.ndarray, q_ref: np.ndarray) -> float:
    """Rotation angle of q_ref* o q (sign-invariant, stable for small angles) [rad]."""
    q = np.asarray(q, float) / np.linalg.norm(q)
    r = np.asarray(q_ref, float) / np.linalg.norm(q_ref)
    d = quat_mul(np.array([r[0], -r[1], -r[2], -r[3]]), q)
    return 2.0 * math.atan2(float(np.linalg.norm(d[1:])), abs(float(d[0])))


# ---- the model ------------------------------------------------------------------------------
class RingModel:
    """Mass properties and equations of motion of the paper's ring-antenna spacecraft."""

    def __init__(self, sc: dict[str, Any], spiral_momentum: bool = True):
        self.spiral_momentum = spiral_momentum
        a = sc["antenna"]
        d = sc["deployment"]
        o = sc["orbit"]
        s = sc["simulation"]
        self.m_c = float(sc["spacecraft"]["mass_kg"])
        J = np.asarray(sc["spacecraft"]["inertia_kgm2"], float)
        self.J = np.diag(J) if J.ndim == 1 else J
        self.mu = a["tape_linear_density_kg_m"]
        self.delta = a["tape_thickness_m"]
        self.b = a["tape_width_m"]
        self.Rk = a["ring_radius_m"]
        self.r0 = a["drum_core_radius_m"]
        self.Jd = a["drum_inertia_kgm2"]
        self.ax, self.ay, self.az = map(float, a["drum_center_m"])
        self.kappa = self.delta / TAU
        self.L = TAU * self.Rk
        self.phi_b = self.r0 / self.kappa
        fb = spiral_F(self.kappa, self.phi_b)
        self.phi_a = brentq(
            lambda p: spiral_F(self.kappa, p) - fb - self.L,
            self.phi_b,
            self.phi_b + self.L / self.kappa,
            xtol=1e-13,
            rtol=4 * np.finfo(float).eps,
        )
        self.F_a = spiral_F(self.kappa, self.phi_a)
        self.Psi = self.phi_a - self.phi_b - TAU
        self.t0, self.T, self.tau = d["start_s"], d["duration_s"], d["ramp_s"]
        self.shape = d.get("ramp_shape", "septic")
        self.V = self.Psi / (self.T - self.tau)
        self.m_tape = self.mu * self.L
        self.M = self.m_c + self.m_tape
        r = R_EARTH + o["altitude_m"]
        self.w_o = math.sqrt(MU_EARTH / r**3)
        self.raan = math.radians(o["raan_deg"])
        self.inc = math.radians(o["inclination_deg"])
        self.u0 = math.radians(o["arg_latitude_deg"])
        self.k = s.get("norm_gain_per_s", 1.0)

    # drum-angle law -> (psi, psi', psi'')
    def psi(self, t: float) -> tuple[float, float, float]:
        dt = t - self.t0
        V, tau, T = self.V, self.tau, self.T
        if dt <= 0:
            return 0.0, 0.0, 0.0
        if dt >= T:
            return self.Psi, 0.0, 0.0
        if dt < tau:
            G, g, gp = ramp(self.shape, dt / tau)
            return V * tau * G, V * g, V / tau * gp
        if dt <= T - tau:
            return V * tau / 2 + V * (dt - tau), V, 0.0
        G, g, gp = ramp(self.shape, (T - dt) / tau)
        return self.Psi - V * tau * G, V * g, -V / tau * gp

    def props(self, t: float) -> dict[str, Any]:
        """Theta^C, dTheta^C/dt, K_r^C, dK_r^C/dt about the system centre of mass, B axes."""
        kap, mu = self.kappa, self.mu
        ax, ay, az, r0, b, de = self.ax, self.ay, self.az, self.r0, self.b, self.delta
        p, pd, pdd = self.psi(t)
        phe = self.phi_a - TAU - p
        sq = math.sqrt(1 + phe * phe)
        s = self.F_a - spiral_F(kap, phe)
        sd = kap * sq * pd
        sdd = kap * (sq * pdd - phe * pd * pd / sq)
        rk, rkd, rkdd = s / TAU, sd / TAU, sdd / TAU
        rl, rld, rldd = kap * phe, -kap * pd, -kap * pdd
        mk, mkd, mkdd = mu * s, mu * sd, mu * sdd
        md, mdd, mddd = self.m_tape - mk, -mkd, -mkdd
        axr, axrd, axrdd = ax - rl + rk, rkd - rld, rkdd - rldd
        # per-unit-mass moments and their rates
        cyl_t, cyl_t_d = (3 * rl**2 + 3 * r0**2 + b**2) / 12, rl * rld / 2
        cyl_a, cyl_a_d = (rl**2 + r0**2) / 2, rl * rld
        ring_t, ring_t_d = (6 * rk**2 + 1.5 * de**2 + b**2) / 12, rk * rkd
        ring_a, ring_a_d = rk**2 + de**2 / 4, 2 * rk * rkd
        a2 = ay * ay + az * az
        Ixx = md * (cyl_t + a2) + mk * (ring_t + a2)
        Ixx_d = mdd * (cyl_t + a2) + md * cyl_t_d + mkd * (ring_t + a2) + mk * ring_t_d
        Iyy = md * (cyl_a + ax * ax + az * az) + mk * (ring_a + axr**2 + az * az)
        Iyy_d = (
            mdd * (cyl_a + ax * ax + az * az)
            + md * cyl_a_d
            + mkd * (ring_a + axr**2 + az * az)
            + mk * (ring_a_d + 2 * axr * axrd)
        )
        Izz = md * (cyl_t + ax * ax + ay * ay) + mk * (ring_t + axr**2 + ay * ay)
        Izz_d = (
            mdd * (cyl_t + ax * ax + ay * ay)
            + md * cyl_t_d
            + mkd * (ring_t + axr**2 + ay * ay)
            + mk * (ring_t_d + 2 * axr * axrd)
        )
        Ixy = -(md * ax * ay + mk * axr * ay)
        Ixy_d = -(mdd * ax * ay + (mkd * axr + mk * axrd) * ay)
        Ixz = -(md * ax * az + mk * axr * az)
        Ixz_d = -(mdd * ax * az + (mkd * axr + mk * axrd) * az)
        Iyz = -self.m_tape * ay * az
        th_c1 = self.J + np.array([[Ixx, Ixy, Ixz], [Ixy, Iyy, Iyz], [Ixz, Iyz, Izz]])
        th_c1_d = np.array([[Ixx_d, Ixy_d, Ixz_d], [Ixy_d, Iyy_d, 0.0], [Ixz_d, 0.0, Izz_d]])
        # first moment m_dl D + m_kl O' and its derivatives
        S = np.array([md * ax + mk * axr, self.m_tape * ay, self.m_tape * az])
        Sd = np.array([mdd * ax + mkd * axr + mk * axrd, 0.0, 0.0])
        Sdd = np.array([mddd * ax + mkdd * axr + 2 * mkd * axrd + mk * axrdd, 0.0, 0.0])
        # relative angular momentum about C1 (eq. 23, corrected)
        A = self.Jd + md * cyl_a
        A_d = mdd * cyl_a + md * cyl_a_d
        Bj = 2 * az + math.pi * rk
        ky_ring = Bj * rkd - az * rld
        ky_ring_d = math.pi * rkd * rkd + Bj * rkdd - az * rldd
        flow, flow_d = 2 * rkd - rld, 2 * rkdd - rldd
        K1 = np.array([0.0, A * pd + mk * ky_ring, -ay * mk * flow])
        K1_d = np.array([0.0, A_d * pd + A * pdd + mkd * ky_ring + mk * ky_ring_d, -ay * (mkd * flow + mk * flow_d)])
        if self.spiral_momentum:
            # moment about C1 of the wound spiral's momentum -mu*sdot*r_L along x, applied at D
            sp, sp_d = mkd * rl, mkdd * rl + mkd * rld
            K1 += np.array([0.0, -az * sp, ay * sp])
            K1_d += np.array([0.0, -az * sp_d, ay * sp_d])
        # about the system centre of mass C
        M = self.M
        r, v, a = S / M, Sd / M, Sdd / M
        E = np.eye(3)
        theta = th_c1 - M * ((r @ r) * E - np.outer(r, r))
        theta_d = th_c1_d - M * (2 * (r @ v) * E - np.outer(v, r) - np.outer(r, v))
        kr = K1 - M * np.cross(r, v)
        kr_d = K1_d - M * np.cross(r, a)
        return {"theta": theta, "theta_d": theta_d, "kr": kr, "kr_d": kr_d, "psi": p, "s": s, "rk": rk}

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        q, w = y[:4], y[4:]
        P = self.props(t)
        h = P["theta"] @ w + P["kr"]
        wd = np.linalg.solve(P["theta"], -P["theta_d"] @ w - np.cross(w, h) - P["kr_d"])
        w_ob = self.w_o * dcm(q)[1]  # orbital rate in B: omega_o * (second row of R)
        wr = w - w_ob
        qd = 0.5 * (quat_mul(q, np.concatenate(([0.0], wr))) + self.k * q * (1.0 - q @ q))
        return np.concatenate((qd, wd))

    def dcm_no(self, t: float) -> np.ndarray:
        """O -> N matrix (columns v, h, r)."""
        so, co = math.sin(self.raan), math.cos(self.raan)
        si, ci = math.sin(self.inc), math.cos(self.inc)
        u = self.u0 + self.w_o * t
        su, cu = math.sin(u), math.cos(u)
        rr = np.array([co * cu - so * su * ci, so * cu + co * su * ci, su * si])
        hh = np.array([so * si, -co * si, ci])
        return np.column_stack((np.cross(hh, rr), hh, rr))

    def kn(self, t: float, y: np.ndarray) -> np.ndarray:
        """Total angular momentum about C in N components."""
        P = self.props(t)
        q = y[:4] / np.linalg.norm(y[:4])
        return self.dcm_no(t) @ (dcm(q) @ (P["theta"] @ y[4:] + P["kr"]))

    def y0(self, sc: dict[str, Any]) -> np.ndarray:
        ang = [math.radians(x) for x in sc["initial"]["krylov_angles_deg"]]
        q = krylov_to_quat(*ang)
        q /= np.linalg.norm(q)
        w = np.asarray(sc["initial"]["rate_rel_orbital_rad_s"], float) + self.w_o * dcm(q)[1]
        return np.concatenate((q, w))

    def breakpoints(self) -> list[float]:
        return [self.t0, self.t0 + self.tau, self.t0 + self.T - self.tau, self.t0 + self.T]


def simulate(
    sc: dict[str, Any] | None = None, rtol: float = 1e-12, atol: float = 1e-14, spiral_momentum: bool = True
) -> dict[str, Any]:
    """Integrate the scenario with solve_ivp DOP853; returns wall time, nfev, final state, max dKN."""
    sc = sc or PAPER
    t_start = time.perf_counter()
    model = RingModel(sc, spiral_momentum)
    s = sc["simulation"]
    t_end, dt_out = s["t_end_s"], s["output_step_s"]
    n = int(math.ceil(t_end / dt_out * (1 - 1e-9))) + 1
    t_out = np.minimum(np.arange(n) * dt_out, t_end)
    t_out[-1] = t_end
    cuts = [0.0] + [b for b in model.breakpoints() if 0.0 < b < t_end] + [t_end]
    y = model.y0(sc)
    ts, ys, nfev = [np.array([0.0])], [y[:, None]], 0
    t_int = time.perf_counter()
    for ta, tb in zip(cuts[:-1], cuts[1:]):
        sel = t_out[(t_out > ta) & (t_out <= tb)]
        sol = solve_ivp(
            model.rhs,
            (ta, tb),
            y,
            method="DOP853",
            rtol=rtol,
            atol=atol,
            t_eval=sel,
            first_step=min(s["step_s"], tb - ta),
            max_step=s.get("max_step_s", 10.0),
        )
        if not sol.success:
            raise RuntimeError(sol.message)
        nfev += sol.nfev
        y = sol.y[:, -1]
        ts.append(sol.t)
        ys.append(sol.y)
    wall_int = time.perf_counter() - t_int
    t_all = np.concatenate(ts)
    y_all = np.concatenate(ys, axis=1)
    kn = np.array([model.kn(t, y_all[:, i]) for i, t in enumerate(t_all)])
    dkn = np.linalg.norm(kn - kn[0], axis=1)
    return {
        "wall_s": wall_int,
        "wall_total_s": time.perf_counter() - t_start,
        "nfev": int(nfev),
        "n_rows": int(t_all.size),
        "final_t_s": float(t_all[-1]),
        "final_q": [float(x) for x in y_all[:4, -1]],
        "final_omega_rad_s": [float(x) for x in y_all[4:, -1]],
        "max_dKN_kgm2_s": float(dkn.max()),
    }


def check_derivatives(sc: dict[str, Any] | None = None) -> float:
    """Largest relative mismatch between the hand-written rates and central differences."""
    m = RingModel(sc or PAPER)
    worst = 0.0
    h = 1e-4
    for t in np.linspace(3.7, 296.3, 23):
        if any(abs(t - b) < 10 * h for b in m.breakpoints()):
            continue
        p, a, c = m.props(t), m.props(t + h), m.props(t - h)
        for key, dkey in (("theta", "theta_d"), ("kr", "kr_d")):
            fd = (a[key] - c[key]) / (2 * h)
            scale = max(np.abs(p[dkey]).max(), 1e-3)
            worst = max(worst, float(np.abs(fd - p[dkey]).max() / scale))
    return worst


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rtol", type=float, default=1e-12)
    ap.add_argument("--atol", type=float, default=1e-14)
    ap.add_argument("--scenario-json", help="a resolved deploydyn scenario as JSON (default: the paper's)")
    ap.add_argument("--check", action="store_true", help="finite-difference check of the rates")
    ap.add_argument("--no-spiral-momentum", action="store_true", help="K_r exactly as the paper's eq. 23 (docs/model.md, difference 13)")
    args = ap.parse_args()
    sc = json.loads(open(args.scenario_json).read()) if args.scenario_json else PAPER
    if args.check:
        print(json.dumps({"max_rel_derivative_mismatch": check_derivatives(sc)}))
        return
    print(json.dumps(simulate(sc, args.rtol, args.atol, not args.no_spiral_momentum), indent=1))


if __name__ == "__main__":
    main()
