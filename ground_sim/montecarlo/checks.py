"""Checks a campaign passes before its first run (issue 16, item 6).

* :func:`check_case`: the ``--case`` of the built-in run functions is parsed and validated in the driver, so a
  bad case is one error line (exit 2) instead of N failed runs;
* :func:`check_trusted`: a campaign folder's ``manifest.json`` names the run function that ``--resume`` and a
  re-fly import; only the registered ones (:data:`KNOWN_RUN_FUNCTIONS`) are imported from a manifest unless the
  user trusts the folder (``--trust-manifest``) -- a folder received from elsewhere must not run arbitrary code.

Guarded by ``tests/unit/ground_sim/montecarlo/test_campaign_checks.py``.
"""
from __future__ import annotations

import math

from gnc.config import ConfigError
from ground_sim.montecarlo.runners import RUN_FUNCTIONS, parse_closed_loop_case

__all__ = ["KNOWN_RUN_FUNCTIONS", "check_case", "check_trusted"]

#: run functions a manifest may name without ``--trust-manifest``: the aliases and the package's test function
KNOWN_RUN_FUNCTIONS = frozenset(RUN_FUNCTIONS.values()) | {"ground_sim.montecarlo.testing:synthetic_run"}


def check_trusted(run_function: str, trust: bool, where) -> None:
    """Refuse to import an unregistered ``module:function`` named by the manifest in ``where``.

    Parameters
    ----------
    run_function : str
        Canonical ``module:function`` read from the manifest.
    trust : bool
        ``--trust-manifest``: the user vouches for the folder.
    where : str or Path
        The campaign folder (named in the error).
    """
    if trust or run_function in KNOWN_RUN_FUNCTIONS:
        return
    raise ConfigError(f"{where}/manifest.json: run_function {run_function!r} is not one of the registered run "
                      f"functions ({', '.join(sorted(KNOWN_RUN_FUNCTIONS))}); it would be imported and run: pass "
                      f"--trust-manifest if you trust this folder")


def check_case(run_function: str, case: str | None) -> None:
    """Validate ``case`` for the built-in run functions (ConfigError naming ``--case``); others are free."""
    if run_function == RUN_FUNCTIONS["closed_loop"]:
        _check_closed_loop(case)
    elif run_function == RUN_FUNCTIONS["open_loop"]:
        _check_open_loop(case)


def _check_closed_loop(case: str | None) -> None:
    from gnc.guidance.cases import CASES
    from ground_sim.sil import SilConfig
    try:
        kw = parse_closed_loop_case(case)
    except ValueError as exc:           # float('x') of t_max_s
        raise ConfigError(f"--case {case!r}: {exc}") from None
    if kw["case"] not in CASES:
        raise ConfigError(f"--case {case!r}: unknown guidance case {kw['case']!r} (one of {', '.join(CASES)})")
    t = kw.get("t_max_s", 200.0)
    if not (math.isfinite(t) and 0 < t <= 3600.0):
        raise ConfigError(f"--case {case!r}: t_max_s must be in (0, 3600] s, got {t!r}")
    try:
        SilConfig(**kw).validate()
    except ConfigError as exc:
        raise ConfigError(f"--case {case!r}: {exc}") from None


def _check_open_loop(case: str | None) -> None:
    from ground_sim.montecarlo.runners import replay_setup
    try:
        replay_setup(case)
    except ConfigError as exc:
        raise ConfigError(f"--case {case!r}: {exc}") from None
