#!/usr/bin/env python3
"""Write examples/table_truss.csv: a truss assembled in orbit, as a ``kind = "table"`` body.

    python examples/make_table_truss.py            # writes table_truss.csv next to this file
    python examples/make_table_truss.py --check    # also checks the closed forms (see below)

Model (all vectors in B about C1, SI units)
--------------------------------------------
A straight truss of linear density ``lam`` is pushed out of a canister at the root point P0
along the unit direction e = +x. Its deployed length is ell(t) = L p(t), 0 <= p <= 1, so the
truss grows to L = 5 m. The table kind has a constant mass, so the body is the whole stock of
truss material, m = lam L: the part not yet assembled sits in the canister, idealised as a
point mass m - lam ell at P0; the assembled part occupies P0 + x e, 0 <= x <= ell, and moves
out as a whole at ell_dot e (new bays are added at the root). Material passes from the
canister to the truss at P0 itself, so no quantity below jumps when it does.

With P(r) = |r|^2 E - r r^T (the point-mass inertia tensor, off-diagonals -m x y):

    S     = m P0 + (lam ell^2 / 2) e
    Theta = m P(P0) + lam [ (ell^2/2) (2 (P0.e) E - P0 e^T - e P0^T) + (ell^3/3) (E - e e^T) ]
    K_r   = integral of lam (P0 + x e) x (ell_dot e) dx = lam ell ell_dot (P0 x e)

Why K_r is consistent with S and Theta
---------------------------------------
The engine differentiates the table itself: every column is interpolated by its own C^2 cubic
spline with zero end slopes, and S_dot, S_ddot, Theta_dot and K_r_dot are the spline's
derivatives. Nothing in the engine can check that the tabulated K_r describes the same motion
as the tabulated S and Theta, and the momentum balance would hold for any K_r (it is exact for
any K_r(t) whose derivative is used). Consistency is the user's job; here it holds by
construction because all three come from one velocity field (canister at rest, truss at
ell_dot e):

* the relative linear momentum  integral of v dm = lam ell ell_dot e  equals dS/dt;
* the material rate  integral of (2 r.v E - v r^T - r v^T) dm
  = lam ell_dot [ell (2 (P0.e) E - e P0^T - P0 e^T) + ell^2 (E - e e^T)]  equals dTheta/dt;
* K_r is the moment of that same momentum field, integral of r x v dm.

``--check`` verifies the three closed forms against a cloud of material points and the two
derivative identities by central differences.

Programme
---------
p(t) is the three-phase law of the engine (docs/model.md, "Deployment law") with septic
ramps: start 0 s, duration T = 200 s, ramp tau = 20 s, constant assembly speed
L/(T - tau) = 0.0278 m/s in between. A programme at one constant rate from 0 to T would stop
dead at T: K_r = lam ell ell_dot (P0 x e) would jump to zero there, which a C^2 spline with
zero end slopes cannot represent (its derivatives would be wrong near the end, and the
spline's K_r would no longer match its own S_dot). The ramps make every column rest-to-rest
and smooth, so the spline reproduces it closely at a 0.5 s spacing.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

LAM_KG_M = 1.0  # truss linear density [kg/m]
LENGTH_M = 5.0  # final length L [m]
MASS_KG = LAM_KG_M * LENGTH_M  # body mass (matches bodies.truss.mass_kg) [kg]
P0_M = (0.3, 0.05, 0.2)  # root point in B about C1 [m]
E_DIR = (1.0, 0.0, 0.0)  # truss direction e (unit)
T_S, TAU_S, START_S = 200.0, 20.0, 0.0  # programme duration, ramp, start [s]
DT_S = 0.5  # sample spacing [s]

COLUMNS = (
    "t_s,Sx_kgm,Sy_kgm,Sz_kgm,Jxx_kgm2,Jyy_kgm2,Jzz_kgm2,Jxy_kgm2,Jxz_kgm2,Jyz_kgm2,"
    "Krx_kgm2_s,Kry_kgm2_s,Krz_kgm2_s"
)


def progress(t: float) -> tuple[float, float]:
    """(p, p_dot [1/s]) of the three-phase septic law from 0 to 1."""
    v = 1.0 / (T_S - TAU_S)
    dt = t - START_S

    def ramp(u: float) -> tuple[float, float]:  # G(u), g(u)
        big_g = u**5 * (7.0 + u * (-14.0 + u * (10.0 - 2.5 * u)))
        g = u**4 * (35.0 + u * (-84.0 + u * (70.0 - 20.0 * u)))
        return big_g, g

    if dt <= 0.0:
        return 0.0, 0.0
    if dt >= T_S:
        return 1.0, 0.0
    if dt < TAU_S:
        big_g, g = ramp(dt / TAU_S)
        return v * TAU_S * big_g, v * g
    if dt <= T_S - TAU_S:
        return v * TAU_S * 0.5 + v * (dt - TAU_S), v
    big_g, g = ramp((T_S - dt) / TAU_S)
    return 1.0 - v * TAU_S * big_g, v * g


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def closed_form(t: float):
    """S [kg m], Theta^{C1} (3x3, tensor entries) [kg m^2], K_r^{C1} [kg m^2/s] at t."""
    p, pd = progress(t)
    ell, elld = LENGTH_M * p, LENGTH_M * pd
    lam, m, p0, e = LAM_KG_M, MASS_KG, P0_M, E_DIR
    s = tuple(m * p0[i] + 0.5 * lam * ell * ell * e[i] for i in range(3))
    pe = dot(p0, e)
    kron = lambda i, j: 1.0 if i == j else 0.0  # noqa: E731
    theta = [
        [
            m * (dot(p0, p0) * kron(i, j) - p0[i] * p0[j])
            + lam
            * (
                0.5 * ell**2 * (2.0 * pe * kron(i, j) - p0[i] * e[j] - e[i] * p0[j])
                + ell**3 / 3.0 * (kron(i, j) - e[i] * e[j])
            )
            for j in range(3)
        ]
        for i in range(3)
    ]
    kr = tuple(lam * ell * elld * c for c in cross(p0, e))
    return s, theta, kr


def row(t: float) -> list[float]:
    s, th, kr = closed_form(t)
    return [t, *s, th[0][0], th[1][1], th[2][2], th[0][1], th[0][2], th[1][2], *kr]


def write_csv(path: Path) -> int:
    n = int(round((T_S + START_S) / DT_S))
    with path.open("w", newline="\n") as fh:
        fh.write("# truss assembled in orbit (examples/make_table_truss.py; regenerate, do not edit)\n")
        fh.write(f"# lam = {LAM_KG_M} kg/m, L = {LENGTH_M} m, mass {MASS_KG} kg, root P0 = {list(P0_M)} m, e = +x\n")
        fh.write(COLUMNS + "\n")
        for i in range(n + 1):
            fh.write(",".join(repr(float(x) + 0.0) for x in row(i * DT_S)) + "\n")
    return n + 1


def check() -> float:
    """Closed forms against material points; dS/dt and dTheta/dt against the velocity field.
    Returns the largest relative difference and prints each."""
    worst = 0.0
    lam, m, p0, e = LAM_KG_M, MASS_KG, P0_M, E_DIR
    for t in (15.0, 100.0, 195.0):
        p, pd = progress(t)
        ell, elld = LENGTH_M * p, LENGTH_M * pd
        n = 20000  # midpoint rule: error O(1/n^2) relative
        dm = lam * ell / n
        pts = [(tuple(p0[k] + (j + 0.5) / n * ell * e[k] for k in range(3)), dm) for j in range(n)]
        pts.append((p0, m - lam * ell))  # canister
        vel = tuple(elld * c for c in e)
        s_pts = [sum(w * r[k] for r, w in pts) for k in range(3)]
        th_pts = [
            [sum(w * (dot(r, r) * (i == j) - r[i] * r[j]) for r, w in pts[:-1]) for j in range(3)]
            for i in range(3)
        ]
        w_c = m - lam * ell
        for i in range(3):
            for j in range(3):
                th_pts[i][j] += w_c * (dot(p0, p0) * (i == j) - p0[i] * p0[j])
        kr_pts = [sum(w * cross(r, vel)[k] for r, w in pts[:-1]) for k in range(3)]
        s, th, kr = closed_form(t)
        # derivatives by central differences of the closed forms
        h = 1e-4
        sp, thp, _ = closed_form(t + h)
        sm, thm, _ = closed_form(t - h)
        sdot = [(sp[k] - sm[k]) / (2 * h) for k in range(3)]
        mom = [lam * ell * vel[k] for k in range(3)]
        thdot = [[(thp[i][j] - thm[i][j]) / (2 * h) for j in range(3)] for i in range(3)]
        rate = [
            [
                sum(w * (2 * dot(r, vel) * (i == j) - vel[i] * r[j] - r[i] * vel[j]) for r, w in pts[:-1])
                for j in range(3)
            ]
            for i in range(3)
        ]
        rel = lambda a, b: max(abs(x - y) for x, y in zip(a, b)) / max(max(map(abs, b)), 1e-300)  # noqa: E731
        flat = lambda mat: [x for r in mat for x in r]  # noqa: E731
        res = {
            "S": rel(s, s_pts),
            "Theta": rel(flat(th), flat(th_pts)),
            "K_r": rel(kr, kr_pts),
            "dS/dt vs momentum": rel(sdot, mom),
            "dTheta/dt vs material rate": rel(flat(thdot), flat(rate)),
        }
        print(f"t = {t:6.1f} s: " + ", ".join(f"{k} {v:.1e}" for k, v in res.items()))
        worst = max(worst, *res.values())
    return worst


def main(argv: list[str]) -> int:
    out = Path(__file__).with_name("table_truss.csv")
    n = write_csv(out)
    print(f"wrote {out} ({n} rows)")
    if "--check" in argv:
        worst = check()
        print(f"largest relative difference {worst:.1e} (midpoint rule and central differences)")
        return 0 if worst < 1e-6 else 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
