"""Shared figure helpers: figures without pyplot's global state, limit lines, mode-change markers.

Figures are :class:`matplotlib.figure.Figure` objects built directly (no ``pyplot``): no global figure registry,
nothing to close, safe from any thread, and no interactive backend is ever selected.  Every builder in this
package returns its figure so that tests (``tests/unit/ground_sim/plots``) and the HTML report can inspect or
embed it; :func:`save` writes it.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

__all__ = ["new_figure", "save", "limit_lines", "mark_modes", "integer_counts", "grid_and_legend", "MODE_COLOURS",
           "LIMIT_STYLE"]

#: one colour per flight-software mode label (flight_sw.modes.Mode.label)
MODE_COLOURS = {"entry": "tab:gray", "powered_descent": "tab:blue", "terminal": "tab:purple",
                "touchdown": "tab:green", "safe": "tab:red"}
#: the look of every limit / bound line (tests find limits by their label, which always says what they are)
LIMIT_STYLE = {"color": "tab:red", "ls": "--", "lw": 1.0}


def new_figure(nrows: int = 1, ncols: int = 1, figsize=(7.0, 4.0), **subplot_kw):
    """A new figure and its axes (``squeeze`` as :meth:`Figure.subplots`).

    Parameters
    ----------
    nrows, ncols : int
        Grid of axes.
    figsize : tuple of float
        Inches.
    **subplot_kw
        Passed to :meth:`matplotlib.figure.Figure.subplots` (``sharex``, ...).

    Returns
    -------
    (Figure, Axes or ndarray of Axes)
    """
    fig = Figure(figsize=figsize, layout="constrained")
    return fig, fig.subplots(nrows, ncols, **subplot_kw)


def save(fig: Figure, path: Path, dpi: int = 110) -> Path:
    """Write ``fig`` as PNG to ``path`` (parents created); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path


def limit_lines(ax, value: float, label: str, *, symmetric: bool = False, vertical: bool = False,
                colour: str | None = None) -> None:
    """Dashed line(s) at a limit ``value`` (and ``-value`` when ``symmetric``), labelled once."""
    style = dict(LIMIT_STYLE)
    if colour is not None:
        style["color"] = colour
    draw = ax.axvline if vertical else ax.axhline
    for i, v in enumerate((value, -value) if symmetric else (value,)):
        draw(v, label=label if i == 0 else None, **style)


def mark_modes(ax, transitions, *, text: bool = True) -> None:
    """A vertical line at every mode change (``[{"t_s", "from", "to", ...}]``), coloured by the new mode and,
    with ``text``, labelled with its name at the top of the axes."""
    for tr in transitions or ():
        t = tr.get("t_s")
        if t is None or not np.isfinite(t):
            continue
        c = MODE_COLOURS.get(tr.get("to"), "k")
        ax.axvline(t, color=c, lw=0.8, ls=":", alpha=0.9)
        if text:
            ax.text(t, 0.98, f" {tr.get('to')}", color=c, rotation=90, va="top", ha="left", fontsize=7,
                    transform=ax.get_xaxis_transform())


def integer_counts(ax) -> None:
    """Count axes show whole numbers only (a histogram of runs has no 2.5 runs)."""
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))


def grid_and_legend(axes, **legend_kw) -> None:
    """A light grid and a legend (``fontsize`` 7 unless ``legend_kw`` says otherwise) on each of ``axes``.

    Parameters
    ----------
    axes : iterable of matplotlib Axes
        The panels of one figure.
    **legend_kw
        Passed to ``Axes.legend``.
    """
    legend_kw.setdefault("fontsize", 7)
    for a in axes:
        a.grid(True, alpha=0.3)
        a.legend(**legend_kw)
