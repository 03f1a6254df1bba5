"""The plant <-> flight-software records: fixed layouts, round trips, rejection of bad values."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from gnc.interfaces import ActuatorCommand, InterfaceError, SensorData

fin = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)


@settings(max_examples=50, deadline=None)
@given(st.tuples(*([fin] * 8)))
def test_actuator_command_round_trip(vals):
    cmd = ActuatorCommand(vals[0], vals[1], vals[2], vals[3], vals[4:8])
    arr = cmd.to_array()
    assert arr.shape == (ActuatorCommand.SIZE,) and arr.dtype == np.float64
    assert ActuatorCommand.from_array(arr) == cmd
    assert list(arr) == [cmd.t_s, cmd.thrust_n, cmd.gimbal_y_rad, cmd.gimbal_z_rad, *cmd.fin_rad]
    assert sum(n for _, n, _ in ActuatorCommand.LAYOUT) == ActuatorCommand.SIZE


@settings(max_examples=50, deadline=None)
@given(st.tuples(*([fin] * 10)), st.tuples(*([st.floats(-1, 1)] * 4)).filter(lambda q: sum(c * c for c in q) > 1e-3),
       st.floats(min_value=1.0, max_value=1e5), st.booleans())
def test_sensor_data_round_trip(vals, q, m, valid):
    q = np.array(q) / np.linalg.norm(q)
    s = SensorData(vals[0], m, vals[1:4], vals[4:7], q, vals[7:10], valid)
    arr = s.to_array()
    assert arr.shape == (SensorData.SIZE,)
    back = SensorData.from_array(arr)
    assert back == s and back.valid is valid
    assert sum(n for _, n, _ in SensorData.LAYOUT) == SensorData.SIZE


@pytest.mark.parametrize("field, bad", [("t_s", math.nan), ("thrust_n", math.inf), ("gimbal_y_rad", -math.inf),
                                        ("gimbal_z_rad", math.nan)])
def test_actuator_command_rejects_non_finite_scalars(field, bad):
    kw = dict(t_s=0.0, thrust_n=1e5)
    kw[field] = bad
    with pytest.raises(InterfaceError, match=rf"ActuatorCommand\.{field}: must be finite"):
        ActuatorCommand(**kw)


def test_actuator_command_rejects_bad_fins():
    with pytest.raises(InterfaceError, match=r"fin_rad\[2\]: must be finite"):
        ActuatorCommand(0.0, 0.0, fin_rad=(0.0, 0.0, math.nan, 0.0))
    with pytest.raises(InterfaceError, match=r"fin_rad: expected 4 values, got 3"):
        ActuatorCommand(0.0, 0.0, fin_rad=(0.0, 0.0, 0.0))
    with pytest.raises(InterfaceError, match=r"thrust_n: expected a number"):
        ActuatorCommand(0.0, "full")
    with pytest.raises(InterfaceError, match=r"expected 8 values, got 7"):
        ActuatorCommand.from_array(np.zeros(7))


def test_sensor_data_rejects_bad_values():
    ok = dict(t_s=0.0, m_kg=1000.0, r_I_m=(1, 2, 3), v_I_m_s=(0, 0, 0), q_BI=(0, 0, 0, 1), omega_B_rad_s=(0, 0, 0))
    for field, bad, msg in [("r_I_m", (0, math.nan, 0), r"r_I_m\[1\]: must be finite"),
                            ("omega_B_rad_s", (0, 0, math.inf), r"omega_B_rad_s\[2\]"),
                            ("m_kg", -5.0, r"m_kg: must be > 0"),
                            ("q_BI", (0, 0, 0, 2.0), r"q_BI: must be a unit quaternion"),
                            ("v_I_m_s", (1, 2), r"v_I_m_s: expected 3 values"),
                            ("valid", 0.5, r"valid: expected true/false")]:
        kw = dict(ok)
        kw[field] = bad
        with pytest.raises(InterfaceError, match=msg):
            SensorData(**kw)
    arr = SensorData(**ok).to_array()
    arr[15] = 0.0
    assert SensorData.from_array(arr).valid is False


def test_records_are_immutable():
    cmd = ActuatorCommand(0.0, 1.0)
    with pytest.raises(AttributeError):
        cmd.thrust_n = 2.0
    assert cmd.replace(thrust_n=2.0).thrust_n == 2.0 and cmd.thrust_n == 1.0


class _Float(float):
    """A float the fast path does not take (not exactly ``float``): the full check runs on the same values."""


_any = st.one_of(st.floats(), st.integers(-5, 5), st.booleans(), st.just("x"))


@settings(max_examples=200, deadline=None)
@given(st.lists(_any, min_size=2, max_size=5), st.integers(3, 4), st.sampled_from(["list", "tuple", "array"]))
def test_fast_path_matches_checks(values, n, kind):
    """``finite_floats`` either declines (None) or returns exactly what ``finite_vector`` returns; it declines
    whatever ``finite_vector`` rejects (the full check then names the field)."""
    from gnc.interfaces import finite_float, finite_floats, finite_vector
    if kind == "array":
        if not all(type(v) is float for v in values):
            return
        value = np.array(values, dtype=float)
    else:
        value = list(values) if kind == "list" else tuple(values)
    fast = finite_floats(value, n)
    try:
        full = finite_vector("R", "f", value, n)
    except InterfaceError:
        assert fast is None
    else:
        assert fast is None or (fast == full and all(type(v) is float for v in fast))
    for v in values:
        f = finite_float(v)
        assert f is None or (type(f) is float and f == v and math.isfinite(f) and type(v) is not bool)


@settings(max_examples=50, deadline=None)
@given(st.tuples(*([fin] * 14)), st.tuples(*([st.floats(-1, 1)] * 4)).filter(lambda q: sum(c * c for c in q) > 1e-3),
       st.floats(min_value=1.0, max_value=1e5), st.booleans())
def test_records_fast_path_equal_full_check(vals, q, m, valid):
    """The records built from floats / float64 arrays (the fast path, once per tick in the closed loop) equal
    the records built from the same values through the full check, with Python floats in every field."""
    q = np.array(q) / np.linalg.norm(q)
    x = np.array(vals)
    fast = SensorData(vals[0], np.float64(m), x[1:4], list(vals[4:7]), q, tuple(x[7:10]), valid)
    full = SensorData(_Float(vals[0]), _Float(m), [_Float(v) for v in vals[1:4]], [_Float(v) for v in vals[4:7]],
                      [_Float(v) for v in q], [_Float(v) for v in vals[7:10]], valid)
    assert fast == full
    cf = ActuatorCommand(x[10], max(0.0, x[11]), x[12], vals[13], tuple(x[10:14]))
    cs = ActuatorCommand(_Float(vals[10]), _Float(max(0.0, vals[11])), _Float(vals[12]), _Float(vals[13]),
                         [_Float(v) for v in vals[10:14]])
    assert cf == cs
    for rec in (fast, cf):
        for name in ("t_s", "m_kg", "thrust_n", "gimbal_y_rad"):
            if hasattr(rec, name):
                assert type(getattr(rec, name)) is float
        for name in ("r_I_m", "v_I_m_s", "q_BI", "omega_B_rad_s", "fin_rad"):
            if hasattr(rec, name):
                assert type(getattr(rec, name)) is tuple and all(type(v) is float for v in getattr(rec, name))
