"""Parameter files: TOML shipped with the package -> frozen, validated dataclasses.

Every parameter of the on-board problem lives in a TOML file (``gnc/data/*.toml``).  ``load_*`` reads one into a
frozen dataclass; a missing, unknown, mistyped or out-of-range field raises :class:`ConfigError` naming the
file and the dotted field path (``vehicle.engine.isp_s``).  Plant-only (truth) parameters live in
``ground_sim/data`` and are loaded by ``ground_sim`` with the same machinery (:mod:`gnc.params_io`).
"""
from __future__ import annotations

import typing
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gnc.params_io import (ConfigError, build, data_path, defaults_disagreeing, load_table, read_toml,
                           require)

__all__ = [
    "ConfigError", "build", "read_toml", "data_path", "load_table", "require", "defaults_disagreeing",
    "MassProps", "Engine", "Geometry", "Aero", "Limits", "Vehicle",
    "Environment", "BoundaryState", "Scenario", "Weights", "Guidance",
    "load_vehicle", "load_environment", "load_scenario", "load_guidance", "MAX_NODES",
]


#: most nodes a guidance problem may have (the paper flies K = 30; the SOCP grows as K^2 in memory)
MAX_NODES = 500


# ----------------------------------------------------------------------------------------------- vehicle
@dataclass(frozen=True)
class MassProps:
    wet_mass_kg: float
    dry_mass_kg: float
    x_cg_wet_m: float          # CG station (from gimbal, towards nose) at wet mass
    x_cg_dry_m: float          # CG station at dry mass (linear in mass in between)
    j_axial_wet_kg_m2: float   # J_A at wet mass
    j_normal_wet_kg_m2: float  # J_N at wet mass
    j_axial_dry_kg_m2: float
    j_normal_dry_kg_m2: float

    def validate(self):
        require(self.dry_mass_kg > 0, "dry_mass_kg: must be > 0")
        require(self.wet_mass_kg > self.dry_mass_kg,
                 f"wet_mass_kg: must exceed dry_mass_kg ({self.wet_mass_kg} <= {self.dry_mass_kg})")
        for n in ("j_axial_wet_kg_m2", "j_normal_wet_kg_m2", "j_axial_dry_kg_m2", "j_normal_dry_kg_m2"):
            require(getattr(self, n) > 0, f"{n}: must be > 0")
        require(self.x_cg_wet_m > 0 and self.x_cg_dry_m > 0, "x_cg_*_m: CG must lie above the gimbal (> 0)")


@dataclass(frozen=True)
class Engine:
    isp_s: float
    thrust_min_n: float
    thrust_max_n: float
    gimbal_max_deg: float
    nozzle_exit_area_m2: float
    thrust_slew_max_n_s: float = 0.0   # Eq. 30 bound; 0 disables the slew-rate constraint
    # deep-throttle floor of the lit engine (vacuum thrust, N; 0 = none): the net thrust cannot go below
    # T_vac_min - A_e P_amb(h).  Guidance imposes it only with Guidance.throttle_floor (the paper's T_min = 0)
    thrust_vac_min_n: float = 0.0

    def validate(self):
        require(self.isp_s > 0, "isp_s: must be > 0")
        require(0 <= self.thrust_vac_min_n < self.thrust_max_n,
                 "thrust_vac_min_n: must satisfy 0 <= T_vac_min < thrust_max_n")
        require(self.thrust_max_n > 0, "thrust_max_n: must be > 0")
        require(0 <= self.thrust_min_n < self.thrust_max_n, "thrust_min_n: must satisfy 0 <= T_min < T_max")
        require(0 < self.gimbal_max_deg < 90, "gimbal_max_deg: must be in (0, 90)")
        require(self.nozzle_exit_area_m2 >= 0, "nozzle_exit_area_m2: must be >= 0")
        require(self.thrust_slew_max_n_s >= 0, "thrust_slew_max_n_s: must be >= 0")


@dataclass(frozen=True)
class Geometry:
    length_m: float
    diameter_m: float
    reference_area_m2: float

    def validate(self):
        for n in ("length_m", "diameter_m", "reference_area_m2"):
            require(getattr(self, n) > 0, f"{n}: must be > 0")


@dataclass(frozen=True)
class Aero:
    c_ax: float            # Eq. 15 spherical-model coefficient
    x_cp_m: float          # CP station of the spherical model (from gimbal towards nose)
    drag_table: str = "aero/booster_aero.npz"   # Eq. 31 source (same data as the plant's tables)

    def validate(self):
        require(self.c_ax >= 0, "c_ax: must be >= 0")


@dataclass(frozen=True)
class Limits:
    tilt_max_deg: float
    omega_max_deg_s: float

    def validate(self):
        require(0 < self.tilt_max_deg <= 90, "tilt_max_deg: must be in (0, 90]")
        require(self.omega_max_deg_s > 0, "omega_max_deg_s: must be > 0")


@dataclass(frozen=True)
class Vehicle:
    name: str
    mass: MassProps
    engine: Engine
    geometry: Geometry
    aero: Aero
    limits: Limits

    def validate(self):
        require(self.mass.x_cg_wet_m < self.geometry.length_m, "mass.x_cg_wet_m: CG beyond vehicle length")


# ----------------------------------------------------------------------------------------------- environment
@dataclass(frozen=True)
class Environment:
    g0_m_s2: float = 9.80665          # standard gravity (Isp and Eq. 3)
    earth_radius_m: float = 6.371e6   # R_E of Eq. 3
    gravity: str = "inverse_square"   # "inverse_square" (Eq. 3) | "constant"
    atmosphere: str = "us76"          # "us76" | "exponential" | "none" (vacuum)
    rho0_kg_m3: float = 1.225         # exponential model only
    p0_pa: float = 101325.0           # exponential model only
    scale_height_m: float = 7200.0    # exponential model only
    back_pressure: bool = True        # A_e * P_amb term of Eq. 1

    def validate(self):
        require(self.g0_m_s2 > 0, "g0_m_s2: must be > 0")
        require(self.earth_radius_m > 0, "earth_radius_m: must be > 0")
        require(self.gravity in ("inverse_square", "constant"),
                 f"gravity: unknown model {self.gravity!r} (expected 'inverse_square' or 'constant')")
        require(self.atmosphere in ("us76", "exponential", "none"),
                 f"atmosphere: unknown model {self.atmosphere!r} (expected 'us76', 'exponential' or 'none')")
        require(self.rho0_kg_m3 >= 0 and self.p0_pa >= 0 and self.scale_height_m > 0,
                 "exponential atmosphere: rho0, p0 >= 0 and scale_height_m > 0 required")

    @property
    def atmosphere_code(self) -> int:
        return {"none": 0, "us76": 1, "exponential": 2}[self.atmosphere]


# ----------------------------------------------------------------------------------------------- scenario
@dataclass(frozen=True)
class BoundaryState:
    r_I_m: tuple[float, float, float]
    v_I_m_s: tuple[float, float, float]
    omega_B_rad_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mass_kg: typing.Optional[float] = None                      # initial: required; final: free
    q_BI: typing.Optional[tuple[float, float, float, float]] = None  # None: free (initial) / required (final)

    def validate(self):
        if self.q_BI is not None:
            n = float(np.linalg.norm(self.q_BI))
            require(abs(n - 1.0) < 1e-6, f"q_BI: must be a unit quaternion (norm {n:.6g})")


@dataclass(frozen=True)
class Scenario:
    name: str
    initial: BoundaryState
    final: BoundaryState
    glide_slope_deg: float = 10.0
    alpha_max_deg: float = 5.0
    q_max_pa: float = 4.0e4
    tof_guess_s: float = 60.0
    final_thrust_axial: bool = False   # zero gimbal at the last node (Szmuk & Acikmese 2018)

    def validate(self):
        require(self.initial.mass_kg is not None, "initial.mass_kg: required")
        require(self.initial.mass_kg > 0, "initial.mass_kg: must be > 0")
        require(self.final.q_BI is not None, "final.q_BI: required (Table 2 fixes the final attitude)")
        require(0 <= self.glide_slope_deg < 90, "glide_slope_deg: must be in [0, 90)")
        require(0 < self.alpha_max_deg < 180, "alpha_max_deg: must be in (0, 180)")
        require(self.q_max_pa > 0, "q_max_pa: must be > 0")
        require(self.tof_guess_s > 0, "tof_guess_s: must be > 0")


# ----------------------------------------------------------------------------------------------- guidance
@dataclass(frozen=True)
class Weights:
    w_nu: float
    w_delta: float
    w_delta_sigma: float

    def validate(self):
        require(self.w_nu > 0 and self.w_delta > 0 and self.w_delta_sigma > 0, "weights must be > 0")


ALGORITHMS = ("ptr", "paper")
STARTS = ("guess", "lcvx")      # Guidance.start: the cold start of the SCP loop


@dataclass(frozen=True)
class Guidance:
    nodes: int
    max_iterations: int
    time_budget_s: float
    tol_virtual: float           # largest re-integrated defect (relative to the problem's scales) of a converged plan
    tol_step: float              # max scaled step ||dx|| + ||du|| under which SCvx has converged
    tol_sigma: float             # |d sigma| / sigma under which the time of flight has converged
    weight_set_1: Weights
    weight_set_2: Weights
    w_m: float = 1.0             # Eq. 26
    tol_cax: float = 1e-3        # Eq. 31 fixed point: largest change of c_ax per node
    w_T: float = 1.0             # Eq. 26
    trust_radius_init: float = 1.0     # hard cap on Delta[k] (scaled), adapted by the ratio test
    trust_radius_warm: float = 1.0     # ... its start when a reference (warm start) is given
    trust_radius_min: float = 1e-3
    trust_radius_max: float = 5.0
    rho_reject: float = 0.0            # ratio test thresholds (actual / predicted reduction)
    rho_shrink: float = 0.25
    rho_grow: float = 0.7
    # The paper algorithm's own scaling and stall rule (it reproduces earlier Table 1 runs bit for bit); PTR
    # derives all of these from the problem (gnc.guidance.scaling) and never calls a stall converged
    scale_length_m: float = 1.0e4
    scale_speed_m_s: float = 1.0e3
    scale_omega_rad_s: float = 0.5
    sigma_min_s: float = 5.0
    sigma_max_s: float = 300.0
    tol_virtual_stall: float = 1e-4
    # The paper loop's warm re-plans (a reference given; cold solves never): the radius shrinks from the step the
    # candidate took, by the quadratic model-error estimate, grows only when it bound the step
    # (gnc.guidance.trust.next_radius); a subproblem infeasible at a shrunk radius is re-solved at a radius
    # between it and the last one that solved; the ratio test rejects under rho_reject_warm; the stall at the
    # minimum radius (tol_virtual_stall) applies at trust_radius_min_warm (0: trust_radius_min).  Off: the
    # Table 1 behaviour (tests/unit/gnc/guidance/test_warm_replan.py)
    warm_radius_from_step: bool = False
    trust_radius_min_warm: float = 0.0
    rho_reject_warm: float = 0.0
    # SCP algorithm (gnc.guidance.scvx, .trust): "ptr" (quadratic trust region, Reynolds, Malyuta et al. 2022)
    # or "paper" (Eqs. 19-21, the ratio-tested hard radius; the shipped default, see guidance.toml)
    algorithm: str = "paper"
    # cold start of the loop (gnc.guidance.start.starting_reference): "guess" (the straight-line
    # gnc.guidance.reference.cold_guess) or "lcvx" (the 3-DoF LCvx plan laid out in 6-DoF,
    # gnc.guidance.lcvx_guess.initial_guess_6dof; the guess when the LCvx finds no plan)
    start: str = "guess"
    # PTR: weight of w sum_k |dx_k|^2 + |du_k|^2 + |d sigma|^2 (scaled) at a cold / warm start, then adapted by
    # ptr_weight_factor (gnc.guidance.trust.next_weight) within [ptr_weight_min, ptr_weight_max]
    ptr_weight: float = 1.0
    ptr_weight_warm: float = 1.0
    ptr_weight_min: float = 1e-3
    ptr_weight_max: float = 1e4
    ptr_weight_factor: float = 2.0
    # PTR: factor of the trust-region weight on the axial thrust columns (gnc.guidance.trust.trust_metric)
    ptr_trust_thrust_axial: float = 1.0
    ptr_w_nu: float = 0.0              # PTR: virtual-control weight (gnc.guidance.trust.virtual_control_weight; 0: the set's)
    ptr_trust_translation: float = 1.0     # ... on mass, position, velocity and sigma
    # fidelity of a PTR step (unplanned re-integrated defect per unit step): rejected above max, relax under
    ptr_fidelity_max: float = 0.03
    ptr_fidelity_relax: float = 0.005
    # PTR: second-order correction of each step whose re-integrated defect is over tol_virtual (one more
    # solve of the same subproblem with the linearisation error added to its offsets; gnc.guidance.correction)
    ptr_second_order: bool = False
    # PTR: stationary also when an accepted step between two plans feasible to tol_virtual changes the case's
    # cost by under this fraction of it at the nominal weight (gnc.guidance.trust.stationary_cost; 0: off)
    ptr_tol_cost: float = 1.0e-4
    ptr_defect_progress: float = 0.0   # PTR: also accept a candidate whose defect is under this fraction of the reference's
    solver_tol: float = 1e-6           # Clarabel gap/feasibility tolerances near convergence
    solver_tol_coarse: float = 1e-4    # ... while the SCvx step is still large (first iteration included)
    coarse_step_factor: float = 10.0   # "large": step > coarse_step_factor * tol_step
    solver_max_iter: int = 100
    solver_method: str = "qdldl"       # Clarabel direct_solve_method: "qdldl" | "faer"
    stc_enable: bool = True
    stc_latch_after: int = 3           # PTR: iteration from which a triggered node keeps its AoA bound (warm: 1)
    stc_trigger_margin: float = 0.1    # PTR: triggered above (1 - margin) Q_max (problem.aoa_linearisation)
    # PTR: the form of Eq. 10 -- "latched" (a trigger set that only grows, problem.aoa_linearisation) or "band"
    # (continuous, the cone opening over stc_trigger_margin Q_max below Q_max: gnc.guidance.aoa)
    stc_form: str = "latched"
    stc_buffer_weight: float = 1.0e3   # penalty on the STC virtual buffer (keeps subproblems feasible)
    # cold solves whose start is already above Q_max (Eq. 10 active from the first node): solve first with the
    # trigger at the start's dynamic pressure, then x this ratio per stage down to Q_max, each stage warm-started
    # from the last (gnc.guidance.continuation; 0: off, one solve at Q_max)
    stc_continuation_ratio: float = 0.0
    integration_substeps: int = 10     # RK4 steps per interval of the FOH discretisation
    # Lossless Time/Mass cases: Gamma enters no cost, so nothing keeps Gamma = |T| (Eq. 27 slack) -- a small
    # price on int Gamma dt makes the relaxation tight without moving the optimum measurably
    lossless_tightening_weight: float = 1.0e-3
    # PTR, lossless cases: weight per node of the exact gap penalty sum_k Gamma_k - (T_bar_k/|T_bar_k|) . T_k >= 0
    # (gnc.guidance.trust.write_cost; 0 disables it; tests/unit/gnc/guidance/test_lossless_gap.py)
    lossless_gap_weight: float = 1.0e-1
    # Eq. 12 / 18 lower bound raised, node by node, to the engine's deep-throttle floor net of back pressure,
    # T_vac_min - A_e P_amb(h_k) at the reference altitude (an engine that stays lit; off = the paper's T_min)
    throttle_floor: bool = False

    def validate(self):
        require(3 <= self.nodes <= MAX_NODES, f"nodes: K must be >= 3 and <= {MAX_NODES} (got {self.nodes})")
        require(self.max_iterations >= 1, "max_iterations: must be >= 1")
        require(self.time_budget_s > 0, "time_budget_s: must be > 0")
        require(self.tol_virtual > 0 and self.tol_step > 0 and self.tol_sigma > 0, "tolerances must be > 0")
        require(0 < self.trust_radius_min <= self.trust_radius_init <= self.trust_radius_max,
                 "trust radii: need 0 < min <= init <= max")
        require(self.trust_radius_min <= self.trust_radius_warm <= self.trust_radius_max,
                 "trust_radius_warm: need min <= warm <= max")
        require(0.0 <= self.trust_radius_min_warm <= self.trust_radius_warm,
                "trust_radius_min_warm: need 0 <= min_warm <= trust_radius_warm")
        require(self.rho_reject_warm <= self.rho_shrink, "rho_reject_warm: need rho_reject_warm <= rho_shrink")
        require(self.rho_reject <= self.rho_shrink < self.rho_grow <= 1.0,
                 "ratio thresholds: need rho_reject <= rho_shrink < rho_grow <= 1")
        require(0 < self.sigma_min_s < self.sigma_max_s, "sigma bounds: need 0 < sigma_min_s < sigma_max_s")
        require(self.algorithm in ALGORITHMS,
                 f"algorithm: unknown SCP algorithm {self.algorithm!r} (expected one of {', '.join(ALGORITHMS)})")
        require(self.stc_form in ("latched", "band"),
                 f"stc_form: unknown AoA form {self.stc_form!r} (expected 'latched' or 'band')")
        require(self.stc_form != "band" or self.stc_trigger_margin > 0, "stc_trigger_margin: must be > 0 for 'band'")
        require(self.start in STARTS, f"start: unknown cold start {self.start!r} (expected one of {', '.join(STARTS)})")
        require(0 < self.ptr_weight_min <= self.ptr_weight <= self.ptr_weight_max
                 and self.ptr_weight_min <= self.ptr_weight_warm <= self.ptr_weight_max,
                 "ptr weights: need 0 < ptr_weight_min <= ptr_weight, ptr_weight_warm <= ptr_weight_max")
        require(self.ptr_w_nu >= 0, "ptr_w_nu: must be >= 0")
        require(self.ptr_tol_cost >= 0, "ptr_tol_cost: must be >= 0")
        require(self.ptr_trust_thrust_axial > 0, "ptr_trust_thrust_axial: must be > 0")
        require(self.ptr_weight_factor >= 1.0 and 0 < self.ptr_fidelity_relax <= self.ptr_fidelity_max,
                 "ptr: need ptr_weight_factor >= 1 and 0 < ptr_fidelity_relax <= ptr_fidelity_max")
        require(self.stc_latch_after >= 0 and 0 <= self.stc_trigger_margin < 1,
                 "stc_latch_after must be >= 0 and stc_trigger_margin in [0, 1)")
        require(0.0 <= self.stc_continuation_ratio < 1.0, "stc_continuation_ratio: must be in [0, 1)")
        require(self.integration_substeps >= 1, "integration_substeps: must be >= 1")
        require(self.lossless_gap_weight >= 0, "lossless_gap_weight: must be >= 0")
        require(self.solver_method in ("qdldl", "faer"),
                 f"solver_method: unknown Clarabel method {self.solver_method!r} (expected 'qdldl' or 'faer')")

    def weights(self, index: int) -> Weights:
        if index not in (1, 2):
            raise ConfigError(f"weight set must be 1 or 2, got {index}")
        return self.weight_set_1 if index == 1 else self.weight_set_2


# ----------------------------------------------------------------------------------------------- loaders
def load_vehicle(path: str | Path | None = None) -> Vehicle:
    return load_table(Vehicle, path or data_path("vehicle.toml"), "vehicle")


def load_environment(path: str | Path | None = None) -> Environment:
    return load_table(Environment, path or data_path("environment.toml"), "environment")


def load_scenario(path: str | Path | None = None) -> Scenario:
    return load_table(Scenario, path or data_path("scenario_table2.toml"), "scenario")


def load_guidance(path: str | Path | None = None) -> Guidance:
    return load_table(Guidance, path or data_path("guidance.toml"), "guidance")
