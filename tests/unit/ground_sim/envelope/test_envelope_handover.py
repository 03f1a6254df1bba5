"""ground_sim.envelope.runner: the hand-over state and the failure reason recorded per closed-loop point."""
from types import SimpleNamespace

import numpy as np

from ground_sim.envelope.runner import failure_reason, handover_metrics

COLS = ("t_s", "r_x_m", "r_y_m", "r_z_m", "v_x_m_s", "v_y_m_s", "v_z_m_s")


def _result(transitions, rows):
    return SimpleNamespace(summary={"transitions": transitions}, truth=np.array(rows, float), truth_columns=COLS)


def test_handover_is_the_truth_state_nearest_the_first_transition_out_of_the_powered_descent():
    rows = [(t, 1000.0 - 100.0 * t, 30.0, -40.0, -100.0, 3.0, 4.0) for t in np.arange(0.0, 5.0, 0.1)]
    res = _result([{"t_s": 0.0, "from": "entry", "to": "powered_descent"},
                   {"t_s": 2.04, "from": "powered_descent", "to": "terminal"},
                   {"t_s": 3.0, "from": "terminal", "to": "safe"}], rows)
    m = handover_metrics(res)
    assert m["handover_to"] == "terminal" and m["handover_t_s"] == 2.04
    assert np.isclose(m["handover_altitude_m"], 800.0)           # the 2.0 s record (nearest to 2.04 s)
    assert np.isclose(m["handover_lateral_m"], 50.0) and np.isclose(m["handover_lateral_speed_m_s"], 5.0)
    assert m["handover_vertical_speed_m_s"] == -100.0


def test_no_handover_without_a_powered_descent():
    m = handover_metrics(_result([{"t_s": 0.0, "from": "entry", "to": "safe"}], [(0.0,) * 7]))
    assert set(m.values()) == {None}


def test_failure_reason_names_what_missed():
    landing = (10.0, 2.0)
    assert failure_reason({"landed": True}, landing) == ""
    assert failure_reason({"ended_by": "time_limit", "safe_reason": "plan lost"}, landing) == \
        "ended by time_limit; safe: plan lost"
    hard = failure_reason({"ended_by": "touchdown", "lateral_error_m": 257.3, "final_speed_m_s": 22.15,
                           "safe_reason": "pad out of reach"}, landing)
    assert hard.startswith("hard touchdown (257 m, 22.1 m/s)") and "pad out of reach" in hard
    assert failure_reason({"ended_by": "touchdown", "lateral_error_m": 12.0, "final_speed_m_s": 1.5},
                          landing).startswith("off target")
    assert failure_reason({"ended_by": "touchdown", "lateral_error_m": 300.0, "final_speed_m_s": 1.5,
                           "safe_soft_at_site": True, "safe_reason": "x"}, landing).startswith("soft at the predicted")
