"""What one envelope point runs on a worker: a guidance solve (:func:`solve_point`) or a closed-loop flight
(:func:`fly_point`), each ``fn(EnvelopeInputs) -> dict`` of metrics (the run-function contract of
:mod:`ground_sim.montecarlo.runners`, so the Monte Carlo executors and :func:`execute_run` carry them).

Guidance solves use the shipped vehicle, environment and guidance settings and the scenario of the point
(:func:`ground_sim.envelope.grid.point_scenario`) with, by default, the flight software's own angle-of-attack
settings (``flight_sw/data/fsw.toml``, ``stc_q_max_pa`` / ``stc_alpha_max_deg``) applied as the flight
software applies them.  A plan passes the re-integration check when every interval, re-integrated from its
node with 4x the guidance's RK4 sub-steps (6-DoF, :func:`gnc.guidance.discretize.discretize`; LCvx: the exact
point mass, :func:`gnc.guidance.lcvx_model.point_mass_defects`), ends within the grid's ``[check]``
tolerances of the next node.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

__all__ = ["EnvelopeInputs", "solve_point", "fly_point", "SOLVE_FUNCTION", "FLY_FUNCTION", "reintegration_defects",
           "count_ignitions", "safe_landing_metrics", "handover_metrics", "failure_reason"]

SOLVE_FUNCTION = "ground_sim.envelope.runner:solve_point"
FLY_FUNCTION = "ground_sim.envelope.runner:fly_point"


@dataclass(frozen=True)
class EnvelopeInputs:
    """One point of one case (picklable; everything a worker needs)."""
    index: int                 # global index: case_index * n_points + point_index
    point_index: int
    case: str
    point: tuple               # values of ground_sim.envelope.grid.DIMENSIONS, in order
    planner: str = "scvx"      # "scvx" | "lcvx"
    nodes: int | None = None
    fsw_aoa: bool = True       # the flight software's AoA settings (else the scenario's)
    check: tuple = (5.0, 1.0, 5.0)         # position m, velocity m/s, mass kg
    landing: tuple = (10.0, 2.0)           # lateral error m, speed m/s (closed loop)
    budget_s: float = 120.0    # SCvx wall-clock budget (large: the iteration cap bounds a solve)
    guidance_file: str | None = None   # guidance settings TOML (default gnc/data/guidance.toml)
    t_max_s: float = 200.0     # closed loop: simulated time limit

    def point_dict(self) -> dict:
        from ground_sim.envelope.grid import DIMENSIONS
        return dict(zip(DIMENSIONS, self.point))

    def flat(self) -> dict:
        """The input columns of the results table (``in.*``)."""
        out = {"case": self.case, "point": self.point_index, "planner": self.planner}
        out.update({f"in.{k}": v for k, v in self.point_dict().items()})
        return out


def _scenario(inputs: EnvelopeInputs):
    from gnc import config
    from ground_sim.envelope.grid import point_scenario
    sc = point_scenario(config.load_scenario(), inputs.point_dict())
    if inputs.fsw_aoa:
        from flight_sw.params import load_fsw
        sc = load_fsw().guidance.tuned_scenario(sc)
    return sc


_GUIDANCE: dict = {}


def _guidance(case: str, nodes, scenario, guidance_file=None):
    """One SCvxGuidance per (case, K, AoA settings) and worker: the kernels load once, the solver structures
    are re-used (only x0 differs between points; the scenario's AoA limits are the same for all)."""
    from gnc import config
    from gnc.guidance.cases import get_case
    from gnc.guidance.problem import GuidanceProblem
    from gnc.guidance.scvx import SCvxGuidance
    key = (case, nodes, scenario.q_max_pa, scenario.alpha_max_deg, guidance_file)
    if key not in _GUIDANCE:
        settings = config.load_guidance(guidance_file)
        pr = GuidanceProblem(config.load_vehicle(), config.load_environment(), scenario, settings, get_case(case),
                             int(nodes or settings.nodes))
        _GUIDANCE[key] = SCvxGuidance(pr)
    return _GUIDANCE[key]


def _x0(scenario) -> np.ndarray:
    from gnc.models.dynamics import I_M, I_Q, I_R, I_V, I_W, NX
    ini = scenario.initial
    x0 = np.zeros(NX)
    x0[I_M], x0[I_R:I_R + 3], x0[I_V:I_V + 3] = ini.mass_kg, ini.r_I_m, ini.v_I_m_s
    x0[I_Q + 3] = 1.0
    x0[I_W:I_W + 3] = ini.omega_B_rad_s
    return x0


def reintegration_defects(problem, X, U, sigma, substep_factor: int = 4) -> dict:
    """Largest interval defects of a 6-DoF plan re-integrated through Eq. 1 (RK4, ``substep_factor`` x the
    guidance's sub-steps, first-order-hold thrust, constant c_ax): position (m), velocity (m/s), mass (kg)."""
    from gnc.guidance.discretize import Workspace, discretize
    from gnc.models.dynamics import I_M, I_R, I_V
    ws = Workspace(problem.K)
    cax = np.full(problem.K, problem.vehicle.aero.c_ax)
    discretize(ws, X, U, sigma, cax, problem.params, substep_factor * problem.settings.integration_substeps)
    d = X[1:] - ws.x_prop
    return {"position_m": float(np.max(np.linalg.norm(d[:, I_R:I_R + 3], axis=1))),
            "velocity_m_s": float(np.max(np.linalg.norm(d[:, I_V:I_V + 3], axis=1))),
            "mass_kg": float(np.max(np.abs(d[:, I_M])))}


def _passes(defects: dict, check: tuple) -> bool:
    return bool(defects) and all(np.isfinite(v) for v in defects.values()) and (
        defects["position_m"] <= check[0] and defects["velocity_m_s"] <= check[1] and defects["mass_kg"] <= check[2])


def _num(x):
    x = float(x)
    return x if math.isfinite(x) else None


def solve_point(inputs: EnvelopeInputs) -> dict:
    """Guidance solve of one point -> status, iterations (SCvx) or SOCP solves (LCvx), solve time, ToF, m_f,
    worst re-integration defects and whether the plan passes the check."""
    sc = _scenario(inputs)
    x0 = _x0(sc)
    if inputs.planner == "lcvx":
        from gnc.guidance.lcvx import problem_from_guidance, solve_lcvx
        g = _guidance(inputs.case, inputs.nodes, sc, inputs.guidance_file)
        sol = solve_lcvx(problem_from_guidance(g.problem, x0, aoa=g.problem.settings.stc_enable))
        ok = sol.status == "converged"
        return {"status": sol.status, "converged": ok, "message": sol.message, "iterations": sol.n_solves,
                "solve_time_s": sol.solve_time_s, "tof_s": _num(sol.t_f), "final_mass_kg": _num(sol.final_mass_kg),
                "socp_time_median_s": float(np.median(sol.socp_times_s)) if sol.socp_times_s else None,
                **{f"defect_{k}": _num(v) for k, v in sol.defects.items()},
                "passes_check": ok and _passes(sol.defects, inputs.check), "check_model": "point-mass"}
    from gnc.guidance.problem import constraint_violations
    g = _guidance(inputs.case, inputs.nodes, sc, inputs.guidance_file)
    t0 = time.perf_counter()
    res = g.solve(x0, q0_fixed=False, budget_s=inputs.budget_s)
    out = {"status": res.status, "converged": res.converged, "message": res.message, "iterations": res.iterations,
           "solve_time_s": time.perf_counter() - t0, "tof_s": _num(res.tof_s), "final_mass_kg": _num(res.final_mass_kg),
           "max_virtual_control": _num(res.max_virtual_control), "check_model": "6dof"}
    if res.X.size and np.all(np.isfinite(res.X)):
        # the guidance result's own re-integration defects when it has them (per quantity, physical units),
        # else re-integrated here
        public = getattr(res, "reintegration_defects", None)
        if public and all(k in public for k in ("position_m", "velocity_m_s", "mass_kg")):
            d = {k: float(public[k]) for k in ("position_m", "velocity_m_s", "mass_kg")}
            out["check_model"] = "6dof (GuidanceResult.reintegration_defects)"
            out["reintegration_defect_rel"] = _num(getattr(res, "reintegration_defect", float("nan")))
        else:
            d = reintegration_defects(g.problem, res.X, res.U, res.sigma_s)
        out.update({f"defect_{k}": v for k, v in d.items()})
        out["passes_check"] = bool(res.converged and _passes(d, inputs.check))
        viol = constraint_violations(g.problem, res.X, res.U, res.Gamma)
        out["aoa_excess_deg"] = _num(math.degrees(viol["aoa"])) if np.isfinite(viol["aoa"]) else None
    else:
        out["passes_check"] = False
    return out


def count_ignitions(thrust_cmd) -> int:
    """Number of times the commanded thrust goes from zero to lit (the first sample lit counts as one)."""
    lit = np.asarray(thrust_cmd, float) > 0.0
    lit = lit[np.isfinite(np.asarray(thrust_cmd, float))] if lit.size else lit
    if not lit.size:
        return 0
    return int(lit[0]) + int(np.count_nonzero(lit[1:] & ~lit[:-1]))


def fly_point(inputs: EnvelopeInputs) -> dict:
    """Closed-loop flight of one point through the SIL (flight software in deterministic guidance mode, no
    wind, drag aero) -> landed within the grid's criteria or the safe-mode reason, final mass, lateral error,
    speed, tilt, ignitions (commanded, from the 10 Hz telemetry)."""
    from flight_sw.params import load_fsw
    from gnc import config
    from ground_sim import sil
    from ground_sim.envelope.grid import point_scenario
    sc = point_scenario(config.load_scenario(), inputs.point_dict())
    res = sil.run_sil(sil.SilConfig(case=inputs.case, scenario=sc, fsw=load_fsw().deterministic(), wind="none",
                                    t_max_s=inputs.t_max_s))
    s = res.summary
    ps = res.plant.summary()
    touchdown = s["ended_by"] == "touchdown"
    lat, spd = s["lateral_error_m"], s["final_speed_m_s"]
    landed = bool(touchdown and lat is not None and spd is not None and lat <= inputs.landing[0]
                  and spd <= inputs.landing[1])
    ign = ps.get("ignitions")
    if ign is None:
        ign = count_ignitions(res.fsw.telemetry.column("thrust_cmd_vac_n"))
    safe = safe_landing_metrics(res, inputs.landing)
    safe.update(handover_metrics(res))
    soft = safe["safe_soft_at_site"]
    # issue 13's exception to "landed": soft at the point the LCvx landing-error plan predicted, the pad proven
    # out of reach by it; a soft landing at the terminal phase's own off-pad site is recorded apart
    status = "landed" if landed else (
        "safe-landing" if soft and safe["safe_by"] == "lcvx" and safe["safe_reachable"] is False else
        "off-pad-landing" if soft else ("safe" if s["final_mode"] == "safe" else s["ended_by"]))
    out = {"status": status, "converged": landed, "landed": landed, "ended_by": s["ended_by"],
            "final_mode": s["final_mode"], "safe_reason": s["safe_reason"], "final_mass_kg": s["final_mass_kg"],
            "lateral_error_m": lat, "final_speed_m_s": spd, "tilt_at_touchdown_deg": s["tilt_at_touchdown_deg"],
            "ignitions": int(ign), "guidance_updates": s["guidance_updates"],
            "guidance_rejected": s["guidance_rejected"], "lcvx_plans": s.get("lcvx_plans"),
            "touchdown_time_s": s["touchdown_time_s"], "sim_wall_s": s["wall_time_s"], **safe}
    out["failure_reason"] = failure_reason(out, inputs.landing)
    return out


def handover_metrics(res) -> dict:
    """The state the powered descent handed over in (issue 13: the terminal phase is to take over only from a
    state it can land from): time, mode entered (``terminal`` or ``safe``), altitude, vertical speed,
    horizontal distance from the pad and horizontal speed, from the truth record nearest the first transition
    out of the powered descent (all None when there was none)."""
    out = {"handover_t_s": None, "handover_to": None, "handover_altitude_m": None,
           "handover_vertical_speed_m_s": None, "handover_lateral_m": None, "handover_lateral_speed_m_s": None}
    tr = next((t for t in res.summary["transitions"] if t["from"] == "powered_descent"), None)
    if tr is None or not len(res.truth):
        return out
    cols = list(res.truth_columns)
    row = res.truth[int(np.argmin(np.abs(res.truth[:, cols.index("t_s")] - tr["t_s"])))]
    c = {k: row[cols.index(k)] for k in ("r_x_m", "r_y_m", "r_z_m", "v_x_m_s", "v_y_m_s", "v_z_m_s")}
    out.update({"handover_t_s": float(tr["t_s"]), "handover_to": tr["to"], "handover_altitude_m": float(c["r_x_m"]),
                "handover_vertical_speed_m_s": float(c["v_x_m_s"]),
                "handover_lateral_m": float(math.hypot(c["r_y_m"], c["r_z_m"])),
                "handover_lateral_speed_m_s": float(math.hypot(c["v_y_m_s"], c["v_z_m_s"]))})
    return out


def failure_reason(row: dict, landing: tuple) -> str:
    """Why a closed-loop point is not ``landed`` (empty when it is), one short phrase from its metrics: the
    plant's ending when it was not a touchdown, else what missed (soft at the predicted point, off-pad soft,
    hard, off target) with the numbers and, for safe mode, its reason."""
    if row.get("landed"):
        return ""
    ended = row.get("ended_by")
    safe = f"; safe: {row['safe_reason']}" if row.get("safe_reason") else ""
    if ended != "touchdown":
        return f"ended by {ended}{safe}"
    lat, spd = row.get("lateral_error_m"), row.get("final_speed_m_s")
    what = ("soft at the predicted point" if row.get("safe_soft_at_site") else
            "hard touchdown" if spd is not None and spd > landing[1] else "off target")
    return f"{what} ({lat:.0f} m, {spd:.1f} m/s){safe}"


def safe_landing_metrics(res, landing: tuple, tilt_max_deg: float = 5.0) -> dict:
    """Safe mode's defined landing in one flight (issue 13): the point it predicted (the controller's landing
    site at the end: the LCvx landing point or the terminal phase's off-pad site) and by whom (``safe_by``), the
    touchdown's distance from it, the fastest climb after safe mode was entered, and whether it was soft at the predicted point (touchdown
    within ``landing`` = (distance m, speed m/s) of it, tilt <= ``tilt_max_deg``, a reason recorded, no climb
    faster than the LCvx planner allows)."""
    from flight_sw.fallback import LcvxPlanner
    s = res.summary
    out = {"safe_site_yz_m": None, "safe_site_miss_m": None, "safe_max_climb_m_s": None,
           "safe_reachable": None, "safe_by": None, "safe_soft_at_site": False}
    t_safe = next((t["t_s"] for t in s["transitions"] if t["to"] == "safe"), None)
    if t_safe is None:
        return out
    cols = list(res.truth_columns)
    tr = res.truth
    t = tr[:, cols.index("t_s")]
    after = t >= t_safe
    site = [float(v) for v in res.fsw.controller.site_yz_m]
    out["safe_site_yz_m"] = site
    lc = res.fsw.fallback.planner
    out["safe_by"] = ("terminal-off-pad" if res.fsw.controller.off_pad else
                      "lcvx" if lc.objective == "landing-error" else "none")
    out["safe_reachable"] = lc.reachable if lc.objective == "landing-error" else None
    out["safe_max_climb_m_s"] = float(np.max(tr[after, cols.index("v_x_m_s")])) if after.any() else None
    if s["ended_by"] == "touchdown":
        yz = tr[-1, cols.index("r_y_m"):cols.index("r_z_m") + 1]
        miss = float(np.hypot(yz[0] - site[0], yz[1] - site[1]))
        out["safe_site_miss_m"] = miss
        tilt = s["tilt_at_touchdown_deg"]
        out["safe_soft_at_site"] = bool(
            miss <= landing[0] and s["final_speed_m_s"] <= landing[1] and tilt is not None and tilt <= tilt_max_deg
            and bool(s["safe_reason"]) and out["safe_max_climb_m_s"] <= LcvxPlanner.CLIMB_MAX_M_S)
    return out
