"""Machine-speed calibration: a fixed CPU workload timed in the same run as the benchmark.

The machine is shared (eight engineers, two cores) and absolute timings swing by 2-3x with the load.  The
targets of issue 14 are ratios of the figures of commit 8c20c71 (:data:`BASELINE`); each baseline figure was
measured together with this calibration workload, so a run scales the targets by ``speed_now / speed_then``
(a slower machine gets proportionally looser absolute targets).  The workload mixes what a guidance solve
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
# The quietest of five runs of bench.guidance.bench_case (5 reps each) on 8c20c71 between 05:23 and 05:32 UTC,
# 2026-12-17 (load average 1.8-2.9; the other runs, under load 5-6.6, were up to 3x slower with the same
# iteration counts).  LosslessTime2's warm re-plan converged there (24 iterations); the issue's 80 ms for it is
# its absolute figure for the issue's machine, scaled here by 290 / 833 (SCVxTime1 cold, ours / the issue's).
BASELINE = dict(
    commit="8c20c71",
    calibration_s=0.0080,
    scvx_time1_cold_s=0.290,          # 8 SCvx iterations, 144 IP iterations
    scvx_time1_warm_s=0.097,          # 3, 50
    lossless_time2_cold_s=0.896,      # 25, 504
    lossless_time2_warm_s=1.05,       # 24, 438
    clarabel_per_ip_iteration_s=0.00178,   # SCVxTime1 cold: 257 ms of Clarabel over 144 IP iterations
    issue_machine_factor=0.290 / 0.833,    # ours / the issue's machine (SCVxTime1 cold)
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
    """Fastest of ``reps`` runs of the fixed workload, seconds (about 8 ms on the quiet development machine;
    the minimum, not the median: it measures the machine's speed rather than the moment's interruptions)."""
    n = 50
    one = sp.diags([-1.0, 2.0, -1.0], [-1, 0, 1], shape=(n, n))
    lap = (sp.kron(sp.identity(n), one) + sp.kron(one, sp.identity(n))).tocsc()
    rhs = np.ones(n * n)
    _workload(lap, rhs)
    ts = []
    for _ in range(reps):
        t0 = time.perf_counter()
        _workload(lap, rhs)
        ts.append(time.perf_counter() - t0)
    return float(np.min(ts))


def machine_factor(cal_s: float) -> float:
    """How much slower this run's machine is than the baseline's (1 = same; nan if no baseline)."""
    ref = BASELINE["calibration_s"]
    return cal_s / ref if np.isfinite(ref) and ref > 0 else float("nan")
