"""The envelope grid: initial conditions around Table 2 defined in a TOML file (``[envelope]``).

:func:`load_grid` reads ``ground_sim/data/envelope_default.toml`` (or the file given) into a frozen, validated
:class:`EnvelopeGrid`; :meth:`EnvelopeGrid.points` lists the points (design and mapping documented in the
default file); :func:`point_scenario` turns one point into the :class:`gnc.config.Scenario` of that start.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass

import numpy as np

from gnc import config
from gnc.config import ConfigError, data_path, load_table

__all__ = ["DIMENSIONS", "Ranges", "Check", "Landing", "EnvelopeGrid", "load_grid", "point_scenario"]

#: the six dimensions of a point, in this order
DIMENSIONS = ("altitude_m", "downrange_m", "cross_range_m", "speed_factor", "flight_path_deg", "mass_kg")


@dataclass(frozen=True)
class Ranges:
    altitude_m: tuple[float, float] = (-3000.0, 3000.0)
    downrange_m: tuple[float, float] = (-3000.0, 3000.0)
    cross_range_m: tuple[float, float] = (-3000.0, 3000.0)
    speed_factor: tuple[float, float] = (0.8, 1.2)
    flight_path_deg: tuple[float, float] = (-10.0, 10.0)
    mass_kg: tuple[float, float] = (12000.0, 14000.0)

    def validate(self):
        for n in DIMENSIONS:
            lo, hi = getattr(self, n)
            if not lo <= hi:
                raise ConfigError(f"ranges.{n}: need low <= high, got [{lo}, {hi}]")
        if self.speed_factor[0] <= 0:
            raise ConfigError("ranges.speed_factor: must be > 0")
        if self.mass_kg[0] <= 0:
            raise ConfigError("ranges.mass_kg: must be > 0")


@dataclass(frozen=True)
class Check:
    position_m: float = 5.0
    velocity_m_s: float = 1.0
    mass_kg: float = 5.0

    def validate(self):
        if not (self.position_m > 0 and self.velocity_m_s > 0 and self.mass_kg > 0):
            raise ConfigError("check: every tolerance must be > 0")


@dataclass(frozen=True)
class Landing:
    lateral_error_m: float = 10.0
    speed_m_s: float = 2.0

    def validate(self):
        if not (self.lateral_error_m > 0 and self.speed_m_s > 0):
            raise ConfigError("landing: every criterion must be > 0")


@dataclass(frozen=True)
class EnvelopeGrid:
    name: str = "default"
    design: str = "latin-hypercube"
    points: int = 48
    seed: int = 2026
    include_nominal: bool = True
    levels: int = 3
    ranges: Ranges = dataclasses.field(default_factory=Ranges)
    check: Check = dataclasses.field(default_factory=Check)
    landing: Landing = dataclasses.field(default_factory=Landing)

    def validate(self):
        if self.design not in ("latin-hypercube", "factorial"):
            raise ConfigError(f"design: expected 'latin-hypercube' or 'factorial', got {self.design!r}")
        if self.points < 1:
            raise ConfigError("points: must be >= 1")
        if self.levels < 1:
            raise ConfigError("levels: must be >= 1")
        if self.seed < 0:
            raise ConfigError("seed: must be >= 0")

    def unit_points(self) -> np.ndarray:
        """Points in the unit hypercube, (n, 6)."""
        if self.design == "factorial":
            lv = np.linspace(0.0, 1.0, self.levels) if self.levels > 1 else np.array([0.5])
            mesh = np.meshgrid(*([lv] * len(DIMENSIONS)), indexing="ij")
            return np.column_stack([m.ravel() for m in mesh])
        rng = np.random.default_rng(self.seed)
        n = self.points
        cols = [(rng.permutation(n) + rng.random(n)) / n for _ in DIMENSIONS]
        u = np.column_stack(cols)
        if self.include_nominal:
            u = np.vstack([self._nominal_unit(), u])
        return u

    def _nominal_unit(self) -> np.ndarray:
        """Unit coordinates of Table 2 itself (0 offset, factor 1, the upper mass bound if 14 t is outside)."""
        out = []
        for n in DIMENSIONS:
            lo, hi = getattr(self.ranges, n)
            nominal = {"speed_factor": 1.0, "mass_kg": 14000.0}.get(n, 0.0)
            out.append(0.5 if hi == lo else min(1.0, max(0.0, (nominal - lo) / (hi - lo))))
        return np.array(out)

    def points_table(self) -> list[dict]:
        """Every point as ``{dimension: value}`` in physical units, in index order."""
        u = self.unit_points()
        lo = np.array([getattr(self.ranges, n)[0] for n in DIMENSIONS])
        hi = np.array([getattr(self.ranges, n)[1] for n in DIMENSIONS])
        vals = lo + u * (hi - lo)
        return [{n: float(v) for n, v in zip(DIMENSIONS, row)} for row in vals]

    def to_table(self) -> dict:
        return dataclasses.asdict(self)

    def digest(self) -> str:
        return hashlib.sha256(json.dumps(self.to_table(), sort_keys=True).encode()).hexdigest()[:16]


def load_grid(path=None) -> EnvelopeGrid:
    """The ``[envelope]`` table of ``path`` (default ``ground_sim/data/envelope_default.toml``); errors name the
    file and the field."""
    return load_table(EnvelopeGrid, path or data_path("envelope_default.toml", "ground_sim"), "envelope")


def grid_from_table(table: dict, where: str = "manifest.grid") -> EnvelopeGrid:
    return config.build(EnvelopeGrid, table, where)


def point_scenario(base: config.Scenario, point: dict) -> config.Scenario:
    """Table 2's scenario with the initial state moved by ``point`` (see the default grid file).

    Downrange is measured along the start's horizontal direction towards the pad, cross-range normal to it
    (horizontal); the flight-path angle is offset keeping the heading of the horizontal velocity.
    """
    ini = base.initial
    r = np.asarray(ini.r_I_m, float)
    v = np.asarray(ini.v_I_m_s, float)
    to_pad = -r[1:] / max(np.linalg.norm(r[1:]), 1e-9)                 # horizontal unit towards the pad
    normal = np.array([to_pad[1], -to_pad[0]])                          # horizontal, normal to it (+y in Table 2)
    d0 = float(np.linalg.norm(r[1:]))
    r_h = -(d0 + point["downrange_m"]) * to_pad + point["cross_range_m"] * normal
    r_new = (r[0] + point["altitude_m"], float(r_h[0]), float(r_h[1]))
    speed = float(np.linalg.norm(v)) * point["speed_factor"]
    vh = v[1:]
    heading = vh / np.linalg.norm(vh) if np.linalg.norm(vh) > 1e-9 else to_pad
    gamma = math.atan2(v[0], float(np.linalg.norm(vh))) + math.radians(point["flight_path_deg"])
    v_new = (speed * math.sin(gamma), *(speed * math.cos(gamma) * heading))
    initial = dataclasses.replace(ini, r_I_m=tuple(float(x) for x in r_new), v_I_m_s=tuple(float(x) for x in v_new),
                                  mass_kg=float(point["mass_kg"]))
    return dataclasses.replace(base, initial=initial)
