"""What every figure shares: matplotlib (imported lazily), the 3 × 3 layout, axes, ticks, events.

The navigation figures put ψ, velocity and position error in rows and the
level axes north, east, down in columns (the report's layout, :data:`NAV_ROWS`
× :data:`LEVEL_AXES`). Times are shown in the unit that suits the run
(:func:`time_unit`), values with ticks that stay readable at any magnitude
(:func:`readable_ticks`), and attitude changes as vertical lines on every panel
(:func:`mark_events`).
"""

from __future__ import annotations

import numpy as np

from ...states import LEVEL_AXES as _STATE_AXES

__all__ = [
    "pyplot",
    "NAV_ROWS",
    "LEVEL_AXES",
    "AXIS_NAMES",
    "NAV_STATES",
    "nav_title",
    "time_unit",
    "time_axis",
    "readable_ticks",
    "value_limits",
    "mark_times",
    "mark_events",
    "BOUNDARY_LABEL",
    "interior_boundaries",
    "mark_boundaries",
    "nav_figure",
    "save",
]

#: Rows of the navigation figures: state prefix and what it is.
NAV_ROWS = (("psi", "ψ"), ("dv", "velocity error"), ("dr", "position error"))
#: Columns of the navigation figures: the level axes.
LEVEL_AXES = tuple(_STATE_AXES)
#: Names of the level axes in panel titles.
AXIS_NAMES = {"N": "north", "E": "east", "D": "down"}
#: The nine navigation states in panel order (row by row).
NAV_STATES = tuple(f"{prefix}_{axis}" for prefix, _ in NAV_ROWS for axis in LEVEL_AXES)

#: Time units of the figures: the largest whose duration limit the run does not exceed.
_TIME_UNITS = ((600.0, 1.0, "s"), (3 * 3600.0, 60.0, "min"), (float("inf"), 3600.0, "hr"))


def pyplot():
    """matplotlib's pyplot with the file-only Agg backend (imported on the first figure).

    Returns
    -------
    module
        ``matplotlib.pyplot``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def nav_title(name):
    """Panel title of a navigation state (``dr_D`` → ``RMS down position error``), else ``RMS NAME``.

    Parameters
    ----------
    name : str
        State name.

    Returns
    -------
    str
        The title.
    """
    prefix, _, axis = name.partition("_")
    what = dict(NAV_ROWS).get(prefix)
    if what is None or axis not in AXIS_NAMES:
        return f"RMS {name}"
    return f"RMS {AXIS_NAMES[axis]} {what}"


def time_unit(duration):
    """The time unit of a run's figures: s up to 10 min, min up to 3 hr, hr beyond.

    Parameters
    ----------
    duration : float [s]
        Length of the run (its last output time).

    Returns
    -------
    factor : float [s]
        Seconds per unit.
    name : str
        ``"s"``, ``"min"`` or ``"hr"`` (the tables' units).
    """
    for limit, factor, name in _TIME_UNITS:
        if duration <= limit:
            return factor, name
    raise AssertionError("unreachable")  # pragma: no cover


def time_axis(times):
    """Times in the unit of :func:`time_unit` and the axis label that names it.

    Parameters
    ----------
    times : ndarray [s]
        Output times.

    Returns
    -------
    values : ndarray
        Times in the chosen unit.
    label : str
        Axis label, ``time [hr]`` and the like.
    """
    factor, name = time_unit(float(times[-1]))
    return np.asarray(times, float) / factor, f"time [{name}]"


def readable_ticks(axis, nbins=5, powerlimits=(-2, 5)):
    """Ticks that read well at any magnitude on one axis of a plot.

    At most ``nbins`` + 1 ticks at 1-2-2.5-5 steps, one number of decimals, no
    offset, and a common power of ten (``×10⁻³`` at the axis end) for values
    below 0.01 or from 10⁵ (``powerlimits``): ``0``, ``5``, ``10`` ``×10⁻⁴`` instead of
    ``0.0000``, ``0.0005``, ``0.0010``.

    Parameters
    ----------
    axis : matplotlib Axis
        ``ax.xaxis`` or ``ax.yaxis``.
    nbins : int
        Largest number of intervals.
    powerlimits : tuple of int
        Decimal exponents outside which the common power of ten is used
        (``(-4, 6)`` keeps 0.005 … 0.01 as decimals, for a swept value).
    """
    from matplotlib import ticker

    axis.set_major_locator(ticker.MaxNLocator(nbins=nbins, steps=[1, 2, 2.5, 5, 10]))
    fmt = ticker.ScalarFormatter(useOffset=False, useMathText=True)
    fmt.set_powerlimits(powerlimits)
    axis.set_major_formatter(fmt)


def value_limits(ax, top, bottom_zero=True):
    """Vertical limits with a margin, so that a constant or zero curve stays clear of the frame.

    Parameters
    ----------
    ax : matplotlib Axes
        The panel.
    top : float
        Largest value drawn (display units); ≤ 0 or NaN when nothing positive was drawn.
    bottom_zero : bool
        Start the axis at zero (RMS values) with a small margin below it.
    """
    top = float(top) if np.isfinite(top) and top > 0 else 1.0
    lo = -0.04 * top if bottom_zero else ax.get_ylim()[0]
    ax.set_ylim(lo, 1.08 * top)


def mark_times(axes, times, factor, label, color="0.35", ls=":"):
    """Mark times with a vertical line on every panel, labelled once (on the first panel).

    Parameters
    ----------
    axes : iterable of matplotlib Axes
        Every panel with a time axis; the first carries the legend label.
    times : sequence of float [s]
        The times to mark.
    factor : float [s]
        Seconds per unit of the time axis (:func:`time_unit`).
    label : str
        Legend entry of the lines.
    color, ls : str
        Colour and line style of the lines.

    Returns
    -------
    int
        Number of times marked.
    """
    values = [float(t) / factor for t in times]
    for k, ax in enumerate(axes):
        for i, t in enumerate(values):
            ax.axvline(t, color=color, ls=ls, lw=1.0, zorder=0.5, label=label if (k == 0 and i == 0) else None)
    return len(values)


def mark_events(axes, events, factor, label="attitude change"):
    """Mark attitude changes with a dotted vertical line on every panel, labelled once.

    Parameters
    ----------
    axes : iterable of matplotlib Axes
        Every panel with a time axis; the first carries the legend label.
    events : sequence of AttitudeEvent
        The scenario's events (their ``time`` [s]).
    factor : float [s]
        Seconds per unit of the time axis (:func:`time_unit`).
    label : str
        Legend entry of the lines.

    Returns
    -------
    int
        Number of events marked.
    """
    return mark_times(axes, [e.time for e in events], factor, label)


#: Legend entry of the segment-boundary marks.
BOUNDARY_LABEL = "segment boundary"


def interior_boundaries(motion, t_end):
    """The segment boundaries of a motion strictly inside a run ``(0, t_end)``.

    Parameters
    ----------
    motion : Motion or None
        A segment trajectory has ``boundaries``; other motions (and None) have none.
    t_end : float [s]
        End of the run.

    Returns
    -------
    list of float [s]
        The boundaries between segments that the run reaches.
    """
    bounds = getattr(motion, "boundaries", ())
    slack = 1e-9 * max(1.0, t_end)
    return [float(b) for b in bounds if slack < b < t_end - slack]


def mark_boundaries(axes, motion, factor, t_end, label=BOUNDARY_LABEL):
    """Mark the segment boundaries of a motion with a dashed vertical line on every panel, labelled once.

    Parameters
    ----------
    axes : iterable of matplotlib Axes
        Every panel with a time axis; the first carries the legend label.
    motion : Motion or None
        The scenario's trajectory (``scenario.trajectory``).
    factor : float [s]
        Seconds per unit of the time axis (:func:`time_unit`).
    t_end : float [s]
        End of the run (boundaries at its ends are not marked).
    label : str
        Legend entry of the lines.

    Returns
    -------
    int
        Number of boundaries marked.
    """
    return mark_times(axes, interior_boundaries(motion, t_end), factor, label, color="tab:purple", ls="--")


def nav_figure(states=NAV_STATES, width=4.1, height=2.8):
    """A figure with one panel per state: the report's 3 × 3 layout for the nine navigation states.

    Parameters
    ----------
    states : sequence of str
        State names, in panel order (up to three per row).
    width, height : float [in]
        Size of one panel.

    Returns
    -------
    fig : matplotlib Figure
        With shared time axes and constrained layout.
    panels : list of matplotlib Axes
        One per state, in the order of ``states``; unused cells are hidden.
    """
    plt = pyplot()
    n = len(states)
    cols = min(n, 3)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(
        rows,
        cols,
        figsize=(width * cols + 0.5, height * rows + 0.6),
        sharex=True,
        squeeze=False,
        constrained_layout=True,
    )
    flat = list(axes.flat)
    for ax in flat[n:]:
        ax.set_visible(False)
    for k, ax in enumerate(flat[:n]):
        if k + cols < n:  # a panel below it carries the time label and ticks
            ax.tick_params(labelbottom=False)
    return fig, flat[:n]


def save(fig, path, dpi=110):
    """Write a figure as PNG and release it.

    Parameters
    ----------
    fig : matplotlib Figure
        The figure.
    path : path-like
        PNG to write.
    dpi : int
        Resolution [dots per inch].

    Returns
    -------
    path-like
        ``path``.
    """
    fig.savefig(path, dpi=dpi)
    pyplot().close(fig)
    return path
