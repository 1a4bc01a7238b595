"""Filter design: what the filter believes (dashed) beside its true error (solid), per navigation state."""

from __future__ import annotations

from ...units import display_factor
from .layout import NAV_STATES, mark_times, nav_figure, nav_title, readable_ticks, save, time_unit, value_limits

__all__ = ["plot_filter_design", "filter_design_figure", "UPDATE_LABEL"]

#: Legend entry of the update-time marks.
UPDATE_LABEL = "update"


def filter_design_figure(result, title=None):
    """The figure of :func:`plot_filter_design`, not yet written.

    Parameters
    ----------
    result : FilterResult
        From :func:`micron_cov.analysis.filter_design.filter_design`.
    title : str, optional
        Figure title; default the scenario name and the filter's size.

    Returns
    -------
    matplotlib Figure
        Nine panels in :data:`~.layout.NAV_STATES` order.
    """
    fig, panels = nav_figure()
    factor, t_name = time_unit(float(result.times[-1]))
    t = result.times / factor
    names = [s.name for s in result.states]
    for k, (name, ax) in enumerate(zip(NAV_STATES, panels)):
        j = names.index(name)
        unit = result.states[j].unit
        true = result.true_rms[:, j] / display_factor(unit)
        believed = result.believed_rms[:, j] / display_factor(unit)
        ax.plot(t, true, lw=1.2, color="C0", label="true")
        ax.plot(t, believed, lw=1.2, color="C1", ls="--", label="filter-believed")
        ax.set_title(nav_title(name), fontsize=10)
        ax.set_ylabel(unit)
        ax.grid(True, alpha=0.3)
        readable_ticks(ax.yaxis)
        value_limits(ax, float(max(true.max(), believed.max())))
        if k >= 6:
            ax.set_xlabel(f"time [{t_name}]")
    mark_times(panels, result.update_times, factor, UPDATE_LABEL)
    panels[0].set_xlim(0.0, float(t[-1]))
    panels[0].legend(fontsize=8)
    fig.suptitle(
        title
        or f"{result.scenario.name}: {result.filter.size}-state filter, "
        f"{result.diagnostics['n_truth_states']}-state truth ({result.model})"
    )
    return fig


def plot_filter_design(path, result, title=None):
    """Believed (dashed) and true (solid) σ of the nine navigation states, update times marked.

    Parameters
    ----------
    path : path-like
        PNG to write.
    result : FilterResult
        From :func:`micron_cov.analysis.filter_design.filter_design`.
    title : str, optional
        Figure title.

    Returns
    -------
    path-like
        ``path``.
    """
    return save(filter_design_figure(result, title), path)
