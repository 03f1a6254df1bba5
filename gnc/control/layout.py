"""Fixed layouts of the controller's packed float arrays, named once (indices are compile-time constants of the
numba kernels; tests/unit/gnc/control/test_control_layout.py pins each one to its source).

* sensor sample (``SensorData.SIZE``): offsets generated from :attr:`gnc.interfaces.SensorData.LAYOUT`
  (``S_T, S_M, S_R, S_V, S_Q, S_W, S_VALID``); ``S_X .. S_X_END`` is the guidance state of Eq. 1
  ``[m, r_I, v_I, q_BI, omega_B]`` inside it (the layout of :mod:`gnc.models.dynamics`, ``NX`` slots)
* demand (``NDM``, ``DM_*``): what stage A of the control tick asks of stage B
* control parameters (``NCP``, ``CP_*``): :class:`gnc.control.params.Control` packed for the kernel
* actuator demand (``NCMD``, ``CMD_*``): ``[T_vac, gimbal_y, gimbal_z, fin1..fin4]``
* tick telemetry (``NTL``, ``T_*``): the slots of ``TEL_NAMES``, every index looked up by name (reordering the
  names moves the indices with them)
* controller memory (``NMEM``, ``MEM_*``) and the sampled plan reference (``NRF``, ``RF_*``)
"""
from __future__ import annotations

from gnc.interfaces import SensorData

__all__ = ["sensor_offsets", "S_T", "S_M", "S_R", "S_V", "S_Q", "S_W", "S_VALID", "S_X", "S_X_END",
           "NDM", "DM_TI", "DM_DFB", "DM_WREF", "DM_MODE", "DM_BLEND", "DM_TBFF",
           "NCP", "NCMD", "CMD_TVAC", "CMD_GY", "CMD_GZ", "CMD_FIN", "CMD_ACT",
           "TEL_NAMES", "NTL", "tel_index", "NMEM", "NRF", "MODE_THRUST", "MODE_PLAN"]


# ---------------------------------------------------------------------------------------------- sensor sample
def sensor_offsets(layout=SensorData.LAYOUT) -> dict:
    """``{field: first slot}`` of a flat record layout.

    Parameters
    ----------
    layout : ``((name, slots, unit), ...)`` (default :attr:`gnc.interfaces.SensorData.LAYOUT`)

    Returns
    -------
    dict name -> offset of its first slot
    """
    out, i = {}, 0
    for name, n, _unit in layout:
        out[name] = i
        i += n
    return out


_S = sensor_offsets()
S_T = _S["t_s"]
S_M = _S["m_kg"]
S_R = _S["r_I_m"]           # 3
S_V = _S["v_I_m_s"]         # 3
S_Q = _S["q_BI"]            # 4, scalar last
S_W = _S["omega_B_rad_s"]   # 3
S_VALID = _S["valid"]       # 1.0 valid / 0.0 stale
S_X = S_M                   # the guidance state [m, r, v, q, omega] is the slice S_X:S_X_END
S_X_END = S_W + 3

# ---------------------------------------------------------------------------------------------- demand
DM_TI = 0        # wanted net thrust in I (N), 3
DM_DFB = 3       # fallback / plan x_B direction in I, 3
DM_WREF = 6      # reference angular velocity in I (rad/s), 3
DM_MODE = 9      # MODE_THRUST (0) | MODE_PLAN (1)
DM_BLEND = 10    # |T| below which the direction fades into DM_DFB (N)
DM_TBFF = 11     # wanted thrust in the reference body frame (N), 3: gimbal feedforward of the "plan" mode
NDM = 14

MODE_THRUST, MODE_PLAN = 0, 1   # attitude reference: along the thrust | the plan's x_B

# ---------------------------------------------------------------------------------------------- control parameters
(CP_KR, CP_KV, CP_AMAX, CP_TRACK, CP_ILIM, CP_AERO_FF, CP_KROLL, CP_WERR, CP_COS_TILT, CP_TMIN, CP_TMAX,
 CP_FIN_X, CP_FIN_R, CP_FIN_S, CP_CAX, CP_TAN_TRACK, CP_DIR_RATE, CP_EREF, CP_SMIN, CP_TVMIN, CP_OFF_FRAC,
 NCP) = range(22)

# ---------------------------------------------------------------------------------------------- actuator demand
CMD_TVAC = 0     # vacuum thrust (N, 0 = engine off)
CMD_GY = 1       # gimbal y (rad)
CMD_GZ = 2       # gimbal z (rad)
CMD_FIN = 3      # fins 1..4 (rad): 3..6
CMD_ACT = 1      # the actuator deflections are CMD_ACT:NCMD
NCMD = 7

# ---------------------------------------------------------------------------------------------- telemetry
TEL_NAMES = ("theta", "psi", "theta_ref", "psi_ref", "err_pitch", "err_yaw", "T_ref_net", "T_cmd_net",
             "T_cmd_vac", "Mx_cmd", "My_cmd", "Mz_cmd", "Mx_ach", "My_ach", "Mz_ach", "sat_flags",
             "tvc_primary", "Q", "mach", "kp", "ki", "kd", "int_pitch", "int_yaw", "dx", "dy", "dz",
             "gy", "gz", "f1", "f2", "f3", "f4", "E_fin", "tilt")
NTL = len(TEL_NAMES)


def tel_index(*names: str) -> int:
    """Slot of ``names[0]`` in :data:`TEL_NAMES`; further names must follow it in order (a vector's slots).

    Parameters
    ----------
    names : one name, or the consecutive names of a vector

    Returns
    -------
    int, the first slot

    Raises
    ------
    ValueError : the names are not consecutive in :data:`TEL_NAMES`
    """
    i = TEL_NAMES.index(names[0])
    if TEL_NAMES[i:i + len(names)] != names:
        raise ValueError(f"telemetry slots {names} are not consecutive in TEL_NAMES")
    return i


T_TH = tel_index("theta")
T_PS = tel_index("psi")
T_THR = tel_index("theta_ref")
T_PSR = tel_index("psi_ref")
T_EY = tel_index("err_pitch")
T_EZ = tel_index("err_yaw")
T_ANG = tel_index("theta", "psi", "theta_ref", "psi_ref", "err_pitch", "err_yaw")   # 6: angles and errors
T_TREF = tel_index("T_ref_net")
T_TCMD = tel_index("T_cmd_net")
T_TVAC = tel_index("T_cmd_vac")
T_MC = tel_index("Mx_cmd", "My_cmd", "Mz_cmd")
T_MA = tel_index("Mx_ach", "My_ach", "Mz_ach")
T_FLAGS = tel_index("sat_flags")
T_PRIM = tel_index("tvc_primary")
T_Q = tel_index("Q")
T_MACH = tel_index("mach")
T_KP = tel_index("kp", "ki", "kd")
T_IY = tel_index("int_pitch")
T_IZ = tel_index("int_yaw")
T_D = tel_index("dx", "dy", "dz")
T_ALLOC = tel_index("gy", "gz", "f1", "f2", "f3", "f4")
T_EFIN = tel_index("E_fin")
T_TILT = tel_index("tilt")

# ---------------------------------------------------------------------------------------------- memory
MEM_IY = 0       # pitch integrator (rad s)
MEM_IZ = 1       # yaw integrator
MEM_PREV = 2     # the previous tick's actuator positions, 6 (rate-limit windows)
MEM_INIT = 8     # 1.0 once the reference prefilter holds a direction
MEM_G = 9        # the tick's scheduled gains (kp, ki, kd pitch; kp, ki, kd yaw), 6
MEM_D = 15       # the prefiltered x_B reference direction in I, 3
NMEM = 18

# ---------------------------------------------------------------------------------------------- plan reference
RF_M = 0          # mass (kg)
RF_R = 1          # r_I (m), 3
RF_V = 4          # v_I (m/s), 3
RF_Q = 7          # q_BI of the plan, 4
RF_W = 11         # omega_B of the plan (rad/s), 3
RF_TB = 14        # planned net thrust in the plan's body frame (N), 3
RF_TI = 17        # planned net thrust in I (N), 3
RF_T = 20         # |T| (N)
RF_DIR = 21       # reference x_B direction in I (unit), 3
RF_THETA = 24     # theta_ref (rad)
RF_PSI = 25       # psi_ref (rad)
RF_STATUS = 26    # STATUS_* of gnc.control.reference
NRF = 27
