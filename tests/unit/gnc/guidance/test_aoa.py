"""The latched angle-of-attack bound of the PTR loop (gnc.guidance.problem.aoa_linearisation), Eq. 10."""
import numpy as np
import pytest

from gnc.guidance.problem import aoa_linearisation
from gnc.models.atmosphere import atmosphere_state

ATM = np.array([1.0, 0.0, 0.0, 1.0])        # US76
COLS = [1, 4, 5, 6, 7, 8, 9, 10]            # (r_x, v, q) columns of the row


def _c_alpha(x, cos_a):
    """c_alpha of Eq. 10 written again: x_B . v + cos(alpha_max) |v| (x_B from the scalar-last quaternion)."""
    q1, q2, q3, q4 = x[7:11]
    xb = np.array([1 - 2 * (q2**2 + q3**2), 2 * (q1 * q2 + q3 * q4), 2 * (q1 * q3 - q2 * q4)])
    v = x[4:7]
    return xb @ v + cos_a * np.linalg.norm(v)


def _state(h, v, q):
    q = np.asarray(q, float) / np.linalg.norm(q)
    return np.concatenate([[9000.0, h, 10.0, -20.0], v, q, [0.0, 0.0, 0.0]])


def _run(X, active, own, q_max=4e4, q_trig=3.6e4, cos_a=np.cos(np.radians(5.0)), hs=4e7):
    K = X.shape[0]
    dx = np.concatenate([[1.4e4], [3e4] * 3, [1.3e3] * 3, [1.0] * 4, [0.5] * 3])
    coef, b, h, trig = np.zeros((K, 8)), np.zeros(K), np.zeros(K), np.zeros(K)
    aoa_linearisation(X, ATM, q_max, q_trig, cos_a, hs, dx, np.asarray(active, float), own, coef, b, h, trig)
    return coef, b, h, trig, dx


def test_row_is_the_linearised_aoa_bound_with_finite_difference_gradients():
    x = _state(8000.0, [-700.0, 30.0, 400.0], [0.05, 0.3, -0.1, 0.94])
    X = np.vstack([x, x])
    cos_a, q_max, hs = np.cos(np.radians(5.0)), 4e4, 4e7
    coef, b, h, trig, dx = _run(X, [0, 0], True)
    rho = atmosphere_state(1, 8000.0, 0.0, 0.0, 1.0)[0]
    assert 0.5 * rho * x[4:7] @ x[4:7] > q_max and trig[0] == 1.0
    assert h[0] == pytest.approx(q_max * _c_alpha(x, cos_a) / hs, rel=1e-12)
    for j, col in enumerate(COLS):
        e = np.zeros(14)
        e[col] = 1e-6 * max(1.0, abs(x[col]))
        fd = q_max / hs * (_c_alpha(x + e, cos_a) - _c_alpha(x - e, cos_a)) / (2 * e[col])
        assert coef[0, j] == pytest.approx(fd * dx[col], rel=1e-5, abs=1e-12), col
    assert coef[0] @ (x[COLS] / dx[COLS]) - b[0] == pytest.approx(h[0], rel=1e-9)


def test_trigger_margin_latch_and_candidate_rows():
    fast = _state(8000.0, [-700.0, 30.0, 400.0], [0.05, 0.3, -0.1, 0.94])     # Q ~ 1e5 Pa
    slow = _state(8000.0, [-60.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0])            # Q ~ 1 kPa
    X = np.vstack([fast, slow, slow])
    coef, _b, h, trig, _dx = _run(X, [0, 1, 0], True)
    assert list(trig) == [1.0, 0.0, 0.0]
    assert np.any(coef[0] != 0) and np.any(coef[1] != 0) and np.all(coef[2] == 0) and h[2] == 0.0
    # a candidate is judged on its subproblem's rows only: its own new trigger is flagged, not imposed
    coef, _b, h, trig, _dx = _run(X, [0, 0, 0], False)
    assert trig[0] == 1.0 and np.all(coef == 0) and np.all(h == 0)
    # the margin bounds a node before it crosses Q_max: 90 % of Q_max triggers
    rho = atmosphere_state(1, 8000.0, 0.0, 0.0, 1.0)[0]
    q_node = 0.5 * rho * fast[4:7] @ fast[4:7]
    assert _run(X, [0, 0, 0], True, q_max=q_node / 0.95, q_trig=q_node / 0.95 * 0.9)[3][0] == 1.0
    assert _run(X, [0, 0, 0], True, q_max=q_node / 0.95, q_trig=q_node / 0.95)[3][0] == 0.0
