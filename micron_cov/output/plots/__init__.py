"""Every figure of micron-cov. matplotlib is imported only when a figure is drawn.

* :func:`plot_rms` — RMS histories of one or more runs (``propagate``, ``compare``);
* :func:`plot_budget_shares`, :func:`plot_budget_histories` — error budgets;
* :func:`plot_sweep`, :func:`plot_sweep_histories` — sweeps;
* :func:`plot_montecarlo` — the Monte Carlo check;
* :func:`plot_trajectory` — the true motion of a moving scenario;
* :func:`plot_simulation`, :func:`plot_ensemble` — one trial's signed errors and an
  ensemble's RMS of the direct simulation (``simulate``).

The shared layout (3 × 3 navigation panels, time units, readable ticks,
attitude-change and segment-boundary marks) is :mod:`micron_cov.output.plots.layout`.
"""

from __future__ import annotations

from .budget import LABEL_SHARE, plot_budget_histories, plot_budget_shares
from .layout import (
    AXIS_NAMES,
    BOUNDARY_LABEL,
    LEVEL_AXES,
    NAV_ROWS,
    NAV_STATES,
    interior_boundaries,
    mark_boundaries,
    mark_events,
    mark_times,
    nav_figure,
    nav_title,
    pyplot,
    readable_ticks,
    save,
    time_axis,
    time_unit,
    value_limits,
)
from .montecarlo import plot_montecarlo
from .rms import plot_rms, rms_figure
from .simulation import ensemble_figure, plot_ensemble, plot_simulation, simulation_figure
from .sweep import axis_value, plot_sweep, plot_sweep_histories, point_label, quantity_name, sweep_axis
from .trajectory import LONG_FLIGHT, TRACK_SAMPLES, ground_track, plot_trajectory, trajectory_figure

__all__ = [
    "plot_rms",
    "plot_budget_shares",
    "plot_budget_histories",
    "plot_sweep",
    "plot_sweep_histories",
    "plot_montecarlo",
    "LABEL_SHARE",
    "AXIS_NAMES",
    "LEVEL_AXES",
    "NAV_ROWS",
    "NAV_STATES",
    "mark_events",
    "nav_figure",
    "nav_title",
    "pyplot",
    "readable_ticks",
    "save",
    "time_axis",
    "time_unit",
    "value_limits",
    "axis_value",
    "point_label",
    "quantity_name",
    "sweep_axis",
    "rms_figure",
    "BOUNDARY_LABEL",
    "interior_boundaries",
    "mark_boundaries",
    "mark_times",
    "plot_trajectory",
    "trajectory_figure",
    "ground_track",
    "TRACK_SAMPLES",
    "LONG_FLIGHT",
    "plot_simulation",
    "simulation_figure",
    "plot_ensemble",
    "ensemble_figure",
]
