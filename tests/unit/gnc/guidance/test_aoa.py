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


# ---------------------------------------------------------------- the continuous band form (gnc.guidance.aoa)
def _band(X, band=0.1, q_max=4e4, cos_a=np.cos(np.radians(5.0)), hs=4e7):
    from gnc.guidance.aoa import aoa_band_linearisation
    K = X.shape[0]
    dx = np.concatenate([[1.4e4], [3e4] * 3, [1.3e3] * 3, [1.0] * 4, [0.5] * 3])
    coef, b, h = np.zeros((K, 8)), np.zeros(K), np.zeros(K)
    aoa_band_linearisation(X, ATM, q_max, band, cos_a, hs, dx, coef, b, h)
    return coef, b, h, dx


def _h_band(x, band=0.1, q_max=4e4, cos_a=np.cos(np.radians(5.0)), hs=4e7):
    """The band form written again: Q_max (c_alpha - |v| phi(Q)) / h_scale, phi = 2 smoothstep(t)."""
    rho = atmosphere_state(1, x[1], 0.0, 0.0, 1.0)[0]
    v = x[4:7]
    Q = 0.5 * rho * v @ v
    t = np.clip((q_max - Q) / (band * q_max), 0.0, 1.0)
    phi = 2.0 * (3.0 * t ** 2 - 2.0 * t ** 3)
    return q_max / hs * (_c_alpha(x, cos_a) - np.linalg.norm(v) * phi)


@pytest.mark.parametrize("speed", [600.0, 380.0, 200.0])      # above Q_max, inside the band, below it
def test_band_row_is_the_linearised_band_form_with_finite_difference_gradients(speed):
    rho = atmosphere_state(1, 8000.0, 0.0, 0.0, 1.0)[0]
    u = np.array([-0.8, 0.05, 0.6]) / np.linalg.norm([-0.8, 0.05, 0.6])
    x = _state(8000.0, speed * u, [0.05, 0.3, -0.1, 0.94])
    Q = 0.5 * rho * speed ** 2
    coef, b, h, dx = _band(x[None, :])
    assert h[0] == pytest.approx(_h_band(x), rel=1e-10)
    if Q >= 4e4:                                   # Eq. 10 itself above Q_max
        assert h[0] == pytest.approx(4e4 * _c_alpha(x, np.cos(np.radians(5.0))) / 4e7, rel=1e-12)
    for j, col in enumerate(COLS):
        e = np.zeros(14)
        e[col] = 1e-6 * max(1.0, abs(x[col]))
        fd = (_h_band(x + e) - _h_band(x - e)) / (2 * e[col])
        assert coef[0, j] == pytest.approx(fd * dx[col], rel=1e-5, abs=1e-9), col
    assert coef[0] @ (x[COLS] / dx[COLS]) - b[0] == pytest.approx(h[0], rel=1e-9, abs=1e-12)


def test_band_form_is_continuous_implies_eq10_and_frees_slow_nodes():
    """h is continuous in Q (no switch at the trigger); above Q_max it is Eq. 10; under (1 - m) Q_max it is
    negative whatever the attitude (the constraint is off without a trigger set)."""
    rho = atmosphere_state(1, 8000.0, 0.0, 0.0, 1.0)[0]
    v_qmax = np.sqrt(2 * 4e4 / rho)
    u = np.array([-0.8, 0.05, 0.6]) / np.linalg.norm([-0.8, 0.05, 0.6])
    q = [0.6, -0.2, 0.1, 0.75]                      # far off engine first: violates Eq. 10 where it applies
    speeds = v_qmax * np.sqrt(np.linspace(0.8, 1.1, 301))       # Q from 0.8 to 1.1 Q_max
    X = np.array([_state(8000.0, s * u, q) for s in speeds])
    h = _band(X)[2]
    assert np.max(np.abs(np.diff(h))) < 0.05 * np.max(np.abs(h))
    Qs = 0.5 * rho * speeds ** 2
    assert np.all(h[Qs >= 4e4] > 0)                 # the violation is seen above Q_max
    assert np.all(h[Qs <= 0.9 * 4e4] < 0)           # and nothing is asked below the band
