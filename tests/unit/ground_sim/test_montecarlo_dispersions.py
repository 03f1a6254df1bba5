"""Monte Carlo dispersions: TOML parsing and errors, seeded per-run draws, application to the truth plant."""
from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import stats

from gnc.config import ConfigError, load_vehicle
from ground_sim.montecarlo import dispersions as D
from ground_sim.plant.config import InitialState, load_plant_config


def _file(tmp_path, text):
    p = tmp_path / "d.toml"
    p.write_text(text)
    return p


def _spec(**tables):
    return D.parse_campaign_table({"dispersions": tables}).dispersions


# ---------------------------------------------------------------------------------------------- the file
def test_default_file_disperses_every_parameter_and_loads():
    f = D.load_campaign_file()
    assert set(f.dispersions.names) == {p.name for p in D.PARAMETERS}
    assert f.criteria == D.Criteria()            # the documented defaults are the dataclass defaults
    assert f.criteria.lateral_error_max_m == 20.0 and f.criteria.touchdown_speed_max_m_s == 3.0
    # the shipped file documents every parameter it sets
    text = D.default_dispersions_path().read_text()
    for p in D.PARAMETERS:
        assert f"[dispersions.{p.name}]" in text


@pytest.mark.parametrize("text,field", [
    ('[dispersions.rho_scal]\ndist = "uniform"\nlow = 0.9\nhigh = 1.1', "dispersions.rho_scal"),
    ('[dispersions.rho_scale]\ndist = "gauss"\nmean = 1.0', "dispersions.rho_scale.dist"),
    ('[dispersions.rho_scale]\nlow = 1.0', "dispersions.rho_scale.dist"),
    ('[dispersions.rho_scale]\ndist = "uniform"\nlow = 0.9', "dispersions.rho_scale.high"),
    ('[dispersions.rho_scale]\ndist = "uniform"\nlow = 0.9\nhigh = "x"', "dispersions.rho_scale.high"),
    ('[dispersions.rho_scale]\ndist = "uniform"\nlow = 1.2\nhigh = 1.1', "dispersions.rho_scale"),
    ('[dispersions.rho_scale]\ndist = "uniform"\nlow = -0.5\nhigh = 1.1', "dispersions.rho_scale.low"),
    ('[dispersions.rho_scale]\ndist = "normal"\nmean = 1.0\nsigma = 0.1', "dispersions.rho_scale.dist"),
    ('[dispersions.rho_scale]\ndist = "uniform"\nlow = 0.9\nhigh = 1.1\nsigma = 2', "dispersions.rho_scale"),
    ('[dispersions.initial_position_m]\ndist = "normal"\nmean = 0.0\nsigma = [1.0, 2.0]',
     "dispersions.initial_position_m.sigma"),
    ('[dispersions.cg_shift_m]\ndist = "normal"\nmean = 0.0\nsigma = -1.0', "dispersions.cg_shift_m.sigma"),
    ('[dispersions.cg_shift_m]\ndist = "truncnormal"\nmean = 0.0\nsigma = 0.1\nlow = 5.0\nhigh = 6.0',
     "dispersions.cg_shift_m"),
    ('[criteria]\nlateral_error_max_m = -1.0', "criteria"),
    ('[criteria]\nrequired_success_rate = 1.5', "required_success_rate"),
    ('[campaign]\nrun_timeout_s = 0', "campaign.run_timeout_s"),
    ('[campaign]\ntimeout = 3', "campaign"),
    ('[dispersion.rho_scale]\ndist = "fixed"\nvalue = 1.0', "dispersion"),
])
def test_bad_fields_are_named(tmp_path, text, field):
    p = _file(tmp_path, text)
    with pytest.raises(ConfigError, match=re.escape(field)) as ei:
        D.load_campaign_file(p)
    assert str(p) in str(ei.value)


def test_scalar_broadcasts_to_vector_parameters():
    spec = _spec(initial_velocity_m_s={"dist": "uniform", "low": -1.0, "high": [1.0, 2.0, 3.0]})
    d = spec.distributions[0]
    assert d.low == (-1.0, -1.0, -1.0) and d.high == (1.0, 2.0, 3.0)


def test_canonical_table_round_trips():
    f = D.load_campaign_file()
    g = D.parse_campaign_table(f.to_table())
    assert g.dispersions == f.dispersions and g.criteria == f.criteria and g.digest() == f.digest()


# ---------------------------------------------------------------------------------------------- draws
def test_draws_depend_only_on_seed_and_index():
    spec = D.load_campaign_file().dispersions
    a = D.draw_run_inputs(spec, 42, 7)
    assert D.draw_run_inputs(spec, 42, 7) == a
    assert D.draw_run_inputs(spec, 42, 8).values != a.values
    assert D.draw_run_inputs(spec, 43, 7).values != a.values
    assert D.draw_run_inputs(spec, 42, 8).wind_seed != a.wind_seed


def test_draw_streams_are_keyed_children_of_the_index_spawn():
    """Run i's stream is a child of SeedSequence(seed).spawn(...)[i], keyed by the parameter name."""
    seed, i = 5, 3
    spec = _spec(rho_scale={"dist": "uniform", "low": 0.5, "high": 1.5})
    child = np.random.SeedSequence(seed).spawn(i + 1)[i]
    assert child.spawn_key == (i,)
    import zlib
    grand = np.random.SeedSequence(child.entropy, spawn_key=child.spawn_key + (zlib.crc32(b"rho_scale"),))
    u = np.random.default_rng(grand).random(1)[0]
    assert D.draw_run_inputs(spec, seed, i).values["rho_scale"] == (0.5 + u,)


def test_removing_a_parameter_leaves_the_other_draws_unchanged():
    full = D.load_campaign_file().dispersions
    sub = D.DispersionSpec(tuple(d for d in full.distributions if d.name not in ("isp_scale", "wind_heading_rad")))
    for i in range(5):
        a, b = D.draw_run_inputs(full, 9, i), D.draw_run_inputs(sub, 9, i)
        for name, v in b.values.items():
            assert a.values[name] == v
        assert (a.wind_seed, a.sensor_seed) == (b.wind_seed, b.sensor_seed)


def _sample(dist: D.Distribution, n: int) -> np.ndarray:
    rng = np.random.default_rng(123)
    return np.array([dist.draw(rng)[0] for _ in range(n)])


def test_distribution_moments():
    n = 4000
    x = _sample(D.Distribution("cg_shift_m", "normal", mean=(0.3,), sigma=(0.2,)), n)
    assert abs(x.mean() - 0.3) < 4 * 0.2 / math.sqrt(n)
    assert abs(x.std() / 0.2 - 1) < 0.06
    x = _sample(D.Distribution("rho_scale", "uniform", low=(0.8,), high=(1.4,)), n)
    assert x.min() >= 0.8 and x.max() <= 1.4
    assert stats.kstest(x, stats.uniform(0.8, 0.6).cdf).pvalue > 1e-3
    # truncated normal, asymmetric bounds: against scipy's law
    x = _sample(D.Distribution("rho_scale", "truncnormal", mean=(1.0,), sigma=(0.1,), low=(0.95,), high=(1.3,)), n)
    assert x.min() >= 0.95 and x.max() <= 1.3
    law = stats.truncnorm((0.95 - 1.0) / 0.1, (1.3 - 1.0) / 0.1, loc=1.0, scale=0.1)
    assert stats.kstest(x, law.cdf).pvalue > 1e-3
    x = _sample(D.Distribution("rho_scale", "fixed", value=(1.07,)), 10)
    assert np.all(x == 1.07)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**63 - 1), index=st.integers(0, 10**6))
def test_default_draws_stay_in_their_bounds(seed, index):
    f = D.load_campaign_file()
    r = D.draw_run_inputs(f.dispersions, seed, index)
    for d in f.dispersions.distributions:
        v = np.array(r.values[d.name])
        assert v.shape == (D._BY_NAME[d.name].size,)
        if d.dist in ("uniform", "truncnormal"):
            assert np.all(v >= d.low) and np.all(v <= d.high)
        assert np.all(v >= D._BY_NAME[d.name].low)
    assert 0 <= r.wind_seed < 2**32 and 0 <= r.sensor_seed < 2**32


def test_bad_seed_or_index():
    spec = D.load_campaign_file().dispersions
    with pytest.raises(ConfigError, match="seed"):
        D.draw_run_inputs(spec, -1, 0)
    with pytest.raises(ConfigError, match="index"):
        D.draw_run_inputs(spec, 1, -2)


# ---------------------------------------------------------------------------------------------- applying
def _nominal():
    cfg = load_plant_config()
    cfg = cfg.with_(wind__components=("steady", "gusts", "dryden"))
    ini = InitialState(13000.0, (25000.0, 10.0, -15000.0), (-850.0, -0.1, 950.0), (0.0, 0.0, 0.0, 1.0),
                       (0.01, 0.0, 0.0))
    return cfg, load_vehicle(), ini


def _inputs(**values):
    return D.RunInputs(0, 1, None, {k: tuple(np.atleast_1d(np.asarray(v, float))) for k, v in values.items()}, 11, 22)


def test_apply_nothing_changes_only_the_seeds():
    cfg, veh, ini = _nominal()
    c2, v2, i2 = _inputs().apply(cfg, veh, ini)
    assert v2 == veh and i2 == ini
    assert c2.wind.seed == 11 and c2.sensors.seed == 22 and c2.engine.seed == 0
    assert c2.with_(wind__seed=cfg.wind.seed, sensors__seed=cfg.sensors.seed, engine__seed=cfg.engine.seed) == cfg


def test_apply_maps_each_parameter_to_its_target():
    cfg, veh, ini = _nominal()
    e = np.array([0.01, -0.02, 0.03])
    inp = _inputs(initial_position_m=[1.0, 2.0, 3.0], initial_velocity_m_s=[-1.0, 0.5, 2.0], initial_attitude_rad=e,
                  initial_rate_rad_s=[0.001, 0.002, -0.003], wet_mass_kg=100.0, isp_scale=1.01, thrust_scale=0.98,
                  inertia_scale=[1.1, 0.9], cg_shift_m=0.05, c_d_scale=1.2, c_l_scale=0.8, x_cp_shift_m=-0.3,
                  fin_cn_scale=1.05, rho_scale=0.95, wind_steady_scale=1.5, wind_heading_rad=0.4,
                  gust_amplitude_scale=2.0, gust_time_shift_s=-5.0, dryden_intensity_scale=0.5,
                  sensor_sigma_r_m=0.7, sensor_sigma_v_m_s=0.07, sensor_sigma_att_rad=0.001,
                  sensor_sigma_omega_rad_s=0.0002, sensor_sigma_m_kg=4.0, sensor_bias_r_m=[1.0, -1.0, 0.5],
                  sensor_bias_v_m_s=[0.1, 0.0, -0.1], sensor_bias_omega_rad_s=[1e-4, 0.0, 0.0], sensor_bias_m_kg=30.0,
                  tvc_bandwidth_scale=0.8, fin_lag_scale=1.3, throttle_lag_scale=1.2,
                  initial_downrange_m=0.0, initial_crossrange_m=0.0, initial_speed_scale=1.0,
                  initial_flight_path_angle_rad=0.0, ignition_failure_probability=0.25)
    assert set(inp.values) == {p.name for p in D.PARAMETERS}
    c, v, i = inp.apply(cfg, veh, ini)
    # initial state (the pad-relative ones: test_apply_pad_relative_initial_state)
    assert np.allclose(i.r_I_m, np.add(ini.r_I_m, [1.0, 2.0, 3.0]))
    assert np.allclose(i.v_I_m_s, np.add(ini.v_I_m_s, [-1.0, 0.5, 2.0]))
    # engine: the run's failure probability and seed
    assert c.engine.ignition_failure_probability == 0.25 and c.engine.seed == inp.engine_seed
    assert np.allclose(i.omega_B_rad_s, np.add(ini.omega_B_rad_s, [0.001, 0.002, -0.003]))
    # attitude error: q0^-1 q = rotation by |e| about e (body frame)
    q0, q = np.array(ini.q_BI), np.array(i.q_BI)
    from scipy.spatial.transform import Rotation
    rv = (Rotation.from_quat(q0).inv() * Rotation.from_quat(q)).as_rotvec()   # independent oracle
    assert np.allclose(rv, e, rtol=1e-9, atol=1e-12)
    assert i.mass_kg == ini.mass_kg + 100.0
    # vehicle
    m0, m = veh.mass, v.mass
    assert m.wet_mass_kg == m0.wet_mass_kg + 100.0 and m.dry_mass_kg == m0.dry_mass_kg
    assert math.isclose(m.j_axial_wet_kg_m2, 1.1 * m0.j_axial_wet_kg_m2)
    assert math.isclose(m.j_axial_dry_kg_m2, 1.1 * m0.j_axial_dry_kg_m2)
    assert math.isclose(m.j_normal_wet_kg_m2, 0.9 * m0.j_normal_wet_kg_m2)
    assert math.isclose(m.j_normal_dry_kg_m2, 0.9 * m0.j_normal_dry_kg_m2)
    assert math.isclose(m.x_cg_wet_m, m0.x_cg_wet_m + 0.05) and math.isclose(m.x_cg_dry_m, m0.x_cg_dry_m + 0.05)
    assert v.engine == veh.engine and v.aero == veh.aero
    # truth scales (multiplying the file's values)
    t0, t = cfg.truth, c.truth
    for name, k in (("isp_scale", 1.01), ("thrust_scale", 0.98), ("c_d_scale", 1.2), ("c_l_scale", 0.8),
                    ("fin_cn_scale", 1.05), ("rho_scale", 0.95)):
        assert math.isclose(getattr(t, name), k * getattr(t0, name)), name
    assert math.isclose(t.x_cp_shift_m, t0.x_cp_shift_m - 0.3)
    # wind: steady profile scaled and rotated about x_I
    w0, w = cfg.wind.steady, c.wind.steady
    a0 = np.arctan2(w0.wind_z_m_s, w0.wind_y_m_s)
    a1 = np.arctan2(w.wind_z_m_s, w.wind_y_m_s)
    assert np.allclose(np.hypot(w.wind_y_m_s, w.wind_z_m_s), 1.5 * np.hypot(w0.wind_y_m_s, w0.wind_z_m_s))
    assert np.allclose(np.angle(np.exp(1j * (a1 - a0))), 0.4)
    for g0, g in zip(cfg.wind.gusts, c.wind.gusts):
        assert g.t_start_s == g0.t_start_s - 5.0 and np.allclose(g.amplitude_I_m_s, np.multiply(2.0, g0.amplitude_I_m_s))
    assert math.isclose(c.wind.dryden.w20_m_s, 0.5 * cfg.wind.dryden.w20_m_s)
    assert np.allclose(c.wind.dryden.sigma_m_s, np.multiply(0.5, cfg.wind.dryden.sigma_m_s))
    # sensors
    s0, s = cfg.sensors, c.sensors
    assert (s.sigma_r_m, s.sigma_v_m_s, s.sigma_att_rad, s.sigma_omega_rad_s, s.sigma_m_kg) == (0.7, 0.07, 0.001,
                                                                                                  0.0002, 4.0)
    assert np.allclose(s.bias_r_I_m, np.add(s0.bias_r_I_m, [1.0, -1.0, 0.5]))
    assert np.allclose(s.bias_v_I_m_s, np.add(s0.bias_v_I_m_s, [0.1, 0.0, -0.1]))
    assert np.allclose(s.bias_omega_B_rad_s, np.add(s0.bias_omega_B_rad_s, [1e-4, 0.0, 0.0]))
    assert s.bias_m_kg == s0.bias_m_kg + 30.0
    # actuators
    a0_, a = cfg.actuators, c.actuators
    assert math.isclose(a.tvc.wn_rad_s, 0.8 * a0_.tvc.wn_rad_s)
    assert math.isclose(a.fins.tau_s, 1.3 * a0_.fins.tau_s)
    assert math.isclose(a.throttle.tau_s, 1.2 * a0_.throttle.tau_s)


def test_apply_pad_relative_initial_state():
    cfg, veh, ini = _nominal()
    r0, v0 = np.array(ini.r_I_m), np.array(ini.v_I_m_s)
    d0 = math.hypot(r0[1], r0[2])
    gamma0 = math.atan2(v0[0], math.hypot(v0[1], v0[2]))
    _c, _v, i = _inputs(initial_downrange_m=-2000.0, initial_crossrange_m=3000.0, initial_speed_scale=0.8,
                        initial_flight_path_angle_rad=0.1).apply(cfg, veh, ini)
    r, v = np.array(i.r_I_m), np.array(i.v_I_m_s)
    assert r[0] == pytest.approx(r0[0])                                   # altitude unchanged
    # downrange along the bearing pad -> vehicle, cross-range perpendicular (x_I x downrange): distances add
    # as the legs of a right triangle
    assert math.hypot(r[1], r[2]) == pytest.approx(math.hypot(d0 - 2000.0, 3000.0), rel=1e-12)
    e_down = np.array([0.0, r0[1], r0[2]]) / d0
    assert np.dot(r - r0, e_down) == pytest.approx(-2000.0)
    assert np.cross(e_down, r - r0)[0] == pytest.approx(3000.0)          # +x_I: the cross-range side
    # speed scaled, flight-path angle turned, heading kept
    assert np.linalg.norm(v) == pytest.approx(0.8 * np.linalg.norm(v0), rel=1e-12)
    assert math.atan2(v[0], math.hypot(v[1], v[2])) == pytest.approx(gamma0 + 0.1, abs=1e-12)
    assert math.atan2(v[2], v[1]) == pytest.approx(math.atan2(v0[2], v0[1]), abs=1e-12)


def test_named_sets_and_the_envelope_set():
    env = D.load_campaign_file("envelope")
    assert D.load_campaign_file("default").to_table() == D.load_campaign_file().to_table()
    vals = {d.name: d for d in env.dispersions.distributions}
    assert (vals["initial_crossrange_m"].low, vals["initial_crossrange_m"].high) == ((-3000.0,), (3000.0,))
    for name in ("initial_downrange_m", "initial_position_m", "initial_speed_scale", "initial_flight_path_angle_rad",
                 "wet_mass_kg"):
        assert vals[name].dist == "uniform", name
    # beside the default one: the same vehicle, wind, sensor and actuator dispersions
    dflt = {d.name: d for d in D.load_campaign_file().dispersions.distributions}
    for name in ("c_d_scale", "wind_steady_scale", "dryden_intensity_scale", "sensor_bias_r_m", "thrust_scale"):
        assert vals[name] == dflt[name], name
    # every draw of the envelope set builds a valid initial state, up to 2 t lighter (Table 2's 14 t: 12-14 t)
    cfg, veh, ini = _nominal()
    for k in range(20):
        _c, _v, s = D.draw_run_inputs(env.dispersions, 5, k).apply(cfg, veh, ini)
        assert ini.mass_kg - 2000.0 <= s.mass_kg <= ini.mass_kg
    with pytest.raises(ConfigError, match="dispersions_nosuchset"):
        D.load_campaign_file("nosuchset")


def test_apply_rejects_unphysical_results_naming_the_field():
    cfg, veh, ini = _nominal()
    with pytest.raises(ConfigError, match="dispersed initial state.*r_I_m"):
        _inputs(initial_position_m=[-30000.0, 0.0, 0.0]).apply(cfg, veh, ini)
    with pytest.raises(ConfigError, match="dispersed vehicle.mass.*wet_mass_kg"):
        _inputs(wet_mass_kg=-11300.0).apply(cfg, veh, ini)


def test_dispersed_plant_builds_and_steps():
    from gnc.interfaces import ActuatorCommand
    from ground_sim.plant.plant import Plant
    f = D.load_campaign_file()
    cfg, veh, ini = _nominal()
    for i in range(3):
        c, v, s = D.draw_run_inputs(f.dispersions, 3, i).apply(cfg, veh, ini)
        p = Plant(s, c, v, t_max_s=1.0)
        meas = p.step(ActuatorCommand(0.0, 0.0, 0.0, 0.0, (0.0, 0.0, 0.0, 0.0)))
        assert meas.valid and np.all(np.isfinite(p.state))
