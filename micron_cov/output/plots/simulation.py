"""Figures of the direct simulation (``micron-cov simulate --plot``): the report's error histories.

The report's Figs. 2.2-2, 2.4-2 and 2.4-3 show one trial's signed navigation errors against
time; here in the 3 × 3 layout of every navigation figure (ψ, velocity, position error in
rows; north, east, down in columns). An ensemble's figure shows the RMS over its trials and,
when given, ``propagate``'s √diag P beside it.
"""

from __future__ import annotations

import numpy as np

from ...units import display_factor
from .layout import (
    AXIS_NAMES,
    NAV_STATES,
    figure_legend,
    mark_boundaries,
    nav_figure,
    readable_ticks,
    save,
    time_unit,
    value_limits,
)

__all__ = ["simulation_figure", "plot_simulation", "ensemble_figure", "plot_ensemble"]

#: What each row of the figure shows.
_ROW_NAMES = {"psi": "ψ", "dv": "velocity error", "dr": "position error"}


def _panel_title(name, prefix=""):
    row, axis = name.split("_")
    return f"{prefix}{AXIS_NAMES[axis]} {_ROW_NAMES[row]}"


def _finish(fig, panels, times, motion, title):
    """Time axis, segment boundaries of the motion, legend and title."""
    t_end = float(times[-1])
    factor, t_name = time_unit(t_end)
    for k, ax in enumerate(panels):
        ax.grid(True, alpha=0.3)
        readable_ticks(ax.yaxis)
        if k >= 6:
            ax.set_xlabel(f"time [{t_name}]")
    n_marks = mark_boundaries(panels, motion, factor, t_end) if motion is not None else 0
    panels[0].set_xlim(0.0, t_end / factor)
    handles, _ = panels[0].get_legend_handles_labels()
    if handles or n_marks:
        figure_legend(fig, panels)
    fig.suptitle(title)
    return factor


def simulation_figure(times, errors, states, title, motion=None):
    """One trial's signed ψ, velocity and position errors against time (the report's error figures).

    Parameters
    ----------
    times : ndarray, shape (n,) [s]
        Output times.
    errors : ndarray, shape (n, 9) [rad, m/s, m]
        Signed errors in :data:`~.layout.NAV_STATES` order.
    states : sequence of StateInfo
        The nine navigation states with their display units.
    title : str
        Figure title.
    motion : Motion, optional
        The true motion; its segment boundaries are marked.

    Returns
    -------
    matplotlib Figure
        Nine panels.
    """
    fig, panels = nav_figure()
    factor, _ = time_unit(float(times[-1]))
    units = {s.name: s.unit for s in states}
    for j, (name, ax) in enumerate(zip(NAV_STATES, panels)):
        y = np.asarray(errors)[:, j] / display_factor(units[name])
        ax.plot(np.asarray(times) / factor, y, lw=1.2, color="tab:blue")
        ax.axhline(0.0, color="0.5", lw=0.6)
        ax.set_title(_panel_title(name), fontsize=10)
        ax.set_ylabel(units[name])
    _finish(fig, panels, times, motion, title)
    return fig


def plot_simulation(path, times, errors, states, title, motion=None):
    """Write :func:`simulation_figure` as PNG.

    Parameters
    ----------
    path : path-like
        PNG to write.
    times : ndarray, shape (n,) [s]
        Output times.
    errors : ndarray, shape (n, 9) [rad, m/s, m]
        Signed errors.
    states : sequence of StateInfo
        Navigation states with display units.
    title : str
        Figure title.
    motion : Motion, optional
        The true motion (segment boundaries marked).

    Returns
    -------
    path-like
        ``path``.
    """
    return save(simulation_figure(times, errors, states, title, motion), path)


def ensemble_figure(times, rms, states, title, sigma=None, trials=None, motion=None, band=None):
    """An ensemble's RMS over trials against time, with the covariance's σ and its sampling band.

    The band is where the RMS of that many trials falls with the band's probability if the
    errors are zero-mean Gaussian with the covariance's σ (the χ² band of ``montecarlo.csv``,
    :func:`micron_cov.analysis.montecarlo.rms_band`): an RMS inside it agrees with σ.

    Parameters
    ----------
    times : ndarray, shape (n,) [s]
        Output times.
    rms : ndarray, shape (n, 9) [rad, m/s, m]
        RMS over trials.
    states : sequence of StateInfo
        Navigation states with display units.
    title : str
        Figure title.
    sigma : ndarray, shape (n, 9), optional [rad, m/s, m]
        √diag P of ``propagate`` at the same times.
    trials : int, optional
        Number of trials (legend).
    motion : Motion, optional
        The true motion (segment boundaries marked).
    band : tuple, optional
        ``(lo, hi, level)``: the sampling band's limits, shape (n, 9) [rad, m/s, m], and its
        two-sided probability [-], shaded behind the curves.

    Returns
    -------
    matplotlib Figure
        Nine panels.
    """
    fig, panels = nav_figure()
    factor, _ = time_unit(float(times[-1]))
    units = {s.name: s.unit for s in states}
    t = np.asarray(times) / factor
    label = f"RMS of {trials} trials" if trials else "RMS over trials"
    for j, (name, ax) in enumerate(zip(NAV_STATES, panels)):
        scale = display_factor(units[name])
        y = np.asarray(rms)[:, j] / scale
        top = float(y.max())
        if band is not None:
            lo, hi, level = band
            hi_j = np.asarray(hi)[:, j] / scale
            ax.fill_between(
                t,
                np.asarray(lo)[:, j] / scale,
                hi_j,
                color="tab:orange",
                alpha=0.2,
                lw=0,
                label=f"{100 * level:g}% sampling band of {trials or 'N'} trials",
            )
            top = max(top, float(hi_j.max()))
        ax.plot(t, y, lw=1.2, color="tab:blue", label=label)
        if sigma is not None:
            s = np.asarray(sigma)[:, j] / scale
            ax.plot(t, s, lw=1.0, ls="--", color="tab:orange", label="σ of propagate")
            top = max(top, float(s.max()))
        ax.set_title(_panel_title(name, "RMS "), fontsize=10)
        ax.set_ylabel(units[name])
        value_limits(ax, top)
    _finish(fig, panels, times, motion, title)
    return fig


def plot_ensemble(path, times, rms, states, title, sigma=None, trials=None, motion=None, band=None):
    """Write :func:`ensemble_figure` as PNG.

    Parameters
    ----------
    path : path-like
        PNG to write.
    times : ndarray, shape (n,) [s]
        Output times.
    rms : ndarray, shape (n, 9) [rad, m/s, m]
        RMS over trials.
    states : sequence of StateInfo
        Navigation states with display units.
    title : str
        Figure title.
    sigma : ndarray, shape (n, 9), optional [rad, m/s, m]
        √diag P of ``propagate``.
    trials : int, optional
        Number of trials.
    motion : Motion, optional
        The true motion.
    band : tuple, optional
        ``(lo, hi, level)``: the sampling band (:func:`ensemble_figure`).

    Returns
    -------
    path-like
        ``path``.
    """
    return save(ensemble_figure(times, rms, states, title, sigma, trials, motion, band), path)
