"""gnc.control.controller: gain-scheduled PID + roll damper + allocation, against a rigid-body test double."""
import math
import tracemalloc

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from gnc.config import load_environment, load_vehicle
from gnc.control import allocation as al
from gnc.control.controller import NCMD, TEL_NAMES, Controller, gain_lookup
from gnc.control.law_stages import clipped_rate_error
from gnc.control.params import GainTable, load_control, load_gains
from gnc.frames import dcm_IB, quat_from_axis_angle, quat_mul
from gnc.models.atmosphere import us76

VEH = load_vehicle()
ENV = load_environment()
CTL = load_control()
GAINS = load_gains(control=CTL)
TEL = {n: i for i, n in enumerate(TEL_NAMES)}


def sensor(t=0.0, m=10000.0, r=(60000.0, 0, 0), v=(0, 0, 0), q=(0, 0, 0, 1), w=(0, 0, 0)):
    s = np.zeros(16)
    s[0], s[1], s[2:5], s[5:8], s[8:12], s[12:15], s[15] = t, m, r, v, q, w, 1.0
    return s


class RigidBodyDouble:
    """TEST DOUBLE of the plant's rotational dynamics (not the real plant): fixed translation, first-order
    actuator lag, moments from the interfaces' sign conventions, Euler-integrated quaternion."""

    def __init__(self, s, T_net, E1=0.0, Er1=0.0, tau=0.03, dist=(0.0, 0.0, 0.0)):
        self.s = s.copy()
        self.T = T_net
        self.E1, self.Er1 = E1, Er1
        self.tau = tau
        self.act = np.zeros(6)
        self.dist = np.asarray(dist, float)
        mp = VEH.mass
        f = (s[1] - mp.dry_mass_kg) / (mp.wet_mass_kg - mp.dry_mass_kg)
        self.l = mp.x_cg_dry_m + f * (mp.x_cg_wet_m - mp.x_cg_dry_m)
        self.J = np.array([mp.j_axial_dry_kg_m2 + f * (mp.j_axial_wet_kg_m2 - mp.j_axial_dry_kg_m2),
                           mp.j_normal_dry_kg_m2 + f * (mp.j_normal_wet_kg_m2 - mp.j_normal_dry_kg_m2)] + [0.0])
        self.J[2] = self.J[1]

    def moment(self):
        gy, gz = self.act[0], self.act[1]
        F = self.T * np.array([math.cos(gy) * math.cos(gz), -math.sin(gz), math.sin(gy) * math.cos(gz)])
        M = np.cross([-self.l, 0.0, 0.0], F)
        d = self.act[2:]
        v = self.s[5:8]
        V = np.linalg.norm(v)
        vb = dcm_IB(self.s[8:12]).T @ v if V > 0 else np.zeros(3)
        ip, iy = (vb[2] / V, -vb[1] / V) if V > 0 else (0.0, 0.0)
        a = np.array([d[0] - ip, d[1] - iy, d[2] + ip, d[3] + iy])     # local incidences (plant fin geometry)
        M += np.array([self.Er1 * a.sum(), -self.E1 * (a[0] - a[2]), -self.E1 * (a[1] - a[3])])
        return M + self.dist

    def step(self, cmd, dt):
        self.act += (cmd[1:7] - self.act) * (dt / self.tau)
        w = self.s[12:15]
        wdot = self.moment() / self.J
        w_new = w + wdot * dt
        q = self.s[8:12]
        dq = quat_from_axis_angle(w_new if np.linalg.norm(w_new) > 0 else [1, 0, 0], np.linalg.norm(w_new) * dt)
        q = quat_mul(q, dq)
        self.s[8:12] = q / np.linalg.norm(q)
        self.s[12:15] = w_new
        self.s[0] += dt


def tilt_deg(s):
    return math.degrees(math.acos(np.clip(dcm_IB(s[8:12])[0, 0], -1, 1)))


def fly(ctl, plant, T_net, seconds, dt=0.01):
    hist = []
    for _ in range(int(round(seconds / dt))):
        cmd = ctl.tick_hold(plant.s, T_net)
        plant.step(cmd, dt)
        hist.append((tilt_deg(plant.s), ctl.tel[TEL["sat_flags"]], ctl.tel[TEL["int_pitch"]]))
    return np.array(hist)


@pytest.mark.parametrize("axis", [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.7, -0.7]])
def test_tvc_attitude_step_settles(axis):
    ctl = Controller(VEH, ENV, CTL, GAINS, 0.01)
    s = sensor(q=quat_from_axis_angle(axis, math.radians(5.0)))
    plant = RigidBodyDouble(s, T_net=400e3)
    h = fly(ctl, plant, 400e3, 6.0)
    assert h[-1, 0] < 0.2                      # settled to < 0.2 deg
    assert np.max(h[100:, 0]) < 5.0 * 1.35       # overshoot of the 5 deg step below 35 % (after 1 s)
    assert np.all(ctl.out[3:] == 0.0)           # high thrust, no Q: TVC alone, fins neutral


def test_fins_attitude_step_settles_at_low_thrust():
    ctl = Controller(VEH, ENV, CTL, GAINS, 0.01)
    s = sensor(r=(10000.0, 0, 0), v=(-300.0, 0, 0), q=quat_from_axis_angle([0, 1, 0], math.radians(3.0)))
    # the double's fin effectiveness: per-fin Q S C_Na (x_fin - x_cg), as on board
    rho = us76(10000.0)[2]
    Q = 0.5 * rho * 300.0 ** 2
    plant = RigidBodyDouble(s, T_net=40e3, E1=Q * 0.8 * 2.6 * (16.5 - 6.4), Er1=Q * 0.8 * 2.6 * 1.3)
    h = fly(ctl, plant, 40e3, 6.0)
    assert ctl.tel[TEL["tvc_primary"]] == 0.0
    assert h[-1, 0] < 0.3


def test_roll_damper_removes_roll_rate():
    ctl = Controller(VEH, ENV, CTL, GAINS, 0.01)
    s = sensor(r=(10000.0, 0, 0), v=(-300.0, 0, 0), w=(0.3, 0, 0))
    rho = us76(10000.0)[2]
    Q = 0.5 * rho * 300.0 ** 2
    plant = RigidBodyDouble(s, T_net=40e3, E1=Q * 0.8 * 2.6 * 10.0, Er1=Q * 0.8 * 2.6 * 1.3)
    fly(ctl, plant, 40e3, 3.0)
    assert abs(plant.s[12]) < 0.3 * math.exp(-1.5 * 3.0) * 3 + 1e-3


def test_error_sign_gives_restoring_moment():
    ctl = Controller(VEH, ENV, CTL, GAINS, 0.01)
    # body rotated +5 deg about +y_B from vertical: the reference (vertical) needs a negative pitch rotation
    s = sensor(q=quat_from_axis_angle([0, 1, 0], math.radians(5.0)))
    ctl.tick_hold(s, 400e3)
    assert ctl.tel[TEL["err_pitch"]] == pytest.approx(-math.radians(5.0), rel=1e-9)
    assert ctl.tel[TEL["My_cmd"]] < 0 and ctl.out[1] < 0       # negative gimbal_y -> negative pitch moment


def test_vacuum_thrust_demand_adds_back_pressure():
    ctl = Controller(VEH, ENV, CTL, GAINS, 0.01)
    for h in (0.0, 5000.0, 20000.0):
        ctl.tick_hold(sensor(r=(h, 0, 0)), 300e3)
        assert ctl.out[0] == pytest.approx(300e3 + VEH.engine.nozzle_exit_area_m2 * us76(h)[1], rel=1e-12)
    ctl.tick_hold(sensor(), 9e9)
    assert ctl.tel[TEL["T_cmd_net"]] == VEH.engine.thrust_max_n


def test_anti_windup_freezes_integrator_while_saturated():
    ctl = Controller(VEH, ENV, CTL, GAINS, 0.01)
    s = sensor(q=quat_from_axis_angle([0, 1, 0], math.radians(30.0)))   # far beyond the authority at 50 kN
    for _ in range(300):
        ctl.tick_hold(s, 50e3)                                          # attitude frozen: error persists
    assert ctl.tel[TEL["sat_flags"]] != 0
    assert ctl.tel[TEL["int_pitch"]] == 0.0
    # an unsaturated small error integrates
    ctl.reset()
    s = sensor(q=quat_from_axis_angle([0, 1, 0], math.radians(0.01)))
    for _ in range(100):
        ctl.tick_hold(s, 600e3)
    assert ctl.tel[TEL["int_pitch"]] == pytest.approx(-math.radians(0.01) * 1.0, rel=0.05)


def test_gain_schedule_interpolates_in_altitude():
    tab = GainTable(altitude_m=(0.0, 1000.0), kp_pitch=(1.0, 3.0), ki_pitch=(0.0, 1.0), kd_pitch=(2.0, 2.0),
                    kp_yaw=(1.0, 3.0), ki_yaw=(0.0, 1.0), kd_yaw=(2.0, 2.0))
    h, G = tab.as_arrays()
    row = np.zeros(6)
    gain_lookup(250.0, h, G, row)
    assert row[0] == pytest.approx(1.5) and row[1] == pytest.approx(0.25)
    gain_lookup(-5.0, h, G, row)
    assert row[0] == 1.0
    gain_lookup(9e3, h, G, row)
    assert row[0] == 3.0


@settings(max_examples=100, deadline=None)
@given(st.floats(0.0, 40000.0), st.lists(st.floats(-1500, 1500), min_size=3, max_size=3),
       st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda q: np.linalg.norm(q) > 0.1),
       st.lists(st.floats(-1, 1), min_size=3, max_size=3), st.floats(0.0, 1e6), st.floats(2750.0, 14000.0))
def test_outputs_finite_and_within_limits_for_any_state(h, v, q, w, T, m):
    ctl = Controller(VEH, ENV, CTL, GAINS, 0.01)
    q = np.asarray(q) / np.linalg.norm(q)
    s = sensor(m=m, r=(h, 0, 0), v=v, q=q, w=w)
    for _ in range(3):
        out = ctl.tick_hold(s, T)
    assert np.all(np.isfinite(out)) and np.all(np.isfinite(ctl.tel))
    assert np.all(np.abs(out[1:3]) <= math.radians(CTL.allocation.gimbal_limit_deg) + 1e-12)
    assert np.all(np.abs(out[3:]) <= math.radians(CTL.allocation.fin_limit_deg) + 1e-12)
    assert 0.0 <= out[0] <= VEH.engine.thrust_max_n + VEH.engine.nozzle_exit_area_m2 * 101325.0 + 1.0


@pytest.mark.parametrize("law", ["hold", "vector", "terminal"])
def test_tick_allocates_nothing(law):
    ctl = Controller(VEH, ENV, CTL, GAINS, 0.01)
    s = sensor(r=(900.0, 0, 0), v=(-100.0, 5.0, 0))
    T_I = np.array([1.0e5, 2.0e3, 0.0])
    tick = {"hold": lambda: ctl.tick_hold(s, 100e3), "vector": lambda: ctl.tick_vector(s, T_I),
            "terminal": lambda: ctl.tick_terminal(s)}[law]
    out0 = tick()
    tracemalloc.start()
    a0 = tracemalloc.get_traced_memory()[0]
    for _ in range(2000):
        out = tick()
    a1, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert out is out0 and out.shape == (NCMD,)
    assert a1 - a0 < 2048 and peak - a0 < 8192


def test_the_engine_switch_decides_lit_or_off_and_lit_is_at_least_the_floor():
    """The kernel flies the engine switch's decision (DM_LIT): off -> a 0 demand (the fins alone); lit -> the
    demand raised to the floor's net thrust T_vac_min - A_e P (what the plant delivers), else the usual vacuum
    demand.  Outside a plan the switch never shuts the engine down (gnc.control.engine_switch)."""
    from gnc.control.reference import PlanTable
    from gnc.models.dynamics import I_M, I_Q, I_R
    h = 2000.0
    P = us76(h)[1]
    A_e = VEH.engine.nozzle_exit_area_m2
    floor_net = VEH.engine.thrust_vac_min_n - A_e * P
    ctl = Controller(VEH, ENV, CTL, GAINS, 0.01)
    s = sensor(r=(h, 0, 0), v=(-200.0, 0, 0))
    ctl.tick_hold(s, 0.2 * floor_net)                          # entry / safe law: lit, at the floor
    assert ctl.ignition.lit and ctl.out[0] == pytest.approx(floor_net + A_e * P, rel=1e-12)
    ctl.tick_hold(s, 2.0 * floor_net)
    assert ctl.out[0] == pytest.approx(2.0 * floor_net + A_e * P, rel=1e-12)
    # a plan coasting (T = 0) for 20 s from t = 5 s: a shutdown once the minimum burn has passed
    tab = PlanTable(4)
    X = np.zeros((3, 14))
    X[:, I_M], X[:, I_R], X[:, I_Q + 3] = 9000.0, h, 1.0
    tab.load(0.0, np.array([0.0, 20.0, 40.0]), X, np.zeros((3, 3)))
    s5 = sensor(t=5.0, r=(h, 0, 0), v=(0.0, 0, 0))
    ctl.tick_plan(s5, tab)
    assert not ctl.ignition.lit and ctl.out[0] == 0.0 and ctl.tel[TEL["T_cmd_net"]] == 0.0





def test_damping_brakes_the_whole_body_rate_beyond_the_rate_error_limit():
    # the clip of the rate error bounds a reference rate's kick, never the damping of the body's own rate
    wl = CTL.pid.rate_error_limit_rad_s
    assert clipped_rate_error(0.0, 2.0 * wl, wl) == -2.0 * wl          # the body's rate: damped in full
    assert clipped_rate_error(3.0 * wl, 0.0, wl) == wl                 # a reference rate: kick clipped
    assert clipped_rate_error(3.0 * wl, -0.5 * wl, wl) == wl
    assert clipped_rate_error(-2.0 * wl, 2.0 * wl, wl) == -2.0 * wl    # both: clipped at the body's rate
    # in the control law: a body turning at twice the limit with no attitude error is braked by kd times its
    # whole rate, as one turning at half the limit is by kd times its rate (the same J_N in both)
    ctl = Controller(VEH, ENV, CTL, GAINS, 0.01)
    ctl.tick_hold(sensor(w=(0.0, 2.0 * wl, 0.0)), 400e3)
    fast = ctl.tel[TEL["My_cmd"]] / (-ctl.tel[TEL["kd"]] * 2.0 * wl)
    ctl.reset()
    ctl.tick_hold(sensor(w=(0.0, 0.5 * wl, 0.0)), 400e3)
    slow = ctl.tel[TEL["My_cmd"]] / (-ctl.tel[TEL["kd"]] * 0.5 * wl)
    assert fast == pytest.approx(slow, rel=1e-9)


def test_large_attitude_error_at_low_thrust_settles_without_growing_swings():
    # envelope point 37 (main 9ff0faf): the off-pad law at 160 kN net, gimbal saturated, swung the body +-30 deg
    # with rates growing to 55 deg/s -- the rate-error clip capped the damping at kd * 0.4 rad/s, so a large error
    # drove the body past the rate it could stop -- and lost control.  Here: 30 deg off, turning away at
    # 0.6 rad/s (clipped damping: still swinging 42 deg after 4 s and 11 deg in the last 3 s)
    ctl = Controller(VEH, ENV, CTL, GAINS, 0.01)
    s = sensor(m=9200.0, r=(200.0, 0, 0), q=quat_from_axis_angle([0, 1, 0], math.radians(30.0)), w=(0, 0.6, 0))
    plant = RigidBodyDouble(s, T_net=160e3)
    h = fly(ctl, plant, 160e3, 12.0)
    assert np.max(h[400:, 0]) < 20.0                       # the swing after 4 s is damped
    assert np.max(h[-300:, 0]) < 1.0                       # upright within 1 deg over the last 3 s
