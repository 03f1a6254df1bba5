"""The controller's packed layouts (gnc/control/layout.py) pinned to their sources: the sensor offsets to
SensorData.LAYOUT, the guidance-state slice to gnc.models.dynamics, the command slots to ActuatorCommand.LAYOUT,
every telemetry slot to its name in TEL_NAMES, and the kernels' outputs to those slots."""
import numpy as np
import pytest

from gnc import config
from gnc.control import layout as L
from gnc.control.controller import Controller
from gnc.control.params import load_control, load_gains
from gnc.interfaces import ActuatorCommand, SensorData
from gnc.models.dynamics import I_M, I_Q, I_R, I_V, I_W, NX


def _sample():
    return SensorData(3.25, 12345.0, (1000.0, -20.0, 30.0), (-90.0, 1.5, -2.5), (0.0, 0.6, 0.0, 0.8),
                      (0.01, -0.02, 0.03), True)


def test_sensor_offsets_are_the_interface_layout():
    s = _sample()
    a = s.to_array()
    assert a.size == SensorData.SIZE == L.S_VALID + 1
    assert a[L.S_T] == s.t_s and a[L.S_M] == s.m_kg
    assert tuple(a[L.S_R:L.S_R + 3]) == s.r_I_m and tuple(a[L.S_V:L.S_V + 3]) == s.v_I_m_s
    assert tuple(a[L.S_Q:L.S_Q + 4]) == s.q_BI and tuple(a[L.S_W:L.S_W + 3]) == s.omega_B_rad_s
    assert a[L.S_VALID] == 1.0
    # generated, not typed: a reordered layout moves the offsets with it
    swapped = tuple(reversed(SensorData.LAYOUT))
    off = L.sensor_offsets(swapped)
    assert off["valid"] == 0 and off["t_s"] == SensorData.SIZE - 1


def test_guidance_state_slice_is_the_dynamics_state():
    a = _sample().to_array()
    x = a[L.S_X:L.S_X_END]
    assert x.size == NX
    assert x[I_M] == a[L.S_M] and np.array_equal(x[I_R:I_R + 3], a[L.S_R:L.S_R + 3])
    assert np.array_equal(x[I_V:I_V + 3], a[L.S_V:L.S_V + 3])
    assert np.array_equal(x[I_Q:I_Q + 4], a[L.S_Q:L.S_Q + 4])
    assert np.array_equal(x[I_W:I_W + 3], a[L.S_W:L.S_W + 3])
    # the plan reference keeps the state's order too
    assert (L.RF_R - L.RF_M, L.RF_V - L.RF_M, L.RF_Q - L.RF_M, L.RF_W - L.RF_M) == (I_R, I_V, I_Q, I_W)


def test_command_slots_are_the_actuator_command_layout_after_its_time():
    names = [n for n, k, _ in ActuatorCommand.LAYOUT for _ in range(k)][1:]
    assert len(names) == L.NCMD == ActuatorCommand.SIZE - 1
    assert names[L.CMD_TVAC] == "thrust_n" and names[L.CMD_GY] == "gimbal_y_rad"
    assert names[L.CMD_GZ] == "gimbal_z_rad" and names[L.CMD_FIN:L.NCMD] == ["fin_rad"] * 4
    assert L.CMD_ACT == L.CMD_GY


@pytest.mark.parametrize("const, names", [
    ("T_TH", ("theta",)), ("T_PS", ("psi",)), ("T_THR", ("theta_ref",)), ("T_PSR", ("psi_ref",)),
    ("T_EY", ("err_pitch",)), ("T_EZ", ("err_yaw",)),
    ("T_ANG", ("theta", "psi", "theta_ref", "psi_ref", "err_pitch", "err_yaw")),
    ("T_TREF", ("T_ref_net",)), ("T_TCMD", ("T_cmd_net",)), ("T_TVAC", ("T_cmd_vac",)),
    ("T_MC", ("Mx_cmd", "My_cmd", "Mz_cmd")), ("T_MA", ("Mx_ach", "My_ach", "Mz_ach")),
    ("T_FLAGS", ("sat_flags",)), ("T_PRIM", ("tvc_primary",)), ("T_Q", ("Q",)), ("T_MACH", ("mach",)),
    ("T_KP", ("kp", "ki", "kd")), ("T_IY", ("int_pitch",)), ("T_IZ", ("int_yaw",)), ("T_D", ("dx", "dy", "dz")),
    ("T_ALLOC", ("gy", "gz", "f1", "f2", "f3", "f4")), ("T_EFIN", ("E_fin",)), ("T_TILT", ("tilt",)),
])
def test_every_telemetry_slot_is_its_name(const, names):
    i = getattr(L, const)
    assert L.TEL_NAMES[i:i + len(names)] == names


def test_tel_index_refuses_a_vector_that_is_not_consecutive():
    with pytest.raises(ValueError, match="not consecutive"):
        L.tel_index("theta", "psi_ref")
    assert len(set(L.TEL_NAMES)) == L.NTL


def test_memory_and_demand_slots_do_not_overlap():
    mem = sorted([(L.MEM_IY, 1), (L.MEM_IZ, 1), (L.MEM_PREV, 6), (L.MEM_INIT, 1), (L.MEM_G, 6), (L.MEM_D, 3)])
    dm = sorted([(L.DM_TI, 3), (L.DM_DFB, 3), (L.DM_WREF, 3), (L.DM_MODE, 1), (L.DM_BLEND, 1), (L.DM_TBFF, 3)])
    for slots, n in ((mem, L.NMEM), (dm, L.NDM)):
        ends = [a + k for a, k in slots]
        assert all(ends[i] <= slots[i + 1][0] for i in range(len(slots) - 1)) and ends[-1] == n


def test_the_kernel_writes_what_the_slots_name():
    veh, env, ctl = config.load_vehicle(), config.load_environment(), load_control()
    c = Controller(veh, env, ctl, load_gains(control=ctl), 0.01)
    s = _sample().to_array()
    out = c.tick_vector(s, np.array([2.0e5, 1.0e4, -5.0e3]))
    tel = c.tel
    assert tel[L.T_TVAC] == out[L.CMD_TVAC]
    assert np.array_equal(tel[L.T_ALLOC:L.T_ALLOC + 6], out[L.CMD_ACT:L.NCMD])
    assert tel[L.T_TREF] == pytest.approx(np.linalg.norm([2.0e5, 1.0e4, -5.0e3]))
    q = s[L.S_Q:L.S_Q + 4]
    assert tel[L.T_TILT] == pytest.approx(np.arccos(1.0 - 2.0 * (q[1] ** 2 + q[2] ** 2)))
    assert c.telemetry()["T_cmd_vac"] == out[L.CMD_TVAC]
