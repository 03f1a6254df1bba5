"""The truth engine: start-up / shut-down transients, ignition budget, minimum burn and coast, refusals,
ignition-failure draws (ground_sim.plant.ignition, the throttle kernel of ground_sim.plant.actuators)."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from gnc.config import load_vehicle
from gnc.interfaces import ActuatorCommand
from ground_sim.plant import layout as L
from ground_sim.plant.config import Engine
from ground_sim.plant.ignition import REFUSALS, EngineSwitch
from ground_sim.plant.plant import Plant

from gs_helpers import make_cfg, state

VEH = load_vehicle()
G0 = 9.80665


def _plant(lit: bool, **engine):
    cfg = make_cfg(gravity="none", engine=dataclasses.replace(load_cfg_engine(), **engine))
    return Plant(state(m=12000.0), cfg, VEH, initial_actuators=ActuatorCommand(0.0, 300e3 if lit else 0.0))


def load_cfg_engine() -> Engine:
    """The issue-13 engine: 3 ignitions in all, burns and coasts of at least 2 s."""
    return dataclasses.replace(make_cfg().engine, ignitions_max=3, min_burn_s=2.0, min_coast_s=2.0)


def _thrust_trace(pl: Plant, cmd: ActuatorCommand, seconds: float):
    out = []
    for _ in range(int(round(seconds / pl.tick_s))):
        pl.step(cmd)
        o = pl.outputs()
        out.append((pl.t_s, o["thrust_vac_n"], o["mdot_kg_s"]))
    return np.array(out)


def test_shipped_engine_is_the_issue_s():
    e = make_cfg().engine
    assert e.ignitions_max == 3 and e.min_burn_s == 2.0 and e.min_coast_s == 2.0


def test_start_transient_rises_with_its_time_constant_then_the_throttle_lag():
    pl = _plant(lit=False)
    e, th = pl.config.engine, pl.config.actuators.throttle
    u = 400e3
    tr = _thrust_trace(pl, ActuatorCommand(0.0, u), 1.5)
    t, T, mdot = tr[:, 0], tr[:, 1], tr[:, 2]
    t1 = e.startup_tau_s * math.log(20.0)                 # 95 % of the demand
    rise = t <= t1 - 0.01
    assert np.allclose(T[rise], u * (1.0 - np.exp(-t[rise] / e.startup_tau_s)), rtol=1e-9)
    after = t >= t1 + 0.01                                 # then the (faster) throttle lag from ~95 %
    ref = u - 0.05 * u * np.exp(-(t[after] - t1) / th.tau_s)
    assert np.allclose(T[after], ref, rtol=2e-3)
    assert np.all(np.diff(T) > 0) and T[-1] == pytest.approx(u, rel=1e-3)
    # the mass flow follows the delivered thrust (vacuum: m' = -T / (Isp g0)) throughout the transient
    assert np.allclose(-mdot, T / (VEH.engine.isp_s * G0), rtol=1e-12)
    assert pl.summary()["engine_ignitions"] == 1


def test_shutdown_transient_decays_and_cuts_off():
    pl = _plant(lit=True)
    e, th = pl.config.engine, pl.config.actuators.throttle
    pl.run(ActuatorCommand(0.0, 300e3), e.min_burn_s + 0.5)
    T0 = pl.outputs()["thrust_vac_n"]
    t0 = pl.t_s
    tr = _thrust_trace(pl, ActuatorCommand(0.0, 0.0), 2.0)
    t, T, mdot = tr[:, 0] - t0, tr[:, 1], tr[:, 2]
    lit = T > 0
    assert np.allclose(T[lit], T0 * np.exp(-t[lit] / e.shutdown_tau_s), rtol=1e-9)
    k = int(np.argmax(~lit))
    assert T[k - 1] >= th.shutdown_cutoff_n and T[k] == 0.0 and np.all(T[k:] == 0.0)
    assert np.all(mdot[k:] == 0.0)
    s = pl.engine.summary()
    assert s["shutdowns"] == 1 and s["events"][-1]["event"] == "shutdown"
    assert s["events"][-1]["burn_s"] == pytest.approx(e.min_burn_s + 0.5, abs=pl.tick_s)


def test_lit_start_counts_and_the_budget_refuses_the_fourth_ignition():
    pl = _plant(lit=True)
    e = pl.config.engine
    on, off = ActuatorCommand(0.0, 300e3), ActuatorCommand(0.0, 0.0)
    for _ in range(e.ignitions_max):                       # lit start + 2 relights use the budget of 3
        pl.run(on, e.min_burn_s)
        pl.run(off, e.min_coast_s)
    s = pl.engine.summary()
    assert s["ignitions"] == e.ignitions_max and s["shutdowns"] == e.ignitions_max
    pl.run(on, 1.0)                                        # a fourth ignition: refused, the engine stays off
    s = pl.engine.summary()
    assert pl.outputs()["thrust_vac_n"] == 0.0 and s["ignitions"] == e.ignitions_max
    assert s["refused"][REFUSALS[0]] == 1 and s["events"][-1]["reason"] == REFUSALS[0]
    assert [ev["event"] for ev in s["events"]].count("ignition") == e.ignitions_max


def test_shutdown_before_the_minimum_burn_keeps_the_floor_then_is_honoured():
    pl = _plant(lit=False)
    e, th = pl.config.engine, pl.config.actuators.throttle
    pl.run(ActuatorCommand(0.0, 300e3), 0.5)               # ignition at 0
    t_ign = 0.0
    pl.step(ActuatorCommand(0.0, 0.0))                     # too early: refused, flown at the floor
    assert pl._cmd[L.C_TVAC] == th.thrust_vac_min_n
    # held off demand: the engine shuts down as soon as the minimum burn is over (Plant.run re-judges it)
    pl.run(ActuatorCommand(0.0, 0.0), 3.0)
    s = pl.engine.summary()
    assert s["refused"][REFUSALS[2]] == 1 and s["shutdowns"] == 1
    shut = [ev for ev in s["events"] if ev["event"] == "shutdown"][0]
    assert shut["t_s"] == pytest.approx(t_ign + e.min_burn_s, abs=pl.dt_s)
    assert pl.outputs()["thrust_vac_n"] == 0.0


def test_relight_before_the_minimum_coast_is_refused_and_counted_once_per_episode():
    sw = EngineSwitch(dataclasses.replace(load_cfg_engine(), min_coast_s=2.0, min_burn_s=2.0), 65e3)
    sw.start(lit=True)
    assert sw.command(2.5, 0.0) == (0.0, False)            # shutdown at 2.5 s
    for t in np.arange(2.6, 4.49, 0.01):                   # relight demanded every tick of the coast
        assert sw.command(float(t), 300e3) == (0.0, False)
    assert sw.refused[REFUSALS[1]] == 1                    # one refused episode, not one per tick
    assert sw.command(4.5, 300e3) == (300e3, True)         # 2 s after the shutdown: honoured
    assert sw.ignitions == 2 and sw.ignitions_left == 1


def test_failure_probability_one_uses_the_ignition_and_restarts_the_coast():
    sw = EngineSwitch(dataclasses.replace(load_cfg_engine(), ignition_failure_probability=1.0), 65e3)
    sw.start(lit=False)
    assert sw.command(0.0, 300e3) == (0.0, False)          # attempt 1 fails
    assert sw.failed == 1 and sw.ignitions == 1 and not sw.lit
    # edge-triggered: the held on demand is not a new attempt
    assert sw.command(1.0, 300e3) == (0.0, False) and sw.refused[REFUSALS[3]] == 1 and sw.ignitions == 1
    sw.command(1.1, 0.0)
    assert sw.command(1.2, 300e3) == (0.0, False) and sw.refused[REFUSALS[1]] == 1   # coast restarted at 0 s
    assert sw.command(2.0, 300e3) == (0.0, False) and sw.ignitions == 2              # attempt 2 fails
    sw.command(2.1, 0.0)
    sw.command(4.0, 300e3)                                                         # attempt 3 fails
    assert sw.failed == 3 and sw.ignitions == 3
    sw.command(4.1, 0.0)
    assert sw.command(7.0, 300e3) == (0.0, False) and sw.refused[REFUSALS[0]] == 1
    assert [ev["event"] for ev in sw.events].count("ignition-failed") == 3


def test_failure_draw_is_seeded_and_has_its_probability():
    base = load_cfg_engine()          # parsed once: the 3000 draws below differ only in seed and probability

    def first_attempt_fails(seed: int, p: float) -> bool:
        sw = EngineSwitch(dataclasses.replace(base, ignition_failure_probability=p, seed=seed), 65e3)
        sw.start(lit=False)
        return sw.command(0.0, 300e3)[0] == 0.0

    p = 0.2
    draws = np.array([first_attempt_fails(s, p) for s in range(3000)])
    assert draws.mean() == pytest.approx(p, abs=4 * math.sqrt(p * (1 - p) / draws.size))
    assert all(first_attempt_fails(s, p) == draws[s] for s in range(50))      # same seed, same outcome
    assert not any(first_attempt_fails(s, 0.0) for s in range(50))


def test_lit_start_never_fails_and_an_unlit_start_has_the_whole_budget():
    sw = EngineSwitch(dataclasses.replace(load_cfg_engine(), ignition_failure_probability=1.0), 65e3)
    sw.start(lit=True)
    assert sw.lit and sw.ignitions == 1 and sw.failed == 0
    sw2 = EngineSwitch(load_cfg_engine(), 65e3)
    sw2.start(lit=False)
    assert sw2.ignitions_left == sw2.cfg.ignitions_max


def test_bad_engine_section_names_the_field():
    from gnc.config import ConfigError
    with pytest.raises(ConfigError, match="engine: ignitions_max"):
        make_cfg(engine__ignitions_max=0)
    with pytest.raises(ConfigError, match="ignition_failure_probability"):
        make_cfg(engine__ignition_failure_probability=1.5)
