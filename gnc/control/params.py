"""Control parameters: ``gnc/control/data/control.toml`` and the gain table ``gnc/control/data/gains.toml``.

Both files go through the machinery of :mod:`gnc.config` (:func:`gnc.config.build`): a missing, unknown,
mistyped or out-of-range field raises :class:`gnc.config.ConfigError` naming the file and the dotted field.
The shipped file is the one source of every value: a field's default (used when a file omits it) equals the
shipped file's value (tests/unit/gnc/control/test_control_params.py).

* ``[control]`` -- the on-board controller of Figure 2: reference construction (thrust vector -> theta_ref,
  psi_ref, T_ref), the optional trajectory-tracking correction, the PID's anti-windup and roll damper, the
  control allocation (TVC / fins, Figure 9's thrust threshold), the on-board fin-effectiveness approximation
  and the settings of the gain-design tool (:mod:`ground_sim.gain_design`).
* ``[gains]`` -- the gain schedule written by the design tool: PID gains of the pitch and yaw channels at
  ``n`` altitude design points, plus a record of how they were obtained.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gnc.config import data_path, load_table, require
from gnc.control.engine_switch import EngineLimits

__all__ = ["Reference", "Tracking", "Pid", "Allocation", "FinModel", "Design", "Terminal", "Control",
           "GainTable", "load_control", "load_gains", "control_path", "gains_path"]



def control_path(name: str = "control.toml") -> Path:
    return data_path(name, "gnc.control")


def gains_path() -> Path:
    return control_path("gains.toml")


@dataclass(frozen=True)
class Reference:
    """How the stored plan becomes the attitude/thrust reference (paper: thrust vector -> theta, psi, T)."""
    attitude: str = "thrust"         # "thrust": x_B along the planned thrust vector; "plan": the plan's q_BI
    thrust_blend_n: float = 30.0e3   # below this planned |T| the x_B reference fades into the plan's x_B

    def validate(self):
        require(self.attitude in ("thrust", "plan"), f"attitude: expected 'thrust' or 'plan', got {self.attitude!r}")
        require(self.thrust_blend_n >= 0, "thrust_blend_n: must be >= 0")


@dataclass(frozen=True)
class Tracking:
    """Trajectory-tracking correction of the thrust vector: a_corr = k_r (r_ref - r) + k_v (v_ref - v)."""
    enabled: bool = True
    k_r_per_s2: float = 0.01
    k_v_per_s: float = 0.2
    accel_max_m_s2: float = 4.0      # |a_corr| cap
    max_angle_deg: float = 8.0       # the corrected thrust stays within this cone around the reference one

    def validate(self):
        require(0 <= self.max_angle_deg < 90, "max_angle_deg: must be in [0, 90)")
        require(self.k_r_per_s2 >= 0 and self.k_v_per_s >= 0, "k_r_per_s2, k_v_per_s: must be >= 0")
        require(self.accel_max_m_s2 >= 0, "accel_max_m_s2: must be >= 0")


@dataclass(frozen=True)
class Pid:
    integrator_limit_rad_s: float = 0.3    # |int e dt| cap (rad s)
    aero_feedforward: bool = True          # cancel the on-board model's aero moment (Eq. 15)
    roll_damper_per_s: float = 1.5         # roll damper: M_x = -k J_A omega_x (fins only)
    rate_error_limit_rad_s: float = 0.4    # omega_ref - omega of the D term clipped at +-max(this, |omega|)
    tilt_max_deg: float = 75.0             # x_B reference direction kept within this tilt (Eq. 7)
    reference_rate_max_deg_s: float = 20.0 # the x_B reference turns at most this fast (prefilter)
    bandwidth_scale_min: float = 0.3       # floor of the run-time bandwidth scaling (low authority)

    def validate(self):
        require(self.integrator_limit_rad_s >= 0, "integrator_limit_rad_s: must be >= 0")
        require(self.roll_damper_per_s >= 0, "roll_damper_per_s: must be >= 0")
        require(self.rate_error_limit_rad_s > 0, "rate_error_limit_rad_s: must be > 0")
        require(0 < self.tilt_max_deg <= 90, "tilt_max_deg: must be in (0, 90]")
        require(self.reference_rate_max_deg_s > 0, "reference_rate_max_deg_s: must be > 0")
        require(0 < self.bandwidth_scale_min <= 1, "bandwidth_scale_min: must be in (0, 1]")


@dataclass(frozen=True)
class Allocation:
    tvc_thrust_threshold_n: float = 100.0e3  # Figure 9 dashed line: TVC first above this net thrust
    gimbal_limit_deg: float = 10.0
    gimbal_rate_limit_deg_s: float = 40.0
    fin_limit_deg: float = 20.0
    fin_rate_limit_deg_s: float = 70.0
    roll_fin_share_deg: float = 5.0          # fin deflection reserved for the roll damper
    moment_tolerance: float = 0.02           # |M_achieved - M_cmd| > tol |M_cmd| (+ 1 N m) is "unmet"

    def validate(self):
        require(self.tvc_thrust_threshold_n >= 0, "tvc_thrust_threshold_n: must be >= 0")
        require(0 < self.gimbal_limit_deg < 90, "gimbal_limit_deg: must be in (0, 90)")
        require(0 < self.fin_limit_deg < 90, "fin_limit_deg: must be in (0, 90)")
        require(self.gimbal_rate_limit_deg_s > 0 and self.fin_rate_limit_deg_s > 0, "rate limits: must be > 0")
        require(0 <= self.roll_fin_share_deg <= self.fin_limit_deg, "roll_fin_share_deg: must be in [0, fin_limit]")
        require(self.moment_tolerance >= 0, "moment_tolerance: must be >= 0")


@dataclass(frozen=True)
class FinModel:
    """On-board approximation of the fins' effectiveness (the truth model lives in ground_sim)."""
    station_m: float
    radial_arm_m: float
    area_m2: float
    mach: tuple[float, ...]
    cn_alpha_per_rad: tuple[float, ...]
    stall_incidence_rad: float = 0.4   # local incidence beyond which a fin adds no normal force

    def validate(self):
        require(self.stall_incidence_rad > 0, "stall_incidence_rad: must be > 0")
        require(self.station_m > 0 and self.radial_arm_m >= 0 and self.area_m2 >= 0,
                 "station_m > 0, radial_arm_m >= 0, area_m2 >= 0 required")
        require(len(self.mach) >= 2 and all(b > a for a, b in zip(self.mach, self.mach[1:])),
                 "mach: need >= 2 strictly increasing breakpoints")
        require(len(self.cn_alpha_per_rad) == len(self.mach), "cn_alpha_per_rad: one value per mach breakpoint")
        require(all(c >= 0 for c in self.cn_alpha_per_rad), "cn_alpha_per_rad: must be >= 0")


@dataclass(frozen=True)
class Design:
    """Settings of the gain-design tool (ground_sim.gain_design)."""
    case: str = "LosslessTime2"        # reference trajectory the vehicle is linearised about
    nodes: int = 30
    points: int = 8                    # n altitude design points
    method: str = "poles"              # "poles": place; "margins": largest bandwidth meeting the margins
    wn_rad_s: float = 3.0              # dominant closed-loop pair (poles) / upper bound (margins)
    zeta: float = 0.7
    integral_ratio: float = 0.25       # integrator pole at -integral_ratio * wn
    tvc_lag_s: float = 0.035           # first-order lag equivalent of the TVC (2nd order: ~ 2 zeta / wn)
    fin_lag_s: float = 0.05            # first-order lag of the fins
    authority_error_rad: float = 0.1   # attitude error that may use the point's whole control authority
    delay_s: float = 0.01              # pure delay in the margin check (one control tick)
    gain_margin_min_db: float = 6.0
    phase_margin_min_deg: float = 35.0
    wn_min_rad_s: float = 0.5

    def validate(self):
        require(self.points >= 2, "points: need >= 2 design points")
        require(self.nodes >= 3, "nodes: must be >= 3")
        require(self.method in ("poles", "margins"), f"method: expected 'poles' or 'margins', got {self.method!r}")
        require(self.wn_rad_s > 0 and self.wn_min_rad_s > 0 and self.wn_min_rad_s <= self.wn_rad_s,
                 "wn_rad_s, wn_min_rad_s: need 0 < wn_min <= wn")
        require(self.zeta > 0, "zeta: must be > 0")
        require(self.integral_ratio > 0, "integral_ratio: must be > 0")
        require(self.tvc_lag_s > 0 and self.fin_lag_s > 0, "tvc_lag_s, fin_lag_s: must be > 0")
        require(self.authority_error_rad > 0, "authority_error_rad: must be > 0")
        require(self.delay_s >= 0, "delay_s: must be >= 0")


@dataclass(frozen=True)
class Terminal:
    """Terminal phase (paper, Simulation results: "lower than 2 km"; here below ``altitude_m``, TVC only) --
    closed-form feedback guidance."""
    enabled: bool = True
    altitude_m: float = 1000.0         # switch-over altitude ...
    lateral_max_m: float = 100.0       # ... once the plan has brought the vehicle this close (horizontally) ...
    altitude_min_m: float = 500.0      # ... and at the latest here
    hover_max_s: float = 3.0           # final descent: longest hover spent damping the horizontal speed
    thrust_fraction: float = 0.75      # t_go is chosen so the demanded thrust is about this fraction of T_max
    t_go_min_s: float = 4.0
    touchdown_speed_m_s: float = 1.5   # targeted vertical speed at the pad
    final_altitude_m: float = 4.0      # the burn ends at touchdown speed this high (then the final descent)
    fins_enabled: bool = False         # TVC only, as the paper proposes
    tilt_max_deg: float = 20.0         # thrust-direction cone of the terminal law
    coast_thrust_n: float = 25.0e3     # net thrust before the terminal burn ignites (engine first, zero AoA)
    final_descent_speed_max_m_s: float = 20.0
    lateral_accel_max_m_s2: float = 6.0
    lateral_ignition_fraction: float = 0.5
    lateral_lead_s: float = 3.0        # horizontal errors nulled this long before touchdown
    hover_lateral_speed_m_s: float = 0.5   # final descent: hover while the slide predicted at the ground is above
    final_lateral_damping_per_s: float = 0.5
    final_lateral_kp_per_s2: float = 0.05
    k_v_per_s: float = 3.0             # final descent: vertical-speed loop
    final_phase_altitude_m: float = 0.0  # above final_altitude_m: the final descent starts here
    upright_altitude_m: float = 20.0   # the tilt cone narrows below this height
    # off-pad landing: during the burn, when even the fastest divert the lateral authority allows
    # (gnc.control.terminal.divert_time) cannot bring the vehicle to rest within off_pad_miss_m of the pad
    # before touchdown, for off_pad_confirm_s, the pad is declared out of reach and the burn retargets the
    # reachable point ahead (the flight software reports it and enters safe mode); off_pad_miss_m = 0: never
    off_pad_miss_m: float = 10.0
    off_pad_confirm_s: float = 0.5

    def validate(self):
        require(self.altitude_m > 0, "altitude_m: must be > 0")
        require(self.off_pad_miss_m >= 0, "off_pad_miss_m: must be >= 0 (0: never declare the pad out of reach)")
        require(self.off_pad_confirm_s >= 0, "off_pad_confirm_s: must be >= 0")
        require(0 < self.altitude_min_m <= self.altitude_m, "altitude_min_m: must be in (0, altitude_m]")
        require(self.lateral_max_m > 0, "lateral_max_m: must be > 0")
        require(self.hover_max_s >= 0, "hover_max_s: must be >= 0")
        require(0 < self.tilt_max_deg < 90, "tilt_max_deg: must be in (0, 90)")
        require(self.coast_thrust_n >= 0, "coast_thrust_n: must be >= 0")
        require(self.lateral_accel_max_m_s2 > 0, "lateral_accel_max_m_s2: must be > 0")
        require(0 < self.lateral_ignition_fraction <= 1, "lateral_ignition_fraction: must be in (0, 1]")
        require(self.lateral_lead_s >= 0, "lateral_lead_s: must be >= 0")
        require(self.hover_lateral_speed_m_s > 0, "hover_lateral_speed_m_s: must be > 0")
        require(self.final_lateral_damping_per_s >= 0 and self.final_lateral_kp_per_s2 >= 0,
                 "final_lateral_damping_per_s, final_lateral_kp_per_s2: must be >= 0")
        require(self.final_descent_speed_max_m_s > 0, "final_descent_speed_max_m_s: must be > 0")
        require(self.k_v_per_s > 0, "k_v_per_s: must be > 0")
        require(self.final_phase_altitude_m >= 0, "final_phase_altitude_m: must be >= 0")
        require(self.upright_altitude_m > 0, "upright_altitude_m: must be > 0")
        require(0 < self.thrust_fraction <= 1, "thrust_fraction: must be in (0, 1]")
        require(self.t_go_min_s > 0, "t_go_min_s: must be > 0")
        require(self.touchdown_speed_m_s >= 0, "touchdown_speed_m_s: must be >= 0")


@dataclass(frozen=True)
class Control:
    reference: Reference
    tracking: Tracking
    pid: Pid
    allocation: Allocation
    fins: FinModel
    design: Design
    terminal: Terminal
    engine: EngineLimits = field(default_factory=EngineLimits)   # switching (gnc.control.engine_switch)
    gains_file: str = "gains.toml"     # relative to gnc/control/data unless absolute


@dataclass(frozen=True)
class GainTable:
    """PID gains at the altitude design points (angular-acceleration form: alpha_cmd = Kp e + Ki int e + Kd de).

    Units: ``kp`` 1/s^2, ``ki`` 1/s^3, ``kd`` 1/s.  The moment demand is ``J_N(m) alpha_cmd``.
    """
    altitude_m: tuple[float, ...]
    kp_pitch: tuple[float, ...]
    ki_pitch: tuple[float, ...]
    kd_pitch: tuple[float, ...]
    kp_yaw: tuple[float, ...]
    ki_yaw: tuple[float, ...]
    kd_yaw: tuple[float, ...]
    source: str = ""                   # how the table was produced (the design tool writes its settings)

    def validate(self):
        n = len(self.altitude_m)
        require(n >= 1, "altitude_m: need at least one design point")
        require(all(b > a for a, b in zip(self.altitude_m, self.altitude_m[1:])),
                 "altitude_m: must be strictly increasing")
        for name in ("kp_pitch", "ki_pitch", "kd_pitch", "kp_yaw", "ki_yaw", "kd_yaw"):
            vals = getattr(self, name)
            require(len(vals) == n, f"{name}: needs one value per design point ({n})")
            require(all(v >= 0 for v in vals), f"{name}: gains must be >= 0")

    def as_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """``(altitude (n,), gains (n, 6))`` with columns ``kp_p, ki_p, kd_p, kp_y, ki_y, kd_y``."""
        g = np.column_stack([self.kp_pitch, self.ki_pitch, self.kd_pitch, self.kp_yaw, self.ki_yaw, self.kd_yaw])
        return np.asarray(self.altitude_m, dtype=float), np.ascontiguousarray(g, dtype=float)


def load_control(path: str | Path | None = None) -> Control:
    return load_table(Control, Path(path) if path else control_path(), "control")


def load_gains(path: str | Path | None = None, control: Control | None = None) -> GainTable:
    """The gain table (default: the one named by ``control.gains_file``); ``[design]`` is the tool's record."""
    if path is None:
        name = (control or load_control()).gains_file
        path = Path(name) if Path(name).is_absolute() else control_path(name)
    return load_table(GainTable, Path(path), "gains", extra_ok=("design",))
