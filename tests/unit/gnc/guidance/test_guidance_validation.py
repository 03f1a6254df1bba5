"""What the guidance core plans from (gnc/guidance/validation.py): each check refuses its bad input by name and
accepts the valid neighbour (so none of them can pass by refusing everything)."""
from __future__ import annotations

import numpy as np
import pytest

from gnc.guidance.problem import GuidanceProblem
from gnc.guidance.validation import (MASS_MARGIN, check_budget, check_initial_state, check_q0_fixed,
                                     check_reference, validate_solve_inputs)
from gnc.models.dynamics import I_M, I_Q, I_R, I_V, NU, NX


@pytest.fixture(scope="module")
def pr():
    return GuidanceProblem.from_files("SCVxTime1", nodes=10)


def test_nominal_inputs_pass(pr):
    x0, q0_fixed = pr.initial_state()
    assert validate_solve_inputs(pr, x0, q0_fixed) == ""


def test_mass_window(pr):
    x0, _ = pr.initial_state()
    m = pr.vehicle.mass
    for mass, ok in ((m.dry_mass_kg, False), (m.dry_mass_kg + 1, True), (m.wet_mass_kg, True),
                     (m.wet_mass_kg * (1 + MASS_MARGIN), True), (m.wet_mass_kg * (1 + 2 * MASS_MARGIN), False),
                     (1e6, False)):
        x = x0.copy()
        x[I_M] = mass
        assert (check_initial_state(pr, x) == "") == ok, mass


@pytest.mark.parametrize("i, v, needle", [(I_R, 0.0, "altitude"), (I_R, -5000.0, "altitude"),
                                          (I_R + 2, 2e6, "position"), (I_V, 2e4, "speed"),
                                          (I_Q + 3, 0.5, "quaternion"), (I_V, np.nan, "NaN")])
def test_state_bounds(pr, i, v, needle):
    x0, _ = pr.initial_state()
    x = x0.copy()
    x[i] = v
    assert needle in check_initial_state(pr, x)


def test_q0_fixed_must_be_a_bool():
    assert check_q0_fixed(True) == check_q0_fixed(np.bool_(False)) == ""
    for v in ("yes", 1, None, 0.0):
        assert "q0_fixed" in check_q0_fixed(v)


def test_reference_checks(pr):
    K = pr.K
    X = np.zeros((K, NX))
    X[:, I_M] = 10000.0
    X[:, I_R] = np.linspace(25000.0, 0.0, K)
    X[:, I_Q + 3] = 1.0
    U = np.zeros((K, NU))
    assert check_reference(pr, (X, U, 60.0)) == ""
    Z = X.copy()
    Z[4, I_Q:I_Q + 4] = 0.0
    assert "quaternion" in check_reference(pr, (Z, U, 60.0))
    for sigma in (-60.0, 0.0, np.nan, "60", None):
        assert "sigma" in check_reference(pr, (X, U, sigma))
    assert "shape" in check_reference(pr, (X[:3], U, 60.0))
    assert "3 items" in check_reference(pr, (X, U))
    assert "dtype" in check_reference(pr, (X.astype(str), U, 60.0))


def test_budget():
    assert check_budget(None) == check_budget(0.3) == ""
    for b in (0.0, -1.0, np.inf, np.nan, "1", True):
        assert "budget" in check_budget(b)
