"""The guidance problem definition: parameters, scaling, constraints and costs (separate from the SCvx loop).

* :class:`GuidanceProblem` gathers vehicle, environment, scenario, guidance settings and a Table 1 case, the
  packed on-board model (:mod:`gnc.models.dynamics`), the scaling (:mod:`gnc.guidance.scaling`) and the
  scaled constants of the SOCP (:mod:`gnc.guidance.socp`).
* :func:`stc_linearisation` -- the dynamic-pressure-triggered angle-of-attack constraint, Eq. 10, and its
  linearisation, Eq. 17, with analytic gradients.
* :func:`trajectory_cost` -- Eqs. 21, 23, 25, 26 evaluated on a trajectory.
* :func:`thrust_lower_bounds` -- the per-node lower bound of Eq. 12 / Eq. 18: the paper's ``T_min``, or the
  engine's deep-throttle floor net of back pressure (``Guidance.throttle_floor``).
* :func:`constraint_violations` -- Eqs. 5-12 and 10 checked on a trajectory (used by tests and by the
  flight software's acceptance checks).
"""
from __future__ import annotations

import functools

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from gnc import config
from gnc.frames import dcm_IB
from gnc.guidance.cases import Case, get_case
from gnc.guidance.scaling import Scaling, sigma_bounds
from gnc.guidance.socp import ProblemConstants, Structure
from gnc.models.atmosphere import atmosphere_state
from gnc.models.dynamics import I_M, I_Q, I_R, I_V, I_W, NU, NX, P_AE, P_ATM, P_HSCALE, P_P0, P_RHO0, pack_params



def check_initial_mass(vehicle: config.Vehicle, scenario: config.Scenario, where) -> None:
    """A scenario file's initial mass must be one the vehicle can have: ``m_dry < m0 <= m_wet`` (Eq. 5 and the
    tank load); otherwise :class:`~gnc.config.ConfigError` naming the file and the field (guarded by
    ``tests/unit/gnc/guidance/test_problem_files.py``).  In flight the measured mass is checked by
    :mod:`gnc.guidance.validation` instead, with its dispersion margin."""
    m0, mp = scenario.initial.mass_kg, vehicle.mass
    if m0 is None:
        return
    if not mp.dry_mass_kg < m0 <= mp.wet_mass_kg:
        raise config.ConfigError(f"{where}: initial.mass_kg = {m0:g} kg is outside the vehicle's "
                                 f"(dry {mp.dry_mass_kg:g} kg, wet {mp.wet_mass_kg:g} kg]")

@dataclass
class GuidanceProblem:
    vehicle: config.Vehicle
    env: config.Environment
    scenario: config.Scenario
    settings: config.Guidance
    case: Case
    K: int
    params: np.ndarray = field(init=False)
    scaling: Scaling = field(init=False)
    consts: ProblemConstants = field(init=False)
    # per-node lit / coast bounds (gnc.guidance.thrust_schedule.ThrustSchedule); None: Eq. 12's own
    thrust_schedule: object = field(default=None, init=False, repr=False, compare=False)
    # floor on the paper loop's virtual-control weight w_nu (gnc.guidance.continuation's rescue raises it)
    nu_weight_floor: float = field(default=0.0, init=False, repr=False, compare=False)

    def __post_init__(self):
        if self.K < 3:
            raise config.ConfigError(f"nodes: K must be >= 3 (got {self.K})")
        self.params = pack_params(self.vehicle, self.env)
        eng = self.vehicle.engine
        s = self.settings
        if s.algorithm != "paper":
            self.scaling = Scaling.for_problem(self.vehicle, self.scenario)
        else:       # the paper loop's fixed scaling (reproduces Table 1 of earlier versions)
            self.scaling = Scaling.from_values(self.vehicle.mass.wet_mass_kg, s.scale_length_m, s.scale_speed_m_s,
                                               s.scale_omega_rad_s, eng.thrust_max_n, self.scenario.tof_guess_s)
        sc = self.scaling
        tilt = np.radians(self.vehicle.limits.tilt_max_deg)
        self.consts = ProblemConstants(
            m_dry_hat=self.vehicle.mass.dry_mass_kg / sc.x[I_M],
            t_min_hat=eng.thrust_min_n / sc.u,
            t_vac_min_hat=(eng.thrust_vac_min_n if s.throttle_floor else 0.0) / sc.u,
            t_max_hat=eng.thrust_max_n / sc.u,
            cos_gimbal=float(np.cos(np.radians(eng.gimbal_max_deg))),
            tan_glide=float(np.tan(np.radians(self.scenario.glide_slope_deg))),
            tilt_cone=float(np.sqrt((1.0 - np.cos(tilt)) / 2.0)),
            omega_max_hat=np.radians(self.vehicle.limits.omega_max_deg_s) / sc.x[I_W],
        )

    @classmethod
    def from_files(cls, case: str = "SCVxTime1", nodes: int | None = None, vehicle=None, environment=None,
                   scenario=None, guidance=None) -> "GuidanceProblem":
        """Load the shipped (or given) TOML files; ``nodes`` overrides the K of the guidance settings.

        Parameters
        ----------
        case : str
            Table 1 case name (:data:`gnc.guidance.cases.CASES`).
        nodes : int, optional
            K (Eq. 4); default: the guidance settings'.
        vehicle, environment, scenario, guidance : path, optional
            TOML files replacing the shipped ones.

        Returns
        -------
        GuidanceProblem
        """
        g = config.load_guidance(guidance)
        v, sc = config.load_vehicle(vehicle), config.load_scenario(scenario)
        check_initial_mass(v, sc, scenario or config.data_path("scenario_table2.toml"))
        return cls(v, config.load_environment(environment), sc, g, get_case(case),
                   int(nodes if nodes is not None else g.nodes))

    def structure(self, q0_fixed: bool) -> Structure:
        return Structure(K=self.K, lossless=self.case.lossless, cost=self.case.cost, q0_fixed=q0_fixed,
                         slew=self.vehicle.engine.thrust_slew_max_n_s > 0, stc=self.settings.stc_enable,
                         final_axial=self.scenario.final_thrust_axial,
                         # PTR's trust region is its quadratic cost: the Eq. 19-20 rows could never bind
                         # (tests/unit/gnc/test_socp.py); the paper loop keeps them
                         trust_rows=self.settings.algorithm != "ptr")

    @property
    def weights(self) -> config.Weights:
        return self.settings.weights(self.case.weight_set)

    @property
    def stc_scale(self) -> float:
        """Scale of h_alpha (Pa m/s) in the scaled SOCP."""
        return self.scenario.q_max_pa * float(self.scaling.x[I_V])

    def sigma_bounds(self, x0: np.ndarray, xf: np.ndarray) -> tuple[float, float]:
        """Time-of-flight bounds (s) of a solve from ``x0`` to ``xf``: :func:`gnc.guidance.scaling.sigma_bounds`
        (PTR), or the paper loop's fixed ``sigma_min_s`` / ``sigma_max_s``."""
        if self.settings.algorithm == "paper":
            return self.settings.sigma_min_s, self.settings.sigma_max_s
        return sigma_bounds(x0, xf, self.vehicle, self.env.g0_m_s2)

    def final_state(self) -> np.ndarray:
        f = self.scenario.final
        x = np.zeros(NX)
        x[I_R:I_R + 3] = f.r_I_m
        x[I_V:I_V + 3] = f.v_I_m_s
        x[I_Q:I_Q + 4] = f.q_BI
        x[I_W:I_W + 3] = f.omega_B_rad_s
        return x

    def initial_state(self) -> tuple[np.ndarray, bool]:
        """Scenario initial state and whether its attitude is fixed (identity placeholder when free).

        Returns
        -------
        x0 : numpy.ndarray
            (NX,) state: mass, r_I, v_I, q_BI (scalar-last), omega_B.
        q0_fixed : bool
            True when the scenario imposes the initial attitude (pass it to ``SCvxGuidance.solve``).
        """
        i = self.scenario.initial
        x = np.zeros(NX)
        x[I_M] = i.mass_kg
        x[I_R:I_R + 3] = i.r_I_m
        x[I_V:I_V + 3] = i.v_I_m_s
        x[I_Q:I_Q + 4] = i.q_BI if i.q_BI is not None else (0.0, 0.0, 0.0, 1.0)
        x[I_W:I_W + 3] = i.omega_B_rad_s
        return x, i.q_BI is not None


# ---------------------------------------------------------------------------------------------- Eq. 10 / 17
@njit(cache=True)
def stc_linearisation(X, atm, q_max, cos_alpha_max, h_scale, dx, coef, bvec, hval):
    """Linearised state-triggered AoA constraint, Eq. 17, at every node of the reference ``X`` (physical).

    ``h_alpha = -min(g_alpha, 0) c_alpha`` with ``g_alpha = Q_max - rho |v|^2 / 2`` (trigger) and
    ``c_alpha = e1 . C_BI v + cos(alpha_max) |v|`` (Eq. 10).  Where triggered (``g_alpha < 0``) the row is
    ``sum_j coef_j x_hat_j - beta <= bvec`` with ``coef = grad h * D_x / h_scale`` over ``(r_x, v, q)``; elsewhere
    the row is all zeros.  ``hval`` receives ``h_alpha / h_scale`` (>= 0 means violated when > 0).
    """
    K = X.shape[0]
    for k in range(K):
        h = X[k, 1]
        v = X[k, 4:7]
        q = X[k, 7:11]
        rho, drho, _p, _dp, _a = atmosphere_state(int(atm[0]), h, atm[1], atm[2], atm[3])
        v2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
        speed = np.sqrt(v2 + 1e-12)
        g = q_max - 0.5 * rho * v2
        q1, q2, q3, q4 = q[0], q[1], q[2], q[3]
        # first column of C_IB: body x axis in inertial; e1 . C_BI v = C_IB[:,0] . v
        c0 = 1.0 - 2.0 * (q2 * q2 + q3 * q3)
        c1 = 2.0 * (q1 * q2 + q3 * q4)
        c2 = 2.0 * (q1 * q3 - q2 * q4)
        vb = c0 * v[0] + c1 * v[1] + c2 * v[2]
        c = vb + cos_alpha_max * speed
        for j in range(8):
            coef[k, j] = 0.0
        bvec[k] = 0.0
        if g >= 0.0:
            hval[k] = 0.0
            continue
        hv = -g * c
        hval[k] = hv / h_scale
        # gradients of g and c (written straight into the row: no scratch arrays)
        dg_dh = -0.5 * drho * v2
        coef[k, 0] = -dg_dh * c * dx[1] / h_scale
        for i in range(3):
            col = c0 if i == 0 else (c1 if i == 1 else c2)
            dc_dvi = col + cos_alpha_max * v[i] / speed
            coef[k, 1 + i] = -(-rho * v[i] * c + g * dc_dvi) * dx[4 + i] / h_scale
        # d(v_B,x)/dq, times -g
        coef[k, 4] = -g * (2.0 * q2 * v[1] + 2.0 * q3 * v[2]) * dx[7] / h_scale
        coef[k, 5] = -g * (-4.0 * q2 * v[0] + 2.0 * q1 * v[1] - 2.0 * q4 * v[2]) * dx[8] / h_scale
        coef[k, 6] = -g * (-4.0 * q3 * v[0] + 2.0 * q4 * v[1] + 2.0 * q1 * v[2]) * dx[9] / h_scale
        coef[k, 7] = -g * (2.0 * q3 * v[1] - 2.0 * q2 * v[2]) * dx[10] / h_scale
        acc = coef[k, 0] * X[k, 1] / dx[1]
        for j in range(1, 4):
            acc += coef[k, j] * X[k, 3 + j] / dx[3 + j]
        for j in range(4, 8):
            acc += coef[k, j] * X[k, 3 + j] / dx[3 + j]
        bvec[k] = acc - hv / h_scale


@njit(cache=True)
def aoa_linearisation(X, atm, q_max, q_trigger, cos_alpha_max, h_scale, dx, active, own, coef, bvec, hval, trig):
    """The AoA bound of Eq. 10 on a latched trigger set, linearised (the PTR loop's form of Eq. 17).

    Nodes ``k`` of ``X`` (physical) with ``active[k] > 0`` (or, with ``own``, ``Q_k > q_trigger``) get the row
    ``Q_max c_alpha(x_k) / h_scale <= beta_k`` linearised about ``x_k`` (``c_alpha = e1 . C_BI v + cos(alpha_max)
    |v|``, Eq. 10: the angle of attack bound itself); the other rows are all zeros.  ``trig[k]`` receives 1 where
    ``Q_k > q_trigger`` (``Q_max`` less a margin that bounds nodes about to cross; the caller latches it),
    ``hval`` the row's value at ``X`` (> 0: violated).  A candidate is evaluated on its reference's rows
    (``own`` False), so the merit of the ratio test sees the constraint the subproblem saw.

    Why not Eq. 17's product ``-min(g, 0) c``: its gradient vanishes at ``Q = Q_max`` and jumps with the trigger,
    so nodes near ``Q_max`` toggle between "free" and "bounded" from one iterate to the next and the step never
    settles (the chattering of SCVX-NOTES).  A node once triggered stays bounded (``latched``), so the set only
    grows and the loop settles; the price is conservatism at nodes that crossed ``Q_max`` on the way and ended
    below it.  Guarded by ``tests/unit/gnc/guidance/test_aoa.py``.
    """
    K = X.shape[0]
    for k in range(K):
        v = X[k, 4:7]
        q = X[k, 7:11]
        rho = atmosphere_state(int(atm[0]), X[k, 1], atm[1], atm[2], atm[3])[0]
        v2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
        trig[k] = 1.0 if 0.5 * rho * v2 > q_trigger else 0.0
        for j in range(8):
            coef[k, j] = 0.0
        bvec[k] = 0.0
        hval[k] = 0.0
        if active[k] == 0.0 and not (own and trig[k] > 0.0):
            continue
        speed = np.sqrt(v2 + 1e-12)
        q1, q2, q3, q4 = q[0], q[1], q[2], q[3]
        c0 = 1.0 - 2.0 * (q2 * q2 + q3 * q3)
        c1 = 2.0 * (q1 * q2 + q3 * q4)
        c2 = 2.0 * (q1 * q3 - q2 * q4)
        c = c0 * v[0] + c1 * v[1] + c2 * v[2] + cos_alpha_max * speed
        f = q_max / h_scale
        hval[k] = f * c
        for i in range(3):
            col = c0 if i == 0 else (c1 if i == 1 else c2)
            coef[k, 1 + i] = f * (col + cos_alpha_max * v[i] / speed) * dx[4 + i]
        coef[k, 4] = f * (2.0 * q2 * v[1] + 2.0 * q3 * v[2]) * dx[7]
        coef[k, 5] = f * (-4.0 * q2 * v[0] + 2.0 * q1 * v[1] - 2.0 * q4 * v[2]) * dx[8]
        coef[k, 6] = f * (-4.0 * q3 * v[0] + 2.0 * q4 * v[1] + 2.0 * q1 * v[2]) * dx[9]
        coef[k, 7] = f * (2.0 * q3 * v[1] - 2.0 * q2 * v[2]) * dx[10]
        acc = 0.0
        for j in range(1, 4):
            acc += coef[k, j] * X[k, 3 + j] / dx[3 + j]
        for j in range(4, 8):
            acc += coef[k, j] * X[k, 3 + j] / dx[3 + j]
        bvec[k] = acc - hval[k]


def dynamic_pressure(problem: GuidanceProblem, X: np.ndarray) -> np.ndarray:
    """Q = rho |v|^2 / 2 at each node (Eq. 2, no wind on board)."""
    p = problem.params
    out = np.empty(X.shape[0])
    for k in range(X.shape[0]):
        rho = atmosphere_state(int(p[P_ATM]), X[k, I_R], p[P_RHO0], p[P_P0], p[P_HSCALE])[0]
        out[k] = 0.5 * rho * float(X[k, I_V:I_V + 3] @ X[k, I_V:I_V + 3])
    return out


def angle_of_attack(X: np.ndarray) -> np.ndarray:
    """alpha: angle between x_B and v_I (rad), pi when falling engine first (gnc.frames)."""
    out = np.empty(X.shape[0])
    for k in range(X.shape[0]):
        xb = dcm_IB(X[k, I_Q:I_Q + 4])[:, 0]
        v = X[k, I_V:I_V + 3]
        s = np.linalg.norm(v)
        out[k] = np.arccos(np.clip(xb @ v / s, -1.0, 1.0)) if s > 1e-9 else np.pi
    return out


# ---------------------------------------------------------------------------------------------- costs
@functools.lru_cache(maxsize=16)
def trapezoid_weights(K: int) -> np.ndarray:
    """Weights of the full trapezoid rule on K uniform nodes of a unit interval (Eq. 25, see note); one
    read-only array per K (the SCvx merit evaluates it every iteration)."""
    w = np.full(K, 1.0 / (K - 1))
    w[0] = w[-1] = 0.5 / (K - 1)
    w.flags.writeable = False
    return w


def thrust_integral(U: np.ndarray, sigma: float, Gamma: np.ndarray | None = None) -> float:
    """Eq. 24-25: int |T| dt over the flight (N s), trapezoid on the nodes; with Gamma if lossless."""
    mag = Gamma if Gamma is not None else np.linalg.norm(U, axis=1)
    return float(sigma * trapezoid_weights(U.shape[0]) @ mag)


def usage_weight(problem: GuidanceProblem) -> float:
    """Weight of the thrust-usage term sigma * int |T| dtau in the SCvx objective (scaled).

    Eq. 25 for Thrust (1), Eq. 26 for Hybrid (w_T), and for the lossless Time/Mass cases the small price on
    int Gamma dt that keeps the Eq. 27 relaxation tight (``lossless_tightening_weight``); 0 otherwise.
    """
    cost, s = problem.case.cost, problem.settings
    if cost == "Thrust":
        return 1.0
    if cost == "Hybrid":
        return s.w_T
    return s.lossless_tightening_weight if problem.case.lossless else 0.0


def usage(problem: GuidanceProblem, U, Gamma=None) -> float:
    """Trapezoid sum of |T_hat| (or Gamma_hat when lossless) over the nodes of the unit interval (Eq. 25)."""
    mag = Gamma if problem.case.lossless else np.linalg.norm(U, axis=1)
    return float(trapezoid_weights(U.shape[0]) @ mag) / problem.scaling.u


def objective(problem: GuidanceProblem, X, U, sigma, Gamma=None) -> float:
    """The SCvx objective without the penalty terms J_w: the case's cost (Eqs. 21, 23, 25, 26) plus the
    lossless tightening term, evaluated exactly (the nonlinear merit of the ratio test uses this)."""
    sc = problem.scaling
    out = 0.0
    cost = problem.case.cost
    if cost == "Time":
        out += sigma / sc.sigma
    if cost in ("Mass", "Hybrid"):
        out -= (problem.settings.w_m if cost == "Hybrid" else 1.0) * X[-1, I_M] / sc.x[I_M]
    w = usage_weight(problem)
    if w:
        out += w * (sigma / sc.sigma) * usage(problem, U, Gamma)
    return out


def objective_model(problem: GuidanceProblem, X, U, sigma, Gamma, sigma_bar, usage_bar) -> float:
    """:func:`objective` as the subproblem sees it: the bilinear ``sigma * usage`` expanded to first order
    about the reference, ``sigma_bar * usage + (sigma - sigma_bar) * usage_bar`` (Eq. 25 keeps
    ``sigma^{i-1}``; its sigma-derivative is added so the model agrees with the objective to first order)."""
    sc = problem.scaling
    w = usage_weight(problem)
    exact = objective(problem, X, U, sigma, Gamma)
    if not w:
        return exact
    u = usage(problem, U, Gamma)
    return exact - w * (sigma / sc.sigma) * u + w * ((sigma_bar / sc.sigma) * u
                                                      + ((sigma - sigma_bar) / sc.sigma) * usage_bar)


def trajectory_cost(problem: GuidanceProblem, X, U, sigma, Gamma=None) -> float:
    """The case's own cost (Eqs. 21, 23, 25, 26) in scaled units, without the SCvx penalty terms J_w."""
    sc = problem.scaling
    cost = problem.case.cost
    if cost == "Time":
        return sigma / sc.sigma
    mass_term = -X[-1, I_M] / sc.x[I_M]
    if cost == "Mass":
        return mass_term
    thrust_term = thrust_integral(U, sigma, Gamma) / (sc.u * sc.sigma)
    if cost == "Thrust":
        return thrust_term
    s = problem.settings
    return s.w_m * mass_term + s.w_T * thrust_term


# ------------------------------------------------------------------------------------- Eq. 12 / 18 floor
@njit(cache=True)
def thrust_lower_bounds(X, params, t_min_hat, t_vac_min_hat, u_scale, out):
    """Scaled lower bound of the thrust magnitude at each node of the reference ``X`` (physical), into ``out``.

    ``max(T_min, T_vac_min - A_e P_amb(h_k))`` / ``u_scale``: Eq. 12's ``Gamma >= T_min`` (lossless) or Eq. 18's
    linearised ``|T| >= T_min`` (SCVx) with the paper's constant ``T_min`` raised to the lit engine's
    deep-throttle floor, whose net thrust depends on the ambient pressure (Eq. 1's back-pressure term).  The
    altitude is the reference's, so the bound is exact at convergence.  ``t_vac_min_hat = 0``: the paper's bound.
    """
    for k in range(X.shape[0]):
        lo = t_min_hat
        if t_vac_min_hat > 0.0:
            _rho, _drho, P, _dP, _a = atmosphere_state(int(params[P_ATM]), X[k, I_R], params[P_RHO0],
                                                       params[P_P0], params[P_HSCALE])
            f = t_vac_min_hat - params[P_AE] * P / u_scale
            if f > lo:
                lo = f
        out[k] = lo


def thrust_floor_n(problem: "GuidanceProblem", X, schedule="problem") -> np.ndarray:
    """Per-node lower bound of the thrust magnitude (N) on trajectory ``X``: the ``schedule``'s (a
    ThrustSchedule; None: Eq. 12's own; ``"problem"``: ``problem.thrust_schedule``)."""
    schedule = problem.thrust_schedule if isinstance(schedule, str) else schedule
    if schedule is not None:
        return schedule.floor_n(problem, X)
    out = np.empty(X.shape[0])
    c = problem.consts
    thrust_lower_bounds(np.ascontiguousarray(X, dtype=float), problem.params, c.t_min_hat, c.t_vac_min_hat,
                        problem.scaling.u, out)
    return out * problem.scaling.u


# ---------------------------------------------------------------------------------------------- checks
STC_TRIGGER_TOL = 1e-3   # Eq. 10 check: triggered where Q > Q_max (1 + tol); see constraint_violations


def constraint_violations(problem: GuidanceProblem, X, U, Gamma=None, schedule="problem") -> dict[str, float]:
    """Largest violation of each constraint over the nodes, in the constraint's own unit (<= 0 means met).

    Keys: mass (kg, Eq. 5), glide_slope (m, Eq. 6), tilt (rad, Eq. 7), omega (rad/s, Eq. 8), quat_norm
    (|1 - |q||, Eq. 9), aoa (rad above alpha_max where Q > Q_max, Eq. 10), gimbal (rad, Eq. 11), thrust_max
    and thrust_min (N, Eq. 12, against :func:`thrust_floor_n` of ``schedule``, as there).

    The state-triggered constraint is checked where ``Q > Q_max (1 + STC_TRIGGER_TOL)``: its trigger is
    linearised about the previous iterate (Eq. 17), so a node converging onto ``Q = Q_max`` from below may end
    a few pascals above it with the constraint not imposed -- ``h_alpha`` itself is then of the order of that
    overshoot times ``c_alpha``, i.e. negligible, while the angle it would bound is not.
    """
    v = problem.vehicle
    sc = problem.scenario
    sch = problem.thrust_schedule if isinstance(schedule, str) else schedule
    r = X[:, I_R:I_R + 3]
    q = X[:, I_Q:I_Q + 4]
    Tn = np.linalg.norm(U, axis=1)
    tilt = np.arccos(np.clip(1.0 - 2.0 * (q[:, 1] ** 2 + q[:, 2] ** 2), -1.0, 1.0))
    gimbal = np.arccos(np.clip(U[:, 0] / np.maximum(Tn, 1e-9), -1.0, 1.0))
    gimbal[Tn < 1e-6 * v.engine.thrust_max_n] = 0.0
    Q = dynamic_pressure(problem, X)
    alpha = angle_of_attack(X)
    trig = Q > sc.q_max_pa * (1.0 + STC_TRIGGER_TOL)
    aoa = np.where(trig, (np.pi - alpha) - np.radians(sc.alpha_max_deg), -np.inf)
    return {
        "mass": float(np.max(v.mass.dry_mass_kg - X[:, I_M])),
        "glide_slope": float(np.max(np.tan(np.radians(sc.glide_slope_deg)) * np.linalg.norm(r[:, 1:], axis=1)
                                    - r[:, 0])),
        "tilt": float(np.max(tilt - np.radians(v.limits.tilt_max_deg))),
        "omega": float(np.max(np.linalg.norm(X[:, I_W:I_W + 3], axis=1) - np.radians(v.limits.omega_max_deg_s))),
        "quat_norm": float(np.max(np.abs(1.0 - np.linalg.norm(q, axis=1)))),
        "aoa": float(np.max(aoa)) if np.any(trig) else -np.inf,
        "gimbal": float(np.max(gimbal - np.radians(v.engine.gimbal_max_deg))),
        "thrust_max": float(np.max(Tn - (v.engine.thrust_max_n if sch is None else sch.ceiling_n(problem, X)))),
        "thrust_min": float(np.max(thrust_floor_n(problem, X, sch) - (Gamma if Gamma is not None else Tn))),
    }
