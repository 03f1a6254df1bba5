"""One clock, rate groups, per-task timing budgets, cycle slips.

The scheduler owns the **simulated (mission) clock**: an integer tick counter; mission time is
``ticks / base_rate_hz`` (exact: no accumulated floating-point drift, rates stay exact over long runs).
Tasks run every ``divisor`` ticks (with an optional ``offset``), in the order they were added.

Every run of a task is timed with the **wall clock** (``clock()``, default :func:`time.perf_counter`; tests
inject a fake one) against the task's budget: a run over budget is an *overrun* (counted per task, with its
maximum).  *Foreground* tasks share the base tick: when their summed time in one tick exceeds the tick period,
that tick is a *cycle slip* (counted, with the longest cycle).  *Background* tasks (the guidance worker: on the
vehicle it runs on its own core and delivers its plan later, see :mod:`flight_sw.guidance_task`) are timed
against their own budget only and never make the cycle slip.

A task that raises is caught: the exception is counted for that task (``errors``, last message kept) and the
loop goes on -- the flight loop never crashes because of one task.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

__all__ = ["Task", "Scheduler"]


@dataclass
class Task:
    name: str
    divisor: int
    func: Callable[[int], None]
    budget_s: float
    offset: int = 0
    background: bool = False
    runs: int = 0
    overruns: int = 0
    errors: int = 0
    last_error: str = ""
    last_s: float = 0.0
    max_s: float = 0.0
    total_s: float = 0.0

    def due(self, tick: int) -> bool:
        return tick >= self.offset and (tick - self.offset) % self.divisor == 0

    def stats(self) -> dict:
        return {"divisor": self.divisor, "runs": self.runs, "overruns": self.overruns, "errors": self.errors,
                "last_error": self.last_error, "budget_s": self.budget_s, "last_s": self.last_s,
                "max_s": self.max_s, "mean_s": self.total_s / self.runs if self.runs else 0.0,
                "background": self.background}


class Scheduler:
    """Rate-group scheduler driven by one base tick (module docstring)."""

    def __init__(self, base_rate_hz: float, clock: Callable[[], float] = time.perf_counter):
        if not (base_rate_hz > 0):
            raise ValueError(f"base rate must be > 0 Hz, got {base_rate_hz!r}")
        self.base_rate_hz = float(base_rate_hz)
        self.period_s = 1.0 / self.base_rate_hz
        self.clock = clock
        self.tasks: list[Task] = []
        self.tick_count = 0            # ticks completed
        self.cycle_slips = 0
        self.max_cycle_s = 0.0
        self.last_cycle_s = 0.0

    # ------------------------------------------------------------------ set-up
    def add(self, name: str, divisor: int, func: Callable[[int], None], budget_s: float, offset: int = 0,
            background: bool = False) -> Task:
        if not isinstance(divisor, int) or divisor < 1:
            raise ValueError(f"task {name!r}: divisor must be a positive integer, got {divisor!r}")
        if offset < 0:
            raise ValueError(f"task {name!r}: offset must be >= 0")
        if any(t.name == name for t in self.tasks):
            raise ValueError(f"task {name!r} already scheduled")
        task = Task(name, divisor, func, float(budget_s), offset, background)
        self.tasks.append(task)
        return task

    def task(self, name: str) -> Task:
        for t in self.tasks:
            if t.name == name:
                return t
        raise KeyError(name)

    # ------------------------------------------------------------------ time
    @property
    def t_s(self) -> float:
        """Mission time of the tick about to run (s)."""
        return self.tick_count / self.base_rate_hz

    def time_of(self, tick: int) -> float:
        return tick / self.base_rate_hz

    # ------------------------------------------------------------------ running
    def tick(self) -> float:
        """Run the tasks due at the current tick; return the foreground cycle time (wall, s)."""
        k = self.tick_count
        cycle = 0.0
        clock = self.clock
        for task in self.tasks:
            if k < task.offset or (k - task.offset) % task.divisor:      # not Task.due(k): no call per task
                continue
            t0 = clock()
            try:
                task.func(k)
            except Exception as exc:      # noqa: BLE001 -- the loop must survive any task failure
                task.errors += 1
                task.last_error = f"{type(exc).__name__}: {exc}"
            dt = clock() - t0
            task.runs += 1
            task.last_s = dt
            task.total_s += dt
            if dt > task.max_s:
                task.max_s = dt
            if dt > task.budget_s:
                task.overruns += 1
            if not task.background:
                cycle += dt
        self.last_cycle_s = cycle
        if cycle > self.max_cycle_s:
            self.max_cycle_s = cycle
        if cycle > self.period_s:
            self.cycle_slips += 1
        self.tick_count += 1
        return cycle

    def stats(self) -> dict:
        return {"ticks": self.tick_count, "base_rate_hz": self.base_rate_hz, "cycle_slips": self.cycle_slips,
                "max_cycle_s": self.max_cycle_s, "tasks": {t.name: t.stats() for t in self.tasks}}
