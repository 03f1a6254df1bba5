"""The frame conventions of gnc.frames, checked against scipy's Rotation (scalar-last, active)."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gnc.frames import dcm_IB, quat_from_axis_angle, quat_from_dcm_IB, quat_mul, skew, tilt_angle


def _random_quats(n, seed=0):
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_dcm_matches_scipy_scalar_last_body_to_inertial():
    for q in _random_quats(20):
        np.testing.assert_allclose(dcm_IB(q), Rotation.from_quat(q).as_matrix(), atol=1e-12)


def test_dcm_is_the_quaternion_sandwich():
    v_B = np.array([0.3, -1.2, 2.0])
    for q in _random_quats(10, seed=1):
        qc = np.array([-q[0], -q[1], -q[2], q[3]])
        v_I = quat_mul(quat_mul(q, np.append(v_B, 0.0)), qc)[:3]
        np.testing.assert_allclose(v_I, dcm_IB(q) @ v_B, atol=1e-12)


def test_identity_is_upright_and_x_is_up():
    q = np.array([0.0, 0.0, 0.0, 1.0])
    np.testing.assert_allclose(dcm_IB(q), np.eye(3))
    assert tilt_angle(q) == 0.0
    # a 30 deg rotation about z_B tilts the nose (x_B) 30 deg towards +y_I
    q30 = quat_from_axis_angle([0, 0, 1], np.radians(30))
    assert tilt_angle(q30) == pytest.approx(np.radians(30))
    assert (dcm_IB(q30) @ [1, 0, 0])[1] > 0


def test_kinematics_matrix_of_eq1_is_right_multiplication_by_body_rate():
    q = _random_quats(1, seed=3)[0]
    w = np.array([0.1, -0.4, 0.25])
    xi = np.array([[q[3], -q[2], q[1]], [q[2], q[3], -q[0]], [-q[1], q[0], q[3]], [-q[0], -q[1], -q[2]]])
    np.testing.assert_allclose(0.5 * xi @ w, 0.5 * quat_mul(q, np.append(w, 0.0)), atol=1e-14)
    # and it integrates to the body-rate rotation: q(t) = q0 (x) exp(w t / 2)
    dt = 1e-6
    q_next = q + 0.5 * xi @ w * dt
    exact = quat_mul(q, quat_from_axis_angle(w, np.linalg.norm(w) * dt))
    np.testing.assert_allclose(q_next, exact, atol=1e-11)


def test_dcm_roundtrip_and_skew():
    for q in _random_quats(10, seed=4):
        q = q if q[3] >= 0 else -q
        np.testing.assert_allclose(quat_from_dcm_IB(dcm_IB(q)), q, atol=1e-10)
    a, b = np.array([1.0, 2.0, 3.0]), np.array([-0.5, 0.2, 4.0])
    np.testing.assert_allclose(skew(a) @ b, np.cross(a, b))


# ---------------------------------------------------------------------------------------------- engine first
def _axes(q):
    C = dcm_IB(np.asarray(q, float))
    return C[:, 0], C[:, 1], C[:, 2]


@pytest.mark.parametrize("v", [(-850.0, -0.1, 950.0), (-300.0, 40.0, -20.0), (-1.0, 0.0, 0.0), (-5.0, 0.0, 200.0),
                               (-10.0, 3.0, 0.0), (-0.2, -100.0, 0.0)])
def test_engine_first_attitude_points_the_engine_into_the_velocity(v):
    from gnc.frames import engine_first_attitude
    q = engine_first_attitude(v)
    assert q.shape == (4,) and abs(np.linalg.norm(q) - 1.0) < 1e-12 and q[3] >= 0.0
    xb, yb, zb = _axes(q)
    vv = np.asarray(v) / np.linalg.norm(v)
    np.testing.assert_allclose(xb, -vv, atol=1e-12)               # alpha = pi: falling engine first
    ref = np.array([0.0, 0.0, 1.0]) if abs(xb[2]) < 0.9 else np.array([0.0, 1.0, 0.0])
    np.testing.assert_allclose(yb, np.cross(ref, xb) / np.linalg.norm(np.cross(ref, xb)), atol=1e-12)
    np.testing.assert_allclose(np.cross(xb, yb), zb, atol=1e-12)  # right-handed


def test_engine_first_attitude_never_upside_down_and_falls_back_at_rest():
    from gnc.frames import engine_first_attitude
    xb, _, _ = _axes(engine_first_attitude((50.0, 3.0, -2.0)))     # rising: x_B stays up
    np.testing.assert_allclose(xb, [1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_array_equal(engine_first_attitude((0.0, 0.0, 0.0)), [0.0, 0.0, 0.0, 1.0])
    fb = np.array([0.0, 0.6, 0.0, 0.8])
    got = engine_first_attitude((0.0, 1e-9, 0.0), fb)
    np.testing.assert_array_equal(got, fb)
    assert got is not fb


def test_dcm_elements_are_the_dcm_row_major():
    from gnc.frames import dcm_IB_elements
    for q in _random_quats(10, seed=3):
        np.testing.assert_array_equal(np.array(dcm_IB_elements(q)).reshape(3, 3), dcm_IB(q))


def test_guidance_cold_guess_uses_the_same_engine_first_attitude():
    from gnc.frames import engine_first_attitude
    from gnc.guidance.reference import cold_guess
    x0 = np.zeros(14)
    x0[0], x0[1:4], x0[4:7], x0[10] = 14000.0, (25000.0, 0.0, -15000.0), (-850.0, -0.1, 950.0), 1.0
    xf = np.zeros(14)
    xf[0], xf[10] = 8000.0, 1.0
    X, _U, _s = cold_guess(x0, xf, 10, 60.0, 9.81, 7000.0, False, 8.0e5)
    np.testing.assert_allclose(X[0, 7:11], engine_first_attitude(x0[4:7]), atol=1e-12)
