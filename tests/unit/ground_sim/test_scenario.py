"""The truth side of a run built once (ground_sim/scenario.py): the plant configuration of the choices, the
initial truth state (engine-first when the attitude is free) -- the same for ``rlv sim`` (SIL, HIL) and
``rlv replay``."""
import dataclasses

import numpy as np
import pytest

from gnc import config
from gnc.frames import dcm_IB
from ground_sim.replay import build_plant, load_replay_scenario
from ground_sim.scenario import WIND_MODELS, first_sensor, initial_truth, plant_config


@pytest.mark.parametrize("aero, wind, seed, rate", [("drag", "none", 1, 100.0), ("tables", "dryden", 7, 50.0),
                                                    ("drag", "gust", 3, 25.0)])
def test_plant_config_carries_the_choices(aero, wind, seed, rate):
    pc = plant_config(aero, wind, seed, rate)
    assert pc.aero.model == aero and pc.wind.components == WIND_MODELS[wind] and pc.wind.seed == seed
    assert pc.integrator.fsw_rate_hz == rate


def test_initial_truth_is_the_scenario_engine_first_when_free():
    sc = config.load_scenario()
    ini = initial_truth(sc)
    assert ini.mass_kg == sc.initial.mass_kg and ini.r_I_m == tuple(sc.initial.r_I_m)
    v = np.asarray(sc.initial.v_I_m_s, float)
    if sc.initial.q_BI is None:
        np.testing.assert_allclose(dcm_IB(np.asarray(ini.q_BI))[:, 0], -v / np.linalg.norm(v), atol=1e-12)
    q = (0.0, 0.0, 0.0, 1.0)
    fixed = dataclasses.replace(sc, initial=dataclasses.replace(sc.initial, q_BI=q))
    assert initial_truth(fixed).q_BI == q
    s0 = first_sensor(ini)
    assert s0.t_s == 0.0 and s0.q_BI == ini.q_BI and s0.v_I_m_s == ini.v_I_m_s and s0.valid


def test_replay_and_sim_start_with_the_same_attitude_for_the_same_velocity():
    rs, path = load_replay_scenario(None)
    assert rs.initial.q_BI is None                   # the shipped replay leaves the attitude free
    replay_q = np.asarray(build_plant(rs, path, None).initial.q_BI)
    sc = config.load_scenario()
    same_v = dataclasses.replace(sc, initial=dataclasses.replace(sc.initial, v_I_m_s=tuple(rs.initial.v_I_m_s),
                                                                  q_BI=None))
    sim_q = np.asarray(initial_truth(same_v).q_BI)
    np.testing.assert_allclose(replay_q, sim_q, atol=1e-12)   # same x_B and the same roll about it
