"""The Monte Carlo check: ensemble RMS against the covariance RMS and its sampling band."""

from __future__ import annotations

from ...units import display_factor
from .layout import (
    NAV_STATES,
    figure_legend,
    mark_events,
    nav_figure,
    nav_title,
    readable_ticks,
    save,
    time_unit,
    value_limits,
)

__all__ = ["plot_montecarlo"]


def plot_montecarlo(path, result, level=0.99, title=None):
    """Ensemble RMS, covariance RMS and sampling band of the nine navigation errors (3 × 3 panels).

    Parameters
    ----------
    path : path-like
        PNG to write.
    result : MonteCarloResult
        A Monte Carlo run (:func:`micron_cov.analysis.montecarlo.monte_carlo`).
    level : float
        Level of the shaded band [-].
    title : str, optional
        Figure title; default scenario name, model and N.

    Returns
    -------
    path-like
        ``path``.
    """
    factor, t_name = time_unit(float(result.times[-1]))
    t = result.times / factor
    lo, hi = result.band(level)
    names = [s.name for s in result.states]
    fig, panels = nav_figure()
    for k, (name, ax) in enumerate(zip(NAV_STATES, panels)):
        j = names.index(name)
        unit = result.states[j].unit
        f = display_factor(unit)
        ax.fill_between(
            t, lo[:, j] / f, hi[:, j] / f, color="C0", alpha=0.25, lw=0, label=f"{100 * level:g}% sampling band"
        )
        ax.plot(t, result.cov_rms[:, j] / f, color="C0", lw=1.0, label="covariance √P")
        ax.plot(t, result.rms[:, j] / f, color="C3", lw=0.9, ls="--", label=f"Monte Carlo, N = {result.n_samples}")
        ax.set_title(nav_title(name), fontsize=10)
        ax.set_ylabel(unit)
        ax.grid(True, alpha=0.3)
        readable_ticks(ax.yaxis)
        value_limits(ax, max(float(hi[:, j].max()), float(result.rms[:, j].max())) / f)
        if k >= 6:
            ax.set_xlabel(f"time [{t_name}]")
    mark_events(panels, result.scenario.events, factor)
    panels[0].set_xlim(0.0, t[-1])
    figure_legend(fig, panels)
    fig.suptitle(title or f"{result.scenario.name}: {result.model}, Monte Carlo against covariance")
    return save(fig, path)
