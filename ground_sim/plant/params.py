"""Pack the validated parameter dataclasses into the kernel's flat float array and table arrays (once)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gnc.config import ConfigError, Vehicle, data_path
from gnc.models.aerodata import load_aero_table
from ground_sim.plant import layout as L
from ground_sim.plant.actuators import second_order_discretisation
from ground_sim.plant.config import PlantConfig

__all__ = ["Tables", "pack_params", "build_tables"]


@dataclass(frozen=True)
class Tables:
    """Arrays the kernel reads (C-contiguous float64; dummies when a model is off, so the signature is fixed)."""
    t_alpha: np.ndarray
    t_mach: np.ndarray
    t_cd: np.ndarray
    t_cl: np.ndarray
    t_xcp: np.ndarray
    fin_mach: np.ndarray
    fin_cna: np.ndarray
    w_alt: np.ndarray
    w_y: np.ndarray
    w_z: np.ndarray
    sig_alt: np.ndarray
    sig_tab: np.ndarray
    gusts: np.ndarray

    def args(self) -> tuple:
        return (self.t_alpha, self.t_mach, self.t_cd, self.t_cl, self.t_xcp, self.fin_mach, self.fin_cna,
                self.w_alt, self.w_y, self.w_z, self.sig_alt, self.sig_tab, self.gusts)


def _f(a) -> np.ndarray:
    # a writable C-contiguous copy: read-only arrays would give the kernel a second numba signature
    return np.array(a, dtype=np.float64, order="C", copy=True)


def pack_params(vehicle: Vehicle, cfg: PlantConfig) -> np.ndarray:
    """The flat parameter vector ``p`` (layout :mod:`ground_sim.plant.layout`)."""
    p = np.zeros(L.NP)
    env, tr, mp, eng = cfg.environment, cfg.truth, vehicle.mass, vehicle.engine
    dt = cfg.integrator.dt_s

    def put(name, value):
        p[L.P_INDEX[name]] = float(value)

    put("DT", dt)
    put("M_WET", mp.wet_mass_kg)
    put("M_DRY", mp.dry_mass_kg)
    put("XCG_WET", mp.x_cg_wet_m)
    put("XCG_DRY", mp.x_cg_dry_m)
    put("JA_WET", mp.j_axial_wet_kg_m2)
    put("JN_WET", mp.j_normal_wet_kg_m2)
    put("JA_DRY", mp.j_axial_dry_kg_m2)
    put("JN_DRY", mp.j_normal_dry_kg_m2)
    put("ISP_G0", eng.isp_s * tr.isp_scale * env.g0_m_s2)
    put("AE", eng.nozzle_exit_area_m2)
    put("THRUST_SCALE", tr.thrust_scale)
    put("GRAV_CODE", env.gravity_code)
    put("G0", env.g0_m_s2)
    put("RE", env.earth_radius_m)
    put("ATM_CODE", env.atmosphere_code)
    put("RHO0", env.rho0_kg_m3)
    put("P0", env.p0_pa)
    put("HSCALE", env.scale_height_m)
    put("BACKP", 1 if env.back_pressure else 0)
    put("RHO_SCALE", tr.rho_scale)
    put("AERO_CODE", cfg.aero.code)
    put("SREF", vehicle.geometry.reference_area_m2)
    put("CAX", vehicle.aero.c_ax * tr.c_d_scale)
    put("XCP", vehicle.aero.x_cp_m + tr.x_cp_shift_m)
    put("CD_SCALE", tr.c_d_scale)
    put("CL_SCALE", tr.c_l_scale)
    put("XCP_SHIFT", tr.x_cp_shift_m)
    fins = cfg.fins
    put("FIN_X", fins.station_m)
    put("FIN_R", fins.radial_arm_m)
    put("FIN_S", fins.area_m2)
    put("FIN_CNMAX", fins.cn_max)
    put("FIN_CN_SCALE", tr.fin_cn_scale)
    for k, az in enumerate(fins.azimuth_deg):
        put(f"FIN_EY{k}", math.cos(math.radians(az)))
        put(f"FIN_EZ{k}", math.sin(math.radians(az)))
    tvc = cfg.actuators.tvc
    phi, gam = second_order_discretisation(tvc.wn_rad_s, tvc.zeta, dt)
    put("TVC_PHI00", phi[0, 0])
    put("TVC_PHI01", phi[0, 1])
    put("TVC_PHI10", phi[1, 0])
    put("TVC_PHI11", phi[1, 1])
    put("TVC_GAM0", gam[0])
    put("TVC_GAM1", gam[1])
    put("TVC_LIM", math.radians(tvc.limit_deg))
    put("TVC_RATE", math.radians(tvc.rate_limit_deg_s))
    fa = cfg.actuators.fins
    put("FIN_DECAY", math.exp(-dt / fa.tau_s))
    put("FIN_LIM", math.radians(fa.limit_deg))
    put("FIN_RATE", math.radians(fa.rate_limit_deg_s))
    th = cfg.actuators.throttle
    put("THR_DECAY", math.exp(-dt / th.tau_s))
    put("THR_MIN", th.thrust_vac_min_n)
    put("THR_MAX", th.thrust_vac_max_n)
    put("THR_CUTOFF", th.shutdown_cutoff_n)
    put("ENG_START_DECAY", math.exp(-dt / cfg.engine.startup_tau_s))
    put("ENG_SHUT_DECAY", math.exp(-dt / cfg.engine.shutdown_tau_s))
    comps = cfg.wind.components
    put("W_STEADY", "steady" in comps)
    put("W_DRYDEN", "dryden" in comps)
    put("W_GUSTS", "gusts" in comps and len(cfg.wind.gusts) > 0)
    dry = cfg.wind.dryden
    if dry is not None:
        put("DRY_W20", dry.w20_m_s)
        put("DRY_LHIGH", dry.length_high_m)
        put("DRY_VMIN", dry.min_airspeed_m_s)
    loc = cfg.loss_of_control
    put("LOC_ON", loc.enabled)
    put("LOC_COS_TILT", math.cos(math.radians(loc.tilt_max_deg)))
    put("LOC_OMEGA", math.radians(loc.omega_max_deg_s))
    if not np.all(np.isfinite(p)):
        bad = [n for n, i in L.P_INDEX.items() if not math.isfinite(p[i])]
        raise ConfigError(f"plant parameters: non-finite packed value(s) {bad}")
    return p


def build_tables(vehicle: Vehicle, cfg: PlantConfig, aero_table=None) -> Tables:
    """Table arrays of the kernel; the aero tables are read only for the ``tables`` model."""
    if cfg.aero.model == "tables":
        if aero_table is None:
            path = Path(cfg.aero.table_file) if cfg.aero.table_file else data_path(vehicle.aero.drag_table)
            aero_table = load_aero_table(path)
        ta = (aero_table.alpha_rad, aero_table.mach, aero_table.cd, aero_table.cl, aero_table.x_cp_m)
    else:
        ta = (np.array([0.0, 1.0]), np.array([0.0, 1.0]), np.zeros((2, 2)), np.zeros((2, 2)), np.zeros((2, 2)))
    w = cfg.wind
    if w.steady is not None:
        steady = (w.steady.altitude_m, w.steady.wind_y_m_s, w.steady.wind_z_m_s)
    else:
        steady = ((0.0, 1.0), (0.0, 0.0), (0.0, 0.0))
    if w.dryden is not None:
        dry = (w.dryden.sigma_altitude_m, w.dryden.sigma_m_s)
    else:
        dry = ((0.0, 1.0), (0.0, 0.0))
    gusts = np.array([[g.t_start_s, g.duration_s, *g.amplitude_I_m_s] for g in w.gusts]).reshape(-1, 5)
    return Tables(*(_f(a) for a in ta), _f(cfg.fins.mach), _f(cfg.fins.cn_alpha_per_rad),
                  *(_f(a) for a in steady), *(_f(a) for a in dry), _f(gusts))
