"""The plant facade: ``Plant.step(ActuatorCommand) -> SensorData`` at the flight-software rate.

Between two ticks the plant integrates ``steps_per_tick`` fine RK4 steps (1 kHz by default) in one call of the
numba kernel :func:`ground_sim.plant.integrator.propagate`; Python runs only once per tick (command clipping,
noise buffers, the sensor model).

Command semantics (see :mod:`gnc.interfaces` for the signs)
-----------------------------------------------------------
* ``thrust_n`` is the **vacuum** thrust demand.  ``0`` = engine off (first-order tail-off, cut below
  ``shutdown_cutoff_n``); a positive demand is clipped to ``[thrust_vac_min_n, thrust_vac_max_n]``; a negative
  demand is clipped to 0 (off).  The engine delivers ``T_vac - A_e P_amb`` net.  Switching the engine on or
  off is then judged by :class:`ground_sim.plant.ignition.EngineSwitch` (ignition budget, minimum burn and
  coast, ignition failures; a demand it cannot honour is refused and counted, ``summary()["engine"]``).
* gimbal angles are clipped to ``+-actuators.tvc.limit_deg`` per axis, fins to ``+-actuators.fins.limit_deg``.
* every clipped channel is counted once per demand (``Plant.clip_counts``); nothing out of range reaches the
  actuator models.  Non-finite demands cannot exist (:class:`gnc.interfaces.ActuatorCommand` rejects them).

A run ends on the first event (:class:`ground_sim.plant.events.Event`); the tick on which it happens returns the
measurement at the event, and any further ``step`` raises :class:`PlantStopped`.
"""
from __future__ import annotations

import math

import numpy as np

from gnc.config import ConfigError, Vehicle, load_vehicle
from gnc.interfaces import ActuatorCommand, InterfaceError, SensorData
from ground_sim.plant import layout as L
from ground_sim.plant.config import InitialState, PlantConfig, load_plant_config
from ground_sim.plant.events import Event, metrics_summary
from ground_sim.plant.ignition import EngineSwitch
from ground_sim.plant.integrator import propagate, rhs
from ground_sim.plant.params import build_tables, pack_params
from ground_sim.plant.sensors import SensorModel

__all__ = ["Plant", "PlantStopped", "TELEMETRY_COLUMNS"]

TELEMETRY_COLUMNS = (
    "t_s", "m_kg", "r_x_m", "r_y_m", "r_z_m", "v_x_m_s", "v_y_m_s", "v_z_m_s",
    "q1", "q2", "q3", "q4", "omega_x_rad_s", "omega_y_rad_s", "omega_z_rad_s",
    "alpha_rad", "mach", "q_pa",
    "gimbal_y_rad", "gimbal_z_rad", "fin1_rad", "fin2_rad", "fin3_rad", "fin4_rad",
    "thrust_vac_n", "thrust_net_n", "mdot_kg_s", "wind_x_m_s", "wind_y_m_s", "wind_z_m_s",
)

_CHUNK = 20000   # fine steps per kernel call in Plant.run (bounds the noise buffer)


class PlantStopped(RuntimeError):
    """``step`` was called after the run had ended."""


class Plant:
    """Nonlinear 6-DoF truth plant.

    Parameters
    ----------
    initial : InitialState
        Initial truth state (mass within ``[m_dry, m_wet]``, altitude > 0, unit quaternion).
    config : PlantConfig, optional
        Truth-plant parameters (default: ``ground_sim/data/plant.toml``).
    vehicle : gnc.config.Vehicle, optional
        Vehicle mass properties, engine, geometry (default: ``gnc/data/vehicle.toml``).
    t_max_s : float
        Time limit of the run (``inf``: none).
    initial_actuators : ActuatorCommand, optional
        Start the actuators settled at this (clipped) demand instead of at rest/engine off.
    aero_table : gnc.models.aerodata.AeroTable, optional
        Body aero tables for the ``tables`` model (default: read from the configured file).
    """

    def __init__(self, initial: InitialState, config: PlantConfig | None = None, vehicle: Vehicle | None = None,
                 *, t_max_s: float = math.inf, initial_actuators: ActuatorCommand | None = None, aero_table=None):
        if not isinstance(initial, InitialState):
            raise ConfigError(f"initial: expected an InitialState, got {type(initial).__name__}")
        try:
            initial.validate()
        except ConfigError as exc:
            raise ConfigError(f"initial.{exc}") from None
        self.config = config if config is not None else load_plant_config()
        self.vehicle = vehicle if vehicle is not None else load_vehicle()
        mp = self.vehicle.mass
        if initial.mass_kg < mp.dry_mass_kg:
            raise ConfigError(f"initial.mass_kg: {initial.mass_kg} kg is below the dry mass {mp.dry_mass_kg} kg")
        if initial.mass_kg > mp.wet_mass_kg * (1 + 1e-12):
            raise ConfigError(f"initial.mass_kg: {initial.mass_kg} kg exceeds the wet mass {mp.wet_mass_kg} kg")
        if not (t_max_s > 0):
            raise ConfigError(f"t_max_s: must be > 0, got {t_max_s}")
        self.initial = initial
        cfg = self.config
        self._p = pack_params(self.vehicle, cfg)
        self._tables = build_tables(self.vehicle, cfg, aero_table)
        self._targs = self._tables.args()
        self.dt_s = cfg.integrator.dt_s
        self.steps_per_tick = cfg.integrator.steps_per_tick
        self.tick_s = self.dt_s * self.steps_per_tick
        self._k_max = math.inf if math.isinf(t_max_s) else int(round(t_max_s / self.dt_s))
        self.t_max_s = t_max_s

        self._x = np.empty(L.NX)
        self._x[L.X_M] = initial.mass_kg
        self._x[L.X_R:L.X_R + 3] = initial.r_I_m
        self._x[L.X_V:L.X_V + 3] = initial.v_I_m_s
        q = np.asarray(initial.q_BI, float)
        self._x[L.X_Q:L.X_Q + 4] = q / np.linalg.norm(q)
        self._x[L.X_W:L.X_W + 3] = initial.omega_B_rad_s
        self._act = np.zeros(L.NA)
        self._act_new = np.zeros(L.NA)
        self._cmd = np.zeros(L.NC)
        self._turb = np.zeros(L.ND)
        self._work = np.zeros((6, L.NX))
        self._metrics = np.zeros(L.NM)
        self._status = np.zeros(L.NS)
        self._dx = np.zeros(L.NX)
        self._dryden = "dryden" in cfg.wind.components
        self._wind_rng = np.random.default_rng(np.random.SeedSequence([cfg.wind.seed, 0xD27D]))
        self._noise = np.zeros((max(self.steps_per_tick, 1) if self._dryden else 1, L.N_NOISE))
        self._sensors = SensorModel(cfg.sensors)
        self._k = 0
        self._t = 0.0
        self.ticks = 0
        self.event = Event.RUNNING
        self.reason = Event.RUNNING.reason(0.0)
        self.clip_counts = {"thrust": 0, "gimbal_y": 0, "gimbal_z": 0, "fins": 0}
        self.last_command: ActuatorCommand | None = None
        self.engine = EngineSwitch(cfg.engine, cfg.actuators.throttle.thrust_vac_min_n)
        if initial_actuators is not None:
            self.engine.start(lit=initial_actuators.thrust_n > 0.0)
            self._load_command(initial_actuators, count=False)
            self._act[L.A_BY], self._act[L.A_BZ] = self._cmd[L.C_BY], self._cmd[L.C_BZ]
            self._act[L.A_FIN:L.A_FIN + 4] = self._cmd[L.C_FIN:L.C_FIN + 4]
            self._act[L.A_TVAC] = self._cmd[L.C_TVAC]
            self._act[L.A_ENG] = L.ENG_RUNNING
        else:
            self.engine.start(lit=False)

    # ------------------------------------------------------------------------------------------ commands
    def _load_command(self, cmd: ActuatorCommand, count: bool = True) -> None:
        if not isinstance(cmd, ActuatorCommand):
            raise InterfaceError(f"Plant.step: expected an ActuatorCommand, got {type(cmd).__name__}")
        a = self.config.actuators
        cc = self.clip_counts if count else dict(self.clip_counts)
        t = cmd.thrust_n
        if t < 0.0:
            cc["thrust"] += 1
            t = 0.0
        elif t > 0.0:
            if t < a.throttle.thrust_vac_min_n:
                cc["thrust"] += 1
                t = a.throttle.thrust_vac_min_n
            elif t > a.throttle.thrust_vac_max_n:
                cc["thrust"] += 1
                t = a.throttle.thrust_vac_max_n
        self._cmd[L.C_TVAC] = t
        self._switch_engine()
        g_lim = math.radians(a.tvc.limit_deg)
        for idx, name, val in ((L.C_BY, "gimbal_y", cmd.gimbal_y_rad), (L.C_BZ, "gimbal_z", cmd.gimbal_z_rad)):
            if abs(val) > g_lim:
                cc[name] += 1
                val = math.copysign(g_lim, val)
            self._cmd[idx] = val
        f_lim = math.radians(a.fins.limit_deg)
        for k, val in enumerate(cmd.fin_rad):
            if abs(val) > f_lim:
                cc["fins"] += 1
                val = math.copysign(f_lim, val)
            self._cmd[L.C_FIN + k] = val
        self.last_command = cmd

    def _switch_engine(self) -> None:
        """The engine's answer to the clipped demand in ``_cmd`` (:class:`EngineSwitch`): refused switches
        replaced by what the engine flies, an ignition starting the start-up transient."""
        want = self._demand_n = self._cmd[L.C_TVAC] if self._cmd[L.C_TVAC] > 0.0 else 0.0
        t, ignited = self.engine.command(self._t, want)
        self._cmd[L.C_TVAC] = t
        if ignited:
            self._act[L.A_ENG] = L.ENG_STARTING

    # ------------------------------------------------------------------------------------------ stepping
    @property
    def t_s(self) -> float:
        return self._t

    @property
    def done(self) -> bool:
        return self.event is not Event.RUNNING

    def _advance(self, n: int) -> None:
        """Run the kernel for up to ``n`` fine steps (n <= noise buffer rows when Dryden is on)."""
        noise = self._noise
        if self._dryden:
            noise = self._noise[:n]
            self._wind_rng.standard_normal(out=noise)
        ev = propagate(self._x, self._act, self._cmd, self._turb, self._p, *self._targs, noise,
                       self._k, n, self._work, self._act_new, self._metrics, self._status)
        steps = int(self._status[L.S_STEPS])
        if ev != Event.RUNNING:
            self._k += steps
            self._t = float(self._status[L.S_T_EVENT]) if ev != Event.NON_FINITE_STATE else self._k * self.dt_s
            self.event = Event(ev)
            self.reason = self.event.reason(self._t, self.config.loss_of_control)
            return
        self._k += steps
        self._t = self._k * self.dt_s
        if self._k >= self._k_max:
            self.event = Event.TIME_LIMIT
            self.reason = self.event.reason(self._t)

    def step(self, cmd: ActuatorCommand) -> SensorData:
        """Apply ``cmd`` (held) for one flight-software tick; return the measurement at the end of it."""
        if self.done:
            raise PlantStopped(f"the run has ended: {self.reason}")
        self._load_command(cmd)
        n = self.steps_per_tick
        if self._k + n > self._k_max:
            n = int(self._k_max - self._k)
        self._advance(n)
        self.ticks += 1
        return self._sensors.measure(self._t, self._x)

    def run(self, cmd: ActuatorCommand, duration_s: float) -> SensorData:
        """Hold ``cmd`` for ``duration_s`` (or until an event): the fixed-command fast path, few kernel calls."""
        if self.done:
            raise PlantStopped(f"the run has ended: {self.reason}")
        if not (duration_s >= 0 and math.isfinite(duration_s)):
            raise ConfigError(f"duration_s: must be finite and >= 0, got {duration_s}")
        self._load_command(cmd)
        k_end = min(self._k + int(round(duration_s / self.dt_s)), self._k_max)
        if self._dryden and self._noise.shape[0] < _CHUNK:
            self._noise = np.zeros((_CHUNK, L.N_NOISE))
        while not self.done and self._k < k_end:
            n = int(min(k_end - self._k, _CHUNK))
            t_ready = self.engine.pending_until()
            if self._t < t_ready < math.inf:      # a refused switch: judge the held demand again then
                n = int(min(n, max(1, math.ceil((t_ready - self._t) / self.dt_s - 1e-9))))
            self._advance(n)
            if math.isfinite(t_ready) and self._t >= t_ready - 1e-9:
                self._cmd[L.C_TVAC] = self._demand_n
                self._switch_engine()
        return self._sensors.measure(self._t, self._x)

    # ------------------------------------------------------------------------------------------ read-outs
    @property
    def state(self) -> np.ndarray:
        """Copy of the truth state ``[m, r_I, v_I, q_BI, omega_B]``."""
        return self._x.copy()

    def truth(self) -> SensorData:
        """The truth state as a (noise-free) :class:`SensorData` record."""
        x = self._x
        return SensorData(self._t, x[L.X_M], x[L.X_R:L.X_R + 3], x[L.X_V:L.X_V + 3], x[L.X_Q:L.X_Q + 4],
                          x[L.X_W:L.X_W + 3], True)

    def actuator_state(self) -> dict:
        a = self._act
        return {"gimbal_y_rad": a[L.A_BY], "gimbal_y_rate_rad_s": a[L.A_BY_DOT], "gimbal_z_rad": a[L.A_BZ],
                "gimbal_z_rate_rad_s": a[L.A_BZ_DOT], "fin_rad": tuple(a[L.A_FIN:L.A_FIN + 4]),
                "thrust_vac_n": a[L.A_TVAC]}

    def outputs(self) -> dict:
        """Flight condition at the current state: ``alpha, mach, Q, thrust, wind`` (frame in the names)."""
        q, alpha, mach, t_net, mdot, a_sens, wx, wy, wz = rhs(
            self._x, self._act, self._act, 0.0, self._t, self._turb, self._p, *self._targs[:10],
            self._targs[12], self._dx)
        return {"alpha_rad": alpha, "mach": mach, "q_pa": q, "thrust_net_n": t_net, "mdot_kg_s": mdot,
                "sensed_accel_m_s2": a_sens, "wind_I_m_s": (wx, wy, wz),
                "thrust_vac_n": self._act[L.A_TVAC] * self._p[L.P_THRUST_SCALE]}

    def telemetry_row(self, out: np.ndarray | None = None) -> np.ndarray:
        """One telemetry record in ``TELEMETRY_COLUMNS`` order."""
        row = np.empty(len(TELEMETRY_COLUMNS)) if out is None else out
        o = self.outputs()
        row[0] = self._t
        row[1:15] = self._x
        row[15], row[16], row[17] = o["alpha_rad"], o["mach"], o["q_pa"]
        a = self._act
        row[18], row[19] = a[L.A_BY], a[L.A_BZ]
        row[20:24] = a[L.A_FIN:L.A_FIN + 4]
        row[24], row[25], row[26] = o["thrust_vac_n"], o["thrust_net_n"], o["mdot_kg_s"]
        row[27:30] = o["wind_I_m_s"]
        return row

    def summary(self) -> dict:
        """End-of-run metrics and the ending event (see :func:`ground_sim.plant.events.metrics_summary`)."""
        s = metrics_summary(self._x, self._metrics, self._t, self.initial.mass_kg, self.vehicle.mass.dry_mass_kg,
                            self.event, self.reason, self.clip_counts)
        s["sensor_dropouts"] = self._sensors.dropouts
        e = self.engine.summary()
        s["engine_ignitions"] = e["ignitions"]            # attempts, the lit start included
        s["engine_failed_starts"] = e["ignitions_failed"]
        s["engine_shutdowns"] = e["shutdowns"]
        s["engine_refused"] = e["refused"]
        s["engine_events"] = e["events"]
        return s
