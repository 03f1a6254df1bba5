"""The SCP loop's subproblem, exposed: linearise and assemble once, and hand out a copy of the SOCP and of the
scaled discrete model it was built from (independent formulations in tests and bench/ solve the very same
subproblem).  A mixin of :class:`gnc.guidance.scvx.SCvxGuidance`, kept apart from the loop itself."""
from __future__ import annotations

import numpy as np

from gnc.guidance.discretize import discretize
from gnc.guidance.records import Subproblem, snapshot
from gnc.guidance.start import starting_reference
from gnc.guidance.trust import PTR_RADIUS


class ExposedSubproblem:
    """``first_subproblem`` and the snapshot the loop hands to a plugged-in subsolver or observer."""

    def first_subproblem(self, x0, q0_fixed: bool = False, reference=None, radius: float | None = None,
                         xf=None) -> Subproblem:
        """Linearise about the cold guess (or ``reference``), assemble, and return a snapshot of the SOCP.

        It carries the assembled Clarabel data and the scaled discrete model (for independent formulations:
        tests, bench/); ``radius``: the hard radius (paper) or the PTR weight, default the settings' cold one.
        """
        pr = self.problem
        s = pr.settings
        x0 = np.asarray(x0, dtype=float)
        xf = pr.final_state() if xf is None else np.asarray(xf, dtype=float)
        self._sig_bounds, self._schedule = pr.sigma_bounds(x0, xf), pr.thrust_schedule
        start = starting_reference(pr, x0, xf, q0_fixed, reference)
        if isinstance(start, str):
            raise ValueError(start)
        X, U, sigma, Gamma = start
        if radius is None:
            radius = s.ptr_weight if self.algorithm == "ptr" else s.trust_radius_init
        inst = self.instance(q0_fixed)
        ws = self._ws[0]
        if self.cax_function is not None:
            self.cax[:] = self.cax_function(X)
        discretize(ws, X, U, sigma, self.cax, pr.params, s.integration_substeps)
        self._assemble(inst, ws, X, U, sigma, Gamma, x0, xf, radius)
        return self._snapshot(inst, ws, X, U, sigma, Gamma, x0, xf, radius, q0_fixed)

    def _snapshot(self, inst, ws, X, U, sigma, Gamma, x0, xf, radius, q0_fixed) -> Subproblem:
        """Copy of the assembled subproblem and of the scaled discrete model it was built from."""
        ptr = self.algorithm == "ptr"
        st = inst.layout.st.stc
        return snapshot(self.problem, inst, ws, self.dx, X, U, sigma, Gamma, x0, xf, q0_fixed,
                        PTR_RADIUS if ptr else radius, radius if ptr else 0.0, self._sig_bounds,
                        self._stc_coef.copy() if st else None, self._stc_b.copy() if st else None)
