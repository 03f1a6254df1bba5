"""gnc.control.reference: the plan as an on-board lookup table (linear interpolation, thrust -> theta/psi/T)."""
import math
import tracemalloc

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.spatial.transform import Rotation

from gnc.control.reference import (NRF, RF_DIR, RF_M, RF_PSI, RF_Q, RF_R, RF_STATUS, RF_T, RF_TB, RF_TI,
                                   RF_THETA, RF_V, STATUS_AFTER, STATUS_BEFORE, STATUS_EMPTY, STATUS_INSIDE,
                                   PlanTable, direction_angles)
from gnc.frames import dcm_IB, quat_from_axis_angle


def make_plan(K=7, tof=30.0, seed=0):
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, tof, K)
    X = np.zeros((K, 14))
    X[:, 0] = np.linspace(14000, 9000, K)
    X[:, 1:4] = rng.normal(size=(K, 3)) * 1000
    X[:, 4:7] = rng.normal(size=(K, 3)) * 100
    for k in range(K):
        X[k, 7:11] = quat_from_axis_angle([0.0, 1.0, 0.2], 0.1 * k)
    X[:, 11:14] = rng.normal(size=(K, 3)) * 0.01
    U = np.zeros((K, 3))
    U[:, 0] = np.linspace(600e3, 100e3, K)
    U[:, 2] = np.linspace(0.0, 10e3, K)
    return t, X, U


def loaded(t0, t, X, U):
    """A plan table holding ``(t, X, U)`` from mission time ``t0``, and a reference vector to sample into."""
    tab = PlanTable(16)
    tab.load(t0, t, X, U)
    return tab, np.zeros(NRF)


def test_nodes_and_midpoints_match_linear_interpolation():
    t, X, U = make_plan()
    tab, out = loaded(100.0, t, X, U)
    for tq in [100.0, 103.3, 115.0, 129.99, 130.0]:
        tab.sample(tq, out)
        for j, col in ((RF_M, 0), (RF_R, 1), (RF_R + 2, 3), (RF_V + 1, 5)):
            assert out[j] == pytest.approx(np.interp(tq, 100.0 + t, X[:, col]), rel=1e-12, abs=1e-9)
        assert out[RF_TB] == pytest.approx(np.interp(tq, 100.0 + t, U[:, 0]))
        assert np.linalg.norm(out[RF_Q:RF_Q + 4]) == pytest.approx(1.0, abs=1e-12)
        assert out[RF_STATUS] == STATUS_INSIDE


def test_clamped_outside_the_plan_and_status():
    t, X, U = make_plan()
    tab, out = loaded(10.0, t, X, U)
    tab.sample(5.0, out)
    assert out[RF_STATUS] == STATUS_BEFORE and out[RF_M] == X[0, 0]
    tab.sample(1e3, out)
    assert out[RF_STATUS] == STATUS_AFTER and out[RF_M] == X[-1, 0]
    tab.clear()
    tab.sample(20.0, out)
    assert out[RF_STATUS] == STATUS_EMPTY


def test_inertial_thrust_and_magnitude():
    t, X, U = make_plan()
    tab, out = loaded(0.0, t, X, U)
    tab.sample(t[3], out)
    TI = dcm_IB(X[3, 7:11]) @ U[3]
    assert np.allclose(out[RF_TI:RF_TI + 3], TI, rtol=1e-12, atol=1e-6)
    assert out[RF_T] == pytest.approx(np.linalg.norm(U[3]))
    # thrust mode: reference x_B direction along the planned thrust (above the blend threshold)
    assert np.allclose(out[RF_DIR:RF_DIR + 3], TI / np.linalg.norm(TI), atol=1e-12)


def test_low_thrust_fades_into_plan_attitude():
    t, X, U = make_plan()
    U[:, 0] = 1e3           # 1 kN, far below the blend threshold
    U[:, 2] = 1e3           # 45 deg off the body axis
    tab, out = loaded(0.0, t, X, U)
    tab.sample(t[2], out, blend_n=1e6, mode=0)
    xb = dcm_IB(X[2, 7:11])[:, 0]
    d = out[RF_DIR:RF_DIR + 3]
    assert math.degrees(math.acos(np.clip(d @ xb, -1, 1))) < 0.1   # 1e3*sqrt2 / 1e6 weight -> ~0.1 deg
    tab.sample(t[2], out, blend_n=0.0, mode=1)                      # plan-attitude mode
    assert np.allclose(out[RF_DIR:RF_DIR + 3], xb, atol=1e-12)


@settings(max_examples=60, deadline=None)
@given(st.floats(-1.4, 1.4), st.floats(-1.4, 1.4))
def test_theta_psi_recover_an_independent_rotation(theta, psi):
    # d = Ry(theta) Rz(psi) e1 built by scipy (active rotations about the fixed-then-moving axes)
    R = Rotation.from_euler("YZ", [theta, psi]).as_matrix()   # intrinsic: about y, then the new z
    d = R[:, 0]
    th, ps = direction_angles(d)
    assert th == pytest.approx(theta, abs=1e-9)
    assert ps == pytest.approx(psi, abs=1e-9)


def test_positive_pitch_tilts_nose_towards_minus_z():
    q = quat_from_axis_angle([0.0, 1.0, 0.0], 0.2)
    d = dcm_IB(q)[:, 0]
    assert d[2] < 0 and direction_angles(d)[0] == pytest.approx(0.2)
    q = quat_from_axis_angle([0.0, 0.0, 1.0], 0.2)
    assert direction_angles(dcm_IB(q)[:, 0])[1] == pytest.approx(0.2)


@pytest.mark.parametrize("bad", ["nan", "too_many", "not_increasing", "shape"])
def test_bad_plans_are_refused_and_leave_the_table_unchanged(bad):
    t, X, U = make_plan()
    tab = PlanTable(8)
    tab.load(0.0, t, X, U)
    before = tab.X.copy(), tab.n
    t2, X2, U2 = make_plan(seed=3)
    if bad == "nan":
        X2[3, 2] = np.nan
    elif bad == "too_many":
        t2, X2, U2 = make_plan(K=9)
    elif bad == "not_increasing":
        t2[4] = t2[3]
    else:
        U2 = U2[:, :2]
    with pytest.raises(ValueError):
        tab.load(0.0, t2, X2, U2)
    assert tab.n == before[1] and np.array_equal(tab.X, before[0])


def test_sample_allocates_nothing():
    t, X, U = make_plan()
    tab, out = loaded(0.0, t, X, U)
    tab.sample(1.0, out)      # compile
    tracemalloc.start()
    snap0 = tracemalloc.take_snapshot()
    for i in range(2000):
        tab.sample(0.01 * i, out)
    snap1 = tracemalloc.take_snapshot()
    tracemalloc.stop()
    grown = sum(s.size_diff for s in snap1.compare_to(snap0, "filename") if s.size_diff > 0)
    assert grown < 4096       # nothing retained per call (2000 calls)
