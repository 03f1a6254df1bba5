"""Fuzz: random inputs to the guidance API, ``SCvxGuidance.solve(x0, q0_fixed, reference, budget_s)`` (issue 16).

Inputs are the scenario's valid ones mutated: ``x0`` (NaN/inf, mass above the wet or below the dry mass,
altitude at or below the ground, huge position/speed/rate, zero or non-unit quaternion, wrong shape, strings,
None, complex), ``q0_fixed`` (bools, numpy bools, ``'yes'``, 1, None), the warm-start reference (a converged
plan, shifted; or broken: zero quaternions, NaN, wrong shapes or types, sigma <= 0 or not a number, wrong
length) and the budget (None, tiny, negative, NaN, a string).  Each mutation is known to be valid-ish
(small perturbations: any status allowed) or invalid (must be ``invalid-input``).

Oracle: ``solve`` never raises, never takes longer than the alarm, returns one of the documented statuses,
``invalid-input`` with a one-line reason for every invalid input -- so never a converged plan from one.
"""
from __future__ import annotations

import os
import signal

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gnc.guidance.problem import GuidanceProblem
from gnc.guidance.scvx import STATUSES, SCvxGuidance
from gnc.models.dynamics import I_M, I_Q, I_R, I_V, I_W, NX

EXAMPLES = int(os.environ.get("RLV_FUZZ_EXAMPLES", "100"))
FUZZ = settings(max_examples=2 * EXAMPLES, deadline=None, derandomize=os.environ.get("RLV_FUZZ_RANDOM") != "1",
                suppress_health_check=list(HealthCheck), database=None)
K = 10


@pytest.fixture(scope="module")
def setup():
    pr = GuidanceProblem.from_files("SCVxTime1", nodes=K)
    g = SCvxGuidance(pr)
    x0, q0_fixed = pr.initial_state()
    plan = g.solve(x0, q0_fixed)
    assert plan.converged
    return pr, g, x0, (plan.X, plan.U, plan.sigma_s)


def _x0_mutations(pr, x0):
    m = pr.vehicle.mass
    def put(i, v):
        x = x0.copy()
        x[i] = v
        return x
    invalid = {
        "nan_mass": put(I_M, np.nan), "inf_pos": put(I_R + 1, np.inf), "nan_rate": put(I_W, np.nan),
        "mass_1e6": put(I_M, 1e6), "mass_above_wet": put(I_M, 1.2 * m.wet_mass_kg),
        "mass_dry": put(I_M, m.dry_mass_kg), "mass_neg": put(I_M, -5.0), "mass_zero": put(I_M, 0.0),
        "alt_neg": put(I_R, -5000.0), "alt_zero": put(I_R, 0.0), "pos_1e12": put(I_R, 1e12),
        "lateral_1e12": put(I_R + 2, 1e12), "speed_1e9": put(I_V, -1e9), "rate_1e3": put(I_W + 1, 1e3),
        "quat_zero": np.r_[x0[:I_Q], 0, 0, 0, 0, x0[I_W:]], "quat_2": np.r_[x0[:I_Q], 0, 0, 0, 2.0, x0[I_W:]],
        "short": x0[:10], "long": np.r_[x0, 1.0], "matrix": np.tile(x0, (2, 1)), "string": "x0",
        "strings": ["1"] * NX, "none": None, "nones": [None] * NX, "complex": x0 + 1j, "bools": [True] * NX,
        "ragged": [[1.0, 2.0], [3.0]],
    }
    valid = {"nominal": x0, "list": list(x0), "ints": np.round(x0).astype(int),
             "lighter": put(I_M, 0.9 * m.wet_mass_kg), "wet_plus_2pct": put(I_M, 1.02 * m.wet_mass_kg),
             "lower": put(I_R, 0.8 * x0[I_R]), "slower": put(I_V, 0.9 * x0[I_V])}
    return valid, invalid


def _ref_mutations(ref):
    X, U, sig = ref
    def with_X(f):
        Y = X.copy()
        f(Y)
        return (Y, U, sig)
    invalid = {
        "zero_quats": with_X(lambda Y: Y.__setitem__((slice(None), slice(I_Q, I_Q + 4)), 0.0)),
        "one_zero_quat": with_X(lambda Y: Y.__setitem__((3, slice(I_Q, I_Q + 4)), 0.0)),
        "nan_X": with_X(lambda Y: Y.__setitem__((2, I_V), np.nan)),
        "zero_mass": with_X(lambda Y: Y.__setitem__((slice(None), I_M), 0.0)),
        "sigma_neg": (X, U, -60.0), "sigma_zero": (X, U, 0.0), "sigma_nan": (X, U, np.nan),
        "sigma_str": (X, U, "60"), "sigma_none": (X, U, None), "sigma_bool": (X, U, True),
        "short_X": (X[:5], U, sig), "short_U": (X, U[:5], sig), "U_T": (X, U.T, sig), "X_str": ("X", U, sig),
        "two_items": (X, U), "four_items": (X, U, sig, 1.0), "string": "reference", "dict": {"X": X},
        "int": 3, "nan_U": (X, np.full_like(U, np.nan), sig), "complex_U": (X, U + 1j, sig),
        "obj_X": (np.array([[None] * NX] * K), U, sig),
    }
    valid = {"none": None, "plan": ref, "list_plan": [X, U, sig], "longer": (X, U, 1.1 * sig),
             "shorter": (X, U, 0.9 * sig)}
    return valid, invalid


Q0_VALID = [True, False, np.bool_(True), np.bool_(False)]
Q0_INVALID = ["yes", "", 1, 0, None, 1.0, [True], np.array([True, False])]
BUDGET_VALID = [None, 0.5, 2.0, 1e-4]
BUDGET_INVALID = [0.0, -1.0, np.nan, np.inf, "1", True, [1.0], 1j]


class Hang(Exception):
    pass


def _alarm(signum, frame):
    raise Hang("solve took longer than 60 s")


@FUZZ
@given(data=st.data())
def test_random_guidance_inputs(setup, data):
    pr, g, x0, ref = setup
    xv, xi = _x0_mutations(pr, x0)
    rv, ri = _ref_mutations(ref)
    parts = {}
    bad = []
    for name, valid, invalid in (("x0", xv, xi), ("reference", rv, ri),
                                 ("q0_fixed", {repr(v): v for v in Q0_VALID}, {repr(v): v for v in Q0_INVALID}),
                                 ("budget", {repr(v): v for v in BUDGET_VALID},
                                  {repr(v): v for v in BUDGET_INVALID})):
        pick_bad = data.draw(st.integers(0, 3), label=f"{name} bad?") == 0
        pool = invalid if pick_bad else valid
        key = data.draw(st.sampled_from(sorted(pool)), label=name)
        parts[name] = pool[key]
        if pick_bad:
            bad.append(f"{name}={key}")
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(60)
    try:
        res = g.solve(parts["x0"], parts["q0_fixed"], reference=parts["reference"], budget_s=parts["budget"])
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    assert res.status in STATUSES
    assert "\n" not in res.message
    if bad:
        assert res.status == "invalid-input", f"{bad}: {res.status} ({res.message})"
        assert res.message, bad
    else:
        assert res.status != "invalid-input", f"valid input refused: {res.message}"


def test_issue_cases_are_refused(setup):
    """The issue's own cases: m0 = 1e6, altitude -5000 m, position 1e12, sigma -60, q0_fixed='yes'."""
    pr, g, x0, ref = setup
    xv, xi = _x0_mutations(pr, x0)
    rv, ri = _ref_mutations(ref)
    for x in (xi["mass_1e6"], xi["alt_neg"], xi["pos_1e12"], xi["mass_above_wet"]):
        assert g.solve(x, False).status == "invalid-input"
    assert g.solve(x0, True, reference=ri["sigma_neg"]).status == "invalid-input"
    assert g.solve(x0, "yes").status == "invalid-input"
    assert g.solve(x0, True, reference=ri["zero_quats"]).status == "invalid-input"
    # and the valid neighbours still plan
    assert g.solve(x0, True, reference=ref).converged
