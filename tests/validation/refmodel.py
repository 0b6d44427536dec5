"""Independent reference models for the validation tests.

Nothing here calls the core except `paper_dict`/`spec_json` (scenario plumbing). Every physical
quantity is recomputed from the scenario numbers and the conventions of docs/model.md:

* the drum law psi(t) (three phases, septic or cycloidal ramps) and the spiral geometry
  (phi_B, phi_A by a bracketing root finder, phi_e, s, r_k, r_L and their rates);
* the tape discretised into material points (wound part on the real Archimedean spiral turning
  with the drum, ring part with its material velocity field), each centreline point spread over
  the tape cross-section (thickness radially, width along y) with Gauss points;
* the torque-free rigid body in Jacobi elliptic functions and the axisymmetric closed form;
* quaternion / rotation-matrix helpers written from the formulas, not from the core.
"""

from __future__ import annotations

import copy
import json
import math
from dataclasses import dataclass

import numpy as np
from scipy import optimize, special

import deploydyn._core as core  # scenario plumbing only (paper_dict, simulate)

TAU = 2.0 * math.pi
MU_EARTH = 3.986004418e14
R_EARTH = 6378137.0


# ---------------------------------------------------------------------------------------------
# scenario plumbing
# ---------------------------------------------------------------------------------------------
def paper_dict() -> dict:
    """The built-in paper scenario as a plain dict (fresh copy)."""
    return json.loads(core.paper_scenario_json())


def with_changes(d: dict, changes: dict) -> dict:
    """Copy of scenario dict `d` with dotted-path keys replaced (value None deletes the key)."""
    out = copy.deepcopy(d)
    for path, value in changes.items():
        keys = path.split(".")
        node = out
        for k in keys[:-1]:
            node = node[k]
        if value is None:
            node.pop(keys[-1], None)
        else:
            node[keys[-1]] = value
    return out


def spec_json(d: dict) -> str:
    return json.dumps(d)


def simulate(d: dict) -> tuple[dict, dict[str, np.ndarray]]:
    """Run a scenario dict through the core; returns (summary, {column: array})."""
    out = core.simulate(spec_json(d))
    data = np.asarray(out["data"])
    cols = {name: data[:, i] for i, name in enumerate(out["columns"])}
    return out["summary"], cols


def orbit_rate(altitude_m: float) -> float:
    r = R_EARTH + altitude_m
    return math.sqrt(MU_EARTH / r**3)


# ---------------------------------------------------------------------------------------------
# rotations and quaternions (scalar first, Hamilton product), from docs/model.md "Attitude in closed form"
# ---------------------------------------------------------------------------------------------
def qmul(p, q) -> np.ndarray:
    p0, p1, p2, p3 = p
    q0, q1, q2, q3 = q
    # (p0 + p) (q0 + q) = p0 q0 - p.q + p0 q + q0 p + p x q
    pv, qv = np.array([p1, p2, p3]), np.array([q1, q2, q3])
    s = p0 * q0 - pv @ qv
    v = p0 * qv + q0 * pv + np.cross(pv, qv)
    return np.array([s, *v])


def rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def rot_axis(axis, angle: float) -> np.ndarray:
    """Rodrigues: active rotation by `angle` about unit `axis`."""
    k = np.asarray(axis, dtype=float)
    k = k / np.linalg.norm(k)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * kx + (1 - math.cos(angle)) * kx @ kx


def dcm_from_quat(q) -> np.ndarray:
    """R(Λ) of docs/model.md ("Attitude in closed form"): v_O = R v_B when Λ takes O into B."""
    l0, l1, l2, l3 = q
    return np.array(
        [
            [1 - 2 * (l2 * l2 + l3 * l3), 2 * (l1 * l2 - l0 * l3), 2 * (l1 * l3 + l0 * l2)],
            [2 * (l1 * l2 + l0 * l3), 1 - 2 * (l1 * l1 + l3 * l3), 2 * (l2 * l3 - l0 * l1)],
            [2 * (l1 * l3 - l0 * l2), 2 * (l2 * l3 + l0 * l1), 1 - 2 * (l1 * l1 + l2 * l2)],
        ]
    )


def dcm_no(t: float, altitude_m: float, inc: float, raan: float, u0: float) -> np.ndarray:
    """O→N matrix, columns (v̂, ĥ, r̂) (docs/model.md "Conventions", the orbit row)."""
    u = u0 + orbit_rate(altitude_m) * t
    co, so = math.cos(raan), math.sin(raan)
    ci, si = math.cos(inc), math.sin(inc)
    cu, su = math.cos(u), math.sin(u)
    r = np.array([co * cu - so * su * ci, so * cu + co * su * ci, su * si])
    h = np.array([so * si, -co * si, ci])
    v = np.cross(h, r)
    return np.column_stack([v, h, r])


# ---------------------------------------------------------------------------------------------
# drum law and spiral geometry
# ---------------------------------------------------------------------------------------------
def ramp(shape: str, u: float) -> tuple[float, float, float]:
    """(G, g, g') of the ramp shape, G = ∫0^u g."""
    if shape == "septic":
        G = 7 * u**5 - 14 * u**6 + 10 * u**7 - 2.5 * u**8
        g = 35 * u**4 - 84 * u**5 + 70 * u**6 - 20 * u**7
        gp = 140 * u**3 * (1 - u) ** 3
        return G, g, gp
    if shape == "cycloidal":
        G = u * u / 2 - (1 - math.cos(TAU * u)) / (TAU * TAU)
        g = u - math.sin(TAU * u) / TAU
        gp = 1 - math.cos(TAU * u)
        return G, g, gp
    raise ValueError(shape)


def arc_length(kappa: float, phi: float) -> float:
    """F(φ) = (κ/2)(φ√(1+φ²) + asinh φ)."""
    return 0.5 * kappa * (phi * math.sqrt(1 + phi * phi) + math.asinh(phi))


@dataclass
class Tape:
    """Geometry and law of the ring antenna, recomputed from the scenario dict."""

    mu: float
    delta: float
    b: float
    R: float
    r0: float
    Jd: float
    D: np.ndarray
    t0: float
    T: float
    tau: float
    shape: str
    kappa: float
    phi_b: float
    phi_a: float
    L: float
    Psi: float
    V: float

    @classmethod
    def from_scenario(cls, d: dict) -> "Tape":
        a, dep = d["antenna"], d["deployment"]
        mu, delta, b = a["tape_linear_density_kg_m"], a["tape_thickness_m"], a["tape_width_m"]
        R, r0 = a["ring_radius_m"], a["drum_core_radius_m"]
        kappa = delta / TAU
        phi_b = r0 / kappa
        L = TAU * R
        f_b = arc_length(kappa, phi_b)
        phi_a = optimize.brentq(
            lambda p: arc_length(kappa, p) - f_b - L, phi_b, phi_b + L / kappa, xtol=1e-13, rtol=1e-15, maxiter=500
        )
        Psi = phi_a - phi_b - TAU
        T, tau = dep["duration_s"], dep["ramp_s"]
        return cls(
            mu=mu, delta=delta, b=b, R=R, r0=r0, Jd=a["drum_inertia_kgm2"], D=np.array(a["drum_center_m"], float),
            t0=dep["start_s"], T=T, tau=tau, shape=dep.get("ramp_shape", "septic"), kappa=kappa,
            phi_b=phi_b, phi_a=phi_a, L=L, Psi=Psi, V=Psi / (T - tau),
        )

    # drum angle jet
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

    def state(self, t: float) -> dict:
        """ψ, φ_e, s, r_k, r_L with first and second time derivatives."""
        p, pd, pdd = self.psi(t)
        k = self.kappa
        phi_e = self.phi_a - TAU - p
        sq = math.sqrt(1 + phi_e * phi_e)
        s = arc_length(k, self.phi_a) - arc_length(k, phi_e)
        sd = k * sq * pd
        sdd = k * (sq * pdd - phi_e * pd * pd / sq)
        return {
            "psi": (p, pd, pdd),
            "phi_e": phi_e,
            "s": (s, sd, sdd),
            "rk": (s / TAU, sd / TAU, sdd / TAU),
            "rL": (k * phi_e, -k * pd, -k * pdd),
        }


# ---------------------------------------------------------------------------------------------
# tape discretised into material points
# ---------------------------------------------------------------------------------------------
def _gauss_panels(a: float, b: float, panel: float, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Composite Gauss–Legendre nodes and weights on [a, b] with panels of about `panel`."""
    n = max(1, int(math.ceil((b - a) / panel)))
    x, w = np.polynomial.legendre.leggauss(order)
    edges = np.linspace(a, b, n + 1)
    half = 0.5 * np.diff(edges)
    mid = 0.5 * (edges[1:] + edges[:-1])
    nodes = (mid[:, None] + half[:, None] * x[None, :]).ravel()
    weights = (half[:, None] * w[None, :]).ravel()
    return nodes, weights


def _cross_section(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss points on [-1/2, 1/2] (fractions of thickness or width) and weights summing to 1."""
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * x, 0.5 * w


@dataclass
class Points:
    """Material points: mass m [kg], position p [m] and velocity v [m/s] relative to B, about C1."""

    m: np.ndarray
    p: np.ndarray
    v: np.ndarray

    def __add__(self, o: "Points") -> "Points":
        return Points(np.concatenate([self.m, o.m]), np.vstack([self.p, o.p]), np.vstack([self.v, o.v]))

    @property
    def mass(self) -> float:
        return float(self.m.sum())

    @property
    def first_moment(self) -> np.ndarray:
        return self.m @ self.p

    @property
    def momentum(self) -> np.ndarray:
        return self.m @ self.v

    def inertia(self, about=np.zeros(3)) -> np.ndarray:
        r = self.p - about
        r2 = np.einsum("ij,ij->i", r, r)
        return np.eye(3) * (self.m @ r2) - np.einsum("i,ij,ik->jk", self.m, r, r)

    def inertia_dot(self) -> np.ndarray:
        """Material derivative of the inertia about C1: Σ m (2 p·v E − v pᵀ − p vᵀ)."""
        pv = np.einsum("ij,ij->i", self.p, self.v)
        vp = np.einsum("i,ij,ik->jk", self.m, self.v, self.p)
        return np.eye(3) * (2 * self.m @ pv) - vp - vp.T

    def h_rel(self, about=np.zeros(3), v_about=np.zeros(3)) -> np.ndarray:
        return self.m @ np.cross(self.p - about, self.v - v_about)


def spiral_points(tape: Tape, t: float, n_thick: int = 3, n_width: int = 3, panel: float = math.pi / 8,
                  order: int = 8) -> Points:
    """The tape still on the drum, on the real Archimedean spiral ρ = κφ, φ ∈ [φ_B, φ_e].

    A point of spiral parameter φ sits at polar angle θ = π + (φ − φ_e) about D in the x–z plane,
    position D + ρ (cos θ, 0, −sin θ) (the outer end φ_e is at A = D − r_L x̂), and turns with the
    drum: v = ψ̇ ŷ × (p − D). Mass per unit length μ, ds = κ√(1+φ²) dφ. Each point is spread
    over the thickness (radius ρ + ζ, weight (ρ + ζ)/ρ: uniform density over the annular section)
    and over the width (y offset η).
    """
    st = tape.state(t)
    phi_e = st["phi_e"]
    _, psid, _ = st["psi"]
    if phi_e <= tape.phi_b * (1 + 1e-15):
        return Points(np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)))
    phi, w = _gauss_panels(tape.phi_b, phi_e, panel, order)
    ds = tape.kappa * np.sqrt(1 + phi * phi) * w
    rho = tape.kappa * phi
    theta = math.pi + (phi - phi_e)
    zt, wt = _cross_section(n_thick)
    yw, ww = _cross_section(n_width)
    R = rho[:, None, None] + tape.delta * zt[None, :, None]
    wgt = (tape.mu * ds)[:, None, None] * (R / rho[:, None, None]) * wt[None, :, None] * ww[None, None, :]
    c, s = np.cos(theta)[:, None, None], np.sin(theta)[:, None, None]
    Y = np.broadcast_to(tape.b * yw[None, None, :], wgt.shape)
    rel = np.stack(np.broadcast_arrays(R * c, Y, -R * s), axis=-1)  # p − D
    p = tape.D + rel
    # v = ψ̇ ŷ × (p − D) = ψ̇ (rel_z, 0, −rel_x)
    v = np.stack([psid * rel[..., 2], np.zeros(wgt.shape), -psid * rel[..., 0]], axis=-1)
    return Points(wgt.ravel(), p.reshape(-1, 3), v.reshape(-1, 3))


def ring_points(tape: Tape, t: float, n_thick: int = 3, n_width: int = 3, panel: float = math.pi / 16,
                order: int = 8) -> Points:
    """The ring: full circle of radius r_k in the x–z plane at y = a_y, centre
    O' = (a_x − r_L + r_k, a_y, a_z). The material point of Lagrangian coordinate l ∈ [0, s] sits at
    α = 2π − l/r_k, position O' + r_k (−cos α, 0, sin α) (α = 0 is A, where tape enters moving
    in +z), velocity Ȯ' + ṙ_k (−cos α, 0, sin α) + (2π − α) ṙ_k (sin α, 0, cos α). A cross-section
    offset ζ along e(α) moves with the section, turning at α̇ = (2π − α) ṙ_k / r_k."""
    st = tape.state(t)
    rk, rkd, _ = st["rk"]
    rl, rld, _ = st["rL"]
    ax, ay, az = tape.D
    o = np.array([ax - rl + rk, ay, az])
    od = np.array([rkd - rld, 0.0, 0.0])
    alpha, w = _gauss_panels(0.0, TAU, panel, order)
    dl = rk * w  # dl = r_k dα
    zt, wt = _cross_section(n_thick)
    yw, ww = _cross_section(n_width)
    e = np.stack([-np.cos(alpha), np.zeros_like(alpha), np.sin(alpha)], axis=-1)
    tg = np.stack([np.sin(alpha), np.zeros_like(alpha), np.cos(alpha)], axis=-1)
    Rr = rk + tape.delta * zt  # radii of the thickness points
    wgt = (tape.mu * dl)[:, None, None] * (Rr / rk)[None, :, None] * wt[None, :, None] * ww[None, None, :]
    yv = tape.b * yw
    p = (
        o[None, None, None, :]
        + Rr[None, :, None, None] * e[:, None, None, :]
        + yv[None, None, :, None] * np.array([0.0, 1.0, 0.0])
    )
    adot = (TAU - alpha) * rkd / rk
    vc = od[None, :] + rkd * e + ((TAU - alpha) * rkd)[:, None] * tg  # centreline velocity
    v = vc[:, None, None, :] + ((Rr - rk)[None, :, None, None] * adot[:, None, None, None] * tg[:, None, None, :])
    v = np.broadcast_to(v, p.shape)
    return Points(wgt.ravel(), p.reshape(-1, 3), np.ascontiguousarray(v).reshape(-1, 3))


def system_by_quadrature(tape: Tape, t: float, carrier_mass: float, carrier_inertia: np.ndarray,
                         **kw) -> dict:
    """Σ over the carrier (mass at C1, inertia J, at rest in B), the drum's spin J_d ψ̇ ŷ, the
    spiral and the ring: r_C, v_C, Θ^{C1}, Θ^C, K_r^{C1}, K_r^C by direct sums."""
    sp, rg = spiral_points(tape, t, **kw), ring_points(tape, t, **kw)
    tp = sp + rg
    psid = tape.state(t)["psi"][1]
    spin = np.array([0.0, tape.Jd * psid, 0.0])
    M = carrier_mass + tp.mass
    rc = tp.first_moment / M
    vc = tp.momentum / M
    theta_c1 = carrier_inertia + tp.inertia()
    # about C: tape points relative to C, plus the carrier's point mass at −r_C moving at −v_C
    theta_c = carrier_inertia + tp.inertia(about=rc) + carrier_mass * (rc @ rc * np.eye(3) - np.outer(rc, rc))
    kr_c1 = tp.h_rel() + spin
    kr_c = tp.h_rel(about=rc, v_about=vc) + spin + carrier_mass * np.cross(-rc, -vc)
    return {
        "spiral": sp, "ring": rg, "tape": tp, "M": M, "r_c": rc, "v_c": vc,
        "theta_c1": theta_c1, "theta_c": theta_c, "kr_c1": kr_c1, "kr_c": kr_c, "spin": spin,
    }


# ---------------------------------------------------------------------------------------------
# torque-free rigid body
# ---------------------------------------------------------------------------------------------
class JacobiTop:
    """Exact torque-free motion of an asymmetric rigid body, ω in body principal axes
    (Landau & Lifshitz, Mechanics §37), written from the formulas with scipy.special.ellipj.

    The axes are relabelled to (1, 2, 3) with I1 < I2 < I3 when H² > 2 E I2 (polhode about the
    major axis) or I1 > I2 > I3 when H² < 2 E I2 (about the minor axis, "interchange 1 and 3").
    An odd relabelling P changes the sign of the gyroscopic term (P(a×b) = det P (Pa × Pb)); the
    middle component is then negated so that I ω̇ + ω × I ω = 0 keeps its form. In those labels

        ω1 = A1 cn(σλt + τ0),  ω2 = s A2 sn(σλt + τ0),  ω3 = s A3 dn(σλt + τ0),
        A1² = (2E I3 − H²)/(I1(I3 − I1)),  A2² = (2E I3 − H²)/(I2(I3 − I2)),
        A3² = (H² − 2E I1)/(I3(I3 − I1)),  λ² = (I3 − I2)(H² − 2E I1)/(I1 I2 I3),
        m = k² = (I2 − I1)(2E I3 − H²)/((I3 − I2)(H² − 2E I1)),

    s = sign ω3(0) (the symmetry (ω1, −ω2, −ω3)), σ = sign(I3 − I1) (from I2 ω̇2 = (I3 − I1) ω3 ω1)
    and the phase τ0 = F(am | m) with am = atan2(s ω2(0)/A2, ω1(0)/A1).
    """

    def __init__(self, inertia, w0):
        I = np.asarray(inertia, float)
        w = np.asarray(w0, float)
        H2 = float(np.sum((I * w) ** 2))
        E2 = float(np.sum(I * w * w))
        order = list(np.argsort(I))
        if H2 < E2 * I[order[1]]:
            order = order[::-1]
        self.order = order
        P = np.eye(3)[order]
        self.sign = np.array([1.0, np.linalg.det(P), 1.0])  # negate the middle one if P is odd
        I1, I2, I3 = I[order]
        w1, w2, w3 = w[order] * self.sign
        self.I = (I1, I2, I3)
        self.A = (
            math.sqrt((E2 * I3 - H2) / (I1 * (I3 - I1))),
            math.sqrt((E2 * I3 - H2) / (I2 * (I3 - I2))),
            math.sqrt((H2 - E2 * I1) / (I3 * (I3 - I1))),
        )
        self.m = (I2 - I1) * (E2 * I3 - H2) / ((I3 - I2) * (H2 - E2 * I1))
        self.lam = math.sqrt((I3 - I2) * (H2 - E2 * I1) / (I1 * I2 * I3))
        self.sigma = 1.0 if I3 > I1 else -1.0
        self.s = 1.0 if w3 >= 0 else -1.0
        am = math.atan2(self.s * w2 / self.A[1], w1 / self.A[0])
        self.tau0 = float(special.ellipkinc(am, self.m))
        self.H2, self.E2 = H2, E2
        self.K = float(special.ellipk(self.m))
        self.period = 4 * self.K / self.lam  # of ω (cn, sn have period 4K)

    def omega(self, t) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, float))
        sn, cn, dn, _ = special.ellipj(self.sigma * self.lam * t + self.tau0, self.m)
        A1, A2, A3 = self.A
        lab = np.stack([A1 * cn, self.s * A2 * sn, self.s * A3 * dn], axis=-1) * self.sign
        out = np.empty_like(lab)
        out[:, self.order] = lab
        return out


def axisymmetric_omega(jt: float, jz: float, w0, t) -> np.ndarray:
    """J = diag(jt, jt, jz): ω_z constant, (ω_x + i ω_y) = (ω_x0 + i ω_y0) e^{iλt},
    λ = (jz − jt)/jt ω_z (from jt ω̇_x = (jt − jz) ω_y ω_z, jt ω̇_y = (jz − jt) ω_z ω_x)."""
    t = np.atleast_1d(np.asarray(t, float))
    lam = (jz - jt) / jt * w0[2]
    z = (w0[0] + 1j * w0[1]) * np.exp(1j * lam * t)
    return np.stack([z.real, z.imag, np.full_like(t, w0[2])], axis=-1)
