"""The truth side of a closed-loop run, built once for the in-process loop (:mod:`ground_sim.sil`) and the HIL
plant (:mod:`ground_sim.hil.setup`): the plant configuration of the run's choices, the initial truth state of a
scenario and the first sensor sample (tests/unit/ground_sim/test_scenario.py).

Set-up choices (documented, all overridable): the initial truth state is the scenario's (Table 2); when the
scenario leaves the initial attitude free, the vehicle starts engine-first (:func:`gnc.frames.engine_first_attitude`,
the guidance cold guess's own choice) with the scenario's rates; the plant's tick is the flight software's base
rate.
"""
from __future__ import annotations

import dataclasses

from gnc import config
from gnc.frames import engine_first_attitude
from gnc.interfaces import SensorData
from ground_sim.plant.config import BodyAero, InitialState, PlantConfig, load_plant_config

__all__ = ["WIND_MODELS", "plant_config", "initial_truth", "first_sensor"]

#: ``rlv sim --wind`` choice -> the plant's wind components
WIND_MODELS = {"none": (), "dryden": ("dryden",), "gust": ("gusts",)}


def plant_config(aero: str, wind: str, seed: int, fsw_rate_hz: float) -> PlantConfig:
    """The shipped plant configuration with the run's body aero model, wind model and seed, ticking at the
    flight software's base rate.

    Parameters
    ----------
    aero : body aero model (``"drag"``: Eq. 15, ``"tables"``)
    wind : ``"none"`` | ``"dryden"`` | ``"gust"`` (:data:`WIND_MODELS`)
    seed : turbulence / gust seed
    fsw_rate_hz : the flight software's base rate (Hz): one plant tick per flight-software tick

    Returns
    -------
    PlantConfig
    """
    pc = load_plant_config()
    return pc.with_(aero=BodyAero(model=aero, table_file=pc.aero.table_file),
                    wind=dataclasses.replace(pc.wind, components=WIND_MODELS[wind], seed=int(seed)),
                    integrator=dataclasses.replace(pc.integrator, fsw_rate_hz=fsw_rate_hz))


def initial_truth(scenario: config.Scenario | None = None) -> InitialState:
    """The initial truth state of ``scenario`` (default Table 2), engine-first when its attitude is free.

    Returns
    -------
    InitialState, validated
    """
    ini = (scenario or config.load_scenario()).initial
    q0 = tuple(ini.q_BI) if ini.q_BI is not None else tuple(float(x) for x in engine_first_attitude(ini.v_I_m_s))
    initial = InitialState(ini.mass_kg, ini.r_I_m, ini.v_I_m_s, q0, ini.omega_B_rad_s)
    initial.validate()
    return initial


def first_sensor(initial: InitialState) -> SensorData:
    """The sample the flight software starts from: the initial truth state at ``t = 0`` (the plant's
    handshake)."""
    return SensorData(0.0, initial.mass_kg, initial.r_I_m, initial.v_I_m_s, initial.q_BI, initial.omega_B_rad_s)
