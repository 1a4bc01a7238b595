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
    "readable_log_ticks",
    "figure_legend",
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


def nav_title(name, quantity="RMS"):
    """Panel title of a navigation state (``dr_D`` → ``RMS down position error``), else ``RMS NAME``.

    Parameters
    ----------
    name : str
        State name.
    quantity : str
        What the panel shows of the state: ``RMS`` (the default), or ``""`` where the figure's title
        says it (one simulated trial's |error|).

    Returns
    -------
    str
        The title.
    """
    prefix, _, axis = name.partition("_")
    what = dict(NAV_ROWS).get(prefix)
    if what is None or axis not in AXIS_NAMES:
        return f"{quantity} {name}".strip()
    return f"{quantity} {AXIS_NAMES[axis]} {what}".strip()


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


#: Superscript digits of the display multipliers (``10⁻³``).
_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _multiplied(label, exponent):
    """An axis label with a display multiplier: ``nm`` → ``10⁻⁶ nm``, ``1σ [arcsec]`` → ``1σ [10⁻⁶ arcsec]``."""
    if not exponent:
        return label
    power = "10" + str(int(exponent)).translate(_SUPERSCRIPT)
    if label.endswith("]") and "[" in label:
        head, _, unit = label[:-1].rpartition("[")
        return f"{head}[{power} {unit}]"
    return f"{power} {label}" if label else power


def _tick_scale(locs, view, powerlimits):
    """The exponent of the display multiplier and the decimals of ticks at ``locs`` (within ``view``)."""
    lo, hi = sorted(view)
    inside = [x for x in locs if lo - 1e-9 * abs(hi - lo) <= x <= hi + 1e-9 * abs(hi - lo)] or list(locs)
    big = max((abs(x) for x in inside), default=0.0)
    exponent = 0
    if big > 0:
        magnitude = int(np.floor(np.log10(big)))
        if magnitude < powerlimits[0] or magnitude >= powerlimits[1]:
            exponent = magnitude
    steps = np.diff(sorted(inside)) / 10.0**exponent
    step = float(steps.min()) if steps.size else 1.0
    decimals = max(0, -int(np.floor(np.log10(step) + 1e-9))) if step > 0 else 0
    if steps.size and step > 0 and abs(round(step * 10**decimals) - step * 10**decimals) > 1e-6:
        decimals += 1  # 2.5 steps
    return exponent, decimals


class _LabelScaleFormatter:
    """A formatter whose common power of ten goes into the axis label, never into offset text.

    Made by :func:`readable_ticks`; the class is built on first use (matplotlib is imported lazily).
    """

    cls = None

    @classmethod
    def make(cls, powerlimits):
        if cls.cls is None:
            from matplotlib import ticker

            class LabelScale(ticker.Formatter):
                def __init__(self, powerlimits):
                    self.powerlimits = powerlimits
                    self.exponent, self.decimals = 0, 1
                    self._base_label = None
                    self._shown_label = None

                def set_locs(self, locs):
                    self.exponent, self.decimals = _tick_scale(locs, self.axis.get_view_interval(), self.powerlimits)
                    label = self.axis.get_label()
                    text = label.get_text()
                    if self._base_label is None or text != self._shown_label:
                        self._base_label = text  # set (or reset) by the figure since the last draw
                    self._shown_label = _multiplied(self._base_label, self.exponent)
                    label.set_text(self._shown_label)

                def __call__(self, x, pos=None):
                    value = x / 10.0**self.exponent
                    if abs(value) < 0.5 * 10.0**-self.decimals:
                        value = 0.0
                    return f"{value:.{self.decimals}f}".replace("-", "\N{MINUS SIGN}")

                def get_offset(self):
                    return ""

            cls.cls = LabelScale
        return cls.cls(powerlimits)


def readable_ticks(axis, nbins=5, powerlimits=(-2, 5)):
    """Ticks that read well at any magnitude on one axis of a plot, and no offset text.

    At most ``nbins`` + 1 ticks at 1-2-2.5-5 steps, one number of decimals, plain
    numbers from 0.01 to below 10⁵ (``0.01``, ``0.02``, ``0.03``); outside those
    (``powerlimits``) a common power of ten that the axis label carries as a display
    multiplier (``10⁻⁴ nm`` beside ticks ``0``, ``5``, ``10`` instead of ``0.0000``, ``0.0005``,
    ``0.0010``), never as offset text at the axis end, where it would collide with the panel's
    title.

    Parameters
    ----------
    axis : matplotlib Axis
        ``ax.xaxis`` or ``ax.yaxis``.
    nbins : int
        Largest number of intervals.
    powerlimits : tuple of int
        Decimal exponents outside which the common power of ten is used.
    """
    from matplotlib import ticker

    axis.set_major_locator(ticker.MaxNLocator(nbins=nbins, steps=[1, 2, 2.5, 5, 10]))
    axis.set_major_formatter(_LabelScaleFormatter.make(powerlimits))


def readable_log_ticks(axis):
    """Plain numbers on a logarithmic axis: ``10``, ``20``, ``50``, ``100``, not ``2×10¹``.

    The decades are labelled, and so are the 2 and 5 between them while the axis spans
    fewer than three decades (more would crowd it).

    Parameters
    ----------
    axis : matplotlib Axis
        ``ax.xaxis`` or ``ax.yaxis`` of a log-scaled axes.
    """
    from matplotlib import ticker

    def plain(value, _pos=None):
        return f"{value:.10g}"

    lo, hi = sorted(axis.get_view_interval())
    decades = np.log10(hi / lo) if lo > 0 and hi > lo else 1.0
    axis.set_major_locator(ticker.LogLocator(base=10.0))
    axis.set_major_formatter(ticker.FuncFormatter(plain))
    axis.set_minor_locator(ticker.LogLocator(base=10.0, subs=np.arange(2, 10)))
    labelled = {2.0, 5.0} if decades < 3 else set()

    def minor(value, _pos=None):
        lead = value / 10.0 ** np.floor(np.log10(value) + 1e-9)
        return plain(value) if round(lead, 6) in labelled else ""

    axis.set_minor_formatter(ticker.FuncFormatter(minor))


def figure_legend(fig, axes, ncols=None, loc="outside lower center"):
    """One legend for a figure, outside its panels: every labelled artist of ``axes``, each label once.

    Parameters
    ----------
    fig : matplotlib Figure
        A figure with constrained layout (the legend gets room of its own).
    axes : iterable of matplotlib Axes
        The panels whose labelled artists the legend lists.
    ncols : int, optional
        Columns of the legend; default up to four, by the number of entries.
    loc : str
        Where, outside the panels (matplotlib's ``"outside …"`` locations).

    Returns
    -------
    matplotlib Legend or None
        None when nothing is labelled.
    """
    seen = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            seen.setdefault(label, handle)
    if not seen:
        return None
    n = len(seen)
    return fig.legend(list(seen.values()), list(seen), loc=loc, ncols=ncols or min(n, 4), fontsize=8, frameon=False)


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
