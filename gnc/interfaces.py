"""The ONE interface between the plant (``ground_sim``) and the flight software: two plain typed records.

Both records are frozen dataclasses of SI scalars (tuples for vectors) with a fixed flat ``float64`` layout
(:meth:`to_array` / :meth:`from_array`) so that they can be packed into packets unchanged (``LAYOUT`` lists the
slots in order, with unit and frame).  Frames and the quaternion follow :mod:`gnc.frames` (``I``: landing-site
inertial, x up; ``B``: body, x from the engine towards the nose; ``q_BI`` scalar-last Hamilton, rotating body
vectors into ``I``).

Construction validates: a NaN or infinite field, a wrong vector length or a non-physical value (negative mass,
non-unit quaternion) raises :class:`InterfaceError` naming the field.  Values that are finite but outside an
actuator's range (e.g. a 15 deg gimbal demand) are *legal* records: the plant clips and counts them.

``ActuatorCommand`` -- what the flight software asks of the actuators at time ``t_s``:

* ``thrust_n``: **vacuum** thrust demand of the engine, N.  ``0`` means engine off; a positive demand is clipped
  by the plant to its throttle range ``[T_vac_min, T_vac_max]``.  The net thrust the vehicle feels is
  ``T_vac - A_e * P_amb`` (Eq. 1's back-pressure term), so a net 600 kN at sea level needs a demand of
  ``600e3 + A_e * p0``.
* ``gimbal_y_rad`` / ``gimbal_z_rad``: TVC gimbal angles.  Positive ``gimbal_y`` tilts the thrust vector towards
  ``+z_B`` and produces a **positive pitch moment about +y_B**; positive ``gimbal_z`` tilts it towards ``-y_B``
  and produces a **positive yaw moment about +z_B** (thrust acts at the gimbal, below the CG).  Thrust direction
  in B: ``[cos gy cos gz, -sin gz, sin gy cos gz]``.
* ``fin_rad``: deflections of the four planar fins, rad.  Fin ``k`` (1..4) sits at azimuth ``(k-1) * 90 deg``
  from ``+y_B`` towards ``+z_B`` (fin 1 on +y_B, fin 2 on +z_B, fin 3 on -y_B, fin 4 on -z_B) unless the plant
  parameters say otherwise; a positive deflection is a right-handed rotation about the fin's outward span axis.
  In engine-first flight (air flowing from the engine towards the nose) fins 1 and 3 pitch
  (``M_y ~ -(d1 - d3)``), fins 2 and 4 yaw (``M_z ~ -(d2 - d4)``), and all four positive deflections roll
  positively about ``+x_B``.  See ``ground_sim.plant.fins`` for the exact model.

``SensorData`` -- what the flight software receives: the measured vehicle state at ``t_s`` and a validity flag
(``valid = False``: the sample is stale, e.g. a dropped measurement; its values repeat the last valid one).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

__all__ = ["InterfaceError", "ActuatorCommand", "SensorData", "finite_scalar", "finite_vector"]


class InterfaceError(ValueError):
    """A record field is non-finite, has the wrong shape or is not physical; the message names the field."""


def finite_scalar(record: str, name: str, value) -> float:
    """``value`` as a finite float, else :class:`InterfaceError` naming ``record.name``."""
    if isinstance(value, bool):
        raise InterfaceError(f"{record}.{name}: expected a number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InterfaceError(f"{record}.{name}: expected a number, got {value!r}") from None
    if not math.isfinite(v):
        raise InterfaceError(f"{record}.{name}: must be finite, got {v!r}")
    return v


def finite_vector(record: str, name: str, value, n: int) -> tuple:
    """``value`` as a tuple of ``n`` finite floats, else :class:`InterfaceError` naming ``record.name[i]``."""
    if isinstance(value, np.ndarray):
        seq = value.reshape(-1).tolist()
    elif isinstance(value, (tuple, list)):
        seq = value
    else:
        try:
            seq = np.asarray(value, dtype=float).reshape(-1).tolist()
        except (TypeError, ValueError):
            raise InterfaceError(f"{record}.{name}: expected {n} numbers, got {value!r}") from None
    if len(seq) != n:
        raise InterfaceError(f"{record}.{name}: expected {n} values, got {len(seq)}")
    out = []
    for i, v in enumerate(seq):
        if isinstance(v, bool):
            raise InterfaceError(f"{record}.{name}[{i}]: expected a number, got {v!r}")
        try:
            f = float(v)
        except (TypeError, ValueError):
            raise InterfaceError(f"{record}.{name}[{i}]: expected a number, got {v!r}") from None
        if not math.isfinite(f):
            raise InterfaceError(f"{record}.{name}[{i}]: must be finite, got {f!r}")
        out.append(f)
    return tuple(out)


def finite_floats(value, n: int) -> tuple | None:
    """``value`` as a tuple of ``n`` Python floats when it already is a tuple, list or float64 array of ``n``
    finite floats, else None -- the fast path of the records' validation (no call per element); on None
    :func:`finite_vector` runs and names the bad element.  Accepts exactly what :func:`finite_vector` accepts
    of these types, with the same result (tests/unit/gnc/test_interfaces.py::test_fast_path_matches_checks).
    """
    tv = type(value)
    if tv is np.ndarray:
        if value.dtype != np.float64 or value.size != n:
            return None
        seq = value.reshape(-1).tolist()
    elif tv is tuple or tv is list:
        if len(value) != n:
            return None
        seq = value
        for v in seq:
            if type(v) is not float:          # float64 elements are converted, anything else: full check
                if not all(type(x) is float or type(x) is np.float64 for x in value):
                    return None
                seq = [float(x) for x in value]
                break
    else:
        return None
    total = 0.0
    for v in seq:
        total += v * 0.0              # nan for a nan or an infinity, 0.0 otherwise
    if total != 0.0:
        return None
    return seq if type(seq) is tuple else tuple(seq)


def store_fields(record, names: tuple, values: tuple) -> None:
    """Write already-checked ``values`` into the frozen ``record``'s fields ``names`` (the records' fast path:
    one place that bypasses the frozen ``__setattr__``, the way a dataclass ``__init__`` does)."""
    for name, value in zip(names, values):
        object.__setattr__(record, name, value)


def finite_float(value) -> float | None:
    """``value`` as a Python float when it already is a finite float / float64, else None (fast path of
    :func:`finite_scalar`, same result)."""
    if (type(value) is float or type(value) is np.float64) and value * 0.0 == 0.0:
        return float(value)
    return None


def _flat_size(layout) -> int:
    return sum(n for _, n, _ in layout)


def _from_flat(cls, arr, layout):
    a = np.asarray(arr, dtype=float).reshape(-1)
    size = _flat_size(layout)
    if a.size != size:
        raise InterfaceError(f"{cls.__name__}.from_array: expected {size} values, got {a.size}")
    kwargs, i = {}, 0
    for name, n, _ in layout:
        kwargs[name] = a[i] if n == 1 else a[i:i + n]
        i += n
    return kwargs


@dataclass(frozen=True)
class ActuatorCommand:
    """Actuator demands of one flight-software tick (see the module docstring for signs and semantics)."""

    t_s: float                                   # s, time the command was issued
    thrust_n: float                              # N, vacuum thrust demand (0 = engine off)
    gimbal_y_rad: float = 0.0                    # rad, +: +pitch moment about +y_B
    gimbal_z_rad: float = 0.0                    # rad, +: +yaw moment about +z_B
    fin_rad: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)   # rad, fins 1..4

    # flat layout: (field, number of slots, unit/frame)
    LAYOUT = (("t_s", 1, "s"), ("thrust_n", 1, "N vacuum"), ("gimbal_y_rad", 1, "rad"),
              ("gimbal_z_rad", 1, "rad"), ("fin_rad", 4, "rad"))
    SIZE = 8
    _FAST_FIELDS = ("t_s", "thrust_n", "gimbal_y_rad", "gimbal_z_rad", "fin_rad")

    def __post_init__(self):
        if self._fast_checked():
            return
        rec = "ActuatorCommand"
        for name in ("t_s", "thrust_n", "gimbal_y_rad", "gimbal_z_rad"):
            object.__setattr__(self, name, finite_scalar(rec, name, getattr(self, name)))
        object.__setattr__(self, "fin_rad", finite_vector(rec, "fin_rad", self.fin_rad, 4))

    def _fast_checked(self) -> bool:
        """Every field already a finite float (the flight software's case, once per tick): stored as Python
        floats, True; else False and the full check of ``__post_init__`` runs (and names a bad field)."""
        t, T, gy, gz = (finite_float(self.t_s), finite_float(self.thrust_n), finite_float(self.gimbal_y_rad),
                        finite_float(self.gimbal_z_rad))
        fins = finite_floats(self.fin_rad, 4)
        if t is None or T is None or gy is None or gz is None or fins is None:
            return False
        store_fields(self, self._FAST_FIELDS, (t, T, gy, gz, fins))
        return True

    def to_array(self, out: np.ndarray | None = None) -> np.ndarray:
        """Flat float64 array in ``LAYOUT`` order: ``[t, thrust, gimbal_y, gimbal_z, fin1..fin4]``."""
        a = np.empty(self.SIZE) if out is None else out
        a[0], a[1], a[2], a[3] = self.t_s, self.thrust_n, self.gimbal_y_rad, self.gimbal_z_rad
        a[4:8] = self.fin_rad
        return a

    @classmethod
    def from_array(cls, arr) -> "ActuatorCommand":
        return cls(**_from_flat(cls, arr, cls.LAYOUT))

    def replace(self, **changes) -> "ActuatorCommand":
        kw = {f.name: getattr(self, f.name) for f in fields(self)}
        kw.update(changes)
        return ActuatorCommand(**kw)


@dataclass(frozen=True)
class SensorData:
    """Measured vehicle state delivered to the flight software at ``t_s``."""

    t_s: float                                        # s
    m_kg: float                                       # kg, vehicle mass
    r_I_m: tuple[float, float, float]                 # m, CG position in I (x up, landing-site origin)
    v_I_m_s: tuple[float, float, float]               # m/s, CG velocity in I
    q_BI: tuple[float, float, float, float]           # scalar-last unit quaternion, body -> inertial
    omega_B_rad_s: tuple[float, float, float]         # rad/s, angular velocity of B w.r.t. I, in B
    valid: bool = True                                # False: stale sample (values repeat the last valid)

    LAYOUT = (("t_s", 1, "s"), ("m_kg", 1, "kg"), ("r_I_m", 3, "m, I"), ("v_I_m_s", 3, "m/s, I"),
              ("q_BI", 4, "scalar-last, B->I"), ("omega_B_rad_s", 3, "rad/s, B"), ("valid", 1, "1.0 / 0.0"))
    SIZE = 16
    QUAT_NORM_TOL = 1e-6
    _FAST_FIELDS = ("t_s", "m_kg", "r_I_m", "v_I_m_s", "q_BI", "omega_B_rad_s")

    def __post_init__(self):
        if self._fast_checked():
            return
        rec = "SensorData"
        for name in ("t_s", "m_kg"):
            object.__setattr__(self, name, finite_scalar(rec, name, getattr(self, name)))
        if self.m_kg <= 0.0:
            raise InterfaceError(f"{rec}.m_kg: must be > 0, got {self.m_kg!r}")
        for name, n in (("r_I_m", 3), ("v_I_m_s", 3), ("q_BI", 4), ("omega_B_rad_s", 3)):
            object.__setattr__(self, name, finite_vector(rec, name, getattr(self, name), n))
        nq = math.sqrt(sum(c * c for c in self.q_BI))
        if abs(nq - 1.0) > self.QUAT_NORM_TOL:
            raise InterfaceError(f"{rec}.q_BI: must be a unit quaternion (norm {nq:.9g})")
        v = self.valid
        if isinstance(v, (float, np.floating, int, np.integer)) and not isinstance(v, bool):
            if float(v) not in (0.0, 1.0):
                raise InterfaceError(f"{rec}.valid: expected true/false (1.0/0.0), got {v!r}")
            v = bool(v)
        if not isinstance(v, (bool, np.bool_)):
            raise InterfaceError(f"{rec}.valid: expected true/false, got {v!r}")
        object.__setattr__(self, "valid", bool(v))

    def _fast_checked(self) -> bool:
        """Finite floats, a positive mass, a unit quaternion and a bool flag (the plant's case, once per
        tick): stored, True; else False and the full check of ``__post_init__`` runs (and names the field)."""
        t, m = finite_float(self.t_s), finite_float(self.m_kg)
        r, v = finite_floats(self.r_I_m, 3), finite_floats(self.v_I_m_s, 3)
        q, w = finite_floats(self.q_BI, 4), finite_floats(self.omega_B_rad_s, 3)
        if (t is None or m is None or r is None or v is None or q is None or w is None or not m > 0.0
                or type(self.valid) is not bool):
            return False
        if abs(math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]) - 1.0) > self.QUAT_NORM_TOL:
            return False
        store_fields(self, self._FAST_FIELDS, (t, m, r, v, q, w))
        return True

    def to_array(self, out: np.ndarray | None = None) -> np.ndarray:
        """Flat float64 array in ``LAYOUT`` order: ``[t, m, r(3), v(3), q(4), omega(3), valid]``."""
        a = np.empty(self.SIZE) if out is None else out
        a[0], a[1] = self.t_s, self.m_kg
        a[2:5], a[5:8], a[8:12], a[12:15] = self.r_I_m, self.v_I_m_s, self.q_BI, self.omega_B_rad_s
        a[15] = 1.0 if self.valid else 0.0
        return a

    @classmethod
    def from_array(cls, arr) -> "SensorData":
        return cls(**_from_flat(cls, arr, cls.LAYOUT))
