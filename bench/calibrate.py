"""Machine-speed calibration: a fixed CPU workload timed in the same run as the benchmark.

The machine is shared (eight engineers, two cores) and wall-clock timings swing by 2-3x with the load; process
CPU times do not, so the targets are judged on CPU time.  The targets of issue 14 are ratios of the figures of
commit 8c20c71 (:data:`BASELINE`); each baseline figure was measured together with this calibration workload,
so a run scales the absolute targets by ``cpu_now / cpu_then`` of the workload (another machine gets
proportionally looser or tighter limits; on this one the factor stays near 1 whatever the load).  The workload mixes what a guidance solve
spends time on: a sparse factorisation (SuperLU of a 2-D Laplacian, single-threaded), dense small-matrix
arithmetic and interpreted Python.
"""
from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

# figures of commit 8c20c71 (before issue 14), medians, measured on the 2-core development machine together
# with calibration(); see the issue-14 commit bodies for the runs.  Seconds.
# Process CPU time (not wall: on this shared machine the wall clock of the same solve swung 3x with the load
# while its CPU time stayed within a few %), medians of 5 reps of bench.guidance.bench_case on 8c20c71's guidance
# code, 2026-12-17 05:47 UTC, load average 5.8 (the wall medians were 0.89 / 0.29 / 2.82 / 3.07 s; at load 2 the
# wall medians matched these CPU times).  LosslessTime2's warm re-plan converged there (24 iterations); the
# issue's 80 ms for it is an absolute figure of the issue's machine, scaled by 294 / 833 (SCVxTime1 cold, ours /
# the issue's).
BASELINE = dict(
    commit="8c20c71",
    calibration_s=0.0076,
    scvx_time1_cold_s=0.294,          # 8 SCvx iterations, 144 IP iterations
    scvx_time1_warm_s=0.097,          # 3, 50
    lossless_time2_cold_s=0.881,      # 25, 504
    lossless_time2_warm_s=0.766,      # 24, 438
    clarabel_per_ip_iteration_s=0.00178,   # SCVxTime1 cold: Clarabel's share of the CPU time over 144 IP its
    issue_machine_factor=0.294 / 0.833,    # ours / the issue's machine (SCVxTime1 cold)
)


def _workload(lap, rhs) -> None:
    lu = splu(lap, permc_spec="COLAMD")
    lu.solve(rhs)
    a = np.full((14, 14), 0.01)
    for _ in range(300):
        a = a @ a + 0.01
    acc = 0
    for i in range(20000):
        acc += i & 7


def calibration(reps: int = 9) -> float:
    """Fastest of ``reps`` runs of the fixed workload, process CPU seconds (about 8 ms on the development
    machine; CPU time and the minimum: the machine's speed, not the moment's load)."""
    n = 50
    one = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(n, n))
    lap = (sp.kron(sp.identity(n), one) + sp.kron(one, sp.identity(n))).tocsc()
    rhs = np.ones(n * n)
    _workload(lap, rhs)
    ts = []
    for _ in range(reps):
        t0 = time.process_time()
        _workload(lap, rhs)
        ts.append(time.process_time() - t0)
    return float(np.min(ts))


def machine_factor(cal_s: float) -> float:
    """How much slower this run's machine is than the baseline's (1 = same; nan if no baseline)."""
    ref = BASELINE["calibration_s"]
    return cal_s / ref if np.isfinite(ref) and ref > 0 else float("nan")
