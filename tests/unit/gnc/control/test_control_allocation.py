"""gnc.control.allocation: TVC-first above the thrust threshold, fins otherwise (Figure 9); limits reported."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from gnc.control import allocation as al

L_ARM = 6.5


def limits(threshold=100e3, glim=10.0, grate=40.0, flim=20.0, frate=70.0, roll=5.0, tvc=1.0, fins=1.0, stall=10.0):
    lim = np.zeros(al.NAL)
    lim[al.AL_STALL] = stall
    lim[al.AL_GLIM], lim[al.AL_GRATE] = math.radians(glim), math.radians(grate)
    lim[al.AL_FLIM], lim[al.AL_FRATE] = math.radians(flim), math.radians(frate)
    lim[al.AL_ROLL_SHARE], lim[al.AL_THRESHOLD], lim[al.AL_TOL] = math.radians(roll), threshold, 0.02
    lim[al.AL_TVC_ON], lim[al.AL_FINS_ON] = tvc, fins
    return lim


def tvc_moment(T, gy, gz):
    """Independent: thrust along [cos gy cos gz, -sin gz, sin gy cos gz] acting at r = -l e1 (interfaces doc)."""
    F = T * np.array([math.cos(gy) * math.cos(gz), -math.sin(gz), math.sin(gy) * math.cos(gz)])
    return np.cross([-L_ARM, 0.0, 0.0], F)


def fin_moment(E1, Er1, d, ip=0.0, iy=0.0):
    """Independent: per-fin local incidences (deflection + flow, the plant's fin geometry in engine-first flow:
    a1 = d1 - ip, a3 = d3 + ip, a2 = d2 - iy, a4 = d4 + iy) in the interfaces' sign model
    M_y = -E1 (a1 - a3), M_z = -E1 (a2 - a4), M_x = Er1 sum(a)."""
    a = np.array([d[0] - ip, d[1] - iy, d[2] + ip, d[3] + iy])
    return np.array([Er1 * a.sum(), -E1 * (a[0] - a[2]), -E1 * (a[1] - a[3])])


def run(M, T, E, Er, prev=None, dt=1.0, lim=None, ip=0.0, iy=0.0):
    out = np.zeros(6)
    Ma = np.zeros(3)
    prev = np.zeros(6) if prev is None else np.asarray(prev, float)
    flags, prim = al.allocate(np.asarray(M, float), T, L_ARM, E, Er, ip, iy, prev, dt,
                              limits() if lim is None else lim, out, Ma)
    return out, Ma, flags, prim


def test_high_thrust_uses_tvc_only():
    M = [0.0, 2.0e5, -1.0e5]
    out, Ma, flags, prim = run(M, 500e3, 1e6, 1e5)
    assert prim == 1
    assert np.allclose(out[2:], 0.0)                     # fins not needed
    assert np.allclose(tvc_moment(500e3, out[0], out[1])[1:], M[1:], rtol=1e-9)
    assert np.allclose(Ma, M, atol=1e-6)
    assert flags == 0


def test_low_thrust_uses_fins_first():
    M = [0.0, 2.0e5, 1.5e5]
    E = 2e6                                              # 2 x per-fin value
    out, Ma, flags, prim = run(M, 50e3, E, 4e5)
    assert prim == 0
    assert out[0] == 0.0 and out[1] == 0.0               # TVC not needed
    assert np.allclose(fin_moment(E / 2, 4e5 / 4, out[2:]), M, atol=1e-6)
    assert flags == 0


def test_secondary_actuator_takes_the_remainder():
    # TVC primary but short of authority: 10 deg at 200 kN is l T sin(10 deg) = 226 kN m
    M = [0.0, 5.0e5, 0.0]
    E = 2e6
    out, Ma, flags, prim = run(M, 200e3, E, 4e5)
    assert prim == 1 and abs(out[0]) == pytest.approx(math.radians(10.0))
    assert flags & al.SAT_TVC_POS and not flags & al.SAT_UNMET_PITCH
    total = tvc_moment(200e3, out[0], out[1]) + fin_moment(E / 2, 1e5, out[2:])
    assert total[1] == pytest.approx(M[1], rel=1e-9)


def test_saturation_is_reported_and_limits_hold():
    M = [3e5, 5e7, -5e7]
    out, Ma, flags, prim = run(M, 600e3, 1e6, 1e5)
    assert flags & al.SAT_TVC_POS and flags & al.SAT_FIN_POS
    assert flags & al.SAT_UNMET_PITCH and flags & al.SAT_UNMET_YAW
    assert np.all(np.abs(out[:2]) <= math.radians(10.0) + 1e-15)
    assert np.all(np.abs(out[2:]) <= math.radians(20.0) + 1e-15)
    assert abs(Ma[1]) < abs(M[1])
    assert set(al.sat_names(flags)) >= {"tvc_position", "fin_position", "pitch_unmet", "yaw_unmet"}


def test_rate_limits_bound_the_step_per_tick():
    dt = 0.01
    out, Ma, flags, prim = run([1e5, 5e5, 5e5], 600e3, 1e6, 1e5, prev=np.zeros(6), dt=dt)
    assert np.all(np.abs(out[:2]) <= math.radians(40.0) * dt + 1e-15)
    assert np.all(np.abs(out[2:]) <= math.radians(70.0) * dt + 1e-15)
    assert flags & al.SAT_TVC_RATE and flags & al.SAT_FIN_RATE


def test_roll_moment_deflects_all_four_fins_the_same_way():
    out, Ma, flags, prim = run([1e4, 0.0, 0.0], 600e3, 1e6, 4e5)
    assert np.all(out[2:] > 0) and np.allclose(out[2:], out[2])
    assert Ma[0] == pytest.approx(1e4)
    out, Ma, flags, prim = run([-1e4, 0.0, 0.0], 600e3, 1e6, 4e5)
    assert np.all(out[2:] < 0)


def test_nose_first_flow_reverses_fin_deflections():
    out_e, *_ = run([0.0, 1e5, 0.0], 10e3, 1e6, 1e5)
    out_n, *_ = run([0.0, 1e5, 0.0], 10e3, -1e6, -1e5)
    assert np.allclose(out_n[2:], -out_e[2:])


def test_fins_cancel_the_flow_incidence_first():
    """Undeflected fins in a flow at incidence push back (weathervane); zero moment needs d = -incidence."""
    E = 2e6
    out, Ma, flags, prim = run([0.0, 0.0, 0.0], 10e3, E, 4e5, ip=0.1, iy=-0.05)
    assert np.allclose(fin_moment(E / 2, 1e5, out[2:], 0.1, -0.05), 0.0, atol=1e-6)
    assert out[4] == pytest.approx(-0.1) and out[2] == pytest.approx(0.1)      # d3 = dp = -ip, d1 = -dp
    assert np.allclose(Ma, 0.0, atol=1e-6) and flags == 0
    # beyond the fin travel the passive moment cannot be cancelled: reported, and TVC (secondary) helps
    out, Ma, flags, prim = run([0.0, 0.0, 0.0], 50e3, E, 4e5, ip=0.5)
    assert flags & al.SAT_FIN_POS and out[0] != 0.0


def test_stall_limits_the_fin_moment():
    lim = limits(stall=0.3)
    out, Ma, flags, prim = run([0.0, 1e7, 0.0], 10e3, 2e6, 4e5, lim=lim)
    assert Ma[1] <= 2e6 * 0.3 + 10e3 * L_ARM * math.sin(math.radians(10.0)) + 1e-6
    assert flags & al.SAT_UNMET_PITCH


def test_fins_off_and_no_dynamic_pressure():
    out, Ma, flags, prim = run([1e4, 1e5, 0.0], 600e3, 1e6, 1e5, lim=limits(fins=0.0))
    assert np.allclose(out[2:], 0.0) and Ma[0] == 0.0 and flags & al.SAT_UNMET_ROLL
    out, Ma, flags, prim = run([0.0, 1e5, 0.0], 0.0, 0.0, 0.0)      # no thrust, no Q: nothing can act
    assert np.allclose(out, 0.0) and flags & al.SAT_UNMET_PITCH


def test_fin_effectiveness_scales_with_dynamic_pressure_and_flow():
    mach = np.array([0.0, 1.0, 2.0])
    cn = np.array([2.0, 3.0, 2.0])
    E, Er = al.fin_effectiveness(1e4, 0.5, 1.0, 10.0, 1.3, 0.8, mach, cn)
    assert E == pytest.approx(2 * 1e4 * 0.8 * 2.5 * 10.0)
    assert Er == pytest.approx(4 * 1e4 * 0.8 * 2.5 * 1.3)
    E2, _ = al.fin_effectiveness(2e4, 0.5, -1.0, 10.0, 1.3, 0.8, mach, cn)
    assert E2 == pytest.approx(-2 * E)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-2e6, 2e6), min_size=3, max_size=3), st.floats(0.0, 7e5), st.floats(-3e6, 3e6),
       st.floats(0.0, 5e5), st.lists(st.floats(-0.3, 0.3), min_size=6, max_size=6), st.floats(1e-3, 0.1),
       st.floats(-0.3, 0.3), st.floats(-0.3, 0.3))
def test_limits_always_hold_and_achieved_moment_is_what_the_deflections_give(M, T, E, Er, prev, dt, ip, iy):
    Er = math.copysign(Er, E) if E != 0 else 0.0
    if abs(E) <= 1e-9:
        ip = iy = 0.0
    prev = np.clip(prev, -math.radians(10.0), math.radians(10.0))
    out, Ma, flags, prim = run(M, T, E, Er, prev=prev, dt=dt, ip=ip, iy=iy)
    assert np.all(np.isfinite(out)) and np.all(np.isfinite(Ma))
    assert np.all(np.abs(out[:2]) <= math.radians(10.0) + 1e-12)
    assert np.all(np.abs(out[2:]) <= math.radians(20.0) + 1e-12)
    assert np.all(np.abs(out[:2] - prev[:2]) <= math.radians(40.0) * dt + 1e-12)
    assert np.all(np.abs(out[2:] - prev[2:]) <= math.radians(70.0) * dt + 1e-12)
    indep = tvc_moment(T, out[0], out[1]) + fin_moment(E / 2, Er / 4, out[2:], ip, iy)
    assert np.allclose(Ma, indep, rtol=1e-9, atol=1e-6)
    for axis, bit in ((0, al.SAT_UNMET_ROLL), (1, al.SAT_UNMET_PITCH), (2, al.SAT_UNMET_YAW)):
        if not flags & bit:
            assert abs(Ma[axis] - M[axis]) <= 0.02 * abs(M[axis]) + 1.0
