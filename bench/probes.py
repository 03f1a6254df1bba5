"""Registry of the runtime measurements beyond guidance: control tick, closed-loop and plant speed.

A probe is one function decorated with :func:`probe`.  ``needs`` lists what must exist first, as
``"module"`` or ``"module:attribute"`` strings; until every one imports, the row reads "not available yet"
with the missing piece named, and the function is not called.  Once they exist the probe runs by itself on
the next ``python -m bench``.  A probe returns a dict with at least ``value`` and ``unit`` (plus any details),
or raises :class:`NotAvailable` with a reason (e.g. the module exists but not the entry point it needs).

Adding a measurement is one function here::

    @probe("hil_rtt", "HIL link round trip", needs=("ground_sim.hil.run:run_hil",))
    def hil_rtt(quick: bool) -> dict:
        ...
        return dict(value=median_s, unit="s", p95=..., packets=n)

Registered: the flight-software control tick and the closed-loop SIL speed (both from the deterministic
nominal flight to touchdown, :mod:`bench.throughput`), Monte Carlo runs per minute on 2 workers, and the
plant-only throughput with fixed commands.
"""
from __future__ import annotations

import importlib
import math
import time
from dataclasses import dataclass

import numpy as np

from bench.stats import summarize


class NotAvailable(Exception):
    """The thing to measure does not exist (yet)."""


@dataclass
class Probe:
    key: str
    title: str
    needs: tuple
    fn: object


PROBES: list[Probe] = []


def probe(key: str, title: str, needs: tuple = ()):
    def deco(fn):
        PROBES.append(Probe(key, title, tuple(needs), fn))
        return fn
    return deco


def missing(needs) -> str | None:
    """The first requirement that cannot be imported / found, or None."""
    for req in needs:
        mod, _, attr = req.partition(":")
        try:
            m = importlib.import_module(mod)
        except ImportError:
            return mod
        if attr and not hasattr(m, attr):
            return req
    return None


def run_probes(quick: bool, progress=None) -> dict:
    say = progress or (lambda *_: None)
    out = {}
    for p in PROBES:
        miss = missing(p.needs)
        if miss:
            out[p.key] = dict(title=p.title, available=False, reason=f"not available yet ({miss} does not exist)")
            continue
        say(f"probe: {p.title}")
        try:
            r = dict(p.fn(quick))
            r.update(title=p.title, available=True)
        except NotAvailable as exc:
            r = dict(title=p.title, available=False, reason=f"not available yet ({exc})")
        except Exception as exc:   # a broken probe must not take the whole benchmark down
            r = dict(title=p.title, available=False, reason=f"probe failed: {type(exc).__name__}: {exc}")
        out[p.key] = r
    return out


# ------------------------------------------------------------------------------------------------ probes
_SIL: dict = {}


def _sil_run(quick: bool):
    """The deterministic nominal SIL flight to touchdown (``rlv sim --deterministic``), shared by the
    closed-loop and control-tick probes: one flight in quick mode, otherwise the second of two (the first pays
    the flight software's own guidance set-ups)."""
    if quick not in _SIL:
        from bench.throughput import sil_realtime
        _SIL[quick] = sil_realtime(flights=1 if quick else 2)
    return _SIL[quick]


@probe("control_tick", "Control tick (flight software control task, SIL run)",
       needs=("flight_sw.fsw:FlightSoftware", "ground_sim.sil:run_sil", "ground_sim.sil:SilConfig"))
def control_tick(quick: bool) -> dict:
    _fig, res = _sil_run(quick)
    st = res.fsw.scheduler.stats()
    tasks = st["tasks"]
    c = tasks.get("control")
    if c is None or not c["runs"]:
        raise NotAvailable("the flight software scheduler has no 'control' task statistics")
    fg = [t for t in tasks.values() if not t["background"]]
    return dict(value=c["mean_s"], unit="s/tick (mean)", max_s=c["max_s"], runs=c["runs"], budget_s=c["budget_s"],
                overruns=c["overruns"], max_cycle_s=st["max_cycle_s"], cycle_slips=st["cycle_slips"],
                base_rate_hz=st["base_rate_hz"], foreground_mean_s=sum(t["mean_s"] * t["runs"] for t in fg) / max(1, st["ticks"]),
                note="the scheduler's own task timers (mean / max, no per-tick distribution is kept)")


@probe("closed_loop", "Closed-loop SIL, deterministic nominal flight (plant + flight software + guidance)",
       needs=("ground_sim.sil:run_sil", "ground_sim.sil:SilConfig", "flight_sw.params:FswParams"))
def closed_loop(quick: bool) -> dict:
    fig, _res = _sil_run(quick)
    from bench.throughput import per_tick_split
    return dict(fig, per_tick=per_tick_split(fig),
                note="guidance re-plans run in-line in simulated time; the initial cold plan is part of the wall")


@probe("montecarlo", "Monte Carlo, closed loop, 2 local workers",
       needs=("ground_sim.montecarlo.campaign:run_campaign",))
def montecarlo(quick: bool) -> dict:
    """A 12-run campaign on 2 workers; in quick mode (CI's two minutes) no campaign is run: the rate is
    estimated from the SIL flight's wall time (two flights in parallel, no worker start-up), and says so."""
    if quick:
        fig, _res = _sil_run(quick)
        raise NotAvailable(f"quick mode runs no campaign; estimate from the nominal SIL flight: 2 workers x 60 s / "
                           f"{fig['cpu_s']:.1f} CPU s = {120.0 / fig['cpu_s']:.1f} runs/min")
    from bench.throughput import montecarlo_rate
    return montecarlo_rate(runs=12, workers=2)


def _engine_first_state():
    """Table 2 initial state with x_B along -v (engine first) -- a plausible attitude for the plant."""
    from gnc.frames import quat_from_dcm_IB
    from ground_sim.plant.config import InitialState
    v = np.array([-850.0, -0.1, 950.0])
    xb = -v / np.linalg.norm(v)
    yb = np.cross([0.0, 0.0, 1.0], xb)
    yb /= np.linalg.norm(yb)
    zb = np.cross(xb, yb)
    q = quat_from_dcm_IB(np.column_stack([xb, yb, zb]))
    return InitialState(14000.0, (25000.0, 0.0, -15000.0), tuple(v), tuple(float(c) for c in q), (0.0, 0.0, 0.0))


@probe("plant", "Plant-only throughput (ground_sim plant, fixed commands)",
       needs=("ground_sim.plant.plant:Plant", "ground_sim.plant.config:InitialState", "gnc.interfaces:ActuatorCommand"))
def plant_throughput(quick: bool) -> dict:
    from gnc.interfaces import ActuatorCommand
    from ground_sim.plant.plant import Plant
    init = _engine_first_state()
    cmd = ActuatorCommand(0.0, 300e3)          # half thrust, gimbal and fins centred, held
    sim_s = 5.0 if quick else 20.0
    reps = 3 if quick else 5
    t0 = time.perf_counter()
    Plant(init, t_max_s=1.0).run(cmd, 1.0)     # JIT / cache load
    first = time.perf_counter() - t0
    fast, ticks, tick_dt = [], [], []
    ended = None
    for _ in range(reps):
        p = Plant(init, t_max_s=sim_s + 1.0)
        t0 = time.perf_counter()
        p.run(cmd, sim_s)
        w = time.perf_counter() - t0
        fast.append(p.t_s / w)
        if p.done:
            ended = p.reason
        p = Plant(init, t_max_s=sim_s + 1.0)
        n = 0
        t0 = time.perf_counter()
        while not p.done and p.t_s < sim_s - 1e-9:
            p.step(cmd)
            n += 1
        w = time.perf_counter() - t0
        ticks.append(p.t_s / w)
        tick_dt.append(w / max(n, 1))
    sf, st = summarize(fast), summarize(ticks)
    return dict(value=sf["median"], unit="sim s / wall s", fixed_command_run=sf, per_tick_step=st,
                per_tick_wall_s=summarize(tick_dt), tick_s=p.tick_s, fine_dt_s=p.dt_s, sim_s=sim_s,
                first_call_s=first, ended_early=ended, note="Plant.run fast path; per_tick_step = Plant.step at "
                "the flight-software rate (Python once per tick)")
