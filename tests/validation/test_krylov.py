"""Evidence: Krylov angles (roll φ, pitch ϑ, yaw ψ; docs/model.md "Attitude in closed form", the
paper's eqs. 6 and 7 corrected).

References written here in numpy: the Hamilton product Λ = M ∘ N ∘ P of the elementary
quaternions M = cos(ϑ/2) + i2 sin(ϑ/2), N = cos(φ/2) + i1 sin(φ/2), P = cos(ψ/2) + i3 sin(ψ/2);
the closed-form half-angle products λ(φ, ϑ, ψ); the rotation matrix Ry(ϑ) Rx(φ) Rz(ψ); and
R(Λ) of docs/model.md. The core is reached through `krylov_to_quat` and `quat_to_krylov`.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import deploydyn._core as core

from . import refmodel as R

RNG = np.random.default_rng(20240607)
N_RANDOM = 2000


def closed_form_lambda(roll, pitch, yaw) -> np.ndarray:
    """The half-angle products of docs/model.md "Attitude in closed form" (the corrected eq. 6)."""
    cf, sf = math.cos(roll / 2), math.sin(roll / 2)
    ct, st = math.cos(pitch / 2), math.sin(pitch / 2)
    cp, sp = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array([
        cp * ct * cf + sp * st * sf,
        cp * ct * sf + sp * st * cf,
        cp * st * cf - sp * ct * sf,
        sp * ct * cf - cp * st * sf,
    ])


def product_mnp(roll, pitch, yaw) -> np.ndarray:
    m = [math.cos(pitch / 2), 0.0, math.sin(pitch / 2), 0.0]
    n = [math.cos(roll / 2), math.sin(roll / 2), 0.0, 0.0]
    p = [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]
    return R.qmul(R.qmul(m, n), p)


def random_angles(n: int) -> np.ndarray:
    """Roll in (−π/2, π/2), pitch and yaw in (−π, π); plus rolls within 0.1° of ±90°."""
    a = np.column_stack([
        RNG.uniform(-math.pi / 2, math.pi / 2, n),
        RNG.uniform(-math.pi, math.pi, n),
        RNG.uniform(-math.pi, math.pi, n),
    ])
    near = np.column_stack([
        np.where(RNG.random(n // 4) < 0.5, -1.0, 1.0) * np.radians(RNG.uniform(89.9, 89.99, n // 4)),
        RNG.uniform(-math.pi, math.pi, n // 4),
        RNG.uniform(-math.pi, math.pi, n // 4),
    ])
    edge = np.array([[math.radians(89.9), 1.0, -2.0], [math.radians(-89.9), -3.0, 3.1], [0.0, math.pi - 1e-9, 0.0],
                     [0.3, -2.5, math.pi - 1e-9], [0.0, 0.0, 0.0]])
    return np.vstack([a, near, edge])


def test_closed_form_lambda_equals_product_m_n_p_and_core():
    """Closed-form λ(φ, ϑ, ψ) = M∘N∘P (numpy Hamilton product) = core krylov_to_quat, for random
    angles: entry-wise 1e-15 (measured 2.2e-16 = 1 ulp)."""
    for roll, pitch, yaw in random_angles(N_RANDOM):
        ref = product_mnp(roll, pitch, yaw)
        assert np.abs(closed_form_lambda(roll, pitch, yaw) - ref).max() <= 1e-15
        assert np.abs(np.array(core.krylov_to_quat(roll, pitch, yaw)) - ref).max() <= 1e-15


def test_quaternion_matrix_equals_ry_rx_rz():
    """R(Λ(φ, ϑ, ψ)) (the matrix of docs/model.md) = Ry(ϑ) Rx(φ) Rz(ψ) (elementary rotations) to 1e-14
    (measured 1.2e-15), and Λ is a unit quaternion to 1e-15."""
    for roll, pitch, yaw in random_angles(N_RANDOM):
        q = np.array(core.krylov_to_quat(roll, pitch, yaw))
        assert abs(np.linalg.norm(q) - 1.0) <= 1e-15
        ref = R.ry(pitch) @ R.rx(roll) @ R.rz(yaw)
        assert np.abs(R.dcm_from_quat(q) - ref).max() <= 1e-14


def test_round_trip_angles_quaternion_angles():
    """angles → Λ → angles (core both ways) over random angles, including rolls within 0.1° of
    ±90°. The inverse is conditioned like 1/cos φ (asin near ±1, and the pitch/yaw split), so
    the bound is |Δ| ≤ 1e-14 + 4e-15/cos φ on each angle, pitch and yaw modulo 2π (measured
    max |Δ| cos φ = 6.4e-16; max |Δ| = 1.7e-12 near 89.99°). Also −Λ gives the same angles."""
    worst = 0.0
    for roll, pitch, yaw in random_angles(N_RANDOM):
        q = core.krylov_to_quat(roll, pitch, yaw)
        back = np.array(core.quat_to_krylov(q))
        back_neg = np.array(core.quat_to_krylov([-x for x in q]))
        want = np.array([roll, pitch, yaw])
        d = np.abs((back - want + math.pi) % (2 * math.pi) - math.pi)  # pitch, yaw modulo 2π
        bound = 1e-14 + 4e-15 / math.cos(roll)
        assert np.all(d <= bound), (roll, pitch, yaw, back)
        assert np.abs(back_neg - back).max() <= 1e-15 + 4e-15 / math.cos(roll)
        worst = max(worst, float(d.max() * math.cos(roll)))
    assert worst < 4e-15


def test_inverse_formula_matches_model_notes():
    """quat_to_krylov against the corrected eq. 7 written here, on random (non-normalised then
    normalised) quaternions: φ = asin(2(λ0λ1 − λ2λ3)), ϑ = atan2(2(λ1λ3 + λ0λ2), λ0² − λ1² − λ2² + λ3²),
    ψ = atan2(2(λ1λ2 + λ0λ3), λ0² − λ1² + λ2² − λ3²); 1e-14."""
    for _ in range(N_RANDOM):
        q = RNG.normal(size=4)
        q /= np.linalg.norm(q)
        l0, l1, l2, l3 = q
        want = [
            math.asin(max(-1.0, min(1.0, 2 * (l0 * l1 - l2 * l3)))),
            math.atan2(2 * (l1 * l3 + l0 * l2), l0 * l0 - l1 * l1 - l2 * l2 + l3 * l3),
            math.atan2(2 * (l1 * l2 + l0 * l3), l0 * l0 - l1 * l1 + l2 * l2 - l3 * l3),
        ]
        assert np.abs(np.array(core.quat_to_krylov(list(q))) - want).max() <= 1e-14


@pytest.mark.parametrize("roll_deg", [89.9, -89.9, 89.99, -89.99])
def test_near_gimbal_lock_attitude_is_preserved(roll_deg):
    """Near roll = ±90° the angles are ill-conditioned (asin near ±1 and the pitch/yaw split), the
    rotation much less: R(Λ(angles(Λ))) = R(Λ) to 1e-14 + 1e-15/cos φ for random pitch and yaw
    (measured 1.6e-16/cos φ: 9.4e-13 at 89.99°, the round-off of asin amplified by 1/cos φ)."""
    for pitch, yaw in RNG.uniform(-math.pi, math.pi, (200, 2)):
        q = core.krylov_to_quat(math.radians(roll_deg), pitch, yaw)
        q2 = core.krylov_to_quat(*core.quat_to_krylov(q))
        assert np.abs(R.dcm_from_quat(q2) - R.dcm_from_quat(q)).max() <= 1e-14 + 1e-15 / math.cos(math.radians(roll_deg))
