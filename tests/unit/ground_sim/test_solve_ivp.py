"""A short 6-DoF run of the plant against scipy ``solve_ivp`` on an independent right-hand side.

The oracle below is written from the equations (Eq. 1-3, 15 and the fin/engine/aero models documented in
``ground_sim.plant``) with numpy vector algebra and ``scipy.spatial.transform.Rotation`` -- none of the plant's
kernels are used, except the shared aero-table interpolation of ``gnc.models.aerodata`` for the ``tables``
model and ``ambiance`` for US76.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.spatial.transform import Rotation

from gnc.config import load_vehicle
from gnc.interfaces import ActuatorCommand
from gnc.models.aerodata import interp2_smooth, load_aero_table
from ground_sim.plant.config import Gust
from ground_sim.plant.plant import Plant
from gnc.frames import engine_first_attitude

from gs_helpers import make_cfg, state

VEH = load_vehicle()
A_SND = 340.29


def oracle_rhs(cfg, cmd, aero_table=None, us76=False):
    mp, eng, geo = VEH.mass, VEH.engine, VEH.geometry
    env = cfg.environment
    fins = cfg.fins
    g0 = env.g0_m_s2
    steady = cfg.wind.steady
    gusts = cfg.wind.gusts if "gusts" in cfg.wind.components else ()
    x_b = np.array([1.0, 0.0, 0.0])
    if us76:
        from ambiance import Atmosphere

    def props(m):
        f = (m - mp.dry_mass_kg) / (mp.wet_mass_kg - mp.dry_mass_kg)
        lerp = lambda dry, wet: dry + f * (wet - dry)  # noqa: E731
        return (lerp(mp.x_cg_dry_m, mp.x_cg_wet_m),
                np.diag([lerp(mp.j_axial_dry_kg_m2, mp.j_axial_wet_kg_m2),
                         lerp(mp.j_normal_dry_kg_m2, mp.j_normal_wet_kg_m2),
                         lerp(mp.j_normal_dry_kg_m2, mp.j_normal_wet_kg_m2)]))

    def f(t, y):
        m, r, v, q, w = y[0], y[1:4], y[4:7], y[7:11], y[11:14]
        x_cg, jm = props(m)
        h = r[0]
        if us76:
            atm = Atmosphere(h)
            rho, p_amb, a = float(atm.density[0]), float(atm.pressure[0]), float(atm.speed_of_sound[0])
        else:
            e = math.exp(-h / env.scale_height_m)
            rho, p_amb, a = env.rho0_kg_m3 * e, env.p0_pa * e, A_SND
        wind = np.array([0.0, np.interp(h, steady.altitude_m, steady.wind_y_m_s),
                         np.interp(h, steady.altitude_m, steady.wind_z_m_s)])
        for g in gusts:
            if g.t_start_s <= t <= g.t_start_s + g.duration_s:
                wind += np.array(g.amplitude_I_m_s) * 0.5 * (1 - math.cos(2 * math.pi * (t - g.t_start_s) / g.duration_s))
        rot = Rotation.from_quat(q)                 # scalar-last, body -> inertial
        va = rot.inv().apply(v - wind)
        speed = np.linalg.norm(va)
        mach = speed / a
        f_b, m_b = np.zeros(3), np.zeros(3)
        # body aero
        if aero_table is None:
            fa = -0.5 * rho * speed * geo.reference_area_m2 * VEH.aero.c_ax * va
            arm = VEH.aero.x_cp_m - x_cg
        else:
            alpha = math.acos(np.clip(va[0] / speed, -1, 1))
            tb = aero_table
            cd = interp2_smooth(tb.alpha_rad, tb.mach, tb.cd, alpha, mach)
            cl = interp2_smooth(tb.alpha_rad, tb.mach, tb.cl, alpha, mach)
            xcp = interp2_smooth(tb.alpha_rad, tb.mach, tb.x_cp_m, alpha, mach)
            vh = va / speed
            l_dir = x_b - (x_b @ vh) * vh
            qs = 0.5 * rho * speed ** 2 * geo.reference_area_m2
            fa = qs * (-cd * vh + cl * l_dir / np.linalg.norm(l_dir))
            arm = xcp - x_cg
        f_b += fa
        m_b += np.cross([arm, 0.0, 0.0], fa)
        # fins
        cna = np.interp(mach, fins.mach, fins.cn_alpha_per_rad)
        for k in range(4):
            phi = math.radians(fins.azimuth_deg[k])
            e_k = np.array([0.0, math.cos(phi), math.sin(phi)])
            r_k = np.array([fins.station_m - x_cg, 0.0, 0.0]) + fins.radial_arm_m * e_k
            turn = Rotation.from_rotvec(cmd.fin_rad[k] * e_k)
            n_k = turn.apply(np.cross(x_b, e_k))
            c_k = turn.apply(x_b)
            flow = -(va + np.cross(w, r_k))
            flow_p = flow - (flow @ e_k) * e_k
            a_loc = math.atan2(flow_p @ n_k, abs(flow_p @ c_k))
            cn = float(np.clip(cna * a_loc, -fins.cn_max, fins.cn_max))
            fk = 0.5 * rho * float(flow_p @ flow_p) * fins.area_m2 * cn * n_k
            f_b += fk
            m_b += np.cross(r_k, fk)
        # engine at the gimbal (station 0)
        t_vac = cmd.thrust_n
        u = (Rotation.from_rotvec([0.0, -cmd.gimbal_y_rad, 0.0]) * Rotation.from_rotvec([0.0, 0.0, -cmd.gimbal_z_rad])).apply(x_b)
        ft = (t_vac - eng.nozzle_exit_area_m2 * p_amb) * u
        f_b += ft
        m_b += np.cross([-x_cg, 0.0, 0.0], ft)
        mdot = -t_vac / (eng.isp_s * g0)
        grav = np.array([-g0 * (env.earth_radius_m / (env.earth_radius_m + h)) ** 2, 0.0, 0.0])
        q1, q2, q3, q4 = q
        omega_mat = 0.5 * np.array([[q4, -q3, q2], [q3, q4, -q1], [-q2, q1, q4], [-q1, -q2, -q3]])
        dw = np.linalg.solve(jm, m_b - np.cross(w, jm @ w))
        return np.concatenate([[mdot], v, rot.apply(f_b) / m + grav, omega_mat @ w, dw])

    return f


CMD = ActuatorCommand(0.0, 400e3, gimbal_y_rad=0.02, gimbal_z_rad=-0.015, fin_rad=(0.05, -0.03, 0.02, 0.04))


def _initial():
    v0 = (-400.0, 30.0, 20.0)
    q0 = (Rotation.from_quat(engine_first_attitude(v0)) * Rotation.from_rotvec([0.0, 0.03, -0.02])).as_quat()
    return state(m=12000.0, r=(11500.0, 100.0, -200.0), v=v0, q=tuple(q0), w=(0.05, 0.02, -0.03))


def _compare(cfg, duration, aero_table=None, us76=False, tol=(1e-9, 1e-8, 1e-9, 1e-9)):
    ini = _initial()
    pl = Plant(ini, cfg, VEH, initial_actuators=CMD, t_max_s=duration)
    pl.run(CMD, duration)
    y0 = np.concatenate([[ini.mass_kg], ini.r_I_m, ini.v_I_m_s, ini.q_BI, ini.omega_B_rad_s])
    sol = solve_ivp(oracle_rhs(cfg, CMD, aero_table, us76), (0.0, duration), y0, method="DOP853",
                    rtol=1e-12, atol=1e-12)
    assert sol.success
    ref = sol.y[:, -1]
    x = pl.state
    ref[7:11] /= np.linalg.norm(ref[7:11])
    tol_rel, tol_v, tol_q, tol_w = tol
    assert x[0] == pytest.approx(ref[0], rel=tol_rel)
    assert np.allclose(x[1:4], ref[1:4], rtol=tol_rel, atol=0.0)
    assert np.allclose(x[4:7], ref[4:7], rtol=0.0, atol=tol_v * np.linalg.norm(ref[4:7]))
    assert np.allclose(x[7:11], ref[7:11], atol=tol_q)
    assert np.allclose(x[11:14], ref[11:14], atol=tol_w * max(1.0, np.linalg.norm(ref[11:14])))
    # the run is not trivial: the vehicle turned and the forces changed the velocity substantially
    assert np.linalg.norm(ref[11:14] - y0[11:14]) > 0.02
    assert np.linalg.norm(ref[4:7] - y0[4:7]) > 50.0
    return pl, ref


def test_six_dof_drag_model_matches_solve_ivp():
    gust = Gust(t_start_s=0.8, duration_s=1.5, amplitude_I_m_s=(2.0, -15.0, 9.0))
    cfg = make_cfg(aero="drag", atmosphere="exponential", gravity="inverse_square", wind=("steady", "gusts"),
                   wind__gusts=(gust,))
    _compare(cfg, 4.0)


def test_six_dof_tables_model_matches_solve_ivp():
    cfg = make_cfg(aero="tables", atmosphere="exponential", gravity="inverse_square", wind=("steady",))
    _compare(cfg, 3.0, aero_table=load_aero_table())


def test_six_dof_us76_matches_solve_ivp_with_ambiance():
    # ambiance's US76 differs from gnc.models.atmosphere by ~1e-6 relative (constants), hence the looser bound
    cfg = make_cfg(aero="drag", atmosphere="us76", gravity="inverse_square", wind=("steady",))
    _compare(cfg, 2.0, us76=True, tol=(1e-7, 1e-6, 1e-7, 1e-6))
