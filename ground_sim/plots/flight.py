"""Plots of one closed-loop flight (``rlv sim``, ``rlv hil run``): plan against flown, limits drawn, mode changes
marked.

A flight is a :class:`FlightRecord` (truth and flight-software telemetry as named columns, the mode transitions,
the limits that apply), made from an in-process result (:func:`record_from_sil`) or from the files of an HIL
``--out`` folder (:func:`record_from_hil_dir`), so both commands draw the same figures:

* ``trajectory.png``  altitude against downrange, flown and planned; the ground track on equal axes with the
  plan, and a zoom of the last kilometre on equal axes with the landing-goal circle;
* ``altitude_velocity.png``  altitude against speed, flown and planned;
* ``deflections.png``  TVC gimbal and fin angles, commanded and achieved, with the command and actuator limits;
* ``thrust.png``  reference, command and delivered thrust with T_max, the throttle floor and the TVC threshold;
* ``attitude.png``  tilt from the vertical (Eq. 7) with the tilt limit, and |omega_B| with the rate limit.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ground_sim.plots.common import limit_lines, mark_modes, new_figure, save

__all__ = ["FlightLimits", "FlightRecord", "record_from_sil", "record_from_hil_dir", "default_limits", "tilt_deg",
           "flight_figures", "plot_flight", "FLIGHT_PLOTS", "LANDING_GOAL_M"]

FLIGHT_PLOTS = ("trajectory", "altitude_velocity", "deflections", "thrust", "attitude")
#: landing goal radius drawn on the ground-track zoom (``rlv sim``'s goal, ground_sim.commands.sim)
LANDING_GOAL_M = 10.0


@dataclass(frozen=True)
class FlightLimits:
    """The limits drawn on the flight plots (SI, degrees where named)."""
    gimbal_cmd_deg: float        # flight-software allocation limit (gnc/control/data/control.toml)
    gimbal_actuator_deg: float   # truth actuator position limit (ground_sim/data/plant.toml)
    fin_cmd_deg: float
    fin_actuator_deg: float
    thrust_max_n: float          # vehicle T_max (gnc/data/vehicle.toml)
    thrust_floor_vac_n: float    # engine deep-throttle floor (vacuum), 0 = none
    tvc_threshold_n: float       # allocation: TVC first above this net thrust (Fig. 9)
    tilt_max_deg: float          # Eq. 7 tilt limit of the guidance
    omega_max_deg_s: float       # Eq. 8 rate limit of the guidance


def default_limits(control=None, vehicle=None, plant_cfg=None) -> FlightLimits:
    """The limits from the given (or shipped) control, vehicle and plant parameters."""
    from gnc import config
    from gnc.control.params import load_control
    from ground_sim.plant.config import load_plant_config
    control = control or load_control()
    vehicle = vehicle or config.load_vehicle()
    act = (plant_cfg or load_plant_config()).actuators
    al = control.allocation
    return FlightLimits(gimbal_cmd_deg=al.gimbal_limit_deg, gimbal_actuator_deg=act.tvc.limit_deg,
                        fin_cmd_deg=al.fin_limit_deg, fin_actuator_deg=act.fins.limit_deg,
                        thrust_max_n=vehicle.engine.thrust_max_n, thrust_floor_vac_n=vehicle.engine.thrust_vac_min_n,
                        tvc_threshold_n=al.tvc_thrust_threshold_n, tilt_max_deg=vehicle.limits.tilt_max_deg,
                        omega_max_deg_s=vehicle.limits.omega_max_deg_s)


@dataclass
class FlightRecord:
    """One flight as named columns: ``truth`` (plant, :data:`ground_sim.plant.plant.TELEMETRY_COLUMNS`),
    ``telemetry`` (flight software, :data:`flight_sw.telemetry.COLUMNS`), the mode ``transitions``
    (``[{"t_s", "from", "to", "reason"}]``) and the :class:`FlightLimits`."""
    case: str
    truth: dict
    telemetry: dict
    transitions: list = field(default_factory=list)
    limits: FlightLimits | None = None


def record_from_sil(result) -> FlightRecord:
    """A :class:`FlightRecord` of an in-process flight (:class:`ground_sim.sil.SilResult`)."""
    fsw = result.fsw
    truth = {c: result.truth[:, i] for i, c in enumerate(result.truth_columns)}
    return FlightRecord(case=result.summary.get("case", ""), truth=truth, telemetry=fsw.telemetry.as_dict(),
                        transitions=fsw.modes.log(), limits=default_limits(fsw.control, fsw.vehicle))


def _read_csv(path: Path) -> dict:
    with open(path) as fh:
        names = fh.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if data.size == 0:
        data = np.empty((0, len(names)))
    return {n: data[:, i] for i, n in enumerate(names)}


def record_from_hil_dir(out: Path, case: str = "") -> FlightRecord:
    """A :class:`FlightRecord` from an ``rlv hil run --out`` folder (``truth.csv``, ``fsw_telemetry.csv``,
    ``fsw_summary.json``).  Raises ``FileNotFoundError`` when a CSV is missing."""
    out = Path(out)
    truth = _read_csv(out / "truth.csv")
    tel = _read_csv(out / "fsw_telemetry.csv")
    transitions = []
    try:
        fs = json.loads((out / "fsw_summary.json").read_text())
        transitions = (fs.get("fsw") or {}).get("transitions") or []
        case = case or fs.get("case") or ""
    except (OSError, ValueError):
        pass
    return FlightRecord(case=case, truth=truth, telemetry=tel, transitions=transitions, limits=default_limits())


def tilt_deg(q: np.ndarray) -> np.ndarray:
    """Tilt of ``x_B`` from the vertical ``x_I`` in degrees (Eq. 7), rows of scalar-last ``q_BI``
    (vectorised :func:`gnc.frames.tilt_angle`)."""
    q = np.atleast_2d(q)
    return np.degrees(np.arccos(np.clip(1.0 - 2.0 * (q[:, 1] ** 2 + q[:, 2] ** 2), -1.0, 1.0)))


def _col(d: dict, name: str) -> np.ndarray:
    v = d.get(name)
    return np.asarray(v, float) if v is not None else np.full(len(next(iter(d.values()), [])), np.nan)


def _trajectory(rec: FlightRecord):
    tr, tel = rec.truth, rec.telemetry
    fig, ax = new_figure(1, 3, figsize=(15, 4.8))
    down = np.hypot(_col(tr, "r_y_m"), _col(tr, "r_z_m"))
    ref_down = np.hypot(_col(tel, "ref_r_y_m"), _col(tel, "ref_r_z_m"))
    ax[0].plot(down / 1e3, _col(tr, "r_x_m") / 1e3, label="flown (truth)")
    ax[0].plot(ref_down / 1e3, _col(tel, "ref_r_x_m") / 1e3, "--", label="plan (reference in use)")
    _mode_points(ax[0], rec, lambda i: (down[i] / 1e3, _col(tr, "r_x_m")[i] / 1e3))
    ax[0].plot([0], [0], "k*", ms=10, label="landing site")
    ax[0].set(xlabel="horizontal distance from the pad [km]", ylabel="altitude x_I [km]",
              title=f"{rec.case}: trajectory")
    for a, zoom in ((ax[1], False), (ax[2], True)):
        sel = _col(tr, "r_x_m") <= 1000.0 if zoom else slice(None)
        rsel = _col(tel, "ref_r_x_m") <= 1000.0 if zoom else slice(None)
        a.plot(_col(tr, "r_z_m")[sel], _col(tr, "r_y_m")[sel], label="flown")
        a.plot(_col(tel, "ref_r_z_m")[rsel], _col(tel, "ref_r_y_m")[rsel], "--", label="plan")
        a.plot([0], [0], "k*", ms=10, label="landing site")
        if zoom:
            th = np.linspace(0, 2 * np.pi, 100)
            a.plot(LANDING_GOAL_M * np.cos(th), LANDING_GOAL_M * np.sin(th), color="tab:green", lw=1,
                   label=f"landing goal {LANDING_GOAL_M:g} m")
            z, y = _col(tr, "r_z_m"), _col(tr, "r_y_m")
            if z.size:
                a.plot([z[-1]], [y[-1]], "rx", ms=8, label="end of flight")
        a.set_aspect("equal", adjustable="datalim")
        a.set(xlabel="z_I [m]", ylabel="y_I [m]",
              title="ground track below 1 km (equal axes)" if zoom else "ground track (equal axes)")
    for a in ax:
        a.grid(True, alpha=0.3)
        a.legend(fontsize=7)
    return fig


def _mode_points(ax, rec, xy) -> None:
    t = _col(rec.truth, "t_s")
    if not t.size:
        return
    from ground_sim.plots.common import MODE_COLOURS
    for tr in rec.transitions:
        i = int(np.clip(np.searchsorted(t, tr["t_s"]), 0, t.size - 1))
        x, y = xy(i)
        ax.plot([x], [y], "o", color=MODE_COLOURS.get(tr["to"], "k"), ms=6, label=f"-> {tr['to']} ({tr['t_s']:.1f} s)")


def _altitude_velocity(rec: FlightRecord):
    tr, tel = rec.truth, rec.telemetry
    fig, ax = new_figure(figsize=(6.5, 4.8))
    speed = np.sqrt(sum(_col(tr, f"v_{a}_m_s") ** 2 for a in "xyz"))
    ref_speed = np.sqrt(sum(_col(tel, f"ref_v_{a}_m_s") ** 2 for a in "xyz"))
    ax.plot(speed, _col(tr, "r_x_m") / 1e3, label="flown (truth)")
    ax.plot(ref_speed, _col(tel, "ref_r_x_m") / 1e3, "--", label="plan (reference in use)")
    _mode_points(ax, rec, lambda i: (speed[i], _col(tr, "r_x_m")[i] / 1e3))
    ax.set(xlabel="|v| [m/s]", ylabel="altitude x_I [km]", title=f"{rec.case}: altitude against speed")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    return fig


def _deflections(rec: FlightRecord):
    tr, tel, lim = rec.truth, rec.telemetry, rec.limits
    t, tt = _col(tr, "t_s"), _col(tel, "t_s")
    fig, ax = new_figure(2, 1, figsize=(8, 6.5), sharex=True)
    for a, name in (("y", "gimbal y"), ("z", "gimbal z")):
        ax[0].plot(tt, np.degrees(_col(tel, f"gimbal_{a}_rad")), lw=0.8, label=f"{name} commanded")
        ax[0].plot(t, np.degrees(_col(tr, f"gimbal_{a}_rad")), lw=1.2, alpha=0.8, label=f"{name} achieved")
    limit_lines(ax[0], lim.gimbal_cmd_deg, f"command limit +-{lim.gimbal_cmd_deg:g} deg", symmetric=True)
    if lim.gimbal_actuator_deg != lim.gimbal_cmd_deg:
        limit_lines(ax[0], lim.gimbal_actuator_deg, f"actuator limit +-{lim.gimbal_actuator_deg:g} deg",
                    symmetric=True, colour="k")
    ax[0].set(ylabel="TVC gimbal [deg]", title=f"{rec.case}: control deflections")
    for k in range(1, 5):
        ax[1].plot(t, np.degrees(_col(tr, f"fin{k}_rad")), lw=1.0, label=f"fin {k} achieved")
    limit_lines(ax[1], lim.fin_cmd_deg, f"command limit +-{lim.fin_cmd_deg:g} deg", symmetric=True)
    limit_lines(ax[1], lim.fin_actuator_deg, f"actuator limit +-{lim.fin_actuator_deg:g} deg", symmetric=True,
                colour="k")
    ax[1].set(xlabel="t [s]", ylabel="fins [deg]")
    for a in ax:
        mark_modes(a, rec.transitions)
        a.grid(True, alpha=0.3)
        a.legend(fontsize=7, ncol=3, loc="lower left")
    return fig


def _thrust(rec: FlightRecord):
    tr, tel, lim = rec.truth, rec.telemetry, rec.limits
    fig, ax = new_figure(figsize=(8, 4.2))
    ax.plot(_col(tel, "t_s"), _col(tel, "thrust_ref_net_n") / 1e3, label="plan |T| (net)")
    ax.plot(_col(tel, "t_s"), _col(tel, "thrust_cmd_net_n") / 1e3, lw=0.8, label="commanded (net)")
    ax.plot(_col(tr, "t_s"), _col(tr, "thrust_net_n") / 1e3, lw=1.2, alpha=0.8, label="delivered (net, truth)")
    limit_lines(ax, lim.thrust_max_n / 1e3, f"T_max {lim.thrust_max_n / 1e3:g} kN")
    if lim.thrust_floor_vac_n > 0:
        limit_lines(ax, lim.thrust_floor_vac_n / 1e3, f"throttle floor {lim.thrust_floor_vac_n / 1e3:.0f} kN (vacuum)",
                    colour="tab:orange")
    limit_lines(ax, lim.tvc_threshold_n / 1e3, f"TVC / fins threshold {lim.tvc_threshold_n / 1e3:g} kN",
                colour="tab:gray")
    mark_modes(ax, rec.transitions)
    ax.set(xlabel="t [s]", ylabel="thrust [kN]", title=f"{rec.case}: thrust magnitude")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="upper center")
    return fig


def _attitude(rec: FlightRecord):
    tr, lim = rec.truth, rec.limits
    t = _col(tr, "t_s")
    q = np.column_stack([_col(tr, f"q{i}") for i in range(1, 5)])
    omega = np.sqrt(sum(_col(tr, f"omega_{a}_rad_s") ** 2 for a in "xyz"))
    fig, ax = new_figure(2, 1, figsize=(8, 6), sharex=True)
    ax[0].plot(t, tilt_deg(q) if t.size else t, label="tilt of x_B from vertical (truth)")
    limit_lines(ax[0], lim.tilt_max_deg, f"tilt limit {lim.tilt_max_deg:g} deg (Eq. 7)")
    ax[0].set(ylabel="tilt [deg]", title=f"{rec.case}: attitude")
    ax[1].plot(t, np.degrees(omega), label="|omega_B| (truth)")
    limit_lines(ax[1], lim.omega_max_deg_s, f"rate limit {lim.omega_max_deg_s:g} deg/s (Eq. 8)")
    ax[1].set(xlabel="t [s]", ylabel="|omega_B| [deg/s]")
    for a in ax:
        mark_modes(a, rec.transitions)
        a.grid(True, alpha=0.3)
        a.legend(fontsize=7, loc="center right")
    return fig


_BUILDERS = {"trajectory": _trajectory, "altitude_velocity": _altitude_velocity, "deflections": _deflections,
             "thrust": _thrust, "attitude": _attitude}


def flight_figures(rec: FlightRecord) -> dict:
    """``{name: Figure}`` for every plot of :data:`FLIGHT_PLOTS`.

    Parameters
    ----------
    rec : FlightRecord
        The flight (``limits`` filled in with :func:`default_limits` when None).

    Returns
    -------
    dict of str to matplotlib.figure.Figure
    """
    if rec.limits is None:
        rec.limits = default_limits()
    return {name: _BUILDERS[name](rec) for name in FLIGHT_PLOTS}


def plot_flight(out: Path, rec_or_result) -> list[Path]:
    """Write the flight plots (``<name>.png`` for :data:`FLIGHT_PLOTS`) into ``out``.

    Parameters
    ----------
    out : Path
        Folder (created).
    rec_or_result : FlightRecord or ground_sim.sil.SilResult
        The flight.

    Returns
    -------
    list of Path
        The files written.
    """
    rec = rec_or_result if isinstance(rec_or_result, FlightRecord) else record_from_sil(rec_or_result)
    return [save(fig, Path(out) / f"{name}.png") for name, fig in flight_figures(rec).items()]
