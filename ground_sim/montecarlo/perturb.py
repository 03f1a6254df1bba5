"""Applying one Monte Carlo run's draws to the nominal truth (:func:`apply_dispersions`).

The draws (:class:`ground_sim.montecarlo.dispersions.RunInputs`) are offsets, scales or values of the
parameters listed in :data:`ground_sim.montecarlo.dispersions.PARAMETERS`.  The initial state is dispersed in
this order: the pad-relative re-parameterisation of the envelope set first (flight-path angle, speed, downrange,
cross-range: see :func:`pad_relative_axes`), then the Cartesian offsets of position, velocity, attitude, rate.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from gnc.config import ConfigError
from gnc.frames import quat_mul

__all__ = ["apply_dispersions", "pad_relative_axes", "turn_flight_path"]


def pad_relative_axes(r_I, v_I) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal unit vectors ``(downrange, crossrange)`` of a state: downrange along the horizontal bearing
    from the pad to the vehicle (or, over the pad, against the horizontal velocity; else ``+y_I``), cross-range
    ``x_I x downrange``.

    Parameters
    ----------
    r_I, v_I : array_like (3,)
        Position (m) and velocity (m/s) in I (x up, pad at the origin).

    Returns
    -------
    (e_down, e_cross) : tuple of ndarray (3,)
    """
    h = np.array([0.0, r_I[1], r_I[2]], float)
    if np.linalg.norm(h) < 1.0:
        h = -np.array([0.0, v_I[1], v_I[2]], float)
    n = np.linalg.norm(h)
    e_down = h / n if n > 1e-9 else np.array([0.0, 1.0, 0.0])
    e_cross = np.cross([1.0, 0.0, 0.0], e_down)
    return e_down, e_cross


def turn_flight_path(v_I, d_gamma: float, speed_scale: float) -> np.ndarray:
    """``v_I`` turned by ``d_gamma`` (rad, +: upwards) in its vertical plane, its magnitude multiplied by
    ``speed_scale``; the flight-path angle is ``gamma = atan2(v_x, |v_h|)``.

    Parameters
    ----------
    v_I : array_like (3,)
        Velocity in I (m/s).
    d_gamma, speed_scale : float
        Flight-path angle offset (rad) and speed factor (>= 0).

    Returns
    -------
    ndarray (3,)
    """
    v = np.asarray(v_I, float)
    vh = math.hypot(v[1], v[2])
    speed = float(np.linalg.norm(v))
    if speed < 1e-9:
        return v.copy()
    gamma = math.atan2(v[0], vh) + d_gamma
    eh = np.array([0.0, v[1], v[2]]) / vh if vh > 1e-9 else np.array([0.0, 1.0, 0.0])
    s = speed * speed_scale
    return s * (math.sin(gamma) * np.array([1.0, 0.0, 0.0]) + math.cos(gamma) * eh)


def apply_dispersions(inputs, cfg, vehicle, initial):
    """Disperse the nominal truth (module docstring for the order of the initial-state dispersions).

    Parameters
    ----------
    inputs : ground_sim.montecarlo.dispersions.RunInputs
        The run's draws and seeds (wind, sensor and engine seeds are always set).
    cfg : ground_sim.plant.config.PlantConfig
    vehicle : gnc.config.Vehicle
        The truth vehicle only (the on-board model keeps the nominal one).
    initial : ground_sim.plant.config.InitialState

    Returns
    -------
    (PlantConfig, Vehicle, InitialState)
        New objects; a dispersed value that makes a section invalid raises :class:`ConfigError` naming the field.
    """
    from ground_sim.plant.config import InitialState
    v = {k: np.asarray(x, float) for k, x in inputs.values.items()}
    rep = dataclasses.replace

    def s1(name, default):
        return float(v[name][0]) if name in v else default

    # --- initial state: pad-relative (envelope) first, then the Cartesian offsets
    r = np.asarray(initial.r_I_m, float)
    vel = np.asarray(initial.v_I_m_s, float)
    e_down, e_cross = pad_relative_axes(r, vel)
    r = r + s1("initial_downrange_m", 0.0) * e_down + s1("initial_crossrange_m", 0.0) * e_cross
    vel = turn_flight_path(vel, s1("initial_flight_path_angle_rad", 0.0), s1("initial_speed_scale", 1.0))
    r = r + v.get("initial_position_m", 0.0)
    vel = vel + v.get("initial_velocity_m_s", 0.0)
    w = np.asarray(initial.omega_B_rad_s) + v.get("initial_rate_rad_s", 0.0)
    q = np.asarray(initial.q_BI, float)
    if "initial_attitude_rad" in v:
        e = v["initial_attitude_rad"]
        ang = float(np.linalg.norm(e))
        if ang > 0:
            dq = np.concatenate([math.sin(0.5 * ang) * e / ang, [math.cos(0.5 * ang)]])
            q = quat_mul(q, dq)
            q = q / np.linalg.norm(q)
    dm = s1("wet_mass_kg", 0.0)
    m0 = initial.mass_kg + dm
    try:
        new_initial = InitialState(m0, tuple(r), tuple(vel), tuple(q), tuple(w))
        new_initial.validate()
    except ConfigError as exc:
        raise ConfigError(f"dispersed initial state: {exc}") from None

    # --- vehicle mass properties
    mp = vehicle.mass
    ja, jn = (v["inertia_scale"] if "inertia_scale" in v else (1.0, 1.0))
    dcg = s1("cg_shift_m", 0.0)
    mp = rep(mp, wet_mass_kg=mp.wet_mass_kg + dm, x_cg_wet_m=mp.x_cg_wet_m + dcg, x_cg_dry_m=mp.x_cg_dry_m + dcg,
             j_axial_wet_kg_m2=mp.j_axial_wet_kg_m2 * ja, j_axial_dry_kg_m2=mp.j_axial_dry_kg_m2 * ja,
             j_normal_wet_kg_m2=mp.j_normal_wet_kg_m2 * jn, j_normal_dry_kg_m2=mp.j_normal_dry_kg_m2 * jn)
    try:
        mp.validate()
        new_vehicle = rep(vehicle, mass=mp)
        new_vehicle.validate()
    except ConfigError as exc:
        raise ConfigError(f"dispersed vehicle.mass: {exc}") from None

    # --- truth scales
    tr = cfg.truth
    tr = rep(tr, isp_scale=tr.isp_scale * s1("isp_scale", 1.0), thrust_scale=tr.thrust_scale * s1("thrust_scale", 1.0),
             c_d_scale=tr.c_d_scale * s1("c_d_scale", 1.0), c_l_scale=tr.c_l_scale * s1("c_l_scale", 1.0),
             x_cp_shift_m=tr.x_cp_shift_m + s1("x_cp_shift_m", 0.0),
             fin_cn_scale=tr.fin_cn_scale * s1("fin_cn_scale", 1.0), rho_scale=tr.rho_scale * s1("rho_scale", 1.0))

    # --- wind
    wind = cfg.wind
    st = wind.steady
    if st is not None and ("wind_steady_scale" in v or "wind_heading_rad" in v):
        k = s1("wind_steady_scale", 1.0)
        h = s1("wind_heading_rad", 0.0)
        c, s = math.cos(h), math.sin(h)
        wy, wz = np.asarray(st.wind_y_m_s), np.asarray(st.wind_z_m_s)
        st = rep(st, wind_y_m_s=tuple(float(x) for x in k * (c * wy - s * wz)),
                 wind_z_m_s=tuple(float(x) for x in k * (s * wy + c * wz)))
    gusts = wind.gusts
    if gusts and ("gust_amplitude_scale" in v or "gust_time_shift_s" in v):
        ka, dt = s1("gust_amplitude_scale", 1.0), s1("gust_time_shift_s", 0.0)
        gusts = tuple(rep(g, t_start_s=g.t_start_s + dt, amplitude_I_m_s=tuple(ka * a for a in g.amplitude_I_m_s))
                      for g in gusts)
    dry = wind.dryden
    if dry is not None and "dryden_intensity_scale" in v:
        k = s1("dryden_intensity_scale", 1.0)
        kw = {}
        for sev in ("light", "moderate", "severe"):
            kw[f"w20_{sev}_m_s"] = getattr(dry, f"w20_{sev}_m_s") * k
            kw[f"sigma_{sev}_m_s"] = tuple(x * k for x in getattr(dry, f"sigma_{sev}_m_s"))
        dry = rep(dry, **kw)
    wind = rep(wind, steady=st, gusts=gusts, dryden=dry, seed=inputs.wind_seed)

    # --- sensors
    se = cfg.sensors

    def add3(base, name):
        return tuple(float(x) for x in np.asarray(base) + v.get(name, 0.0))

    se = rep(se, seed=inputs.sensor_seed,
             sigma_r_m=s1("sensor_sigma_r_m", se.sigma_r_m), sigma_v_m_s=s1("sensor_sigma_v_m_s", se.sigma_v_m_s),
             sigma_att_rad=s1("sensor_sigma_att_rad", se.sigma_att_rad),
             sigma_omega_rad_s=s1("sensor_sigma_omega_rad_s", se.sigma_omega_rad_s),
             sigma_m_kg=s1("sensor_sigma_m_kg", se.sigma_m_kg),
             bias_r_I_m=add3(se.bias_r_I_m, "sensor_bias_r_m"), bias_v_I_m_s=add3(se.bias_v_I_m_s, "sensor_bias_v_m_s"),
             bias_omega_B_rad_s=add3(se.bias_omega_B_rad_s, "sensor_bias_omega_rad_s"),
             bias_m_kg=se.bias_m_kg + s1("sensor_bias_m_kg", 0.0))

    # --- actuators
    act = cfg.actuators
    act = rep(act, tvc=rep(act.tvc, wn_rad_s=act.tvc.wn_rad_s * s1("tvc_bandwidth_scale", 1.0)),
              fins=rep(act.fins, tau_s=act.fins.tau_s * s1("fin_lag_scale", 1.0)),
              throttle=rep(act.throttle, tau_s=act.throttle.tau_s * s1("throttle_lag_scale", 1.0)))
    # --- engine: the run's ignition-failure draws
    eng = rep(cfg.engine, seed=int(getattr(inputs, "engine_seed", cfg.engine.seed)),
              ignition_failure_probability=s1("ignition_failure_probability", cfg.engine.ignition_failure_probability))
    try:
        new_cfg = cfg.with_(truth=tr, wind=wind, sensors=se, actuators=act, engine=eng)
    except ConfigError as exc:
        raise ConfigError(f"dispersed {exc}") from None
    return new_cfg, new_vehicle, new_initial
