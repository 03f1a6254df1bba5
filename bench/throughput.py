"""Closed-loop throughput: the SIL real-time factor of the nominal flight (deterministic mode, guidance
included) and Monte Carlo runs per minute on 2 worker processes.

* :func:`sil_realtime` flies ``rlv sim --deterministic`` (``run_sil`` with ``FswParams.deterministic()``, the
  nominal LosslessTime2 flight to touchdown), by default twice in this process -- the first flight pays
  JIT-cache loading and Clarabel set-ups -- and reports the last, split into guidance (every
  ``SCvxGuidance.solve``: the initial plan, fall-backs and re-plans; their count per guidance request and the
  SCvx iterations and CPU time of the warm ones), the control task (the scheduler's timer), plant stepping and
  everything else (scheduling, interfaces, telemetry, the SIL loop).
* :func:`montecarlo_rate` runs a small closed-loop campaign (``run_campaign``, the default dispersions) on a
  local pool of 2 workers and reports runs / minute of wall time (worker start-up included, as a user sees it)
  and the per-run wall times the workers measured.
"""
from __future__ import annotations

import time

from bench.stats import summarize


def _timed(cls, name: str):
    """Wrap the method ``cls.name`` to accumulate its wall time; returns the accumulator and the restore
    callable (bench-side instrumentation: the product code is not touched)."""
    acc = {"s": 0.0, "cpu": 0.0, "n": 0}
    orig = getattr(cls, name)

    def timed(self, *a, **kw):
        c0 = time.process_time()
        t0 = time.perf_counter()
        try:
            return orig(self, *a, **kw)
        finally:
            acc["s"] += time.perf_counter() - t0
            acc["cpu"] += time.process_time() - c0
            acc["n"] += 1

    setattr(cls, name, timed)

    def restore():
        setattr(cls, name, orig)
    return acc, restore


def _solve_log(cls):
    """Wrap ``cls.solve`` to log ``(warm, iterations, CPU s)`` of every call; returns the log and the restore."""
    log = []
    orig = cls.solve

    def solve(self, x0, q0_fixed=False, reference=None, *a, **kw):
        c0 = time.process_time()
        r = orig(self, x0, q0_fixed, reference, *a, **kw)
        log.append((reference is not None, int(getattr(r, "iterations", 0)), time.process_time() - c0))
        return r

    cls.solve = solve

    def restore():
        cls.solve = orig
    return log, restore


def sil_realtime(flights: int = 2, t_max_s: float = 200.0) -> tuple[dict, object]:
    """The figures of the last of ``flights`` deterministic nominal flights, and its ``SilResult``."""
    from flight_sw.params import load_fsw
    from gnc.guidance.scvx import SCvxGuidance
    from ground_sim.plant.plant import Plant
    from ground_sim.sil import SilConfig, run_sil
    out = []
    for i in range(flights):
        plant, r1 = _timed(Plant, "step")
        log, r3 = _solve_log(SCvxGuidance)
        guid, r2 = _timed(SCvxGuidance, "solve")     # every plan, whichever path of the FSW asked for it
        try:
            c0 = time.process_time()
            t0 = time.perf_counter()
            res = run_sil(SilConfig(t_max_s=t_max_s, fsw=load_fsw().deterministic()))
            wall = time.perf_counter() - t0
            cpu = time.process_time() - c0
        finally:
            r1()
            r2()
            r3()
        st = res.fsw.scheduler.stats()
        c = st["tasks"].get("control", {})
        c_wall = float(c.get("mean_s", 0.0)) * int(c.get("runs", 0))
        g_wall = guid["s"]
        sim_s = float(res.plant.t_s)
        ticks = max(int(st.get("ticks", 0)), 1)
        other = wall - g_wall - c_wall - plant["s"]
        out.append(dict(flight=i + 1, sim_s=sim_s, wall_s=wall, realtime_factor=sim_s / wall, cpu_s=cpu,
                        realtime_factor_cpu=sim_s / cpu,
                        guidance_wall_s=g_wall, guidance_runs=guid["n"], control_wall_s=c_wall,
                        plant_wall_s=plant["s"], plant_steps=plant["n"], ticks=ticks, other_wall_s=other,
                        other_per_tick_s=other / ticks, without_guidance=sim_s / max(wall - g_wall, 1e-9),
                        guidance_cpu_s=guid["cpu"], plant_cpu_s=plant["cpu"],
                        rest_cpu_per_tick_s=(cpu - guid["cpu"] - plant["cpu"]) / ticks,
                        without_guidance_cpu=sim_s / max(cpu - guid["cpu"], 1e-9),
                        guidance_requests=int(res.summary.get("guidance_requests", 0)),
                        solves_per_request=guid["n"] / max(int(res.summary.get("guidance_requests", 0)), 1),
                        warm_iterations=summarize([it for warm, it, _ in log if warm]),
                        warm_cpu_s=summarize([c for warm, _, c in log if warm]),
                        ended_by=res.summary.get("ended_by"), case=res.summary.get("case"),
                        landed=res.summary.get("ended_by") == "touchdown"))
    last = out[-1]
    return dict(value=last["realtime_factor"], unit="sim s / wall s", flights=out, **{k: last[k] for k in (
        "sim_s", "wall_s", "cpu_s", "realtime_factor_cpu", "guidance_wall_s", "guidance_runs", "control_wall_s", "plant_wall_s", "other_wall_s",
        "other_per_tick_s", "without_guidance", "ended_by", "case", "ticks", "guidance_cpu_s", "plant_cpu_s",
        "rest_cpu_per_tick_s", "without_guidance_cpu", "guidance_requests", "solves_per_request", "warm_iterations",
        "warm_cpu_s")}), res


def montecarlo_rate(runs: int = 4, workers: int = 2, seed: int = 1) -> dict:
    from ground_sim.montecarlo.campaign import CampaignSpec, run_campaign
    spec = CampaignSpec(runs=runs, seed=seed)
    t0 = time.perf_counter()
    res = run_campaign(spec, None, workers=workers, progress=None, plots=False)
    wall = time.perf_counter() - t0
    rows = res.rows
    per_run = summarize([r.get("wall_s") for r in rows])
    per_cpu = summarize([r.get("cpu_s") for r in rows])
    ok = sum(1 for r in rows if r.get("event") == "touchdown")
    return dict(value=60.0 * len(rows) / wall, unit="runs / min", runs=len(rows), workers=workers, wall_s=wall,
                per_run_wall=per_run, per_run_cpu=per_cpu,
                runs_per_min_cpu=60.0 * workers / per_cpu["median"] if per_cpu["n"] else float("nan"),
                touchdowns=ok,
                criteria_met=res.summary.get("criteria_met"), executor=res.summary.get("executor"),
                note="value: wall clock of run_campaign, worker start-up included; runs_per_min_cpu: 2 workers x "
                     "60 s / the median CPU time of a run (the rate with both cores to ourselves)")


def per_tick_split(sil: dict) -> dict:
    """Per control tick: guidance, control task, plant, and the rest (flight-software scheduling, interfaces,
    the SIL loop), in seconds."""
    n = max(sil["ticks"], 1)
    return dict(guidance=sil["guidance_wall_s"] / n, control=sil["control_wall_s"] / n,
                plant=sil["plant_wall_s"] / n, other=sil["other_wall_s"] / n)
