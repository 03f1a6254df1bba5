"""The typed records of the HIL link's ground packets (TELEMETRY, GROUND_COMMAND, COMMAND_ACK) and their
enumerations; the sensor and actuator records are :mod:`gnc.interfaces`'.  Every record validates its fields
on construction (:class:`gnc.interfaces.InterfaceError` naming the field); :mod:`flight_sw.hil.packets` frames
them and re-exports every name here."""
from __future__ import annotations

import enum
import operator
from dataclasses import dataclass

from gnc.interfaces import InterfaceError, finite_scalar, finite_vector

__all__ = ["CommandCode", "AckStatus", "TelemetryFlag", "Telemetry", "GroundCommand", "CommandAck", "U8", "U32"]


class CommandCode(enum.IntEnum):
    """Ground -> flight software commands."""
    ARM = 1            # arm the flight software (allow the powered phases to start)
    ABORT = 2          # abort: the flight software goes to its abort/safe mode
    SET_SCENARIO = 3   # select scenario ``scenario_id`` (only before arming)
    PING = 4           # link check: answered by a CommandAck echoing ``token`` and the ping's time tag


class AckStatus(enum.IntEnum):
    ACCEPTED = 0
    REJECTED = 1       # not allowed in the current mode (e.g. SET_SCENARIO after ARM)
    INVALID = 2        # arguments out of range (e.g. unknown scenario id)


class TelemetryFlag(enum.IntFlag):
    ARMED = 0x01
    ABORTED = 0x02
    PLAN_VALID = 0x04
    SENSOR_STALE = 0x08
    GUIDANCE_BUSY = 0x10
    TOUCHDOWN = 0x20


U8, U32 = (0, 0xFF), (0, 0xFFFFFFFF)   # unsigned field ranges


def _uint(rec: str, name: str, v, rng) -> int:
    if isinstance(v, bool):
        raise InterfaceError(f"{rec}.{name}: expected an integer, got {v!r}")
    try:
        v = operator.index(v)
    except TypeError:
        raise InterfaceError(f"{rec}.{name}: expected an integer, got {v!r}") from None
    if not rng[0] <= v <= rng[1]:
        raise InterfaceError(f"{rec}.{name}: must be in [{rng[0]}, {rng[1]}], got {v}")
    return int(v)


@dataclass(frozen=True)
class Telemetry:
    """Flight software -> ground: one fixed-rate telemetry record (mode, counters, state, last command)."""
    t_s: float                                   # s, flight-software time of the record
    mode: int                                    # mode id (the flight software's mode table)
    flags: int                                   # TelemetryFlag bits
    scenario_id: int                             # selected scenario id
    guidance_status: int                         # status id of the last guidance solve
    plans_accepted: int                          # plans accepted into the plan store
    cycle_slips: int                             # control cycles that missed their deadline
    sensor_accepted: int                         # sensor packets accepted by the link
    sensor_rejected: int                         # sensor datagrams rejected by the link (all reasons)
    m_kg: float                                  # kg, last sensor mass
    r_I_m: tuple[float, float, float]            # m, last sensor position
    v_I_m_s: tuple[float, float, float]          # m/s, last sensor velocity
    q_BI: tuple[float, float, float, float]      # last sensor attitude
    omega_B_rad_s: tuple[float, float, float]    # rad/s, last sensor rate
    thrust_n: float                              # N, last commanded vacuum thrust
    gimbal_y_rad: float
    gimbal_z_rad: float
    fin_rad: tuple[float, float, float, float]
    plan_age_s: float                            # s, age of the plan in use (-1: none)
    guidance_latency_s: float                    # s, latency of the last guidance solve (-1: none)

    def __post_init__(self):
        rec = "Telemetry"
        for name, rng in (("mode", U8), ("flags", U8), ("scenario_id", U8), ("guidance_status", U8),
                          ("plans_accepted", U32), ("cycle_slips", U32), ("sensor_accepted", U32),
                          ("sensor_rejected", U32)):
            object.__setattr__(self, name, _uint(rec, name, getattr(self, name), rng))
        for name in ("t_s", "m_kg", "thrust_n", "gimbal_y_rad", "gimbal_z_rad", "plan_age_s",
                     "guidance_latency_s"):
            object.__setattr__(self, name, finite_scalar(rec, name, getattr(self, name)))
        for name, n in (("r_I_m", 3), ("v_I_m_s", 3), ("q_BI", 4), ("omega_B_rad_s", 3), ("fin_rad", 4)):
            object.__setattr__(self, name, finite_vector(rec, name, getattr(self, name), n))


@dataclass(frozen=True)
class GroundCommand:
    """Ground -> flight software command."""
    code: CommandCode
    scenario_id: int = 0          # SET_SCENARIO only (0 otherwise)
    token: int = 0                # chosen by the ground, echoed in the CommandAck

    def __post_init__(self):
        rec = "GroundCommand"
        try:
            code = CommandCode(self.code)
        except ValueError:
            raise InterfaceError(f"{rec}.code: unknown command code {self.code!r} "
                                 f"(expected one of {', '.join(f'{c.value}={c.name}' for c in CommandCode)})"
                                 ) from None
        object.__setattr__(self, "code", code)
        object.__setattr__(self, "scenario_id", _uint(rec, "scenario_id", self.scenario_id, U8))
        object.__setattr__(self, "token", _uint(rec, "token", self.token, U32))
        if code is not CommandCode.SET_SCENARIO and self.scenario_id != 0:
            raise InterfaceError(f"{rec}.scenario_id: must be 0 for {code.name}, got {self.scenario_id}")


@dataclass(frozen=True)
class CommandAck:
    """Flight software -> ground: answer to one GroundCommand."""
    code: CommandCode
    status: AckStatus
    token: int                    # the command's token
    echo_time_s: float            # the command packet's time tag (PING: round trip = now - echo_time_s)

    def __post_init__(self):
        rec = "CommandAck"
        try:
            object.__setattr__(self, "code", CommandCode(self.code))
        except ValueError:
            raise InterfaceError(f"{rec}.code: unknown command code {self.code!r}") from None
        try:
            object.__setattr__(self, "status", AckStatus(self.status))
        except ValueError:
            raise InterfaceError(f"{rec}.status: unknown status {self.status!r}") from None
        object.__setattr__(self, "token", _uint(rec, "token", self.token, U32))
        object.__setattr__(self, "echo_time_s", finite_scalar(rec, "echo_time_s", self.echo_time_s))
