"""CCSDS AEM v2 export: round trip through our strict reader and through ccsds_ndm (an
independent strict ADM v2 reader from PyPI, ``ccsds-ndm-py``), rejection of invalid files, and the
physics of the exported attitude (it carries the body momentum onto the conserved inertial one)."""

from __future__ import annotations

import datetime as dt
import math
import re
from pathlib import Path

import deploydyn as dd
import numpy as np
import pytest
from deploydyn.io import aem


# --------------------------------------------------------------------------------------------
# Independent numpy references (written from docs/model.md "Conventions" and "Attitude in closed form"; the package uses the core's versions)
# --------------------------------------------------------------------------------------------
def quat_mul(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product ``p ∘ q`` of (..., 4) arrays, scalar first."""
    p = np.asarray(p, dtype=np.float64)
    q = np.asarray(q, dtype=np.float64)
    p0, p1, p2, p3 = np.moveaxis(p, -1, 0)
    q0, q1, q2, q3 = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            p0 * q0 - p1 * q1 - p2 * q2 - p3 * q3,
            p0 * q1 + p1 * q0 + p2 * q3 - p3 * q2,
            p0 * q2 - p1 * q3 + p2 * q0 + p3 * q1,
            p0 * q3 + p1 * q2 - p2 * q1 + p3 * q0,
        ],
        axis=-1,
    )


def quat_from_dcm(r: np.ndarray) -> np.ndarray:
    """Quaternion (scalar first, scalar ≥ 0) of (..., 3, 3) rotation matrices ``R``
    (``v_A = R v_B``), by Shepperd's method: the largest squared component is taken first."""
    r = np.asarray(r, dtype=np.float64)
    shape = r.shape[:-2]
    r = r.reshape(-1, 3, 3)
    tr = r[:, 0, 0] + r[:, 1, 1] + r[:, 2, 2]
    cand = np.stack([tr, r[:, 0, 0], r[:, 1, 1], r[:, 2, 2]], axis=1)
    k = np.argmax(cand, axis=1)
    q = np.empty((r.shape[0], 4))
    for case in range(4):
        m = k == case
        if not np.any(m):
            continue
        a = r[m]
        if case == 0:
            s = 2.0 * np.sqrt(1.0 + tr[m])
            q[m] = np.stack(
                [0.25 * s, (a[:, 2, 1] - a[:, 1, 2]) / s, (a[:, 0, 2] - a[:, 2, 0]) / s, (a[:, 1, 0] - a[:, 0, 1]) / s],
                axis=1,
            )
        elif case == 1:
            s = 2.0 * np.sqrt(1.0 + a[:, 0, 0] - a[:, 1, 1] - a[:, 2, 2])
            q[m] = np.stack(
                [(a[:, 2, 1] - a[:, 1, 2]) / s, 0.25 * s, (a[:, 0, 1] + a[:, 1, 0]) / s, (a[:, 0, 2] + a[:, 2, 0]) / s],
                axis=1,
            )
        elif case == 2:
            s = 2.0 * np.sqrt(1.0 - a[:, 0, 0] + a[:, 1, 1] - a[:, 2, 2])
            q[m] = np.stack(
                [(a[:, 0, 2] - a[:, 2, 0]) / s, (a[:, 0, 1] + a[:, 1, 0]) / s, 0.25 * s, (a[:, 1, 2] + a[:, 2, 1]) / s],
                axis=1,
            )
        else:
            s = 2.0 * np.sqrt(1.0 - a[:, 0, 0] - a[:, 1, 1] + a[:, 2, 2])
            q[m] = np.stack(
                [(a[:, 1, 0] - a[:, 0, 1]) / s, (a[:, 0, 2] + a[:, 2, 0]) / s, (a[:, 1, 2] + a[:, 2, 1]) / s, 0.25 * s],
                axis=1,
            )
    q[q[:, 0] < 0.0] *= -1.0
    return q.reshape(shape + (4,))


def orbital_rate(altitude_m: float) -> float:
    """Circular-orbit rate ω_o = sqrt(μ / (R_E + h)³) [rad/s]."""
    r = 6378137.0 + float(altitude_m)
    return math.sqrt(3.986004418e14 / (r * r * r))


def dcm_no(t_s: np.ndarray, orbit: dict) -> np.ndarray:
    """O→N matrices (n, 3, 3) at times ``t_s`` for a scenario ``orbit`` table
    (``altitude_m``, ``inclination_deg``, ``raan_deg``, ``arg_latitude_deg``): columns (v̂, ĥ, r̂),
    ``v_N = dcm_no v_O``. Written here from docs/model.md ("Conventions", the orbit row), independently of the core's ``CircularOrbit::dcm_no``."""
    t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
    w = orbital_rate(orbit["altitude_m"])
    om = math.radians(orbit.get("raan_deg", 0.0))
    inc = math.radians(orbit.get("inclination_deg", 0.0))
    u = math.radians(orbit.get("arg_latitude_deg", 0.0)) + w * t
    so, co = math.sin(om), math.cos(om)
    si, ci = math.sin(inc), math.cos(inc)
    su, cu = np.sin(u), np.cos(u)
    rhat = np.stack([co * cu - so * su * ci, so * cu + co * su * ci, su * si], axis=-1)
    hhat = np.broadcast_to(np.array([so * si, -co * si, ci]), rhat.shape)
    vhat = np.cross(hhat, rhat)
    return np.stack([vhat, hhat, rhat], axis=-1)


DOP853 = {"simulation.method": "dop853"}
W_COLS = ("wx_rad_s", "wy_rad_s", "wz_rad_s")


@pytest.fixture(scope="module")
def dop_result() -> dd.Result:
    """The paper scenario with DOP853 (3001 rows, milliseconds of engine time)."""
    res = dd.simulate(dd.Scenario.paper().with_changes(DOP853))
    assert res.status == "ok"
    return res


@pytest.fixture(scope="module")
def aem_file(dop_result: dd.Result, tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("aem") / aem.AEM_NAME
    aem.write_aem(
        dop_result,
        path,
        epoch_utc="2026-01-01T00:00:00",
        object_name="DEPLOYDYN_SC",
        object_id="NONE",
        creation_date="2026-06-01T12:00:00",
    )
    return path


def _ccsds_ndm():
    ndm = pytest.importorskip("ccsds_ndm", reason="ccsds-ndm-py (the test requirement) is not installed")
    # The unrelated PyPI package `ccsds-ndm` has the same import name: make the clash obvious.
    assert hasattr(ndm, "Aem") and hasattr(ndm, "from_file"), (
        "the imported ccsds_ndm is not ccsds-ndm-py; install `ccsds-ndm-py`, not `ccsds-ndm`"
    )
    return ndm


def _body_momentum(res: dd.Result) -> np.ndarray:
    """H_B = Θ^C ω + K_r (n, 3) from the output columns."""
    j = np.empty((len(res), 3, 3))
    for (a, b), col in {
        (0, 0): "Jxx_kgm2", (1, 1): "Jyy_kgm2", (2, 2): "Jzz_kgm2",
        (0, 1): "Jxy_kgm2", (0, 2): "Jxz_kgm2", (1, 2): "Jyz_kgm2",
    }.items():  # fmt: skip
        j[:, a, b] = j[:, b, a] = res[col]
    w = np.stack([res[c] for c in W_COLS], axis=1)
    kr = np.stack([res[c] for c in ("Krx_kgm2_s", "Kry_kgm2_s", "Krz_kgm2_s")], axis=1)
    return np.einsum("nij,nj->ni", j, w) + kr


def _adm_attitude_matrix(q_scalar_last: np.ndarray) -> np.ndarray:
    """ADM v2 attitude matrix A(q), written out from the standard: v_B = A v_A, q = (q1 q2 q3 qc)."""
    q1, q2, q3, qc = np.moveaxis(q_scalar_last, -1, 0)
    a = np.empty(q_scalar_last.shape[:-1] + (3, 3))
    a[..., 0, 0] = q1 * q1 - q2 * q2 - q3 * q3 + qc * qc
    a[..., 0, 1] = 2 * (q1 * q2 + q3 * qc)
    a[..., 0, 2] = 2 * (q1 * q3 - q2 * qc)
    a[..., 1, 0] = 2 * (q1 * q2 - q3 * qc)
    a[..., 1, 1] = -q1 * q1 + q2 * q2 - q3 * q3 + qc * qc
    a[..., 1, 2] = 2 * (q2 * q3 + q1 * qc)
    a[..., 2, 0] = 2 * (q1 * q3 + q2 * qc)
    a[..., 2, 1] = 2 * (q2 * q3 - q1 * qc)
    a[..., 2, 2] = -q1 * q1 - q2 * q2 + q3 * q3 + qc * qc
    return a


def _assert_rel(actual: np.ndarray, expected: np.ndarray, rtol: float) -> None:
    actual, expected = np.asarray(actual), np.asarray(expected)
    assert actual.shape == expected.shape
    scale = np.maximum(np.abs(expected), np.finfo(float).tiny)
    err = np.abs(actual - expected) / scale
    bad = np.argwhere(err > rtol)
    assert bad.size == 0, f"{len(bad)} values differ by more than {rtol:g} relative, first at {bad[0]}: " \
        f"{actual[tuple(bad[0])]!r} vs {expected[tuple(bad[0])]!r}"


# --------------------------------------------------------------------------------------------
# Round trips
# --------------------------------------------------------------------------------------------
def test_round_trip_through_our_reader(dop_result: dd.Result, aem_file: Path) -> None:
    data = aem.read_aem(aem_file)
    assert data.header["CCSDS_AEM_VERS"] == "2.0"
    assert data.header["ORIGINATOR"] == "DEPLOYDYN"
    assert data.header["CREATION_DATE"].startswith("2026-06-01T12:00:00")
    meta = data.metadata
    expected = {
        "OBJECT_NAME": "DEPLOYDYN_SC",
        "OBJECT_ID": "NONE",
        "REF_FRAME_A": "EME2000",
        "REF_FRAME_B": "SC_BODY_1",
        "TIME_SYSTEM": "UTC",
        "START_TIME": "2026-01-01T00:00:00.000000000",
        "STOP_TIME": "2026-01-01T00:05:00.000000000",
        "ATTITUDE_TYPE": "QUATERNION/ANGVEL",
        "ANGVEL_FRAME": "SC_BODY_1",
        "INTERPOLATION_METHOD": "HERMITE",
        "INTERPOLATION_DEGREE": 3,
    }
    for key, value in expected.items():
        assert meta[key] == value, key
    assert len(data.segments) == 1
    n = len(dop_result)
    assert len(data.epochs) == n == 3001
    np.testing.assert_allclose(data.t_s, dop_result.t, rtol=0, atol=1e-9)
    assert data.datetimes[10] == dt.datetime(2026, 1, 1, 0, 0, 1)

    q_nb = aem.inertial_attitude(dop_result)  # scalar first
    _assert_rel(data.quaternions, np.concatenate([q_nb[:, 1:], q_nb[:, :1]], axis=1), 1e-15)
    w_deg = np.degrees(np.stack([dop_result[c] for c in W_COLS], axis=1))
    _assert_rel(data.angvel, w_deg, 1e-15)


def test_file_has_no_v1_keywords_and_17_digit_numbers(aem_file: Path) -> None:
    text = aem_file.read_text(encoding="ascii")
    assert text.startswith("CCSDS_AEM_VERS = 2.0\n")
    for v1 in ("QUATERNION_TYPE", "ATTITUDE_DIR", "RATE_FRAME"):
        assert v1 not in text
    data_lines = text.split("DATA_START\n", 1)[1].split("DATA_STOP", 1)[0].splitlines()
    fields = data_lines[1].split()
    assert len(fields) == 8
    assert all(re.fullmatch(r"-?\d\.\d{16}e[+-]\d\d", f) for f in fields[1:]), fields


def test_round_trip_through_ccsds_ndm(dop_result: dd.Result, aem_file: Path) -> None:
    ndm = _ccsds_ndm()
    msg = ndm.from_file(str(aem_file))
    assert isinstance(msg, ndm.Aem)
    assert not msg.validate()  # None or an empty list of problems
    assert msg.header.originator == "DEPLOYDYN"
    assert len(msg.segments) == 1
    seg = msg.segments[0]
    m = seg.metadata
    assert (m.object_name, m.object_id) == ("DEPLOYDYN_SC", "NONE")
    assert (m.ref_frame_a, m.ref_frame_b, m.time_system) == ("EME2000", "SC_BODY_1", "UTC")
    assert m.attitude_type == "QUATERNION/ANGVEL"
    assert m.angvel_frame == "SC_BODY_1"
    assert m.interpolation_method == "HERMITE" and m.interpolation_degree == 3

    ours = aem.read_aem(aem_file)
    states = seg.data.attitude_states
    assert len(states) == len(dop_result)
    assert [str(s.epoch) for s in states] == ours.epochs
    values = np.array([s.values for s in states], dtype=np.float64)
    assert values.shape == (len(dop_result), 7)
    q_nb = aem.inertial_attitude(dop_result)
    _assert_rel(values[:, :4], np.concatenate([q_nb[:, 1:], q_nb[:, :1]], axis=1), 1e-15)
    _assert_rel(values[:, 4:], np.degrees(np.stack([dop_result[c] for c in W_COLS], axis=1)), 1e-15)
    # the numpy view of the same parser agrees too
    _assert_rel(np.asarray(seg.data.attitude_states_numpy, dtype=np.float64), values, 1e-15)


# --------------------------------------------------------------------------------------------
# Physics of the exported attitude
# --------------------------------------------------------------------------------------------
def test_aem_quaternion_carries_body_momentum_onto_constant_inertial_momentum(
    dop_result: dd.Result, aem_file: Path
) -> None:
    """A(q)ᵀ H_B = KN(0) at every epoch, with A the ADM attitude matrix written from the standard:
    the file's quaternion is EME2000(=N) -> SC_BODY_1 in the standard's own convention."""
    data = aem.read_aem(aem_file)
    a = _adm_attitude_matrix(data.quaternions)
    h_b = _body_momentum(dop_result)
    kn0 = np.array([dop_result[c][0] for c in ("KNx_kgm2_s", "KNy_kgm2_s", "KNz_kgm2_s")])
    kn = np.einsum("nji,nj->ni", a, h_b)  # Aᵀ H_B
    rel = np.linalg.norm(kn - kn0, axis=1) / np.linalg.norm(kn0)
    assert rel.max() < 1e-9, f"max relative momentum mismatch {rel.max():.3g} at t = {dop_result.t[rel.argmax()]}"
    # the other way round: A KN(0) is H_B
    hb_from_kn = np.einsum("nij,j->ni", a, kn0)
    assert (np.linalg.norm(hb_from_kn - h_b, axis=1) / np.linalg.norm(kn0)).max() < 1e-9


def test_inertial_attitude_matches_numpy_reference_and_momentum_columns(dop_result: dd.Result) -> None:
    """The core's q_NB equals q_NO ∘ Λ built here in numpy (sign continuous), and R(q_NB) H_B
    reproduces the KN columns the core computes through matrices (row by row)."""
    lam = np.stack([dop_result[c] for c in ("q0", "q1", "q2", "q3")], axis=1)
    lam /= np.linalg.norm(lam, axis=1, keepdims=True)
    ref = quat_mul(quat_from_dcm(dcm_no(dop_result.t, dop_result.scenario["orbit"])), lam)
    q_core = aem.inertial_attitude(dop_result)
    ref *= np.sign(np.einsum("ij,ij->i", ref, q_core))[:, None]
    assert np.abs(q_core - ref).max() < 1e-14
    r = aem.dcm_from_quat(aem.inertial_attitude(dop_result))
    kn = np.einsum("nij,nj->ni", r, _body_momentum(dop_result))
    kn_core = np.stack([dop_result[c] for c in ("KNx_kgm2_s", "KNy_kgm2_s", "KNz_kgm2_s")], axis=1)
    assert np.abs(kn - kn_core).max() < 1e-12 * np.linalg.norm(kn_core[0])
    # and dcm_no itself: orthonormal, right-handed, turning about its own y axis at ω_o
    orbit = dop_result.scenario["orbit"]
    t = np.array([0.0, 100.0, 100.001])
    m = dcm_no(t, orbit)
    assert np.allclose(np.einsum("nji,njk->nik", m, m), np.eye(3), atol=1e-15)
    assert np.allclose(np.linalg.det(m), 1.0, atol=1e-15)
    w = orbital_rate(orbit["altitude_m"])
    dm = (m[2] - m[1]) / 1e-3
    cross = np.array([[0, 0, w], [0, 0, 0], [-w, 0, 0]])
    assert np.abs(dm - m[1] @ cross).max() < 1e-8


def test_quaternions_unit_and_sign_continuous(aem_file: Path) -> None:
    q = aem.read_aem(aem_file).quaternions
    assert np.abs(np.linalg.norm(q, axis=1) - 1.0).max() < 1e-14
    assert q[0, 3] >= 0.0
    assert np.all(np.einsum("ij,ij->i", q[1:], q[:-1]) > 0.0)


def test_quat_from_dcm_inverts_dcm_from_quat() -> None:
    rng = np.random.default_rng(7)
    q = rng.normal(size=(500, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[q[:, 0] < 0] *= -1
    back = quat_from_dcm(aem.dcm_from_quat(q))
    assert np.abs(back - q).max() < 1e-14
    # composition: R(p ∘ q) = R(p) R(q)
    p = q[::-1]
    assert np.abs(aem.dcm_from_quat(quat_mul(p, q)) - aem.dcm_from_quat(p) @ aem.dcm_from_quat(q)).max() < 1e-14


def test_cubic_hermite_between_lines_reproduces_the_attitude(tmp_path: Path) -> None:
    """INTERPOLATION_DEGREE = 3 is enough: Hermite interpolation of the file's quaternions and
    rates (q̇ = ½ q ∘ (0, ω), scalar first) at the midpoints matches a run with twice the output rate."""
    fine = dd.simulate(dd.Scenario.paper().with_changes({**DOP853, "simulation.output_step_s": 0.05}))
    coarse = dd.simulate(dd.Scenario.paper().with_changes(DOP853))
    path = tmp_path / "c.aem"
    aem.write_aem(coarse, path)
    data = aem.read_aem(path)
    q = np.concatenate([data.quaternions[:, 3:], data.quaternions[:, :3]], axis=1)
    w = np.radians(data.angvel)
    qd = 0.5 * quat_mul(q, np.concatenate([np.zeros((len(w), 1)), w], axis=1))
    h = float(np.diff(data.t_s).max())
    s = 0.5
    qi = (
        (2 * s**3 - 3 * s**2 + 1) * q[:-1] + (s**3 - 2 * s**2 + s) * h * qd[:-1]
        + (-2 * s**3 + 3 * s**2) * q[1:] + (s**3 - s**2) * h * qd[1:]
    )  # fmt: skip
    qi /= np.linalg.norm(qi, axis=1, keepdims=True)
    truth = aem.inertial_attitude(fine)[1::2]
    rel = quat_mul(qi * [1, -1, -1, -1], truth)
    angle = 2 * np.arcsin(np.clip(np.linalg.norm(rel[:, 1:], axis=1), 0, 1))
    assert angle.max() < 1e-9, f"Hermite midpoint error {angle.max():.3g} rad"


# --------------------------------------------------------------------------------------------
# Metadata from the scenario, epochs
# --------------------------------------------------------------------------------------------
FAST = {
    "simulation.method": "dop853",
    "simulation.t_end_s": 20.0,
    "simulation.output_step_s": 0.25,
    "deployment.duration_s": 20.0,
    "deployment.ramp_s": 5.0,
}


def test_defaults_come_from_the_scenario(tmp_path: Path) -> None:
    sc = dd.Scenario.paper().with_changes(
        {
            **FAST,
            "spacecraft.name": "RING SAT 1",
            "spacecraft.id": "2026-999Z",
            "simulation.epoch_utc": "2026-03-04T23:59:50.5",
        }
    )
    res = dd.simulate(sc)
    path = tmp_path / "a.aem"
    aem.write_aem(res, path)
    data = aem.read_aem(path)
    assert data.metadata["OBJECT_NAME"] == "RING SAT 1"
    assert data.metadata["OBJECT_ID"] == "2026-999Z"
    assert data.metadata["START_TIME"] == "2026-03-04T23:59:50.500000000"
    assert data.metadata["STOP_TIME"] == "2026-03-05T00:00:10.500000000"
    assert data.epochs[1] == "2026-03-04T23:59:50.750000000"
    np.testing.assert_allclose(data.t_s, res.t, rtol=0, atol=1e-9)
    created = dt.datetime.fromisoformat(data.header["CREATION_DATE"])
    assert abs((dt.datetime.now(dt.UTC).replace(tzinfo=None) - created).total_seconds()) < 600
    _ccsds_ndm().from_file(str(path))


def test_epoch_with_offset_is_converted_to_utc(dop_result: dd.Result, tmp_path: Path) -> None:
    path = tmp_path / "a.aem"
    aem.write_aem(dop_result, path, epoch_utc="2026-01-01T01:00:00+01:00", object_name="X", object_id="Y")
    assert aem.read_aem(path).metadata["START_TIME"] == "2026-01-01T00:00:00.000000000"


def test_format_epoch_is_exact_decimal() -> None:
    base = dt.datetime(2026, 12, 31, 23, 59, 59, 900000)
    assert aem.format_epoch(base, 0.1) == "2027-01-01T00:00:00.000000000"
    assert aem.format_epoch(base, 0.30000000000000004) == "2027-01-01T00:00:00.200000000"
    assert aem.format_epoch(dt.datetime(2026, 1, 1), 1e-10) == "2026-01-01T00:00:00.000000000"
    assert aem.parse_epoch("2026-032T01:02:03.25")[0] == dt.datetime(2026, 2, 1, 1, 2, 3)


def test_rigid_body_scenario(tmp_path: Path) -> None:
    res = dd.simulate(dd.Scenario.paper().with_changes({**FAST, "antenna": None}))
    path = tmp_path / "rigid.aem"
    aem.write_aem(res, path)
    data = aem.read_aem(path)
    a = _adm_attitude_matrix(data.quaternions)
    kn0 = np.array([res[c][0] for c in ("KNx_kgm2_s", "KNy_kgm2_s", "KNz_kgm2_s")])
    kn = np.einsum("nji,nj->ni", a, _body_momentum(res))
    assert (np.linalg.norm(kn - kn0, axis=1) / np.linalg.norm(kn0)).max() < 1e-9


# --------------------------------------------------------------------------------------------
# Invalid files are rejected by our reader
# --------------------------------------------------------------------------------------------
def _edit(src: Path, dst: Path, pattern: str, repl: str, count: int = 1) -> Path:
    text, n = re.subn(pattern, repl, src.read_text(encoding="ascii"), count=count, flags=re.M)
    assert n >= 1, f"pattern {pattern!r} not found"
    dst.write_text(text, encoding="ascii")
    return dst


@pytest.mark.parametrize(
    ("pattern", "repl", "message"),
    [
        # ADM v1 keywords
        (r"^(ATTITUDE_TYPE = .*)$", r"\1\nQUATERNION_TYPE = LAST", "QUATERNION_TYPE is an ADM v1 keyword"),
        (r"^(REF_FRAME_B = .*)$", r"\1\nATTITUDE_DIR = A2B", "ATTITUDE_DIR is an ADM v1 keyword"),
        (r"^(ORIGINATOR = .*)$", r"\1\nQUATERNION_TYPE = LAST", "QUATERNION_TYPE is an ADM v1 keyword"),
        (r"^ANGVEL_FRAME = SC_BODY_1$", "RATE_FRAME = REF_FRAME_B", "RATE_FRAME is an ADM v1 keyword"),
        # missing ANGVEL_FRAME for a */ANGVEL type
        (r"^ANGVEL_FRAME = SC_BODY_1\n", "", "ANGVEL_FRAME is mandatory"),
        # wrong version
        (r"^CCSDS_AEM_VERS = 2\.0$", "CCSDS_AEM_VERS = 1.0", "only ADM v2"),
        (r"^CCSDS_AEM_VERS = 2\.0\n", "", "first line must be 'CCSDS_AEM_VERS = 2.0'"),
        # mandatory keys
        (r"^OBJECT_NAME = .*\n", "", "OBJECT_NAME is missing"),
        (r"^OBJECT_ID = .*\n", "", "OBJECT_ID is missing"),
        (r"^REF_FRAME_A = .*\n", "", "REF_FRAME_A is missing"),
        (r"^REF_FRAME_B = .*\n", "", "REF_FRAME_B is missing"),
        (r"^TIME_SYSTEM = .*\n", "", "TIME_SYSTEM is missing"),
        (r"^START_TIME = .*\n", "", "START_TIME is missing"),
        (r"^STOP_TIME = .*\n", "", "STOP_TIME is missing"),
        (r"^ATTITUDE_TYPE = .*\n", "", "ATTITUDE_TYPE is missing"),
        (r"^CREATION_DATE = .*\n", "", "CREATION_DATE is missing"),
        (r"^ORIGINATOR = .*\n", "", "ORIGINATOR is missing"),
        # other structural errors
        (r"^OBJECT_ID = (.*)$", r"OBJECT_ID = \1\nOBJECT_ID = AGAIN", "OBJECT_ID given twice"),
        (r"^(REF_FRAME_B = .*)\n(TIME_SYSTEM = .*)$", r"\2\n\1", "out of order"),
        (r"^REF_FRAME_B = .*$", "REF_FRAME_C = SC_BODY_1", "unknown metadata keyword"),
        (r"^INTERPOLATION_DEGREE = 3$", "INTERPOLATION_DEGREE = three", "positive integer"),
        (r"^ATTITUDE_TYPE = .*$", "ATTITUDE_TYPE = QUATERNION/RATE", "not an ADM v2 AEM type"),
        (r"^DATA_STOP\n", "", "DATA_STOP missing"),
        (r"^(2026-01-01T00:00:00\.100000000 \S+ \S+ \S+ \S+ \S+ \S+) \S+$", r"\1", "needs 7"),
        (r"^2026-01-01T00:00:00\.100000000 (\S+)", r"2026-01-01T00:00:00.100000000 0.5", "norm"),
        (r"^2026-01-01T00:00:00\.200000000", "2026-01-01T00:00:00.100000000", "does not increase"),
        (r"^STOP_TIME = .*$", "STOP_TIME = 2026-01-01T00:04:00", "outside START_TIME..STOP_TIME"),
        (r"^2026-01-01T00:00:00\.100000000", "2026-13-01T00:00:00.1", "not a valid date-time"),
    ],
)
def test_reader_rejects_invalid_files(aem_file: Path, tmp_path: Path, pattern: str, repl: str, message: str) -> None:
    bad = _edit(aem_file, tmp_path / "bad.aem", pattern, repl)
    with pytest.raises(aem.AemError, match=re.escape(message)):
        aem.read_aem(bad)


@pytest.mark.parametrize(
    ("pattern", "repl"),
    [
        (r"^(ATTITUDE_TYPE = .*)$", r"\1\nQUATERNION_TYPE = LAST"),
        (r"^(REF_FRAME_B = .*)$", r"\1\nATTITUDE_DIR = A2B"),
        (r"^ANGVEL_FRAME = SC_BODY_1\n", ""),
    ],
)
def test_ccsds_ndm_rejects_the_same_v1_and_incomplete_files(
    aem_file: Path, tmp_path: Path, pattern: str, repl: str
) -> None:
    """The negative cases are realistic: the independent reader refuses them too."""
    ndm = _ccsds_ndm()
    bad = _edit(aem_file, tmp_path / "bad.aem", pattern, repl)
    with pytest.raises((ndm.NdmError, ndm.NdmFormatError)):
        ndm.from_file(str(bad))


def test_reader_errors_name_file_and_line(aem_file: Path, tmp_path: Path) -> None:
    bad = _edit(aem_file, tmp_path / "bad.aem", r"^(REF_FRAME_B = .*)$", r"\1\nATTITUDE_DIR = A2B")
    with pytest.raises(aem.AemError) as info:
        aem.read_aem(bad)
    assert info.value.line is not None and str(bad) in str(info.value)
    line = bad.read_text().splitlines()[info.value.line - 1]
    assert line.startswith("ATTITUDE_DIR")
    missing = tmp_path / "missing.aem"
    with pytest.raises(aem.AemError, match="cannot be read"):
        aem.read_aem(missing)
    empty = tmp_path / "empty.aem"
    empty.write_text("\n")
    with pytest.raises(aem.AemError, match="empty"):
        aem.read_aem(empty)


def test_write_refuses_an_empty_result(tmp_path: Path, dop_result: dd.Result) -> None:
    empty = dd.Result(dop_result.columns, np.zeros((0, len(dop_result.columns))), {}, dop_result.scenario)
    with pytest.raises(ValueError, match="no rows"):
        aem.write_aem(empty, tmp_path / "x.aem")
    assert not (tmp_path / "x.aem").exists()


def test_the_comment_names_what_the_run_carries(aem_file: Path, tmp_path: Path) -> None:
    """Issue 20, section 2: the AEM's (and OEM's) comment says what deploys, not "a ring antenna"
    for every run."""
    from deploydyn.io import oem

    assert "while the ring antenna antenna deploys" in aem_file.read_text().splitlines()[1]
    boom = dd.simulate(dd.Scenario.from_toml(Path(__file__).resolve().parents[2] / "examples" / "gg_boom.toml")
                       .with_changes({**DOP853, "simulation.t_end_s": 200.0, "simulation.output_step_s": 1.0}))
    path = tmp_path / aem.AEM_NAME
    aem.write_aem(boom, path, epoch_utc="2026-01-01T00:00:00", object_name="X", object_id="Y")
    line = path.read_text().splitlines()[1]
    assert "tape boom boom deploys" in line and "ring antenna" not in line, line
    opath = tmp_path / "orbit.oem"
    oem.write_oem(boom, opath, epoch_utc="2026-01-01T00:00:00", object_name="X", object_id="Y")
    assert "tape boom boom deploys" in opath.read_text().splitlines()[1]
    rigid = dd.simulate(dd.Scenario.paper().with_changes({**DOP853, "antenna": None, "simulation.t_end_s": 10.0}))
    aem.write_aem(rigid, path, epoch_utc="2026-01-01T00:00:00", object_name="X", object_id="Y")
    assert "with no carried body (fixed geometry)" in path.read_text().splitlines()[1]
