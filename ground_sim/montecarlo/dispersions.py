"""Dispersions: named distributions from a TOML file, drawn per run, applied to the truth plant.

File format (the shipped defaults, with their reasoning, are ``ground_sim/data/dispersions_default.toml``)::

    [dispersions.rho_scale]          # one table per dispersed parameter (the names below)
    dist = "truncnormal"             # "normal" | "uniform" | "truncnormal" | "fixed"
    mean = 1.0
    sigma = 0.05
    low = 0.85
    high = 1.15

Distribution fields (a number, or an array with one value per component of a vector parameter):
``normal``: ``mean``, ``sigma`` (>= 0); ``uniform``: ``low``, ``high``; ``truncnormal``: ``mean``, ``sigma``
(> 0), ``low``, ``high`` (the normal restricted to ``[low, high]``, drawn by inverse CDF); ``fixed``: ``value``.
A parameter not listed is not dispersed (the plant/vehicle nominal value is flown).  Parameters whose domain is
bounded (scales, time constants) refuse an unbounded ``normal``: use ``truncnormal`` or ``uniform``.

Each parameter has a *kind*: ``offset`` (added to the nominal), ``scale`` (multiplies the nominal) or
``value`` (replaces the nominal).  :data:`PARAMETERS` lists them with their targets (see :func:`apply`).

Seeding (bitwise reproducible, independent of worker order and count): run ``i`` of a campaign with seed ``S``
draws parameter ``name`` from ``default_rng(SeedSequence(S, spawn_key=(i, crc32(name))))`` -- a keyed child of
``SeedSequence(S).spawn(...)[i]`` (which is ``SeedSequence(S, spawn_key=(i,))``).  Adding, removing or
re-ordering parameters therefore never changes the draws of the others.  The run's wind-turbulence seed and
sensor-noise and ignition-failure seeds are derived the same way (keys ``"wind_seed"``, ``"sensor_seed"``,
``"engine_seed"``).  Applying a run's draws to the plant: :mod:`ground_sim.montecarlo.perturb`.

Named sets: ``load_campaign_file("envelope")`` reads ``ground_sim/data/dispersions_envelope.toml`` (any bare
name ``NAME`` without a file of that name: ``dispersions_NAME.toml``); the default is ``default``.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from gnc.config import ConfigError, data_path, read_toml
from ground_sim.montecarlo.perturb import apply_dispersions

apply = apply_dispersions     # the documented name of this module's API (see perturb.py)

__all__ = ["Parameter", "PARAMETERS", "Distribution", "DispersionSpec", "RunInputs", "Criteria", "CampaignFile",
           "load_campaign_file", "parse_campaign_table", "draw_run_inputs", "apply", "default_dispersions_path",
           "dispersions_path",
           "DISTRIBUTIONS"]

DISTRIBUTIONS = ("normal", "uniform", "truncnormal", "fixed")


@dataclass(frozen=True)
class Parameter:
    name: str
    size: int
    kind: str                 # "offset" | "scale" | "value"
    unit: str
    low: float = -math.inf    # domain of the drawn value (inclusive)
    doc: str = ""


_INF = math.inf
#: every dispersable parameter, in the (documented) column order of the results table
PARAMETERS: tuple[Parameter, ...] = (
    Parameter("initial_position_m", 3, "offset", "m", doc="added to the initial r_I (x up, y, z)"),
    Parameter("initial_velocity_m_s", 3, "offset", "m/s", doc="added to the initial v_I"),
    Parameter("initial_attitude_rad", 3, "offset", "rad",
              doc="small rotation vector in B: q_BI <- q_BI (x) dq(e)"),
    Parameter("initial_rate_rad_s", 3, "offset", "rad/s", doc="added to the initial omega_B"),
    Parameter("initial_downrange_m", 1, "offset", "m",
              doc="moves the initial position horizontally away from the pad (along its horizontal bearing)"),
    Parameter("initial_crossrange_m", 1, "offset", "m",
              doc="moves the initial position horizontally across the bearing (x_I x the downrange direction)"),
    Parameter("initial_speed_scale", 1, "scale", "-", low=0.0, doc="multiplies the initial |v_I| (direction kept)"),
    Parameter("initial_flight_path_angle_rad", 1, "offset", "rad",
              doc="turns the initial v_I in its vertical plane (+: upwards), |v_I| kept"),
    Parameter("wet_mass_kg", 1, "offset", "kg",
              doc="loaded propellant: added to the vehicle wet mass and to the initial mass"),
    Parameter("isp_scale", 1, "scale", "-", low=1e-6, doc="multiplies plant.truth.isp_scale"),
    Parameter("thrust_scale", 1, "scale", "-", low=0.0, doc="multiplies plant.truth.thrust_scale"),
    Parameter("inertia_scale", 2, "scale", "-", low=1e-6,
              doc="[axial, normal]: multiplies J_A and J_N (wet and dry)"),
    Parameter("cg_shift_m", 1, "offset", "m", doc="added to the wet and dry CG stations"),
    Parameter("c_d_scale", 1, "scale", "-", low=0.0, doc="multiplies plant.truth.c_d_scale (c_ax / C_D)"),
    Parameter("c_l_scale", 1, "scale", "-", low=0.0, doc="multiplies plant.truth.c_l_scale (C_L, tables)"),
    Parameter("x_cp_shift_m", 1, "offset", "m", doc="added to plant.truth.x_cp_shift_m"),
    Parameter("fin_cn_scale", 1, "scale", "-", low=0.0, doc="multiplies plant.truth.fin_cn_scale"),
    Parameter("rho_scale", 1, "scale", "-", low=0.0, doc="multiplies plant.truth.rho_scale (density)"),
    Parameter("wind_steady_scale", 1, "scale", "-", low=0.0, doc="multiplies the steady wind profile"),
    Parameter("wind_heading_rad", 1, "offset", "rad",
              doc="rotates the steady wind profile about x_I (from +y_I towards +z_I)"),
    Parameter("gust_amplitude_scale", 1, "scale", "-", low=0.0, doc="multiplies every 1-cosine gust amplitude"),
    Parameter("gust_time_shift_s", 1, "offset", "s", doc="added to every gust start time"),
    Parameter("dryden_intensity_scale", 1, "scale", "-", low=0.0,
              doc="multiplies the Dryden W20 and sigma tables (all severities)"),
    Parameter("sensor_sigma_r_m", 1, "value", "m", low=0.0, doc="replaces plant.sensors.sigma_r_m"),
    Parameter("sensor_sigma_v_m_s", 1, "value", "m/s", low=0.0, doc="replaces plant.sensors.sigma_v_m_s"),
    Parameter("sensor_sigma_att_rad", 1, "value", "rad", low=0.0, doc="replaces plant.sensors.sigma_att_rad"),
    Parameter("sensor_sigma_omega_rad_s", 1, "value", "rad/s", low=0.0,
              doc="replaces plant.sensors.sigma_omega_rad_s"),
    Parameter("sensor_sigma_m_kg", 1, "value", "kg", low=0.0, doc="replaces plant.sensors.sigma_m_kg"),
    Parameter("sensor_bias_r_m", 3, "offset", "m", doc="added to plant.sensors.bias_r_I_m"),
    Parameter("sensor_bias_v_m_s", 3, "offset", "m/s", doc="added to plant.sensors.bias_v_I_m_s"),
    Parameter("sensor_bias_omega_rad_s", 3, "offset", "rad/s", doc="added to plant.sensors.bias_omega_B_rad_s"),
    Parameter("sensor_bias_m_kg", 1, "offset", "kg", doc="added to plant.sensors.bias_m_kg"),
    Parameter("tvc_bandwidth_scale", 1, "scale", "-", low=1e-6,
              doc="multiplies the TVC natural frequency (lag ~ 1/wn)"),
    Parameter("fin_lag_scale", 1, "scale", "-", low=1e-6, doc="multiplies the fin actuator time constant"),
    Parameter("throttle_lag_scale", 1, "scale", "-", low=1e-6, doc="multiplies the throttle time constant"),
    Parameter("ignition_failure_probability", 1, "value", "-", low=0.0,
              doc="replaces plant.engine.ignition_failure_probability (per relight attempt, <= 1)"),
)
_BY_NAME = {p.name: p for p in PARAMETERS}


# ---------------------------------------------------------------------------------------------- distributions
@dataclass(frozen=True)
class Distribution:
    """One parameter's distribution; all fields broadcast to the parameter's size."""
    name: str
    dist: str
    mean: tuple[float, ...] = ()
    sigma: tuple[float, ...] = ()
    low: tuple[float, ...] = ()
    high: tuple[float, ...] = ()
    value: tuple[float, ...] = ()

    def draw(self, rng: np.random.Generator) -> tuple[float, ...]:
        n = _BY_NAME[self.name].size
        if self.dist == "fixed":
            x = np.asarray(self.value, float)
        elif self.dist == "normal":
            x = np.asarray(self.mean) + np.asarray(self.sigma) * rng.standard_normal(n)
        elif self.dist == "uniform":
            lo, hi = np.asarray(self.low), np.asarray(self.high)
            x = lo + (hi - lo) * rng.random(n)
        else:  # truncnormal, inverse CDF (exact in the tails, unlike naive rejection with a bound)
            from scipy.stats import truncnorm
            mu, sg = np.asarray(self.mean), np.asarray(self.sigma)
            a, b = (np.asarray(self.low) - mu) / sg, (np.asarray(self.high) - mu) / sg
            u = rng.random(n)
            x = mu + sg * truncnorm.ppf(u, a, b)
            x = np.clip(x, self.low, self.high)
        return tuple(float(v) for v in x)

    def to_table(self) -> dict:
        out = {"dist": self.dist}
        for f in ("mean", "sigma", "low", "high", "value"):
            v = getattr(self, f)
            if v:
                out[f] = list(v)
        return out


_FIELDS = {"normal": ("mean", "sigma"), "uniform": ("low", "high"), "truncnormal": ("mean", "sigma", "low", "high"),
           "fixed": ("value",)}


def _numbers(raw: Any, n: int, where: str) -> tuple[float, ...]:
    vals = raw if isinstance(raw, (list, tuple)) else [raw]
    if isinstance(raw, (list, tuple)) and len(vals) not in (1, n):
        raise ConfigError(f"{where}: expected a number or an array of {n} numbers, got {len(vals)} values")
    out = []
    for k, v in enumerate(vals):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ConfigError(f"{where}: expected a number{' or an array of numbers' if n > 1 else ''}, got {raw!r}")
        v = float(v)
        if not math.isfinite(v):
            raise ConfigError(f"{where}: must be finite, got {v!r}")
        out.append(v)
    return tuple(out * n) if len(out) == 1 else tuple(out)


def parse_distribution(name: str, table: Any, where: str) -> Distribution:
    if name not in _BY_NAME:
        raise ConfigError(f"{where}: unknown dispersion parameter {name!r}; expected one of "
                          f"{', '.join(p.name for p in PARAMETERS)}")
    if not isinstance(table, Mapping):
        raise ConfigError(f"{where}: expected a table with 'dist = ...', got {table!r}")
    p = _BY_NAME[name]
    dist = table.get("dist")
    if dist not in DISTRIBUTIONS:
        raise ConfigError(f"{where}.dist: {'missing' if dist is None else f'unknown distribution {dist!r}'} "
                          f"(expected one of {', '.join(DISTRIBUTIONS)})")
    need = _FIELDS[dist]
    extra = sorted(set(table) - set(need) - {"dist"})
    if extra:
        raise ConfigError(f"{where}: unknown field(s) {extra} for dist = {dist!r} (expected {list(need)})")
    kw = {}
    for f in need:
        if f not in table:
            raise ConfigError(f"{where}.{f}: missing required field for dist = {dist!r}")
        kw[f] = _numbers(table[f], p.size, f"{where}.{f}")
    d = Distribution(name, dist, **kw)
    if dist in ("normal", "truncnormal"):
        for k, s in enumerate(d.sigma):
            if not (s > 0 if dist == "truncnormal" else s >= 0):
                raise ConfigError(f"{where}.sigma: must be {'> 0' if dist == 'truncnormal' else '>= 0'}, got {s}")
    if dist in ("uniform", "truncnormal"):
        for lo, hi in zip(d.low, d.high):
            ok = lo < hi if dist == "truncnormal" else lo <= hi
            if not ok:
                raise ConfigError(f"{where}: need low {'<' if dist == 'truncnormal' else '<='} high "
                                  f"(got low = {lo}, high = {hi})")
        if min(d.low) < p.low:
            raise ConfigError(f"{where}.low: {p.name} must stay >= {p.low:g} (got low = {min(d.low)})")
    if dist == "truncnormal":
        for mu, sg, lo, hi in zip(d.mean, d.sigma, d.low, d.high):
            a, b = (lo - mu) / sg, (hi - mu) / sg
            if a > 8 or b < -8:
                raise ConfigError(f"{where}: [low, high] lies more than 8 sigma from the mean (empty truncation)")
    if dist == "normal" and p.low > -math.inf and max(d.sigma) > 0:
        raise ConfigError(f"{where}.dist: an unbounded normal can leave the domain of {p.name} "
                          f"[{p.low:g}, inf); use 'truncnormal' with low >= {p.low:g}, or 'uniform'")
    if dist == "normal" and p.low > -math.inf and min(d.mean) < p.low:
        raise ConfigError(f"{where}.mean: {p.name} must stay >= {p.low:g}")
    if dist == "fixed" and min(d.value) < p.low:
        raise ConfigError(f"{where}.value: {p.name} must stay >= {p.low:g} (got {min(d.value)})")
    return d


# ---------------------------------------------------------------------------------------------- campaign file
@dataclass(frozen=True)
class Criteria:
    """Landing success criteria of one run (all must hold) and the campaign's required success rate."""
    lateral_error_max_m: float = 20.0
    touchdown_speed_max_m_s: float = 3.0
    tilt_max_deg: float = 5.0
    rate_max_deg_s: float = 5.0
    required_success_rate: float = 0.95

    def validate(self):
        for f in ("lateral_error_max_m", "touchdown_speed_max_m_s", "tilt_max_deg", "rate_max_deg_s"):
            if not getattr(self, f) > 0:
                raise ConfigError(f"{f}: must be > 0, got {getattr(self, f)}")
        if not 0 <= self.required_success_rate <= 1:
            raise ConfigError(f"required_success_rate: must be in [0, 1], got {self.required_success_rate}")


@dataclass(frozen=True)
class DispersionSpec:
    """The dispersed parameters in :data:`PARAMETERS` order (undispersed ones absent)."""
    distributions: tuple[Distribution, ...] = ()

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(d.name for d in self.distributions)

    def to_table(self) -> dict:
        return {d.name: d.to_table() for d in self.distributions}


@dataclass(frozen=True)
class CampaignFile:
    dispersions: DispersionSpec
    criteria: Criteria = field(default_factory=Criteria)
    run_timeout_s: float = 600.0
    source: str = ""

    def to_table(self) -> dict:
        """Canonical, self-contained form (stored in the campaign manifest; :func:`parse_campaign_table` reads it)."""
        return {"campaign": {"run_timeout_s": self.run_timeout_s}, "criteria": dataclasses.asdict(self.criteria),
                "dispersions": self.dispersions.to_table()}

    def digest(self) -> str:
        t = self.to_table()
        t["campaign"] = {}   # the timeout does not change any run's inputs
        t["criteria"] = {}
        return hashlib.sha256(json.dumps(t, sort_keys=True).encode()).hexdigest()[:16]


def default_dispersions_path() -> Path:
    return data_path("dispersions_default.toml", "ground_sim")


def dispersions_path(name_or_file: str | Path) -> Path:
    """A file path as given, or for a bare set name (``default``, ``envelope``) with no such file the shipped
    ``ground_sim/data/dispersions_<name>.toml``.

    Parameters
    ----------
    name_or_file : str or Path
        A TOML path or a set name.

    Returns
    -------
    Path
        The file to read (existence is checked by the reader, which names it).
    """
    p = Path(name_or_file)
    if p.exists() or p.suffix or len(p.parts) > 1:
        return p
    return data_path(f"dispersions_{p.name}.toml", "ground_sim")


def parse_campaign_table(raw: Mapping, where: str = "") -> CampaignFile:
    from gnc.config import build
    pre = f"{where}: " if where else ""
    extra = set(raw) - {"dispersions", "criteria", "campaign"}
    if extra:
        raise ConfigError(f"{pre}unknown top-level table(s) {sorted(extra)} (expected [dispersions], [criteria], "
                          f"[campaign])")
    disp = raw.get("dispersions", {})
    if not isinstance(disp, Mapping):
        raise ConfigError(f"{pre}dispersions: expected a table")
    dists = {n: parse_distribution(n, t, f"{pre}dispersions.{n}") for n, t in disp.items()}
    spec = DispersionSpec(tuple(dists[p.name] for p in PARAMETERS if p.name in dists))
    try:
        crit = build(Criteria, raw.get("criteria", {}), "criteria")
    except ConfigError as exc:
        raise ConfigError(f"{pre}{exc}") from None
    camp = raw.get("campaign", {})
    if not isinstance(camp, Mapping):
        raise ConfigError(f"{pre}campaign: expected a table")
    bad = set(camp) - {"run_timeout_s"}
    if bad:
        raise ConfigError(f"{pre}campaign: unknown field(s) {sorted(bad)}; expected ['run_timeout_s']")
    to = camp.get("run_timeout_s", 600.0)
    if isinstance(to, bool) or not isinstance(to, (int, float)) or not to > 0 or not math.isfinite(to):
        raise ConfigError(f"{pre}campaign.run_timeout_s: must be a finite number > 0, got {to!r}")
    return CampaignFile(spec, crit, float(to), where)


def load_campaign_file(path: str | Path | None = None) -> CampaignFile:
    """Read a dispersions/campaign TOML (default: ``ground_sim/data/dispersions_default.toml``), given as a
    path or a set name (:func:`dispersions_path`)."""
    path = dispersions_path(path) if path else default_dispersions_path()
    return parse_campaign_table(read_toml(path), str(path))


# ---------------------------------------------------------------------------------------------- drawing
def _key(name: str) -> int:
    return zlib.crc32(name.encode())


def _stream(seed: int, index: int, name: str) -> np.random.SeedSequence:
    return np.random.SeedSequence(seed, spawn_key=(index, _key(name)))


@dataclass(frozen=True)
class RunInputs:
    """Everything that makes run ``index`` of a campaign what it is (picklable, JSON-able)."""
    index: int
    campaign_seed: int
    case: str | None
    values: Mapping[str, tuple[float, ...]]    # drawn values of the dispersed parameters
    wind_seed: int
    sensor_seed: int
    engine_seed: int = 0                       # the ignition-failure draws (plant.engine.seed)

    def flat(self) -> dict:
        """``{"in.<name>[.k]": value}`` in :data:`PARAMETERS` order, plus the two seeds."""
        out = {}
        for p in PARAMETERS:
            if p.name in self.values:
                v = self.values[p.name]
                if p.size == 1:
                    out[f"in.{p.name}"] = v[0]
                else:
                    for k, x in enumerate(v):
                        out[f"in.{p.name}.{k}"] = x
        out["in.wind_seed"] = self.wind_seed
        out["in.sensor_seed"] = self.sensor_seed
        out["in.engine_seed"] = self.engine_seed
        return out

    def apply(self, cfg, vehicle, initial):
        """``(PlantConfig, Vehicle, InitialState)`` with this run's dispersions and seeds (see :func:`apply`)."""
        return apply_dispersions(self, cfg, vehicle, initial)


def draw_run_inputs(spec: DispersionSpec, seed: int, index: int, case: str | None = None) -> RunInputs:
    if not (isinstance(seed, int) and seed >= 0):
        raise ConfigError(f"seed: must be an integer >= 0, got {seed!r}")
    if not (isinstance(index, int) and index >= 0):
        raise ConfigError(f"run index: must be an integer >= 0, got {index!r}")
    values = {d.name: d.draw(np.random.default_rng(_stream(seed, index, d.name))) for d in spec.distributions}
    wind = int(_stream(seed, index, "wind_seed").generate_state(1)[0])
    sens = int(_stream(seed, index, "sensor_seed").generate_state(1)[0])
    eng = int(_stream(seed, index, "engine_seed").generate_state(1)[0])
    return RunInputs(index, seed, case, values, wind, sens, eng)


