"""RMS histories of one or more covariance runs in the report's 3 × 3 layout."""

from __future__ import annotations

import numpy as np

from ...units import display_factor
from .layout import (
    NAV_STATES,
    figure_legend,
    mark_boundaries,
    mark_events,
    nav_figure,
    nav_title,
    readable_ticks,
    save,
    time_unit,
    value_limits,
)

__all__ = ["plot_rms", "rms_figure", "mark_updates", "UPDATE_LABEL", "DENSE_UPDATES", "STRIP_BINS"]


def rms_figure(results, labels=None, title=None):
    """The figure of :func:`plot_rms`, not yet written (to inspect or write elsewhere).

    Parameters
    ----------
    results : Result or sequence of Result
        One or more runs to overlay (e.g. both models).
    labels : sequence of str, optional
        Legend entries, one per result.
    title : str, optional
        Figure title; default the scenario name and the model(s).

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
        figure_legend(fig, panels)
    models = list(dict.fromkeys(r.model for r in results))
    fig.suptitle(title or f"{scenario.name} ({', '.join(models)})")
    return fig


#: Legend entry of the measurement-update marks.
UPDATE_LABEL = "measurement update"


#: Update times from which the marks are a density strip instead of one tick per update.
DENSE_UPDATES = 200
#: Bins of the density strip across the time axis.
STRIP_BINS = 240


def _interval_text(seconds):
    """``10 s``, ``5 min``, ``1 hr``: the spacing of the updates in the unit that reads best."""
    for factor, name in ((3600.0, "hr"), (60.0, "min")):
        if seconds >= factor:
            return f"{seconds / factor:.3g} {name}"
    return f"{seconds:.3g} s"


def mark_updates(axes, updates, factor):
    """Mark the measurement-update times along the foot of every panel: a rug, or a density strip.

    Up to :data:`DENSE_UPDATES` distinct times: a rug of short ticks in the bottom 3 % of the
    panel, one collection per panel. From there on ticks would merge into a solid band, so the
    times are a density strip instead: the bottom 3 % of the panel cut into :data:`STRIP_BINS`
    bins of time, each shaded by the number of updates in it (darkest: the busiest bin), one
    collection per panel; its legend entry gives the number of updates and their median spacing.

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
    seconds = np.unique([u.time for u in updates]) if updates else np.zeros(0)
    times = seconds / factor
    if not times.size:
        return 0
    if times.size < DENSE_UPDATES:
        for k, ax in enumerate(axes):
            ax.vlines(
                times,
                0.0,
                0.03,
                transform=ax.get_xaxis_transform(),
                colors="tab:green",
                alpha=0.6,
                linewidth=0.8,
                label=UPDATE_LABEL if k == 0 else None,
            )
        return int(times.size)
    from matplotlib.collections import PolyCollection
    from matplotlib.colors import to_rgba

    counts, edges = np.histogram(times, STRIP_BINS, range=(0.0, float(times[-1])))
    shade = counts / counts.max()
    keep = counts > 0
    boxes = [[(a, 0.0), (b, 0.0), (b, 0.03), (a, 0.03)] for a, b in zip(edges[:-1][keep], edges[1:][keep])]
    colours = [to_rgba("tab:green", 0.15 + 0.6 * x) for x in shade[keep]]
    label = f"{UPDATE_LABEL}s: {times.size}, every {_interval_text(float(np.median(np.diff(seconds))))}"
    for k, ax in enumerate(axes):
        strip = PolyCollection(
            boxes,
            facecolors=colours,
            edgecolors="none",
            transform=ax.get_xaxis_transform(),
            label=label if k == 0 else None,
        )
        ax.add_collection(strip, autolim=False)
    return int(times.size)


def plot_rms(path, results, labels=None, title=None):
    """RMS ψ, velocity and position histories in the report's layout (3 × 3 panels).

    Times are in s, min or hr after the run's length (:func:`~.layout.time_unit`);
    attitude changes and the segment boundaries of a trajectory of the (first)
    scenario are marked on every panel, and the measurement updates of an aided
    (first) run as a rug of ticks or, when there are many, a density strip along the foot of each
    panel (:func:`mark_updates`). The legend sits below the panels, the model is in the title.

    Parameters
    ----------
    path : path-like
        PNG to write.
    results : Result or sequence of Result
        One or more runs to overlay (e.g. both models).
    labels : sequence of str, optional
        Legend entries, one per result.
    title : str, optional
        Figure title; default the scenario name and the model(s).

    Returns
    -------
    path-like
        ``path``.
    """
    return save(rms_figure(results, labels, title), path)
