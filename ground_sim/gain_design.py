"""Gain-design tool: linearise the vehicle about the reference trajectory at ``n`` altitude points and compute
the gain-scheduled PID gains (paper Figure 2: *a reference trajectory corresponding to the simulated case is
stored offline and used through the RLV linear model to tune the scheduled PID controllers by sampling the
system in n different points according to the altitude*).

Run ``python -m ground_sim.gain_design [--config control.toml] [--out gains.toml] [--case NAME] [--points N]``;
it solves the design case's guidance problem (cold), designs the gains and writes the gain table together
with a ``[design]`` record of everything it was run with (settings, linear models, poles, margins).

Linear model per axis (pitch about ``y_B``; yaw about ``z_B`` likewise), from the on-board dynamics of Eq. 1
(:func:`gnc.models.dynamics.dynamics_jac`) at the reference state and thrust:

    theta'' = a theta + b theta' + u,     tau u' + u = alpha_cmd            (rigid body + actuator lag)

``a = d(omega_dot)/d(theta)`` is the aerodynamic stiffness of Eq. 15 (``delta q = q (x) [theta/2 e_axis, 1]``)
plus the undeflected fins' weathervane stiffness ``-E_fin / J_N`` (on-board fin model), ``b = d(omega_dot)/d(omega)``.  The controller's allocation inverts the actuator effectiveness, so the loop
input is the angular acceleration demand ``alpha_cmd`` (``M_cmd = J_N alpha_cmd``).  When the controller
cancels the on-board aero moment and allocates the fins against the flow incidence (``aero_feedforward``) the
stiffness it sees is the model error only: the design plant then has ``a = 0`` and the margins are checked for
``a = +- aero_uncertainty |a|``.

PID ``alpha_cmd = Kp e + Ki int e + Kd e'`` closes the loop with characteristic polynomial

    tau s^4 + (1 - tau b) s^3 + (Kd - b - tau a) s^2 + (Kp - a) s + Ki = 0 .

Pole placement: the dominant pair ``s^2 + 2 zeta wn s + wn^2``, the integrator pole ``-r wn`` and the fourth
pole fixed by the sum of the roots (``-(1/tau - b)``), matched coefficient by coefficient.  Margins: the loop
``L = C(s) G(s) e^{-s T_d}`` (``T_d`` one control tick) on a frequency grid; gain margin (upper, and the
lower one of the conditionally stable loop), phase margin.  ``method = "margins"`` (and ``"poles"`` when a
point misses its margins) lowers ``wn`` by 10 % steps until the stated margins hold, down to ``wn_min``.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from gnc.config import load_environment, load_vehicle
from gnc.control.params import Control, Design, GainTable, gains_path, load_control
from gnc.frames import quat_mul
from gnc.models.dynamics import I_R, I_Q, I_W, NU, NX, dynamics_jac, pack_params

__all__ = ["axis_model", "place_pid", "loop_margins", "closed_loop_poles", "design_point", "design_gains",
           "design_altitudes", "write_gain_table", "main"]

AERO_UNCERTAINTY = 0.5


def axis_model(x: np.ndarray, u: np.ndarray, c_ax: float, params: np.ndarray) -> dict:
    """``{a_pitch, b_pitch, a_yaw, b_yaw}`` of the linear attitude model at state ``x`` and thrust ``u``."""
    f = np.zeros(NX)
    A = np.zeros((NX, NX))
    B = np.zeros((NX, NU))
    dynamics_jac(np.asarray(x, float), np.asarray(u, float), float(c_ax), params, f, A, B, True)
    q = np.asarray(x[I_Q:I_Q + 4], float)
    out = {}
    for name, axis, row in (("pitch", 1, I_W + 1), ("yaw", 2, I_W + 2)):
        e = np.zeros(4)
        e[axis] = 1.0
        dq_dth = 0.5 * quat_mul(q, e)          # body-frame small rotation about the axis
        out[f"a_{name}"] = float(A[row, I_Q:I_Q + 4] @ dq_dth)
        out[f"b_{name}"] = float(A[row, I_W + axis])
    return out


def place_pid(a: float, b: float, tau: float, wn: float, zeta: float, ratio: float) -> tuple[float, float, float]:
    """``(Kp, Ki, Kd)`` placing the closed-loop poles (module docstring); raises if the 4th pole is unstable."""
    s_sum = 1.0 / tau - b
    p_i = -ratio * wn
    p4 = -s_sum + 2.0 * zeta * wn + ratio * wn
    if p4 >= 0.0:
        raise ValueError(f"wn = {wn:.3g} rad/s is too fast for the actuator lag tau = {tau:.3g} s "
                         f"(the fourth pole would be at {p4:.3g})")
    c = np.polymul(np.polymul([1.0, 2.0 * zeta * wn, wn * wn], [1.0, -p_i]), [1.0, -p4])
    _, _c3, c2, c1, c0 = c
    kd = tau * c2 + b + tau * a
    kp = tau * c1 + a
    ki = tau * c0
    return float(kp), float(ki), float(kd)


def closed_loop_poles(a, b, tau, kp, ki, kd) -> np.ndarray:
    return np.roots([tau, 1.0 - tau * b, kd - b - tau * a, kp - a, ki])


def loop_margins(a, b, tau, kp, ki, kd, delay_s: float = 0.0) -> dict:
    """Gain margins (upper / lower, dB), phase margin (deg) and crossover of ``L = C G e^{-s T_d}``."""
    w = np.logspace(-3, 3, 20000)
    s = 1j * w
    L = (kp + ki / s + kd * s) / ((tau * s + 1.0) * (s * s - b * s - a)) * np.exp(-s * delay_s)
    mag = np.abs(L)
    ph = np.unwrap(np.angle(L))
    # shift the phase so that it starts in (-360, 0]
    ph -= 2 * np.pi * np.ceil(ph[0] / (2 * np.pi))
    pm = math.inf
    wc = float("nan")
    for i in np.nonzero(np.diff(np.sign(mag - 1.0)) != 0)[0]:
        pmi = math.degrees(ph[i]) + 180.0
        pmi = (pmi + 180.0) % 360.0 - 180.0
        if pmi < pm:
            pm, wc = pmi, float(w[i])
    gm_up, gm_low = math.inf, -math.inf
    rel = (ph + np.pi) / (2 * np.pi)
    for i in np.nonzero(np.diff(np.floor(rel)) != 0)[0]:
        g_db = -20.0 * math.log10(mag[i])
        if g_db > 0:
            gm_up = min(gm_up, g_db)
        else:
            gm_low = max(gm_low, g_db)
    return {"gain_margin_db": gm_up, "gain_margin_low_db": gm_low, "phase_margin_deg": pm, "crossover_rad_s": wc}


def _margins_ok(m: dict, d: Design) -> bool:
    return (m["gain_margin_db"] >= d.gain_margin_min_db and m["gain_margin_low_db"] <= -d.gain_margin_min_db
            and m["phase_margin_deg"] >= d.phase_margin_min_deg)


def design_point(a: float, b: float, d: Design, aero_feedforward: bool, tau: float,
                 alpha_max: float = math.inf) -> dict:
    """Gains of one axis at one design point, with the margins at the nominal and perturbed stiffness.

    ``tau`` is the lag of the point's primary actuator, ``alpha_max`` (rad/s^2) its control authority: ``wn``
    is lowered until the margins hold and ``Kp * authority_error_rad <= alpha_max`` (down to ``wn_min``).
    """
    a_nom = 0.0 if aero_feedforward else a
    spread = AERO_UNCERTAINTY * abs(a)
    wn = d.wn_rad_s
    while True:
        kp, ki, kd = place_pid(a_nom, b, tau, wn, d.zeta, d.integral_ratio)
        cases = [loop_margins(ai, b, tau, kp, ki, kd, d.delay_s)
                 for ai in (a_nom, a_nom - spread, a_nom + spread)]
        worst = {"gain_margin_db": min(c["gain_margin_db"] for c in cases),
                 "gain_margin_low_db": max(c["gain_margin_low_db"] for c in cases),
                 "phase_margin_deg": min(c["phase_margin_deg"] for c in cases),
                 "crossover_rad_s": cases[0]["crossover_rad_s"]}
        ok = _margins_ok(worst, d)
        within = kp * d.authority_error_rad <= alpha_max
        if (ok and within) or wn * 0.9 < d.wn_min_rad_s:
            break
        wn *= 0.9
    poles = closed_loop_poles(a_nom, b, tau, kp, ki, kd)
    return {"kp": kp, "ki": ki, "kd": kd, "wn_rad_s": wn, "a": a, "a_design": a_nom, "b": b, "tau_s": tau,
            "alpha_max_rad_s2": alpha_max, "within_authority": bool(within),
            "margins": worst, "margins_met": ok, "poles": [[float(p.real), float(p.imag)] for p in poles],
            "stable": bool(np.all(poles.real < 0))}


def authority(x: np.ndarray, u: np.ndarray, control: Control, vehicle, env) -> dict:
    """Primary actuator, its lag and the pitch/yaw angular-acceleration authority (rad/s^2) at one point.

    TVC ``l T sin(delta_max)`` plus fins ``E (delta_max,fin - delta_roll)`` (on-board effectiveness models of
    :mod:`gnc.control.allocation`), divided by ``J_N(m)``.
    """
    from gnc.control.allocation import fin_effectiveness
    from gnc.frames import dcm_IB
    from gnc.models.atmosphere import atmosphere_state
    mp = vehicle.mass
    frac = (x[0] - mp.dry_mass_kg) / (mp.wet_mass_kg - mp.dry_mass_kg)
    x_cg = mp.x_cg_dry_m + frac * (mp.x_cg_wet_m - mp.x_cg_dry_m)
    J_N = mp.j_normal_dry_kg_m2 + frac * (mp.j_normal_wet_kg_m2 - mp.j_normal_dry_kg_m2)
    T = float(np.linalg.norm(u))
    a = control.allocation
    rho, _, _, _, a_snd = atmosphere_state(env.atmosphere_code, float(x[I_R]), env.rho0_kg_m3, env.p0_pa,
                                           env.scale_height_m)
    v = np.asarray(x[4:7], float)
    speed = float(np.linalg.norm(v))
    vb = dcm_IB(np.asarray(x[I_Q:I_Q + 4], float)).T @ v
    flow = -vb[0] / speed if speed > 1.0 else 0.0
    f = control.fins
    E, _ = fin_effectiveness(0.5 * rho * speed ** 2, speed / a_snd, flow, f.station_m - x_cg, f.radial_arm_m,
                             f.area_m2, np.asarray(f.mach, float), np.asarray(f.cn_alpha_per_rad, float))
    m_tvc = x_cg * T * math.sin(math.radians(a.gimbal_limit_deg))
    m_fin = abs(E) * math.radians(a.fin_limit_deg - a.roll_fin_share_deg)
    tvc_primary = T >= a.tvc_thrust_threshold_n
    return {"primary": "tvc" if tvc_primary else "fins",
            "tau_s": control.design.tvc_lag_s if tvc_primary else control.design.fin_lag_s,
            "alpha_max_rad_s2": (m_tvc + m_fin) / J_N, "tvc_moment_nm": m_tvc, "fin_moment_nm": m_fin,
            # the undeflected fins' weathervane stiffness: M = E * incidence, incidence = -theta
            "a_fins": -abs(E) / J_N}


def design_altitudes(X: np.ndarray, n: int) -> np.ndarray:
    """``n`` altitudes evenly spread over the reference's altitude range."""
    h = X[:, I_R]
    return np.linspace(float(np.min(h)), float(np.max(h)), n)


def _state_at_altitude(t, X, U, h):
    """Reference state and thrust where the (descending) trajectory passes altitude ``h`` (first passage)."""
    alt = X[:, I_R]
    idx = np.nonzero((alt[:-1] >= h) & (alt[1:] <= h))[0]
    if idx.size == 0:
        i = int(np.argmin(np.abs(alt - h)))
        return X[i].copy(), U[i].copy()
    i = int(idx[0])
    den = alt[i] - alt[i + 1]
    w = 0.0 if den == 0 else (alt[i] - h) / den
    x = (1 - w) * X[i] + w * X[i + 1]
    x[I_Q:I_Q + 4] /= np.linalg.norm(x[I_Q:I_Q + 4])
    return x, (1 - w) * U[i] + w * U[i + 1]


def design_gains(t, X, U, control: Control, vehicle=None, env=None) -> tuple[GainTable, dict]:
    """Design the gain table for the reference ``(t, X, U)``; returns the table and the design record."""
    vehicle = vehicle or load_vehicle()
    env = env or load_environment()
    d = control.design
    params = pack_params(vehicle, env)
    hs = design_altitudes(np.asarray(X), d.points)
    rows = []
    for h in hs:
        x, u = _state_at_altitude(np.asarray(t), np.asarray(X), np.asarray(U), h)
        lin = axis_model(x, u, vehicle.aero.c_ax, params)
        auth = authority(x, u, control, vehicle, env)
        pitch = design_point(lin["a_pitch"] + auth["a_fins"], lin["b_pitch"], d, control.pid.aero_feedforward,
                             auth["tau_s"], auth["alpha_max_rad_s2"])
        yaw = design_point(lin["a_yaw"] + auth["a_fins"], lin["b_yaw"], d, control.pid.aero_feedforward,
                           auth["tau_s"], auth["alpha_max_rad_s2"])
        rows.append({"altitude_m": float(h), "mass_kg": float(x[0]), "speed_m_s": float(np.linalg.norm(x[4:7])),
                     "thrust_n": float(np.linalg.norm(u)), "primary": auth["primary"], "pitch": pitch, "yaw": yaw})
    table = GainTable(
        altitude_m=tuple(float(r["altitude_m"]) for r in rows),
        kp_pitch=tuple(r["pitch"]["kp"] for r in rows), ki_pitch=tuple(r["pitch"]["ki"] for r in rows),
        kd_pitch=tuple(r["pitch"]["kd"] for r in rows),
        kp_yaw=tuple(r["yaw"]["kp"] for r in rows), ki_yaw=tuple(r["yaw"]["ki"] for r in rows),
        kd_yaw=tuple(r["yaw"]["kd"] for r in rows),
        source=f"ground_sim.gain_design, case {d.case}, K = {d.nodes}, {d.points} points, method {d.method}")
    table.validate()
    record = {"settings": asdict(d), "aero_feedforward": control.pid.aero_feedforward,
              "aero_uncertainty": AERO_UNCERTAINTY, "points": rows,
              "all_margins_met": all(r["pitch"]["margins_met"] and r["yaw"]["margins_met"] for r in rows),
              "all_stable": all(r["pitch"]["stable"] and r["yaw"]["stable"] for r in rows)}
    return table, record


# ------------------------------------------------------------------------------------------------ TOML writer
def _fmt(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        v = float(v)
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        if math.isnan(v):
            return "nan"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def write_gain_table(path: str | Path, table: GainTable, record: dict) -> Path:
    """Write ``[gains]`` (read by :func:`gnc.control.params.load_gains`) and the ``[design]`` record."""
    path = Path(path)
    lines = ["# PID gain schedule written by `python -m ground_sim.gain_design` -- do not edit by hand, re-run the tool.",
             f"# {time.strftime('%Y-%m-%d %H:%M:%S')}; units: kp 1/s^2, ki 1/s^3, kd 1/s "
             "(alpha_cmd = kp e + ki int e + kd de, M = J_N alpha_cmd)", "[gains]"]
    for name in ("altitude_m", "kp_pitch", "ki_pitch", "kd_pitch", "kp_yaw", "ki_yaw", "kd_yaw", "source"):
        lines.append(f"{name} = {_fmt(getattr(table, name))}")
    lines += ["", "[design]", "# the settings the tool was run with"]
    for k, v in record["settings"].items():
        lines.append(f"{k} = {_fmt(v)}")
    lines.append(f"aero_feedforward = {_fmt(record['aero_feedforward'])}")
    lines.append(f"aero_uncertainty = {_fmt(record['aero_uncertainty'])}")
    lines.append(f"all_margins_met = {_fmt(record['all_margins_met'])}")
    lines.append(f"all_stable = {_fmt(record['all_stable'])}")
    for r in record["points"]:
        lines += ["", "[[design.point]]"]
        for k in ("altitude_m", "mass_kg", "speed_m_s", "thrust_n", "primary"):
            lines.append(f"{k} = {_fmt(r[k])}")
        for ax in ("pitch", "yaw"):
            p = r[ax]
            for k in ("a", "a_design", "b", "tau_s", "alpha_max_rad_s2", "wn_rad_s", "within_authority",
                      "margins_met", "stable"):
                lines.append(f"{ax}_{k} = {_fmt(p[k])}")
            for k, v in p["margins"].items():
                lines.append(f"{ax}_{k} = {_fmt(v)}")
            lines.append(f"{ax}_poles = {_fmt([list(x) for x in p['poles']])}")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    return path


def reference_trajectory(case: str, nodes: int):
    """Cold guidance solve of the design case from the scenario's initial state: ``(t, X, U)``."""
    from gnc.guidance.problem import GuidanceProblem
    from gnc.guidance.scvx import SCvxGuidance
    pr = GuidanceProblem.from_files(case, nodes=nodes)
    x0, q0_fixed = pr.initial_state()
    res = SCvxGuidance(pr).solve(x0, q0_fixed)
    if res.X.size == 0:
        raise RuntimeError(f"guidance for the design case {case} failed: {res.status} ({res.message})")
    return res.t_s, res.X, res.U, res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m ground_sim.gain_design", description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", type=Path, default=None, help="control TOML (default: gnc/control/data/control.toml)")
    ap.add_argument("--out", type=Path, default=None, help="gain table to write (default: the shipped gains.toml)")
    ap.add_argument("--case", default=None, help="override the design case")
    ap.add_argument("--points", type=int, default=None, help="override the number of altitude points")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args(argv)
    try:
        control = load_control(args.config)
        if args.case or args.points:
            import dataclasses
            d = dataclasses.replace(control.design, **({"case": args.case} if args.case else {}),
                                    **({"points": args.points} if args.points else {}))
            d.validate()
            control = dataclasses.replace(control, design=d)
        t, X, U, res = reference_trajectory(control.design.case, control.design.nodes)
        table, record = design_gains(t, X, U, control)
        out = write_gain_table(args.out or gains_path(), table, record)
    except (ValueError, RuntimeError, FileNotFoundError) as exc:
        print(f"ground_sim.gain_design: error: {exc}", file=sys.stderr)
        return 2
    summary = {"out": str(out), "case": control.design.case, "guidance_status": res.status,
               "points": len(table.altitude_m), "all_margins_met": record["all_margins_met"],
               "all_stable": record["all_stable"],
               "altitude_m": list(table.altitude_m), "kp_pitch": list(table.kp_pitch),
               "ki_pitch": list(table.ki_pitch), "kd_pitch": list(table.kd_pitch),
               "min_phase_margin_deg": min(r[a]["margins"]["phase_margin_deg"] for r in record["points"]
                                           for a in ("pitch", "yaw")),
               "min_gain_margin_db": min(r[a]["margins"]["gain_margin_db"] for r in record["points"]
                                         for a in ("pitch", "yaw"))}
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"gain table for {summary['case']} ({summary['points']} altitude points) -> {out}")
        print(f"  margins met everywhere: {summary['all_margins_met']}, all stable: {summary['all_stable']}; "
              f"worst PM {summary['min_phase_margin_deg']:.1f} deg, worst GM {summary['min_gain_margin_db']:.1f} dB")
        for r in record["points"]:
            p = r["pitch"]
            print(f"  h = {r['altitude_m']:8.0f} m  a = {p['a']:+.3g} 1/s^2  wn = {p['wn_rad_s']:.2f}  "
                  f"{r['primary']:4s} amax = {p['alpha_max_rad_s2']:.3g}  Kp = {p['kp']:.3g}  Ki = {p['ki']:.3g}  Kd = {p['kd']:.3g}  PM = {p['margins']['phase_margin_deg']:.1f}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
