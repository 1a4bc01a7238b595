"""RMS histories of one or more covariance runs in the report's 3 × 3 layout."""

from __future__ import annotations

from ...units import display_factor
from .layout import (NAV_STATES, mark_boundaries, mark_events, nav_figure, nav_title, readable_ticks, save,
                     time_unit, value_limits)

__all__ = ["plot_rms", "rms_figure"]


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
    n_marks += mark_boundaries(panels, getattr(scenario, "trajectory", None), factor, t_end)
    ax0.set_xlim(0.0, t_end / factor)
    if labels or n_marks:
        ax0.legend(fontsize=8)
    fig.suptitle(title or scenario.name)
    return fig


def plot_rms(path, results, labels=None, title=None):
    """RMS ψ, velocity and position histories in the report's layout (3 × 3 panels).

    Times are in s, min or hr after the run's length (:func:`~.layout.time_unit`);
    attitude changes and the segment boundaries of a trajectory of the (first)
    scenario are marked on every panel.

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
