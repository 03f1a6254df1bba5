"""Fixed layouts of the plant's preallocated float arrays (indices are compile-time constants of the kernels).

* ``x``  (``NX``) truth state of Eq. 1: ``[m, r_I(3), v_I(3), q_BI(4), omega_B(3)]``
* ``act`` (``NA``) actuator states: gimbal y angle & rate, gimbal z angle & rate, fins 1..4, delivered vacuum
  thrust (before the truth thrust scale), engine transient phase
* ``cmd`` (``NC``) the clipped actuator demand of the current tick: ``[T_vac, gimbal_y, gimbal_z, fin1..4]``
* ``turb`` (``ND``) Dryden filter states (``u``: 1, ``v``: 2, ``w``: 2) and the held turbulence velocity in I
* ``p`` (``NP``) every scalar parameter, packed by :func:`ground_sim.plant.params.pack_params`
* ``metrics`` (``NM``) running extrema and counters, ``status`` (``NS``) event code / time of the event
"""
from __future__ import annotations

# ---------------------------------------------------------------------------------------------- truth state
X_M = 0
X_R = 1          # r_I: 1, 2, 3   (x up)
X_V = 4          # v_I: 4, 5, 6
X_Q = 7          # q_BI: 7..10 (scalar last)
X_W = 11         # omega_B: 11, 12, 13
NX = 14

# ---------------------------------------------------------------------------------------------- actuators
A_BY = 0         # gimbal y angle (rad)
A_BY_DOT = 1     # gimbal y rate (rad/s)
A_BZ = 2
A_BZ_DOT = 3
A_FIN = 4        # fins 1..4: 4..7 (rad)
A_TVAC = 8       # delivered vacuum thrust state (N)
A_ENG = 9        # engine transient phase: ENG_RUNNING (throttle lag) | ENG_STARTING (start-up transient)
NA = 10

ENG_RUNNING = 0.0
ENG_STARTING = 1.0

# ---------------------------------------------------------------------------------------------- command
C_TVAC = 0
C_BY = 1
C_BZ = 2
C_FIN = 3        # 3..6
NC = 7

# ---------------------------------------------------------------------------------------------- turbulence
D_U1 = 0
D_V1 = 1
D_V2 = 2
D_W1 = 3
D_W2 = 4
D_OUT_I = 5      # held turbulence velocity in I: 5, 6, 7
ND = 8
N_NOISE = 5      # standard normals per fine step

# ---------------------------------------------------------------------------------------------- parameters
_P_NAMES = (
    # time step
    "DT",
    # mass properties (linear in mass between dry and wet)
    "M_WET", "M_DRY", "XCG_WET", "XCG_DRY", "JA_WET", "JN_WET", "JA_DRY", "JN_DRY",
    # engine
    "ISP_G0", "AE", "THRUST_SCALE",
    # environment
    "GRAV_CODE", "G0", "RE", "ATM_CODE", "RHO0", "P0", "HSCALE", "BACKP", "RHO_SCALE",
    # body aero
    "AERO_CODE", "SREF", "CAX", "XCP", "CD_SCALE", "CL_SCALE", "XCP_SHIFT",
    # fins
    "FIN_X", "FIN_R", "FIN_S", "FIN_CNMAX", "FIN_CN_SCALE",
    "FIN_EY0", "FIN_EY1", "FIN_EY2", "FIN_EY3", "FIN_EZ0", "FIN_EZ1", "FIN_EZ2", "FIN_EZ3",
    # TVC: exact discretisation [b, bdot]+ = PHI [b, bdot] + GAM u, limits
    "TVC_PHI00", "TVC_PHI01", "TVC_PHI10", "TVC_PHI11", "TVC_GAM0", "TVC_GAM1", "TVC_LIM", "TVC_RATE",
    # fins actuators and throttle
    "FIN_DECAY", "FIN_LIM", "FIN_RATE", "THR_DECAY", "THR_MIN", "THR_MAX", "THR_CUTOFF",
    # engine transients: start-up and shut-down decay factors per fine step
    "ENG_START_DECAY", "ENG_SHUT_DECAY",
    # wind
    "W_STEADY", "W_DRYDEN", "W_GUSTS", "DRY_W20", "DRY_LHIGH", "DRY_VMIN",
    # loss of control
    "LOC_ON", "LOC_COS_TILT", "LOC_OMEGA",
)
for _i, _n in enumerate(_P_NAMES):
    globals()["P_" + _n] = _i
NP = len(_P_NAMES)
P_INDEX = {n: i for i, n in enumerate(_P_NAMES)}

# ---------------------------------------------------------------------------------------------- metrics
M_MAX_Q = 0          # Pa
M_T_MAX_Q = 1        # s
M_MAX_QALPHA = 2     # Pa rad (alpha measured from the body axis line: engine-first = 0)
M_T_MAX_QALPHA = 3
M_MAX_MACH = 4
M_MAX_TILT = 5       # rad
M_MAX_OMEGA = 6      # rad/s
M_N_RATE_TVC = 7     # fine steps with a TVC axis rate-limited
M_N_RATE_FIN = 8     # fine steps with a fin rate-limited
M_N_STOP_TVC = 9     # fine steps with a TVC axis on its position stop
M_N_STOP_FIN = 10
M_BURN_S = 11        # time with the engine burning
M_MAX_ACCEL = 12     # m/s^2, sensed (non-gravitational) acceleration
NM = 13

# ---------------------------------------------------------------------------------------------- status
S_EVENT = 0          # event code (ground_sim.plant.events)
S_T_EVENT = 1        # time of the event (s), interpolated within the fine step for touchdown / burn-out
S_STEPS = 2          # fine steps taken in the last call
NS = 3
