"""flight_sw.modes: transitions in order, latched safe/touchdown, every transition logged; the terminal
altitude is control.toml's (gnc.control.params.Terminal)."""
import dataclasses

from flight_sw.modes import Mode, ModeManager
from gnc.control.params import load_control

TERMINAL = load_control().terminal
H_T = TERMINAL.altitude_m                     # the terminal phase's altitude (control.toml)

BASE = dict(altitude_m=20000.0, sensors_ok=True, has_plan=False, plan_lost=False, ignite=False, touchdown=False,
            entry_timed_out=False)


def upd(mm, t, **kw):
    a = dict(BASE)
    a.update(kw)
    return mm.update(t, **a)


def test_nominal_sequence():
    mm = ModeManager(TERMINAL)
    assert upd(mm, 0.0) == Mode.ENTRY
    assert upd(mm, 0.01, has_plan=True) == Mode.POWERED_DESCENT
    assert upd(mm, 50.0, has_plan=True, altitude_m=0.95 * H_T, ignite=True) == Mode.TERMINAL
    assert upd(mm, 60.0, has_plan=True, plan_lost=True) == Mode.TERMINAL        # terminal ignores the plan
    assert upd(mm, 65.0, touchdown=True) == Mode.TOUCHDOWN
    assert upd(mm, 66.0, sensors_ok=False) == Mode.TOUCHDOWN                    # latched
    assert [(t["from"], t["to"]) for t in mm.log()] == [("entry", "powered_descent"),
                                                         ("powered_descent", "terminal"), ("terminal", "touchdown")]
    assert all(t["reason"] for t in mm.log())


def test_safe_responses():
    mm = ModeManager(TERMINAL)
    upd(mm, 0.0, has_plan=True)
    assert upd(mm, 5.0, has_plan=True, sensors_ok=False) == Mode.SAFE
    assert upd(mm, 6.0, has_plan=True) == Mode.SAFE                              # latched
    assert "sensor" in mm.safe_reason
    mm = ModeManager(TERMINAL)
    assert upd(mm, 12.0, entry_timed_out=True) == Mode.SAFE and "no accepted plan" in mm.safe_reason
    mm = ModeManager(TERMINAL)
    upd(mm, 0.0, has_plan=True)
    assert upd(mm, 70.0, has_plan=True, plan_lost=True, altitude_m=H_T + 1.0) == Mode.SAFE
    assert "plan lost" in mm.safe_reason
    mm = ModeManager(TERMINAL)
    upd(mm, 0.0, has_plan=True)
    assert upd(mm, 70.0, has_plan=True, plan_lost=True, altitude_m=H_T - 1.0) == Mode.TERMINAL


def test_terminal_disabled_means_plan_end_is_safe():
    mm = ModeManager(dataclasses.replace(TERMINAL, enabled=False))
    upd(mm, 0.0, has_plan=True)
    assert upd(mm, 50.0, has_plan=True, ignite=True, altitude_m=0.1 * H_T) == Mode.POWERED_DESCENT
    assert upd(mm, 70.0, has_plan=True, plan_lost=True, altitude_m=0.1 * H_T) == Mode.SAFE
