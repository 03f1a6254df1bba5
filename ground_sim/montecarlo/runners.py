"""Run functions: what one Monte Carlo run flies.

The contract (the "run function" interface): ``fn(inputs: RunInputs) -> dict`` of end-of-run metrics, SI units,
JSON-able values (nested dicts are flattened to ``a.b`` columns).  The campaign needs these keys for its
criteria and plots: ``event`` (``"touchdown"``, ...), ``touchdown`` (bool), ``lateral_error_m``,
``final_speed_m_s``, ``tilt_at_touchdown_deg``, ``rate_at_touchdown_deg_s``, ``final_mass_kg``,
``final_r_y_m``, ``final_r_z_m``; anything else (``guidance.*`` statistics, ...) is recorded as extra columns.
A run function must be deterministic given ``inputs`` and must raise on a broken run (the campaign records the
exception as a failed run).

Run functions are named ``"module:function"`` (picklable by name, recorded in the campaign manifest so a resume or
a re-fly uses the same one) or by one of the aliases of :data:`RUN_FUNCTIONS`.

ACTIVE: :data:`DEFAULT_RUN_FUNCTION` = ``"closed_loop"`` (the SIL, :mod:`ground_sim.sil`); the open-loop stand-in
the machinery was developed with stays available as ``--run-function open_loop``.
"""
from __future__ import annotations

import importlib
import math
from pathlib import Path

from gnc.config import ConfigError

__all__ = ["RUN_FUNCTIONS", "DEFAULT_RUN_FUNCTION", "resolve_run_function", "run_function_name", "open_loop_run",
           "closed_loop_run", "fly_closed_loop", "parse_closed_loop_case", "plant_metrics"]

RUN_FUNCTIONS = {
    "open_loop": "ground_sim.montecarlo.runners:open_loop_run",
    "closed_loop": "ground_sim.montecarlo.runners:closed_loop_run",
}
#: the run function of ``rlv montecarlo`` when none is given (see the module docstring)
DEFAULT_RUN_FUNCTION = "closed_loop"


def run_function_name(name: str | None) -> str:
    """Canonical ``module:function`` of an alias or a name (``None``: the default)."""
    name = name or DEFAULT_RUN_FUNCTION
    name = RUN_FUNCTIONS.get(name, name)
    if ":" not in name:
        raise ConfigError(f"run function: {name!r} is neither one of {sorted(RUN_FUNCTIONS)} nor 'module:function'")
    return name


def resolve_run_function(name: str | None):
    ref = run_function_name(name)
    mod, _, attr = ref.partition(":")
    try:
        fn = getattr(importlib.import_module(mod), attr)
    except (ImportError, AttributeError) as exc:
        raise ConfigError(f"run function {ref!r}: cannot import ({exc})") from None
    if not callable(fn):
        raise ConfigError(f"run function {ref!r}: not callable")
    return fn


def plant_metrics(plant) -> dict:
    """The plant's end-of-run summary plus the touchdown point (``final_r_y_m``, ``final_r_z_m``)."""
    s = plant.summary()
    x = plant.state
    s["final_r_y_m"] = float(x[2])
    s["final_r_z_m"] = float(x[3])
    s["sim_time_s"] = float(plant.t_s)
    return s


# ---------------------------------------------------------------------------------------------- open loop
_CACHE: dict = {}


def _replay_setup(case: str | None):
    """(scenario, path, commands) of the open-loop case: ``None``/``"replay_default"`` = the shipped replay
    scenario, else a path to a replay scenario TOML (``[replay]``, see :mod:`ground_sim.replay`)."""
    from ground_sim.replay import load_commands, load_replay_scenario, resolve_path
    key = case or "replay_default"
    if key not in _CACHE:
        sc, spath = load_replay_scenario(None if key == "replay_default" else Path(key))
        cpath = resolve_path(spath, sc.commands_file)
        if cpath is None:
            raise ConfigError(f"{spath}: the open-loop Monte Carlo needs replay.commands_file")
        _CACHE[key] = (sc, spath, load_commands(cpath))
    return _CACHE[key]


#: public name of the open-loop case loader (``ground_sim.montecarlo.checks`` validates ``--case`` with it)
replay_setup = _replay_setup


def open_loop_run(inputs) -> dict:
    """Open-loop stand-in: the dispersed plant flies the case's fixed command history (no controller).

    ``inputs.case``: ``None`` / ``"replay_default"`` (the shipped ``replay_default.toml``) or a replay scenario
    TOML path.  Command rows are held from the first flight-software tick at or after their time (the
    :mod:`ground_sim.replay` semantics) through :meth:`Plant.run`, the fixed-command fast path.
    """
    from ground_sim.plant.plant import Plant
    from ground_sim.replay import build_plant
    sc, spath, hist = _replay_setup(inputs.case)
    nominal = build_plant(sc, spath, hist.command(0))
    cfg, vehicle, initial = inputs.apply(nominal.config, nominal.vehicle, nominal.initial)
    plant = Plant(initial, cfg, vehicle, t_max_s=sc.duration_s,
                  initial_actuators=hist.command(0) if sc.settle_actuators else None)
    n = hist.t_s.size
    tick = plant.tick_s
    for i in range(n):
        if plant.done:
            break
        t_end = hist.t_s[i + 1] if i + 1 < n else sc.duration_s
        t_end = math.ceil(t_end / tick - 1e-9) * tick
        plant.run(hist.command(i), max(0.0, t_end - plant.t_s))
    if not plant.done:   # duration reached exactly on the last segment boundary
        plant.run(hist.command(n - 1), tick)
    out = plant_metrics(plant)
    out["run_function"] = "open_loop"
    return out


# ---------------------------------------------------------------------------------------------- closed loop
CLOSED_LOOP_DEFAULT_CASE = "LosslessTime2"
#: SIL summary fields recorded as ``guidance.*`` / ``fsw.*`` columns (wall-clock ones are marked ``_wall``)
_SIL_FIELDS = {"guidance_updates": "guidance.updates", "guidance_rejected": "guidance.rejected",
               "guidance_requests": "guidance.requests", "guidance_max_latency_s": "guidance.max_latency_wall_s",
               "predicted_final_mass_kg": "guidance.predicted_final_mass_kg",
               "final_mass_error_pct": "guidance.final_mass_error_pct", "rejections": "guidance.rejections",
               "cycle_slips": "fsw.cycle_slips_wall", "control_overruns": "fsw.control_overruns_wall",
               "max_cycle_s": "fsw.max_cycle_wall_s", "final_mode": "fsw.final_mode", "faults": "fsw.faults",
               "safe_reason": "fsw.safe_reason"}


def parse_closed_loop_case(case: str | None) -> dict:
    """``"NAME[;wind=none|dryden|gust][;aero=drag|tables][;t_max_s=S]"`` -> SilConfig keyword arguments.
    Default: ``LosslessTime2`` with Dryden turbulence (its intensity and seed dispersed per run)."""
    kw = {"case": CLOSED_LOOP_DEFAULT_CASE, "wind": "dryden"}
    parts = [p.strip() for p in (case or "").split(";") if p.strip()]
    for p in parts:
        if "=" not in p:
            kw["case"] = p
            continue
        k, _, v = p.partition("=")
        k, v = k.strip(), v.strip()
        if k in ("wind", "aero"):
            kw[k] = v
        elif k == "t_max_s":
            kw[k] = float(v)
        else:
            raise ConfigError(f"--case {case!r}: unknown option {k!r} (expected wind=, aero=, t_max_s=)")
    return kw


def fly_closed_loop(inputs):
    """One dispersed closed-loop flight -> ``(ground_sim.sil.SilResult, hook)`` (telemetry, FSW, plant included:
    what ``rlv sim --from-campaign DIR --run I`` needs to write its usual artefacts).

    The dispersions act on the TRUTH only (plant configuration, truth vehicle, initial truth state); the flight
    software keeps the nominal on-board model.  ``inputs.case``: see :func:`parse_closed_loop_case`.

    The dispersed truth goes in through ``SilConfig.perturb`` (applied before the first sensor sample, so the
    first plan is computed from the dispersed initial state).
    """
    from flight_sw.params import load_fsw
    from ground_sim import sil
    kw = parse_closed_loop_case(inputs.case)
    # deterministic guidance (iteration cap, simulated worst-case latency): the same run gives the same
    # flight whatever the machine's load, worker count or executor
    fsw = load_fsw().deterministic()
    return sil.run_sil(sil.SilConfig(**kw, fsw=fsw, perturb=inputs.apply)), "perturb"


def closed_loop_run(inputs) -> dict:
    """Closed-loop run function: :func:`fly_closed_loop` -> the plant's metrics plus ``guidance.*`` / ``fsw.*``."""
    kw = parse_closed_loop_case(inputs.case)
    res, hook = fly_closed_loop(inputs)
    out = plant_metrics(res.plant)
    s = res.summary
    for k, name in _SIL_FIELDS.items():
        if k in s:
            out[name] = s[k]
    fsw = getattr(res, "fsw", None)
    budget = getattr(getattr(getattr(fsw, "params", None), "scheduler", None), "guidance_budget_s", None)
    if budget is not None:
        out["guidance.budget_wall_s"] = float(budget)
    out["run_function"] = "closed_loop"
    out["closed_loop_case"] = kw["case"]
    out["perturbation_hook"] = hook
    return out
