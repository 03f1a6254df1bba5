"""Everything the guidance core plans from, checked before it plans (issue 16, items 3 and 5).

:func:`validate_solve_inputs` is called at the entry of :meth:`gnc.guidance.scvx.SCvxGuidance.solve` (through
:func:`guarded_solve`) and returns the reason of an ``invalid-input`` result, or ``""``:

* the initial state ``x0`` (Eq. 1's state ``m, r_I, v_I, q_BI, omega_B``): 14 finite real numbers; the mass
  within ``[m_dry, m_wet (1 + MASS_MARGIN)]`` (the margin covers the propellant-load dispersion and the mass
  estimate's noise, about 3 % and 0.5 % of m_wet, while 1e6 kg is refused); the altitude ``x_I`` above the
  ground; the position, speed and rate bounded (:data:`R_MAX_M`, :data:`V_MAX_M_S`, :data:`OMEGA_MAX_RAD_S`);
  a unit quaternion;
* the target ``xf`` (when given): 14 finite real numbers, a unit quaternion;
* ``q0_fixed``: a real ``bool`` (``'yes'`` or ``1`` are refused: a string is always "true");
* the warm-start ``reference = (X, U, sigma)``: real arrays of shapes ``(K, 14)`` and ``(K, 3)``, finite,
  masses positive, quaternions of unit norm (within :data:`REF_QUAT_TOL`: a plan's nodes drift slightly, a zero
  quaternion is refused before the kernels divide by its norm), sigma (the time of flight) a finite number > 0;
* the budget: ``None`` (the settings') or a finite real number of seconds > 0.

:func:`guarded_solve` also turns an arithmetic exception of the numba kernels on odd-but-valid numbers
(``ZeroDivisionError``, ``FloatingPointError``, ``OverflowError``) into ``invalid-input``: the core never raises
on input.  Guarded by ``tests/unit/gnc/guidance/test_validation.py`` and ``tests/fuzz/test_fuzz_guidance_api.py``.
"""
from __future__ import annotations

import functools
import numbers
import time

import numpy as np

from gnc.models.dynamics import I_M, I_Q, I_R, I_V, I_W, NU, NX

__all__ = ["MASS_MARGIN", "R_MAX_M", "V_MAX_M_S", "OMEGA_MAX_RAD_S", "QUAT_TOL", "REF_QUAT_TOL",
           "validate_solve_inputs", "check_initial_state", "check_target", "check_reference", "check_budget",
           "check_q0_fixed", "guarded_solve"]

#: initial mass accepted up to m_wet * (1 + MASS_MARGIN) (propellant-load dispersion + estimate noise)
MASS_MARGIN = 0.05
#: largest |r_I| planned from (a re-entry burn starts some tens of km from the pad)
R_MAX_M = 1.0e6
#: largest |v_I| planned from (orbital speed is 7.8 km/s)
V_MAX_M_S = 1.0e4
#: largest |omega_B| planned from
OMEGA_MAX_RAD_S = 10.0
#: |q| - 1 tolerated on the initial and final attitude
QUAT_TOL = 1e-3
#: |q| - 1 tolerated on the reference's nodes
REF_QUAT_TOL = 0.1


def _real_array(x, shape: tuple, what: str):
    """``(float array, "")`` or ``(None, reason)``: real (not bool, complex, object or string) entries of
    ``shape``, all finite."""
    try:
        a = np.asarray(x)
    except (TypeError, ValueError) as exc:        # ragged nested sequences
        return None, f"{what}: not an array of numbers ({exc})"
    if a.dtype.kind not in "iuf":
        return None, f"{what}: expected real numbers, got dtype {a.dtype}"
    if a.shape != shape:
        return None, f"{what}: expected shape {shape}, got {a.shape}"
    a = a.astype(float)
    if not np.all(np.isfinite(a)):
        return None, f"{what}: has NaN or infinite entries"
    return a, ""


def _real_number(v) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_))


def _quat_error(x: np.ndarray) -> float:
    return abs(float(np.linalg.norm(x[I_Q:I_Q + 4])) - 1.0)


def check_initial_state(problem, x0) -> str:
    """Reason ``x0`` cannot be planned from for ``problem``'s vehicle, or ``""``."""
    x, msg = _real_array(x0, (NX,), f"initial state (m, r_I, v_I, q_BI, omega_B: {NX} entries)")
    if msg:
        return msg
    mp = problem.vehicle.mass
    m_hi = mp.wet_mass_kg * (1.0 + MASS_MARGIN)
    if not x[I_M] > mp.dry_mass_kg:
        return f"initial mass {x[I_M]:.6g} kg is not above the dry mass {mp.dry_mass_kg:.6g} kg"
    if not x[I_M] <= m_hi:
        return (f"initial mass {x[I_M]:.6g} kg exceeds the wet mass {mp.wet_mass_kg:.6g} kg "
                f"(+{100 * MASS_MARGIN:g} % margin: {m_hi:.6g} kg)")
    if not x[I_R] > 0.0:
        return f"initial altitude r_I[0] = {x[I_R]:.6g} m is not above the ground"
    r, v, w = (float(np.linalg.norm(x[i:i + 3])) for i in (I_R, I_V, I_W))
    if r > R_MAX_M:
        return f"initial position |r_I| = {r:.6g} m exceeds {R_MAX_M:g} m"
    if v > V_MAX_M_S:
        return f"initial speed |v_I| = {v:.6g} m/s exceeds {V_MAX_M_S:g} m/s"
    if w > OMEGA_MAX_RAD_S:
        return f"initial rate |omega_B| = {w:.6g} rad/s exceeds {OMEGA_MAX_RAD_S:g} rad/s"
    if _quat_error(x) > QUAT_TOL:
        return f"initial quaternion q_BI is not unit norm (|q| = {np.linalg.norm(x[I_Q:I_Q + 4]):.6g})"
    return ""


def check_target(xf) -> str:
    """Reason the target state ``xf`` is unusable, or ``""``."""
    x, msg = _real_array(xf, (NX,), f"target state ({NX} entries)")
    if msg:
        return msg
    if _quat_error(x) > QUAT_TOL:
        return f"target quaternion q_BI is not unit norm (|q| = {np.linalg.norm(x[I_Q:I_Q + 4]):.6g})"
    return ""


def check_q0_fixed(q0_fixed) -> str:
    """Reason ``q0_fixed`` is not a real bool, or ``""``."""
    if isinstance(q0_fixed, (bool, np.bool_)):
        return ""
    return f"q0_fixed: expected True or False, got {q0_fixed!r} ({type(q0_fixed).__name__})"


def check_reference(problem, reference) -> str:
    """Reason the warm-start ``reference = (X, U, sigma)`` is unusable for ``problem``, or ``""``."""
    if reference is None:
        return ""
    K = problem.K
    try:
        n = len(reference)
    except TypeError:
        return f"reference: expected (X, U, sigma), got {type(reference).__name__}"
    if isinstance(reference, (str, bytes, dict)) or n != 3:
        return f"reference: expected the 3 items (X, U, sigma), got {type(reference).__name__} of length {n}"
    X, msg = _real_array(reference[0], (K, NX), "reference states X")
    if msg:
        return msg
    _, msg = _real_array(reference[1], (K, NU), "reference controls U")
    if msg:
        return msg
    sigma = reference[2]
    if not _real_number(sigma) or not np.isfinite(float(sigma)) or float(sigma) <= 0.0:
        return f"reference time of flight sigma: expected a finite number of seconds > 0, got {sigma!r}"
    if not np.all(X[:, I_M] > 0.0):
        return "reference states X: a node has a mass <= 0"
    qn = np.abs(np.linalg.norm(X[:, I_Q:I_Q + 4], axis=1) - 1.0)
    if np.max(qn) > REF_QUAT_TOL:
        return f"reference states X: node {int(np.argmax(qn))} has a quaternion far from unit norm"
    big = np.max(np.linalg.norm(X[:, I_R:I_R + 3], axis=1))
    if big > 10 * R_MAX_M:
        return f"reference states X: |r_I| = {big:.6g} m at a node is not a trajectory to land"
    return ""


def check_budget(budget_s) -> str:
    """Reason ``budget_s`` is not ``None`` or a finite real number of seconds > 0, or ``""``."""
    if budget_s is None:
        return ""
    if not _real_number(budget_s) or not np.isfinite(float(budget_s)) or float(budget_s) <= 0.0:
        return f"time budget must be a positive number of seconds (got {budget_s!r})"
    return ""


def validate_solve_inputs(problem, x0, q0_fixed=False, reference=None, budget_s=None, xf=None) -> str:
    """Reason the core must not plan from these inputs (the message of ``invalid-input``), or ``""``.

    Parameters
    ----------
    problem : GuidanceProblem
        Vehicle, scenario, settings and K.
    x0 : array_like, shape (14,)
        Initial state (Eq. 1).
    q0_fixed : bool
        Whether the initial attitude is imposed.
    reference : tuple (X, U, sigma) or None
        Warm-start reference trajectory.
    budget_s : float or None
        Wall-clock budget (None: the settings').
    xf : array_like, shape (14,), optional
        Target state (None: the scenario's).

    Returns
    -------
    str
        ``""`` when everything is valid, else one line naming the input and what is wrong.
    """
    for msg in (check_q0_fixed(q0_fixed), check_budget(budget_s), check_initial_state(problem, x0),
                "" if xf is None else check_target(xf), check_reference(problem, reference)):
        if msg:
            return msg
    return ""


def guarded_solve(solve):
    """Decorator of ``SCvxGuidance.solve``: inputs validated first (:func:`validate_solve_inputs`), arithmetic
    exceptions of the kernels returned as ``invalid-input``; the core never raises on input."""
    @functools.wraps(solve)
    def wrapper(self, x0, q0_fixed=False, reference=None, budget_s=None, xf=None, **kw):
        t0 = time.perf_counter()
        msg = validate_solve_inputs(self.problem, x0, q0_fixed, reference, budget_s, xf)
        if not msg:
            try:
                return solve(self, x0, q0_fixed, reference=reference, budget_s=budget_s, xf=xf, **kw)
            except (ZeroDivisionError, FloatingPointError, OverflowError) as exc:
                msg = f"numerical failure of the guidance kernels on this input ({type(exc).__name__}: {exc})"
        return self._result("invalid-input", msg, None, [], t0)
    return wrapper
