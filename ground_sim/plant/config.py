"""Truth-plant parameters: ``ground_sim/data/plant.toml`` -> frozen, validated dataclasses.

Uses the machinery of :mod:`gnc.config` (:func:`gnc.config.build`): a missing, unknown, mistyped or
out-of-range field raises :class:`gnc.config.ConfigError` naming the file and the dotted field path
(``plant.actuators.tvc.wn_rad_s``).  The vehicle's mass properties, engine and geometry are the reference
vehicle (``gnc/data/vehicle.toml``); the truth side may disperse them through ``[plant.truth]``.
"""
from __future__ import annotations

import dataclasses
import math
import typing
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gnc.config import ConfigError, Environment, build, data_path, load_table, require as _require

__all__ = [
    "Integrator", "Truth", "BodyAero", "Fins", "Tvc", "FinActuators", "Throttle", "Actuators",
    "SteadyWind", "Dryden", "Gust", "Wind", "Sensors", "LossOfControl", "PlantConfig",
    "InitialState", "PlantEnvironment", "load_plant_config", "AERO_MODELS", "WIND_COMPONENTS",
    "DRYDEN_SEVERITIES", "GRAVITY_MODELS",
]

AERO_MODELS = ("none", "drag", "tables")
WIND_COMPONENTS = ("steady", "dryden", "gusts")
DRYDEN_SEVERITIES = ("light", "moderate", "severe")
GRAVITY_MODELS = ("constant", "inverse_square", "none")   # index = kernel code


@dataclass(frozen=True)
class PlantEnvironment(Environment):
    """The truth environment: :class:`gnc.config.Environment` plus ``gravity = "none"`` (analytic tests)."""

    def validate(self):
        _require(self.gravity in GRAVITY_MODELS,
                 f"gravity: unknown model {self.gravity!r} (expected one of {', '.join(GRAVITY_MODELS)})")
        base = self if self.gravity != "none" else dataclasses.replace(self, gravity="constant")
        Environment.validate(base)

    @property
    def gravity_code(self) -> int:
        return GRAVITY_MODELS.index(self.gravity)



def _increasing(name: str, xs):
    _require(len(xs) >= 2, f"{name}: need at least 2 breakpoints")
    _require(all(b > a for a, b in zip(xs, xs[1:])), f"{name}: breakpoints must be strictly increasing")


@dataclass(frozen=True)
class Integrator:
    dt_s: float = 1.0e-3          # fixed RK4 step
    fsw_rate_hz: float = 100.0    # rate of Plant.step (flight-software tick); 1/(fsw_rate dt) must be integral

    def validate(self):
        _require(0 < self.dt_s <= 0.1, f"dt_s: must be in (0, 0.1] s, got {self.dt_s}")
        _require(self.fsw_rate_hz > 0, "fsw_rate_hz: must be > 0")
        n = 1.0 / (self.fsw_rate_hz * self.dt_s)
        _require(n >= 1 - 1e-9 and abs(n - round(n)) < 1e-6,
                 f"fsw_rate_hz: the tick 1/{self.fsw_rate_hz} s must be a whole number of dt_s={self.dt_s} s "
                 f"steps (got {n:.6g})")

    @property
    def steps_per_tick(self) -> int:
        return int(round(1.0 / (self.fsw_rate_hz * self.dt_s)))


@dataclass(frozen=True)
class Truth:
    """Dispersions of the truth relative to the nominal vehicle model (1 / 0 = nominal)."""
    rho_scale: float = 1.0        # density multiplier (atmosphere)
    c_d_scale: float = 1.0        # multiplies c_ax (drag model) and C_D (tables)
    c_l_scale: float = 1.0        # multiplies C_L (tables)
    x_cp_shift_m: float = 0.0     # added to the CP station (both models)
    isp_scale: float = 1.0        # multiplies the vacuum Isp
    thrust_scale: float = 1.0     # delivered / demanded vacuum thrust
    fin_cn_scale: float = 1.0     # multiplies the fin normal-force slope

    def validate(self):
        for n in ("rho_scale", "c_d_scale", "c_l_scale", "isp_scale", "thrust_scale", "fin_cn_scale"):
            _require(getattr(self, n) >= 0, f"{n}: must be >= 0")
        _require(self.isp_scale > 0, "isp_scale: must be > 0")


@dataclass(frozen=True)
class BodyAero:
    model: str = "drag"           # "none" | "drag" (Eq. 15, c_ax) | "tables" (C_D, C_L, x_cp vs alpha, Mach)
    table_file: str = ""          # "" = the vehicle's table (gnc/data/<vehicle.aero.drag_table>)

    def validate(self):
        _require(self.model in AERO_MODELS,
                 f"model: unknown aero model {self.model!r} (expected one of {', '.join(AERO_MODELS)})")

    @property
    def code(self) -> int:
        return AERO_MODELS.index(self.model)


@dataclass(frozen=True)
class Fins:
    station_m: float                              # station of the fins' centre of pressure
    radial_arm_m: float                           # distance of the fin CP from the body axis
    area_m2: float                                # planform area of ONE fin
    azimuth_deg: tuple[float, float, float, float]   # span direction: from +y_B towards +z_B
    mach: tuple[float, ...]                       # breakpoints of the normal-force slope
    cn_alpha_per_rad: tuple[float, ...]           # dC_N/d(alpha_local), per rad, referred to area_m2
    cn_max: float                                 # |C_N| saturation (stall)

    def validate(self):
        _require(self.station_m > 0, "station_m: must be > 0")
        _require(self.radial_arm_m >= 0, "radial_arm_m: must be >= 0")
        _require(self.area_m2 >= 0, "area_m2: must be >= 0")
        _increasing("mach", self.mach)
        _require(self.mach[0] >= 0, "mach: must be >= 0")
        _require(len(self.cn_alpha_per_rad) == len(self.mach),
                 f"cn_alpha_per_rad: needs one value per mach breakpoint ({len(self.mach)})")
        _require(all(c >= 0 for c in self.cn_alpha_per_rad), "cn_alpha_per_rad: must be >= 0")
        _require(self.cn_max > 0, "cn_max: must be > 0")


@dataclass(frozen=True)
class Tvc:
    wn_rad_s: float               # second-order natural frequency
    zeta: float                   # damping ratio
    limit_deg: float              # +- position limit of each gimbal axis
    rate_limit_deg_s: float       # +- rate limit of each axis

    def validate(self):
        _require(self.wn_rad_s > 0, "wn_rad_s: must be > 0")
        _require(self.zeta > 0, "zeta: must be > 0")
        _require(0 < self.limit_deg < 90, "limit_deg: must be in (0, 90)")
        _require(self.rate_limit_deg_s > 0, "rate_limit_deg_s: must be > 0")


@dataclass(frozen=True)
class FinActuators:
    tau_s: float                  # first-order time constant
    limit_deg: float
    rate_limit_deg_s: float

    def validate(self):
        _require(self.tau_s > 0, "tau_s: must be > 0")
        _require(0 < self.limit_deg < 90, "limit_deg: must be in (0, 90)")
        _require(self.rate_limit_deg_s > 0, "rate_limit_deg_s: must be > 0")


@dataclass(frozen=True)
class Throttle:
    tau_s: float                  # first-order lag of the delivered vacuum thrust
    thrust_vac_min_n: float       # lowest throttle setting while burning (positive demands below are raised)
    thrust_vac_max_n: float       # full throttle (vacuum)
    shutdown_cutoff_n: float      # after a 0 (off) demand the tail-off is cut to 0 below this thrust

    def validate(self):
        _require(self.tau_s > 0, "tau_s: must be > 0")
        _require(self.thrust_vac_min_n >= 0, "thrust_vac_min_n: must be >= 0")
        _require(self.thrust_vac_max_n > self.thrust_vac_min_n,
                 "thrust_vac_max_n: must exceed thrust_vac_min_n")
        _require(self.shutdown_cutoff_n >= 0, "shutdown_cutoff_n: must be >= 0")


@dataclass(frozen=True)
class Actuators:
    tvc: Tvc
    fins: FinActuators
    throttle: Throttle


@dataclass(frozen=True)
class SteadyWind:
    altitude_m: tuple[float, ...]
    wind_y_m_s: tuple[float, ...]     # wind velocity (towards which the air moves), y_I component
    wind_z_m_s: tuple[float, ...]

    def validate(self):
        _increasing("altitude_m", self.altitude_m)
        n = len(self.altitude_m)
        _require(len(self.wind_y_m_s) == n and len(self.wind_z_m_s) == n,
                 f"wind_y_m_s, wind_z_m_s: need one value per altitude breakpoint ({n})")


@dataclass(frozen=True)
class Dryden:
    """Dryden turbulence, MIL-F-8785C / MIL-HDBK-1797 forms and length scales (see ``wind.py``)."""
    severity: str = "moderate"                    # which sigma row / W20 of the tables below
    w20_light_m_s: float = 7.72                   # wind speed at 6.1 m (20 ft): low-altitude intensity
    w20_moderate_m_s: float = 15.43
    w20_severe_m_s: float = 23.15
    sigma_altitude_m: tuple[float, ...] = ()      # medium/high-altitude intensity breakpoints
    sigma_light_m_s: tuple[float, ...] = ()       # probability of exceedance 1e-2
    sigma_moderate_m_s: tuple[float, ...] = ()    # 1e-3
    sigma_severe_m_s: tuple[float, ...] = ()      # 1e-5
    length_high_m: float = 533.4                  # 1750 ft, above 2000 ft
    min_airspeed_m_s: float = 5.0                 # floor of V in the filter time constants

    def validate(self):
        _require(self.severity in DRYDEN_SEVERITIES,
                 f"severity: unknown {self.severity!r} (expected one of {', '.join(DRYDEN_SEVERITIES)})")
        for s in DRYDEN_SEVERITIES:
            _require(getattr(self, f"w20_{s}_m_s") >= 0, f"w20_{s}_m_s: must be >= 0")
        _increasing("sigma_altitude_m", self.sigma_altitude_m)
        n = len(self.sigma_altitude_m)
        for s in DRYDEN_SEVERITIES:
            row = getattr(self, f"sigma_{s}_m_s")
            _require(len(row) == n, f"sigma_{s}_m_s: needs one value per altitude breakpoint ({n})")
            _require(all(v >= 0 for v in row), f"sigma_{s}_m_s: must be >= 0")
        _require(self.length_high_m > 0, "length_high_m: must be > 0")
        _require(self.min_airspeed_m_s > 0, "min_airspeed_m_s: must be > 0")

    @property
    def sigma_m_s(self) -> tuple[float, ...]:
        return getattr(self, f"sigma_{self.severity}_m_s")

    @property
    def w20_m_s(self) -> float:
        return getattr(self, f"w20_{self.severity}_m_s")


@dataclass(frozen=True)
class Gust:
    """One 1-cosine discrete gust: ``v_I = A_I (1 - cos(2 pi (t - t_start)/duration)) / 2`` in its window."""
    t_start_s: float
    duration_s: float
    amplitude_I_m_s: tuple[float, float, float]

    def validate(self):
        _require(self.duration_s > 0, "duration_s: must be > 0")


@dataclass(frozen=True)
class Wind:
    components: tuple[str, ...] = ()              # any of "steady", "dryden", "gusts"
    seed: int = 1
    steady: typing.Optional[SteadyWind] = None
    dryden: typing.Optional[Dryden] = None
    gusts: tuple[Gust, ...] = ()

    def validate(self):
        for i, c in enumerate(self.components):
            _require(c in WIND_COMPONENTS,
                     f"components[{i}]: unknown wind component {c!r} (expected any of {', '.join(WIND_COMPONENTS)})")
        _require(len(set(self.components)) == len(self.components), "components: listed twice")
        _require("steady" not in self.components or self.steady is not None,
                 "steady: the 'steady' component needs a [steady] profile")
        _require("dryden" not in self.components or self.dryden is not None,
                 "dryden: the 'dryden' component needs a [dryden] table")
        _require(self.seed >= 0, "seed: must be >= 0")


@dataclass(frozen=True)
class Sensors:
    """Measurement = truth + constant bias + white Gaussian noise (seeded); optional dropouts."""
    seed: int = 7
    sigma_r_m: float = 0.0
    sigma_v_m_s: float = 0.0
    sigma_att_rad: float = 0.0            # small rotation per body axis applied to q_BI
    sigma_omega_rad_s: float = 0.0
    sigma_m_kg: float = 0.0
    bias_r_I_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    bias_v_I_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    bias_omega_B_rad_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    bias_m_kg: float = 0.0
    dropout_probability: float = 0.0      # per tick; a dropped sample repeats the last one with valid=False

    def validate(self):
        for n in ("sigma_r_m", "sigma_v_m_s", "sigma_att_rad", "sigma_omega_rad_s", "sigma_m_kg"):
            _require(getattr(self, n) >= 0, f"{n}: must be >= 0")
        _require(0 <= self.dropout_probability < 1, "dropout_probability: must be in [0, 1)")
        _require(self.seed >= 0, "seed: must be >= 0")


@dataclass(frozen=True)
class LossOfControl:
    enabled: bool = True
    tilt_max_deg: float = 90.0
    omega_max_deg_s: float = 60.0

    def validate(self):
        _require(0 < self.tilt_max_deg <= 180, "tilt_max_deg: must be in (0, 180]")
        _require(self.omega_max_deg_s > 0, "omega_max_deg_s: must be > 0")


@dataclass(frozen=True)
class PlantConfig:
    integrator: Integrator
    environment: PlantEnvironment
    truth: Truth
    aero: BodyAero
    fins: Fins
    actuators: Actuators
    wind: Wind
    sensors: Sensors
    loss_of_control: LossOfControl

    def with_(self, **sections) -> "PlantConfig":
        """Copy with whole sections or ``section__field`` values replaced (validated again)."""
        top = {}
        for key, val in sections.items():
            if "__" in key:
                sec, fld = key.split("__", 1)
                base = top.get(sec, getattr(self, sec))
                top[sec] = dataclasses.replace(base, **{fld: val})
            else:
                top[key] = val
        new = dataclasses.replace(self, **top)
        for f in dataclasses.fields(new):
            sub = getattr(new, f.name)
            if hasattr(sub, "validate"):
                try:
                    sub.validate()
                except ConfigError as exc:
                    raise ConfigError(f"plant.{f.name}: {exc}") from None
        return new


@dataclass(frozen=True)
class InitialState:
    """Initial truth state (``q_BI`` scalar-last body -> inertial, as in :mod:`gnc.frames`)."""
    mass_kg: float
    r_I_m: tuple[float, float, float]
    v_I_m_s: tuple[float, float, float]
    q_BI: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    omega_B_rad_s: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def validate(self):
        _require(self.mass_kg > 0, f"mass_kg: must be > 0, got {self.mass_kg}")
        n = math.sqrt(sum(c * c for c in self.q_BI))
        _require(abs(n - 1.0) < 1e-6, f"q_BI: must be a unit quaternion (norm {n:.6g})")
        _require(self.r_I_m[0] > 0, f"r_I_m[0]: initial altitude must be > 0, got {self.r_I_m[0]}")

    def __post_init__(self):
        # also usable directly from Python: coerce and check like a TOML table would be
        for name, n in (("r_I_m", 3), ("v_I_m_s", 3), ("q_BI", 4), ("omega_B_rad_s", 3)):
            arr = np.asarray(getattr(self, name), dtype=float).reshape(-1)
            if arr.size != n:
                raise ConfigError(f"{name}: expected {n} values, got {arr.size}")
            if not np.all(np.isfinite(arr)):
                raise ConfigError(f"{name}: must be finite, got {arr.tolist()}")
            object.__setattr__(self, name, tuple(float(v) for v in arr))
        m = float(self.mass_kg)
        if not math.isfinite(m):
            raise ConfigError(f"mass_kg: must be finite, got {self.mass_kg!r}")
        object.__setattr__(self, "mass_kg", m)
        # range checks live in validate(): gnc.config.build runs it (with the field path); the Plant runs it too

    @classmethod
    def from_array(cls, x) -> "InitialState":
        x = np.asarray(x, dtype=float)
        return cls(float(x[0]), tuple(x[1:4]), tuple(x[4:7]), tuple(x[7:11]), tuple(x[11:14]))


def default_plant_path() -> Path:
    return data_path("plant.toml", "ground_sim")


def load_plant_config(path: str | Path | None = None) -> PlantConfig:
    """Load ``[plant]`` of ``path`` (default: the shipped ``ground_sim/data/plant.toml``)."""
    path = Path(path) if path else default_plant_path()
    return load_table(PlantConfig, path, "plant")
