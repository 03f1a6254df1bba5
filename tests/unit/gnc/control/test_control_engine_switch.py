"""On-board engine switching (gnc.control.engine_switch): hysteresis, minimum times, the ignition budget and
the plan's coast look-ahead."""
from __future__ import annotations

import math

import numpy as np
import pytest

from gnc.control.engine_switch import EngineLimits, IgnitionManager, floor_net_n, planned_coast_s
from gnc.models.dynamics import I_R, NU, NX

T_VAC_MIN, A_E = 65066.25, 0.5
ATM = (1, 1.225, 101325.0, 7200.0)      # US76


def _floor(h):
    return floor_net_n(h, T_VAC_MIN, A_E, *ATM)


def _plan(times, thrusts, h=5000.0):
    n = len(times)
    X = np.zeros((n, NX))
    X[:, I_R] = h
    U = np.zeros((n, NU))
    U[:, 0] = thrusts
    return np.asarray(times, float), X, U, n


def test_floor_is_the_vacuum_floor_less_back_pressure():
    assert _floor(0.0) == pytest.approx(T_VAC_MIN - A_E * 101325.0)
    assert _floor(80e3) > _floor(5e3) > _floor(0.0)      # less back pressure higher up


def test_planned_coast_finds_the_burn_ahead_by_interpolation():
    fl = _floor(5000.0)
    # thrust 0 until node 2 (t = 20), then ramps to 2 floors at t = 30: crosses 0.9 floor at t = 24.5
    tn, X, U, n = _plan([0.0, 10.0, 20.0, 30.0, 40.0], [0.0, 0.0, 0.0, 2 * fl, 2 * fl])
    got = planned_coast_s(5.0, tn, X, U, n, 0.9, T_VAC_MIN, A_E, *ATM)
    assert got == pytest.approx(20.0 + 10.0 * 0.45 - 5.0, rel=1e-9)
    assert planned_coast_s(35.0, tn, X, U, n, 0.9, T_VAC_MIN, A_E, *ATM) == 0.0          # burning now
    # no burn ahead: the coast lasts to the plan's end
    tn2, X2, U2, n2 = _plan([0.0, 10.0, 20.0], [0.0, 0.0, 0.0])
    assert planned_coast_s(4.0, tn2, X2, U2, n2, 0.9, T_VAC_MIN, A_E, *ATM) == pytest.approx(16.0)


def _mgr(**kw):
    m = IgnitionManager(EngineLimits(**kw))
    m.start(0.0, lit=True)
    return m


def test_short_coasts_are_flown_at_the_floor_and_long_ones_shut_down():
    m = _mgr(coast_min_s=4.0)
    fl = 40e3
    assert m.decide(5.0, 0.0, fl, coast_ahead_s=3.0, allow_shutdown=True)          # too short: lit
    assert m.ignitions == 1
    assert not m.decide(5.01, 0.0, fl, coast_ahead_s=6.0, allow_shutdown=True)     # long enough: off
    assert m.shutdowns == 1


def test_hysteresis_and_minimum_times_keep_the_switch_count_low():
    m = _mgr(min_burn_s=2.2, min_coast_s=2.2, off_fraction=0.5, on_fraction=0.9, ignitions_reserve=0,
             ignitions_max=100)
    fl = 40e3
    rng = np.random.default_rng(1)
    switches, lit_prev, t_last = 0, True, 0.0
    for k in range(3000):                       # 30 s of a demand chattering around half the floor
        t = 5.0 + 0.01 * k
        lit = m.decide(t, fl * (0.5 + 0.05 * rng.standard_normal()), fl, coast_ahead_s=10.0, allow_shutdown=True)
        if lit != lit_prev:
            assert t - t_last >= 2.2 - 1e-9     # never faster than the minimum burn / coast
            switches, t_last = switches + 1, t
        lit_prev = lit
    # 0.5 floor +- 5 %: it shuts down once and never reaches the 0.9 floor that relights
    assert switches == 1 and not m.lit and m.ignitions == 1


def test_the_budget_and_its_reserve_are_never_exceeded():
    m = _mgr(ignitions_max=3, ignitions_reserve=1, min_burn_s=0.0, min_coast_s=0.0)
    fl, t = 40e3, 1.0
    for _ in range(20):                         # alternate long planned coasts and burns
        m.decide(t, 0.0, fl, 10.0, True)
        t += 5.0
        m.decide(t, 2 * fl, fl, 0.0, True)
        t += 5.0
    assert m.ignitions == 2                     # one coast taken: the last ignition is the reserve
    assert m.ignitions_left == 1 and m.lit
    m2 = _mgr(ignitions_max=3, ignitions_reserve=0, min_burn_s=0.0, min_coast_s=0.0)
    for _ in range(20):
        m2.decide(t, 0.0, fl, 10.0, True)
        t += 5.0
        m2.decide(t, 2 * fl, fl, 0.0, True)
        t += 5.0
    assert m2.ignitions == 3 and m2.lit         # no reserve: all three, and never a fourth


def test_outside_a_plan_the_engine_is_relit_and_never_shut_down():
    m = _mgr(min_coast_s=2.2)
    fl = 40e3
    m.decide(5.0, 0.0, fl, 10.0, True)          # off in a planned coast
    assert not m.lit
    assert not m.decide(6.0, 0.0, fl, 0.0, allow_shutdown=False)       # min coast first
    assert m.decide(7.3, 0.0, fl, 0.0, allow_shutdown=False)           # then relit (terminal / safe)
    assert m.decide(20.0, 0.0, fl, 10.0, allow_shutdown=False)         # and kept lit


def test_relight_leads_the_plan_s_burn_by_the_start_transient():
    m = _mgr(relight_lead_s=1.0, min_coast_s=2.2)
    fl = 40e3
    m.decide(5.0, 0.0, fl, 10.0, True)
    assert not m.decide(10.0, 0.0, fl, 5.0, True)
    assert not m.decide(13.9, 0.0, fl, 1.1, True)
    assert m.decide(14.0, 0.0, fl, 1.0, True) and m.ignitions == 2


def test_bad_limits_name_the_field():
    from gnc.config import ConfigError
    with pytest.raises(ConfigError, match="off_fraction"):
        EngineLimits(off_fraction=0.9, on_fraction=0.5).validate()
    with pytest.raises(ConfigError, match="ignitions_max"):
        EngineLimits(ignitions_max=0).validate()
    assert math.isinf(IgnitionManager(EngineLimits()).t_switch_s)


def _confirm_run(flow_kg_s, m_noise=0.0, seed=0):
    m = IgnitionManager(EngineLimits(min_coast_s=2.2), floor_flow_kg_s=22.0)
    m.start(0.0, lit=True)
    m.decide(5.0, 0.0, 40e3, 10.0, True)                 # planned coast
    m.decide(10.0, 80e3, 40e3, 0.0, True)                # relight at 10 s
    rng = np.random.default_rng(seed)
    mass = 8000.0
    for k in range(1, 300):
        t = 10.0 + 0.01 * k
        mass -= flow_kg_s * 0.01
        m.confirm(t, mass + m_noise * rng.standard_normal())
        m.decide(t, 80e3, 40e3, 0.0, True)
    return m


def test_a_start_without_propellant_flow_is_a_failed_start_and_is_retried():
    ok = _confirm_run(flow_kg_s=22.0, m_noise=10.0)      # the floor's flow, 10 kg sensor noise: confirmed
    assert ok.failed_starts == 0 and ok.lit and ok.ignitions == 2
    bad = _confirm_run(flow_kg_s=0.0, m_noise=10.0)      # nothing burns: failed, then relit after the coast
    assert bad.failed_starts == 1 and bad.ignitions == 3 and bad.lit
    ev = [e for _t, e in bad.events]
    assert any(e.startswith("failed start") for e in ev) and ev[-1] == "ignition 3"
    fail_t = [t for t, e in bad.events if e.startswith("failed start")][0]
    assert 11.8 <= fail_t <= 11.81 + 0.01
    assert [t for t, e in bad.events if e == "ignition 3"][0] >= 10.0 + 2.2     # min coast from the attempt
