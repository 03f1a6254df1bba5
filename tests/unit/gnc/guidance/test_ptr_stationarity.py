"""PTR's cost half of stationarity (gnc.guidance.trust.stationary_cost): the change of the case's cost by an
accepted step, predicted and actual, under ptr_tol_cost of the cost, measured at the nominal weight."""
import dataclasses

import pytest

from gnc.guidance.problem import GuidanceProblem
from gnc.guidance.trust import COST_FLOOR, stationary_cost


def _settings(**kw):
    pr = GuidanceProblem.from_files("SCVxTime1", nodes=8)
    return dataclasses.replace(pr.settings, algorithm="ptr", **kw)


def test_a_change_under_the_tolerance_of_the_cost_is_stationary():
    s = _settings(ptr_tol_cost=1e-4)
    cost = 0.9
    small, large = 0.5e-4 * cost, 2e-4 * cost
    assert stationary_cost(s, cost, cost - small, cost - small, s.ptr_weight)
    assert not stationary_cost(s, cost, cost - large, cost - large, s.ptr_weight)
    # relative to the cost's own size, either sign of the cost (a Mass case's cost is -m_f / scale)
    assert stationary_cost(s, -cost, -cost - small, -cost - small, s.ptr_weight)
    assert not stationary_cost(s, 10 * cost, 10 * cost - 10 * large, 10 * cost - 10 * large, s.ptr_weight)


def test_predicted_and_actual_change_must_both_be_small():
    s = _settings(ptr_tol_cost=1e-4)
    cost, small, large = 0.9, 1e-6, 1e-3
    assert not stationary_cost(s, cost, cost - small, cost - large, s.ptr_weight)    # the model missed
    assert not stationary_cost(s, cost, cost - large, cost - small, s.ptr_weight)    # the model promised more


def test_a_stiff_weight_cannot_fake_cost_stationarity():
    """The change a linear cost gets under ``w |dz|^2`` falls as 1 / w: measured at the nominal weight, a change
    that passes at w = ptr_weight fails at 8 ptr_weight; a weight looser than the nominal is not credited."""
    s = _settings(ptr_tol_cost=1e-4)
    cost = 0.9
    change = 0.5e-4 * cost
    assert stationary_cost(s, cost, cost - change, cost - change, s.ptr_weight)
    assert not stationary_cost(s, cost, cost - change, cost - change, 8 * s.ptr_weight)
    assert stationary_cost(s, cost, cost - change / 8, cost - change / 8, 4 * s.ptr_weight)
    loose = 2e-4 * cost
    assert not stationary_cost(s, cost, cost - loose, cost - loose, s.ptr_weight / 8)


def test_a_cost_near_zero_is_judged_on_the_floor_and_zero_tolerance_disables_the_test():
    s = _settings(ptr_tol_cost=1e-4)
    assert stationary_cost(s, 0.0, -0.5e-4 * COST_FLOOR, -0.5e-4 * COST_FLOOR, s.ptr_weight)
    assert not stationary_cost(s, 0.0, -2e-4 * COST_FLOOR, -2e-4 * COST_FLOOR, s.ptr_weight)
    off = _settings(ptr_tol_cost=0.0)
    assert not stationary_cost(off, 0.9, 0.9, 0.9, off.ptr_weight)


def test_tolerance_is_validated():
    with pytest.raises(Exception, match="ptr_tol_cost"):
        _settings(ptr_tol_cost=-1e-4).validate()
