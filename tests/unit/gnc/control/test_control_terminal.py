"""gnc.control.terminal: the terminal-phase law (coast, E-guidance burn, final descent)."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from gnc.config import load_environment, load_vehicle
from gnc.control.params import load_control
from gnc.control.terminal import (PHASE_BURN, PHASE_COAST, PHASE_FINAL, TILT_AT_PAD_RAD, TP_HF, TP_VTD,
                                  divert_time, off_pad_site, required_deceleration, rest_to_rest_time,
                                  terminal_demand, terminal_params)

VEH = load_vehicle()
ENV = load_environment()
TERM = load_control().terminal
TP = terminal_params(TERM, VEH, ENV)


def sens(h, ry, rz, vx, vy, vz, m=8000.0):
    s = np.zeros(16)
    s[1], s[2:5], s[5:8], s[8:12], s[15] = m, (h, ry, rz), (vx, vy, vz), (0, 0, 0, 1), 1
    return s


def g_at(h):
    return ENV.g0_m_s2 * (ENV.earth_radius_m / (ENV.earth_radius_m + h)) ** 2


@settings(max_examples=100, deadline=None)
@given(st.floats(50.0, 2000.0), st.floats(20.0, 300.0))
def test_vertical_channel_is_e_guidance_with_the_constant_deceleration_time_to_go(h, V):
    """Independent: 6 ZEM / t^2 - 2 ZEV / t (vertical) at t = 2 h' / (V + v_td) equals the constant deceleration."""
    hf, vtd = TP[TP_HF], TP[TP_VTD]
    hp = h - hf
    t = 2 * hp / (V + vtd)
    g = g_at(h)
    zem = hf - (h - V * t - 0.5 * g * t * t)
    zev = -vtd - (-V - g * t)
    a_e = 6 * zem / t ** 2 - 2 * zev / t
    assert required_deceleration(h, -V, TP) == pytest.approx(a_e, rel=1e-9)
    # and it stops the fall exactly at h_f with v_td: V^2 - v_td^2 = 2 (a - g) h'
    assert (V ** 2 - vtd ** 2) == pytest.approx(2 * (a_e - g) * hp, rel=1e-9)


def test_coast_points_into_the_flow_then_ignites_at_the_thrust_fraction():
    dm = np.zeros(14)
    s = sens(1500.0, 0.0, 0.0, -150.0, 0.0, 2.0)
    phase, t_go, ign, hov = terminal_demand(s, TP, False, True, dm)
    assert phase == PHASE_COAST and not ign
    T = dm[0:3]
    assert np.linalg.norm(T) == pytest.approx(TERM.coast_thrust_n)
    assert np.allclose(T / np.linalg.norm(T), -s[5:8] / np.linalg.norm(s[5:8]))
    # low enough that m a_req >= fraction T_max: the burn starts
    s = sens(250.0, 0.0, 0.0, -160.0, 0.0, 0.0)
    assert 8000.0 * required_deceleration(250.0, -160.0, TP) >= TERM.thrust_fraction * VEH.engine.thrust_max_n
    phase, t_go, ign, hov = terminal_demand(s, TP, False, True, dm)
    assert ign and phase == PHASE_BURN
    assert dm[0] == pytest.approx(8000.0 * required_deceleration(250.0, -160.0, TP))


def test_tilt_cone_and_thrust_limits():
    dm = np.zeros(14)
    for s in (sens(800.0, 300.0, -300.0, -150.0, 30.0, -40.0), sens(50.0, 40.0, 0.0, -30.0, 10.0, 0.0)):
        terminal_demand(s, TP, True, True, dm)
        T = dm[0:3]
        tilt = math.degrees(math.atan2(math.hypot(T[1], T[2]), T[0]))
        assert tilt <= TERM.tilt_max_deg + 1e-9
        assert VEH.engine.thrust_min_n <= np.linalg.norm(T) <= VEH.engine.thrust_max_n + 1e-6


def test_final_descent_hovers_while_sliding():
    dm = np.zeros(14)
    s = sens(TP[TP_HF], 0.0, 0.0, -0.5, 5.0, 0.0)
    phase, _, _, hov = terminal_demand(s, TP, True, True, dm)
    assert phase == PHASE_FINAL and hov and dm[1] < 0          # hover, brake the slide
    phase, _, _, hov = terminal_demand(s, TP, True, False, dm)  # hover time used up: descend anyway
    assert not hov


@pytest.mark.parametrize("vh, hovers", [(1.5, False), (2.5, True)])
def test_final_descent_hovers_only_for_a_slide_the_descent_cannot_damp(vh, hovers):
    """At h_f = 4 m the descent takes h / v_td; over it the lateral damping slows the slide to
    vh exp(-k t), but no faster than the 4-degree cone allows, vh - g tan(4 deg) t.  1.5 m/s is damped by
    the ground (descend at once: each second of hover is ~40 kg), 2.5 m/s is not (hover first)."""
    dm = np.zeros(14)
    t = TP[TP_HF] / TERM.touchdown_speed_m_s
    at_ground = max(vh * math.exp(-TERM.final_lateral_damping_per_s * t), vh - g_at(TP[TP_HF]) * math.tan(TILT_AT_PAD_RAD) * t)
    assert (at_ground > TERM.hover_lateral_speed_m_s) == hovers and vh > TERM.hover_lateral_speed_m_s
    phase, _, _, hov = terminal_demand(sens(TP[TP_HF], 0.0, 0.0, -0.5, vh, 0.0), TP, True, True, dm)
    assert phase == PHASE_FINAL and hov == hovers and dm[1] < 0     # braking the slide either way


def fly_point_mass(r, v, m=8000.0, dt=0.01, ignited=False):
    """TEST DOUBLE: a 3-DoF point mass obeying the demanded thrust exactly (no attitude, no drag)."""
    dm = np.zeros(14)
    hover_s = 0.0
    t = 0.0
    r, v = np.array(r, float), np.array(v, float)
    for _ in range(20000):
        s = sens(r[0], r[1], r[2], v[0], v[1], v[2], m)
        phase, _, ign, hov = terminal_demand(s, TP, ignited, hover_s < TERM.hover_max_s, dm)
        ignited = ign
        hover_s += dt if hov else 0.0
        a = dm[0:3] / m + np.array([-g_at(r[0]), 0.0, 0.0])
        m -= np.linalg.norm(dm[0:3]) / (VEH.engine.isp_s * ENV.g0_m_s2) * dt
        v = v + a * dt
        r = r + v * dt
        t += dt
        if r[0] <= 0.0:
            return r, v, m, t
    raise AssertionError("no touchdown")


@pytest.mark.parametrize("r0, v0", [((2000.0, 0.0, -60.0), (-250.0, 0.0, 10.0)),
                                    ((1500.0, 30.0, 40.0), (-120.0, -3.0, -5.0)),
                                    ((600.0, 0.0, 0.0), (-60.0, 0.0, 0.0))])
def test_point_mass_lands_softly_on_the_pad(r0, v0):
    r, v, m, _t = fly_point_mass(r0, v0)
    assert np.linalg.norm(v) < 2.0
    assert math.hypot(r[1], r[2]) < 5.0
    assert m > VEH.mass.dry_mass_kg


def test_a_lit_burn_slow_and_high_goes_back_to_the_coast():
    """Ignited, 800 m up, sinking at 2.3 m/s: the constant-deceleration law alone would hover down at that
    speed for ~6 min; the burn is released (coast), and re-ignites for the landing."""
    dm = np.zeros(14)
    s = sens(800.0, 0.0, 0.0, -2.3, 0.0, 0.5)
    phase, _t_go, ign, _hov = terminal_demand(s, TP, True, True, dm)
    assert not ign and phase == PHASE_COAST
    # a burn in its normal regime (fast, or close to the pad) stays lit
    for s in (sens(800.0, 0.0, 0.0, -120.0, 0.0, 0.0), sens(30.0, 0.0, 0.0, -10.0, 0.0, 0.0)):
        assert terminal_demand(s, TP, True, True, dm)[2]


@pytest.mark.parametrize("v_up", [2.3, 37.0])
def test_point_mass_thrown_up_with_the_burn_lit_still_lands_softly_and_soon(v_up):
    """The HIL case that timed out hovering: the plan ran out 770 m up with the vehicle climbing."""
    r, v, m, t = fly_point_mass((770.0, 0.0, 20.0), (v_up, 1.0, 3.3), ignited=True)
    assert np.linalg.norm(v) < 2.0 and math.hypot(r[1], r[2]) < 5.0
    assert t < 40.0 and m > VEH.mass.dry_mass_kg


def test_lateral_approach_speed_is_held_to_what_can_still_be_stopped():
    """Far from the pad and closing faster than sqrt(a_max d), the along-track channel brakes (saturated
    E-guidance alone would still accelerate towards the pad); slower, it is plain E-guidance."""
    dm = np.zeros(14)
    amax = TERM.lateral_accel_max_m_s2
    d = 100.0
    fast = math.sqrt(amax * d) + 10.0
    terminal_demand(sens(300.0, 0.0, -d, -60.0, 0.0, fast), TP, True, True, dm)
    assert dm[2] < 0.0                                        # thrust against the approach (towards -z)
    slow = 0.5 * math.sqrt(amax * d)
    terminal_demand(sens(300.0, 0.0, -d, -60.0, 0.0, slow), TP, True, True, dm)
    assert dm[2] > 0.0                                        # still accelerating towards the pad


def test_point_mass_far_off_the_pad_does_not_overshoot():
    """500 m up, 230 m off laterally (a plan that ran far off under link faults): the divert is beyond the
    burn's authority, but the approach-speed limit halves the overshoot (117 m past the pad without it).  It
    still arrives with ~12 m/s of horizontal speed: this case is out of the terminal phase's reach."""
    r, v, m, _t = fly_point_mass((500.0, 0.0, -230.0), (-115.0, 0.0, 16.0), ignited=True)
    assert abs(r[2]) < 60.0


# ------------------------------------------------------------------------------- off-pad landing
def _at_rest_after(T, u, a, sign):
    """Independent kinematics: where a double integrator starting at 0 with speed u ends after exactly T s
    of acceleration sign * a then -sign * a, durations fixed by ending at rest (None if impossible)."""
    t1 = 0.5 * (T - sign * u / a)
    t2 = 0.5 * (T + sign * u / a)
    if t1 < -1e-12 or t2 < -1e-12:
        return None
    v1 = u + sign * a * t1
    return u * t1 + 0.5 * sign * a * t1 * t1 + v1 * t2 - 0.5 * sign * a * t2 * t2


def test_rest_to_rest_time_closed_forms():
    assert rest_to_rest_time(0.0, 0.0, 3.0) == 0.0
    assert rest_to_rest_time(150.0, 0.0, 6.0) == pytest.approx(2 * math.sqrt(150.0 / 6.0))
    assert rest_to_rest_time(10.0 ** 2 / (2 * 5.0), 10.0, 5.0) == pytest.approx(2.0)    # just braking
    assert rest_to_rest_time(0.0, 10.0, 5.0) == pytest.approx(2.0 + 2.0 * math.sqrt(2.0))  # stop, come back


@settings(max_examples=200, deadline=None)
@given(st.floats(-300.0, 300.0), st.floats(-40.0, 40.0), st.floats(1.0, 8.0))
def test_rest_to_rest_time_is_the_shortest_bang_bang(D, u, a):
    """At T a one-switch profile ends at rest exactly on D; 1 % sooner, the positions reachable at rest
    (between the two one-switch profiles) do not contain D."""
    T = rest_to_rest_time(D, u, a)
    ends = [p for p in (_at_rest_after(T, u, a, +1), _at_rest_after(T, u, a, -1)) if p is not None]
    assert min(abs(p - D) for p in ends) < 1e-6 * (1.0 + abs(D) + u * u / a)
    if T > 1e-3:
        ends = [p for p in (_at_rest_after(0.99 * T, u, a, +1), _at_rest_after(0.99 * T, u, a, -1))
                if p is not None]
        if ends:
            assert not (min(ends) <= D <= max(ends))
    assert rest_to_rest_time(D, u, a) == pytest.approx(rest_to_rest_time(-D, -u, a), abs=1e-9)


def test_divert_time_within_the_miss_disc():
    a = 6.0
    assert divert_time(0.0, -5.0, 0.0, 0.0, a, 10.0) == 0.0                 # already within 10 m, at rest
    assert divert_time(0.0, -230.0, 0.0, 0.0, a, 10.0) == pytest.approx(2 * math.sqrt(220.0 / a))
    assert divert_time(0.0, -230.0, 0.0, 0.0, a, 0.0) == pytest.approx(2 * math.sqrt(230.0 / a))
    # a cross speed of 12 m/s takes 2 s to stop, whatever the along-track
    assert divert_time(0.0, -5.0, 12.0, 0.0, a, 10.0) == pytest.approx(2.0)
    sy, sz = off_pad_site(0.0, -230.0, 0.0, 16.0, a)
    assert (sy, sz) == pytest.approx((0.0, -230.0 + 16.0 ** 2 / a))         # half the authority to stop


def _terminal_controller():
    from gnc.control.controller import Controller
    from gnc.control.params import load_gains
    ctl_params = load_control()
    return Controller(VEH, ENV, ctl_params, load_gains(control=ctl_params), 0.01)


def test_pad_out_of_reach_is_declared_with_a_reachable_site_and_the_numbers():
    """500 m up, 230 m off laterally at 115 m/s down: no divert within the tilt cone makes it (see the
    point-mass test above).  After off_pad_confirm_s of the burn the controller retargets the point ahead."""
    ctl = _terminal_controller()
    s = sens(500.0, 0.0, -230.0, -115.0, 0.0, 16.0)
    n = int(round(TERM.off_pad_confirm_s / 0.01))
    for i in range(n + 1):
        ctl.tick_terminal(s)
        assert ctl.off_pad == (i >= n - 1) or ctl.off_pad == (i >= n)
    assert ctl.off_pad
    assert ctl.site_yz_m == pytest.approx((0.0, -230.0 + 16.0 ** 2 / TERM.lateral_accel_max_m_s2))
    assert "pad out of reach: 230 m off at 500 m altitude" in ctl.off_pad_reason
    ctl.reset()
    assert not ctl.off_pad and np.all(ctl.site_yz_m == 0.0)


@pytest.mark.parametrize("r0, v0", [((2000.0, 0.0, -60.0), (-250.0, 0.0, 10.0)),
                                    ((1500.0, 30.0, 40.0), (-120.0, -3.0, -5.0)),
                                    ((500.0, 0.0, -80.0), (-115.0, 0.0, 16.0))])
def test_reachable_pads_are_never_declared_out_of_reach(r0, v0):
    """The controller on the point mass of fly_point_mass's cases (and a 80 m divert from 500 m): the
    off-pad check runs every burn tick and stays quiet."""
    ctl = _terminal_controller()
    r, v, m = np.array(r0), np.array(v0), 8000.0
    for _ in range(6000):
        s = sens(r[0], r[1], r[2], v[0], v[1], v[2], m)
        ctl.tick_terminal(s)
        T = ctl.demand[0:3]
        v = v + (T / m + np.array([-g_at(r[0]), 0.0, 0.0])) * 0.01
        r = r + v * 0.01
        if r[0] <= 0.0:
            break
    assert not ctl.off_pad, ctl.off_pad_reason
    assert math.hypot(r[1], r[2]) < 5.0
