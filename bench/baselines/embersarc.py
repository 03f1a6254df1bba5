"""An EmbersArc-style SCvx loop (CVXPY + ECOS, the problem rebuilt every iteration) as a speed reference.

The public EmbersArc implementation (SuccessiveConvexificationFreeFinalTime) of Szmuk & Acikmese's free-final-
time 6-DoF problem is built this way: FOH discretisation of every interval with ``scipy.integrate.odeint`` on the
augmented (state + variational) system, a CVXPY problem whose parameters are not DPP -- so CVXPY canonicalises it
again every iteration -- solved by ECOS, and a fixed-weight loop

    min  w_sigma sigma + w_nu |nu|_1 + w_delta delta + w_sigma_tr s_sigma
    s.t. FOH dynamics + nu,  boundary states,  m >= m_dry,  glide slope,  tilt,  |omega| <= omega_max,
         gimbal,  |T| <= T_max,  T_min <= (T_bar / |T_bar|) . T,  T_lateral[K-1] = 0 (``final_thrust_axial``),
         | sum_k |x_k - x_bar_k|^2 + |u_k - u_bar_k|^2 |_1 <= delta,  |sigma - sigma_bar| <= s_sigma

with ``w_delta`` multiplied by 1.5 every iteration, stopped when ``delta < 1e-3``, ``s_sigma < 1e-3`` and
``|nu|_1 < 1e-7`` (EmbersArc's settings, SCVX-NOTES.md), in the problem's own units (no scaling: meant for the
non-dimensional problem).  Here it runs on gnc's problem definition (the on-board model of
:mod:`gnc.models.dynamics`, called from Python in the odeint right-hand side), from gnc's own cold guess -- so against ``SCvxGuidance`` on the same problem the comparison is the loop
machinery: discretisation, problem construction, solver.  It is a reference, not a product: nothing imports it
but the bench.  Its stop is a stall of the 1.5x weight growth, not an optimum (the steps shrink geometrically):
:func:`bench_embersarc` also reports ``tof_held``, t_f after a few more iterations with the weight held
(gnc/data/problems/szmuk2018/scenario.toml has the numbers).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import cvxpy as cp
import numpy as np
from scipy.integrate import odeint

from gnc.guidance.reference import cold_guess
from gnc.guidance.socp import initial_condition_states
from gnc.models.dynamics import I_M, I_Q, I_R, I_W, NU, NX, dynamics_jac

W_SIGMA, W_NU, W_DELTA, W_DELTA_SIGMA = 1.0, 1e5, 1e-3, 1e-1
TOL_DELTA, TOL_SIGMA, TOL_NU = 1e-3, 1e-3, 1e-7


@dataclass
class EmbersArcResult:
    status: str
    iterations: int
    sigma_s: float
    final_mass_kg: float
    wall_s: float
    t_discretize_s: float
    t_cvxpy_s: float            # build + canonicalisation (CVXPY's compile) per the whole run
    t_solver_s: float           # ECOS's own time
    history: list = field(default_factory=list, repr=False)
    X: np.ndarray | None = field(default=None, repr=False)     # the last iterate (physical)
    U: np.ndarray | None = field(default=None, repr=False)
    w_delta: float = W_DELTA                                   # the trust-region weight it ended with


def _rhs(y, tau, u0, u1, sigma, cax, p, f, A, B):
    """Augmented FOH system on one interval of normalised time (tau in [0, dtau] scaled to [0, 1])."""
    x = y[:NX]
    Phi = y[NX:NX + NX * NX].reshape(NX, NX)
    lam_p = tau
    lam_m = 1.0 - tau
    u = lam_m * u0 + lam_p * u1
    dynamics_jac(x, u, cax, p, f, A, B, True)
    iPhi = np.linalg.inv(Phi)
    out = np.empty_like(y)
    out[:NX] = sigma * f
    out[NX:NX + NX * NX] = (sigma * A @ Phi).ravel()
    o = NX + NX * NX
    out[o:o + NX * NU] = (iPhi @ (sigma * B) * lam_m).ravel()
    o += NX * NU
    out[o:o + NX * NU] = (iPhi @ (sigma * B) * lam_p).ravel()
    o += NX * NU
    out[o:o + NX] = iPhi @ f
    return out


def discretize_odeint(pr, X, U, sigma, cax):
    """EmbersArc's FOH: per interval, odeint of the augmented system in the Phi^-1 form, then
    ``Bm = Phi int Phi^-1 B lam_m``, ``Bp = ...``, ``S = Phi int Phi^-1 f``, ``z = x_prop - A x - Bm u - Bp u - S sigma``."""
    K = X.shape[0]
    dtau = 1.0 / (K - 1)
    f, A, B = np.zeros(NX), np.zeros((NX, NX)), np.zeros((NX, NU))
    Ad, Bm, Bp = np.zeros((K - 1, NX, NX)), np.zeros((K - 1, NX, NU)), np.zeros((K - 1, NX, NU))
    S, z = np.zeros((K - 1, NX)), np.zeros((K - 1, NX))
    y0 = np.zeros(NX + NX * NX + 2 * NX * NU + NX)
    for k in range(K - 1):
        y0[:] = 0.0
        y0[:NX] = X[k]
        y0[NX:NX + NX * NX] = np.eye(NX).ravel()

        def rhs(y, t):
            return dtau * _rhs(y, t, U[k], U[k + 1], sigma, 0.5 * (cax[k] + cax[k + 1]), pr.params, f, A, B)
        y1 = odeint(rhs, y0, [0.0, 1.0])[1]
        Phi = y1[NX:NX + NX * NX].reshape(NX, NX)
        o = NX + NX * NX
        Ad[k] = Phi
        Bm[k] = Phi @ y1[o:o + NX * NU].reshape(NX, NU)
        o += NX * NU
        Bp[k] = Phi @ y1[o:o + NX * NU].reshape(NX, NU)
        o += NX * NU
        S[k] = Phi @ y1[o:o + NX]
        z[k] = y1[:NX] - Ad[k] @ X[k] - Bm[k] @ U[k] - Bp[k] @ U[k + 1] - S[k] * sigma
    return Ad, Bm, Bp, S, z


def build(pr, Xb, Ub, sb, model, x0, xf, q0_fixed, w_delta):
    """The subproblem of one iteration in the problem's own units (EmbersArc scales nothing: its problem is
    non-dimensional), a new CVXPY problem of numpy constants."""
    K = pr.K
    dx = np.ones(NX)
    du, ds = 1.0, 1.0
    veh, scen = pr.vehicle, pr.scenario
    eng = veh.engine
    Ad, Bm, Bp, S, z = model
    X, U = cp.Variable((K, NX)), cp.Variable((K, NU))
    nu = cp.Variable((K - 1, NX))
    sig, delta, s_sig = cp.Variable(), cp.Variable(), cp.Variable()
    Xh, Uh, sh = Xb / dx, Ub / du, sb / ds
    cons = []
    for k in range(K - 1):        # scaled FOH: x_hat' = D^-1 (A D x_hat + ...)
        Ak = Ad[k] * dx[None, :] / dx[:, None]
        cons.append(X[k + 1] == Ak @ X[k] + (Bm[k] * du / dx[:, None]) @ U[k] + (Bp[k] * du / dx[:, None]) @ U[k + 1]
                    + (S[k] * ds / dx) * sig + z[k] / dx + nu[k])
    pin = initial_condition_states(q0_fixed)
    cons += [X[0, pin] == x0[pin] / dx[pin], X[K - 1, I_R:] == xf[I_R:] / dx[I_R:]]
    if scen.final_thrust_axial:   # EmbersArc: U[1:3, K-1] = 0 (without it t_f falls below the problem's: 3.697)
        cons += [U[K - 1, 1:] == 0.0]
    cons += [X[:, I_M] >= veh.mass.dry_mass_kg / dx[I_M]]
    tg = np.tan(np.radians(scen.glide_slope_deg))
    tilt = np.sqrt((1.0 - np.cos(np.radians(veh.limits.tilt_max_deg))) / 2.0)
    wmax = np.radians(veh.limits.omega_max_deg_s) / dx[I_W]
    cg = np.cos(np.radians(eng.gimbal_max_deg))
    Tb = Uh / (np.linalg.norm(Uh, axis=1, keepdims=True) + 1e-12)
    for k in range(K):
        r = X[k, I_R:I_R + 3] * dx[I_R]
        cons += [tg * cp.norm(r[1:3]) <= r[0], cp.norm(X[k, I_Q + 1:I_Q + 3]) <= tilt,
                 cp.norm(X[k, I_W:I_W + 3]) <= wmax, cg * cp.norm(U[k]) <= U[k, 0],
                 cp.norm(U[k]) <= eng.thrust_max_n / du, Tb[k] @ U[k] >= eng.thrust_min_n / du]
    dxs = cp.sum(cp.square(X - Xh), axis=1) + cp.sum(cp.square(U - Uh), axis=1)
    cons += [cp.norm(dxs, 1) <= delta, cp.abs(sig - sh) <= s_sig,
             sig >= 0.1 * pr.scenario.tof_guess_s / ds]          # EmbersArc: sigma >= 0.1 (guess 1)
    obj = cp.Minimize(W_SIGMA * sig + W_NU * cp.sum(cp.abs(nu)) + w_delta * delta + W_DELTA_SIGMA * s_sig)
    return cp.Problem(obj, cons), (X, U, sig, delta, s_sig, nu)


def solve(pr, max_iterations: int = 30, progress=None, start=None, w_delta: float = W_DELTA,
          growth: float = 1.5, stop: bool = True) -> EmbersArcResult:
    """The loop from gnc's cold guess of ``pr`` (min time, whatever the case's cost), or from ``start`` =
    ``(X, U, sigma)``; ``w_delta`` multiplied by ``growth`` every iteration; ``stop=False`` runs all
    ``max_iterations`` (the held-weight continuation of :func:`bench_embersarc`)."""
    say = progress or (lambda *_: None)
    t_start = time.perf_counter()
    x0, q0_fixed = pr.initial_state()
    xf = pr.final_state()
    if start is None:
        Xb, Ub, sb = cold_guess(x0, xf, pr.K, pr.scenario.tof_guess_s, pr.env.g0_m_s2,
                                pr.vehicle.mass.dry_mass_kg, q0_fixed, pr.vehicle.engine.thrust_max_n)
    else:
        Xb, Ub, sb = (np.array(start[0]), np.array(start[1]), float(start[2]))
    cax = np.full(pr.K, pr.vehicle.aero.c_ax)
    t_disc = t_cvx = t_sol = 0.0
    hist = []
    status = "max-iterations"
    for it in range(1, max_iterations + 1):
        t0 = time.perf_counter()
        model = discretize_odeint(pr, Xb, Ub, sb, cax)
        t1 = time.perf_counter()
        prob, (X, U, sig, delta, s_sig, nu) = build(pr, Xb, Ub, sb, model, x0, xf, q0_fixed, w_delta)
        prob.solve(solver=cp.ECOS)
        t2 = time.perf_counter()
        st = prob.solver_stats
        solver_s = float(st.solve_time or 0.0) + float(getattr(st, "setup_time", None) or 0.0)
        t_disc += t1 - t0
        t_sol += solver_s
        t_cvx += (t2 - t1) - solver_s
        if X.value is None:
            status = f"solver-failed ({prob.status})"
            break
        Xb, Ub, sb = X.value, U.value, float(sig.value)
        nu1 = float(np.sum(np.abs(nu.value)))
        hist.append(dict(it=it, sigma_s=sb, delta=float(delta.value), s_sigma=float(s_sig.value), nu=nu1,
                         t_discretize=t1 - t0, t_cvxpy_solve=t2 - t1, status=prob.status))
        say(f"embersarc-style it {it}: t_f {sb:.4f}, delta {float(delta.value):.1e}, nu {nu1:.1e}")
        w_delta *= growth
        if stop and float(delta.value) < TOL_DELTA and float(s_sig.value) < TOL_SIGMA and nu1 < TOL_NU:
            status = "converged"
            break
    return EmbersArcResult(status, len(hist), sb, float(Xb[-1, I_M]), time.perf_counter() - t_start, t_disc, t_cvx,
                           t_sol, hist, Xb, Ub, w_delta)


# ============================================================================================ bench entry
PROBLEM_DIR = ("gnc", "data", "problems", "szmuk2018")
EMBERSARC_ITERATIONS = 15      # iterations of the public implementation on this problem (issue 12 / 14)
# its stop is a stall, not an optimum (gnc/data/problems/szmuk2018/scenario.toml): from there, this many more
# iterations with w_delta held at HOLD_W_DELTA (no 1.5x growth) show t_f still falling
HOLD_ITERATIONS, HOLD_W_DELTA = 8, 1e-2


def problem_files():
    """``(vehicle, environment, scenario)`` paths of the non-dimensional problem, or None if not shipped."""
    from pathlib import Path
    root = Path(__file__).resolve().parents[2].joinpath(*PROBLEM_DIR)
    files = tuple(root / f"{n}.toml" for n in ("vehicle", "environment", "scenario"))
    return files if all(f.exists() for f in files) else None


def bench_embersarc(quick: bool, K: int = 50, case: str = "SCVxTime1", reps: int = 3, progress=None) -> dict:
    """Ours (PTR, cold solves, CPU time) against the EmbersArc-style loop on the non-dimensional problem at
    ``K``.

    Full mode runs the reference loop to its end (timed), then ``HOLD_ITERATIONS`` more with the weight held
    (untimed: ``reference.tof_held``); quick mode does not run it."""
    say = progress or (lambda *_: None)
    files = problem_files()
    if quick:
        # its first iterations (far from feasible) cost several times its later ones: no honest
        # extrapolation from a few, and the whole loop (15-30 s of CPU) does not fit CI's two minutes
        return dict(available=False, reason="full mode only (python -m bench): the reference loop takes 15-30 s")
    if files is None:
        return dict(available=False, reason="the non-dimensional problem files (gnc/data/problems/szmuk2018) "
                                              "are not there yet")
    from bench.guidance import timed_solve
    from gnc.guidance.problem import GuidanceProblem
    from gnc.guidance.scvx import SCvxGuidance
    import dataclasses
    pr = GuidanceProblem.from_files(case, nodes=K, vehicle=files[0], environment=files[1], scenario=files[2])
    # the problem-scaled PTR loop (the paper loop's scales are for the 1e4 m vehicle: issue 12)
    pr.settings = dataclasses.replace(pr.settings, algorithm="ptr")
    pr = GuidanceProblem(pr.vehicle, pr.env, pr.scenario, pr.settings, pr.case, K)
    g = SCvxGuidance(pr)
    x0, q0 = pr.initial_state()
    g.solve(x0, q0)
    ours = [timed_solve(g, x0, q0)[1] for _ in range(reps)]
    cpu_ours = float(np.median([o["cpu"] for o in ours]))
    say(f"embersarc-style reference, nondim K={K}: ours {cpu_ours * 1e3:.0f} ms CPU, {ours[0]['iterations']} it")
    c0 = time.process_time()
    ref = solve(pr, max_iterations=40, progress=say)
    full = time.process_time() - c0
    held = solve(pr, max_iterations=HOLD_ITERATIONS, progress=say, start=(ref.X, ref.U, ref.sigma_s),
                 w_delta=HOLD_W_DELTA, growth=1.0, stop=False)
    note = (f"CPU times; the reference ran {ref.iterations} iterations ({ref.status}, t_f {ref.sigma_s:.4f}; the "
            f"public implementation: {EMBERSARC_ITERATIONS}, 3.7711); its stop is a stall of its 1.5x weight "
            f"growth: {HOLD_ITERATIONS} more iterations at w_delta {HOLD_W_DELTA:g} held take t_f to "
            f"{held.sigma_s:.4f}")
    return dict(available=True, K=K, case=case, ours_cpu_s=cpu_ours, ours_iterations=ours[0]["iterations"],
                ours_status=ours[0]["status"], ours_tof=ours[0]["sigma_s"], reference_cpu_s=full,
                reference=dict(status=ref.status, iterations=ref.iterations, tof=ref.sigma_s, wall_s=ref.wall_s,
                               t_discretize_s=ref.t_discretize_s, t_cvxpy_s=ref.t_cvxpy_s,
                               t_solver_s=ref.t_solver_s, tof_held=held.sigma_s,
                               held_iterations=held.iterations),
                speedup=full / cpu_ours, note=note)
