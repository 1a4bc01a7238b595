"""RMS histories of one or more covariance runs in the report's 3 × 3 layout."""

from __future__ import annotations

import numpy as np

from ...units import display_factor
from .layout import (
    NAV_STATES,
    mark_boundaries,
    mark_events,
    nav_figure,
    nav_title,
    readable_ticks,
    save,
    time_unit,
    value_limits,
)

__all__ = ["plot_rms", "rms_figure", "mark_updates", "UPDATE_LABEL"]


def rms_figure(results, labels=None, title=None):
    """The figure of :func:`plot_rms`, not yet written (to inspect or write elsewhere).

    Parameters
    ----------
    results : Result or sequence of Result
        One or more runs to overlay (e.g. both models).
    labels : sequence of str, optional
        Legend entries, one per result.
    title : str, optional
        Figure title; default the scenario name.

    Returns
    -------
    matplotlib Figure
        Nine panels in :data:`~.layout.NAV_STATES` order.
    """
    results = [results] if not isinstance(results, (list, tuple)) else list(results)
    fig, panels = nav_figure()
    t_end = max(float(r.times[-1]) for r in results)
    factor, t_name = time_unit(t_end)
    for k, (name, ax) in enumerate(zip(NAV_STATES, panels)):
        top = 0.0
        for r_i, result in enumerate(results):
            t = result.times / factor
            j = result.index(name)
            unit = result.states[j].unit
            y = result.rms[:, j] / display_factor(unit)
            ax.plot(t, y, lw=1.2, label=labels[r_i] if labels else None)
            top = max(top, float(y.max()))
        ax.set_title(nav_title(name), fontsize=10)
        ax.set_ylabel(unit)
        ax.grid(True, alpha=0.3)
        readable_ticks(ax.yaxis)
        value_limits(ax, top)
        if k >= 6:
            ax.set_xlabel(f"time [{t_name}]")
    ax0 = panels[0]
    scenario = results[0].scenario
    n_marks = mark_events(panels, scenario.events, factor)
    n_marks += mark_boundaries(panels, scenario.trajectory, factor, t_end)
    n_marks += mark_updates(panels, getattr(results[0], "updates", ()), factor)
    ax0.set_xlim(0.0, t_end / factor)
    if labels or n_marks:
        ax0.legend(fontsize=8)
    fig.suptitle(title or scenario.name)
    return fig


#: Legend entry of the measurement-update marks.
UPDATE_LABEL = "measurement update"


def mark_updates(axes, updates, factor):
    """Mark the measurement-update times with a rug of short ticks along the foot of every panel.

    A tick per update time, in axes coordinates (the bottom 3 % of the panel), thin and light,
    so that thousands of updates (one every 10 s for 12 h) read as a band without hiding the curves.

    Parameters
    ----------
    axes : iterable of matplotlib Axes
        Every panel with a time axis; the first carries the legend label.
    updates : sequence of UpdateRecord
        The run's updates (their ``time`` [s]).
    factor : float [s]
        Seconds per unit of the time axis.

    Returns
    -------
    int
        Number of distinct update times marked.
    """
    times = np.unique([u.time for u in updates]) / factor if updates else np.zeros(0)
    if not times.size:
        return 0
    dense = times.size >= 200  # thousands of ticks merge into a light band
    for k, ax in enumerate(axes):
        ax.vlines(
            times,
            0.0,
            0.03,
            transform=ax.get_xaxis_transform(),
            colors="tab:green",
            alpha=0.25 if dense else 0.6,
            linewidth=0.4 if dense else 0.8,
            label=UPDATE_LABEL if k == 0 else None,
        )
    return int(times.size)


def plot_rms(path, results, labels=None, title=None):
    """RMS ψ, velocity and position histories in the report's layout (3 × 3 panels).

    Times are in s, min or hr after the run's length (:func:`~.layout.time_unit`);
    attitude changes and the segment boundaries of a trajectory of the (first)
    scenario are marked on every panel, and the measurement updates of an aided
    (first) run as a rug of ticks along the foot of each panel.

    Parameters
    ----------
    path : path-like
        PNG to write.
    results : Result or sequence of Result
        One or more runs to overlay (e.g. both models).
    labels : sequence of str, optional
        Legend entries, one per result.
    title : str, optional
        Figure title; default the scenario name.

    Returns
    -------
    path-like
        ``path``.
    """
    return save(rms_figure(results, labels, title), path)
