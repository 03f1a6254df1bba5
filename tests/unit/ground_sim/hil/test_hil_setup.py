"""The HIL plant set-up (ground_sim/hil/setup.py): the warm-up compiles the truth plant before the node is ready
and leaves no trace in the flights it then builds."""
import numpy as np

from ground_sim.hil import setup
from ground_sim.hil.setup import SimChoices, plant_setup, warm_up
from gnc.interfaces import ActuatorCommand


class _Stub:
    def __init__(self, cmd, horizon=3):
        self.t_s, self.done, self.commands, self.horizon = 0.0, False, [cmd], horizon

    def step(self, cmd):
        assert cmd.t_s == self.t_s              # each warm-up command is stamped at the plant's own time
        self.commands.append(cmd)
        self.t_s += 0.01
        self.done = len(self.commands) > self.horizon


def test_warm_up_steps_a_throwaway_plant_lit_until_it_is_done():
    made = []

    def factory(cmd):
        made.append(_Stub(cmd))
        return made[-1]

    warm_up(factory, 1.0e5, steps=5)
    assert len(made) == 1
    p = made[0]
    assert len(p.commands) == 4                 # the first command, then steps until done (horizon 3)
    assert all(c.thrust_n == 1.0e5 for c in p.commands)


def test_plant_setup_warms_up_and_its_flights_start_fresh_and_identical(monkeypatch):
    calls = []
    real = setup.warm_up
    monkeypatch.setattr(setup, "warm_up", lambda f, t, **kw: (calls.append(t), real(f, t, **kw)))
    sens0, factory, rate = plant_setup(SimChoices(wind="dryden", seed=3))
    assert len(calls) == 1 and calls[0] > 0
    rows = []
    for _ in range(2):                          # the warm-up's plant shares no state (wind RNG, clock) with these
        cmd = ActuatorCommand(0.0, calls[0], 0.01, -0.01, (0.0, 0.0, 0.0, 0.0))
        p = factory(cmd)
        assert p.t_s == 0.0
        for _ in range(20):
            p.step(ActuatorCommand(p.t_s, cmd.thrust_n, 0.01, -0.01, (0.0, 0.0, 0.0, 0.0)))
        rows.append(np.asarray(p.telemetry_row(), float))
    np.testing.assert_array_equal(rows[0], rows[1])
    assert rate > 0 and sens0.t_s == 0.0
