"""Sweep figures: the chosen RMS against the first swept key, and the histories of every point."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ... import sources as src
from ...units import display_factor
from .layout import (
    LEVEL_AXES,
    NAV_STATES,
    mark_events,
    nav_figure,
    nav_title,
    pyplot,
    readable_log_ticks,
    readable_ticks,
    save,
    time_unit,
    value_limits,
)

__all__ = ["plot_sweep", "plot_sweep_histories", "quantity_name", "sweep_axis", "axis_value", "point_label"]

_NUMBER = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*?)\s*$")

#: Readable names of scenario keys (and of the words of error keys).
_KEY_NAMES = {
    "name": "scenario name",
    "model": "model",
    "instruments": "instrument model",
    "site.latitude": "latitude",
    "constants.earth_radius": "earth radius",
    "constants.gravity": "gravity",
    "constants.earth_rate": "earth rate",
    "attitude.euler.roll": "roll",
    "attitude.euler.pitch": "pitch",
    "attitude.euler.heading": "heading",
    "rsa.gamma1": "spin axis γ1",
    "rsa.gamma2": "spin axis γ2",
    "time.duration": "run length",
    "time.step": "time step",
    "vertical_channel.tau": "vertical channel τ",
    "vertical_channel.zeta": "vertical channel ζ",
    "errors.mass_unbalance.coefficient": "mass-unbalance coefficient P_g",
}
_WORDS = {
    "mesg1": "MESG 1",
    "mesg2": "MESG 2",
    "aro_scale_factor": "ARO scale factor",
    "psi": "ψ",
    "error": "error δP_g",
    "mass_unbalance": "mass-unbalance",
}


def axis_value(value):
    """The number of a swept value (``"30 deg"`` → 30.0, ``0.7`` → 0.7), or None.

    Parameters
    ----------
    value : str or float
        A document value.

    Returns
    -------
    float or None
        Its number, or None when it has none (a file name).
    """
    if isinstance(value, (int, float)):
        return float(value)
    m = _NUMBER.match(str(value))
    return float(m.group(1)) if m else None


def _value_unit(value):
    m = _NUMBER.match(str(value)) if not isinstance(value, (int, float)) else None
    return m.group(2) if m else ""


def quantity_name(setting):
    """What a swept key is, for an axis label (``errors.mesg1.bias_drift[0]`` → ``1σ MESG 1 bias drift x``).

    Parameters
    ----------
    setting : Setting
        A swept key (:func:`micron_cov.analysis.sweep.parse_set`).

    Returns
    -------
    str
        The quantity's name, the axis of a triad included.
    """
    key = setting.key
    block = None
    if key in _KEY_NAMES:
        name = _KEY_NAMES[key]
    elif key.startswith("errors."):
        rest = key[len("errors.") :]
        tail = next((t for t in (".sigma", ".correlation_time") if rest.endswith(t)), "")
        block_key = rest[: len(rest) - len(tail)]
        block = next((b for b in src.BLOCKS if b.key == block_key), None)
        words = " ".join(_WORDS.get(w, w.replace("_", " ")) for w in block_key.split("."))
        name = f"correlation time of the {words}" if tail == ".correlation_time" else f"1σ {words}"
    else:
        name = key
    if setting.index is not None:
        frame = block.frame if block is not None else "L"
        axes = ("x", "y", "z") if frame == "M" else LEVEL_AXES
        name += f" {axes[setting.index]}"
    return name


def sweep_axis(setting, values):
    """Positions, axis label and tick labels of the first swept key.

    A key whose values are numbers in one display unit (or in units that
    :func:`micron_cov.units.display_factor` converts to the first one's) is a
    numeric axis labelled ``NAME [UNIT]``; any other (instrument files, model
    names) is one position per distinct value, named by its file stem.

    Parameters
    ----------
    setting : Setting
        The first swept key.
    values : sequence
        Its value at every point.

    Returns
    -------
    x : list of float
        Position of every point.
    label : str
        Axis label.
    ticks : list of str or None
        Tick labels of a categorical axis (positions 0, 1, …), None for a numeric one.
    """
    name = quantity_name(setting)
    numbers = [axis_value(v) for v in values]
    units = [_value_unit(v) for v in values]
    if all(n is not None for n in numbers):
        unit = units[0]
        try:
            scale = [1.0 if u == unit else display_factor(u) / display_factor(unit) for u in units]
        except (KeyError, ValueError):
            scale = None
        if scale is not None:
            x = [n * s for n, s in zip(numbers, scale)]
            return x, f"{name} [{unit}]" if unit else name, None
    categories = list(dict.fromkeys(map(str, values)))
    ticks = [Path(c).stem if setting.key == "instruments" else c for c in categories]
    return [float(categories.index(str(v))) for v in values], name, ticks


def point_label(point, settings):
    """Legend entry of a sweep point: its values, in the order of the keys (file stems for instruments).

    Parameters
    ----------
    point : SweepPoint
        The point.
    settings : sequence of Setting
        The swept keys (their names are the legend's title, :func:`quantity_name`).

    Returns
    -------
    str
        ``0.01 deg/hr, 30 deg``.
    """
    return ", ".join(_shown_value(s, point.values[s.label]) for s in settings)


def _shown_value(setting, value):
    return Path(str(value)).stem if setting.key == "instruments" else str(value)


def plot_sweep(path, points, settings, outputs, title=None, quantity="RMS"):
    """The outputs against the first swept key; one line per combination of the others.

    Parameters
    ----------
    path : path-like
        PNG to write.
    points : sequence of SweepPoint
        From :func:`micron_cov.analysis.sweep.run_sweep`.
    settings : sequence of Setting
        The swept keys; the first is the horizontal axis.
    outputs : sequence of str
        Output state names, one panel each.
    title : str, optional
        Figure title.
    quantity : str
        What each output is, for the panel titles: ``RMS`` (a covariance sweep, an ensemble's), or
        ``""`` where ``title`` says it (one simulated trial's |error| in a mechanization study).

    Returns
    -------
    path-like
        ``path``.
    """
    units = next((p.units for p in points if p.error is None), {})
    first = settings[0]
    x_all, x_label, ticks = sweep_axis(first, [p.values[first.label] for p in points])
    position = {id(p): x for p, x in zip(points, x_all)}
    others = settings[1:]
    lines = {}
    for p in points:
        lines.setdefault(tuple(p.values[o.label] for o in others), []).append(p)
    fig, panels = nav_figure(outputs, width=4.2, height=3.2)
    for k, (name, ax) in enumerate(zip(outputs, panels)):
        shown = []
        for combo, pts in lines.items():
            ok = [p for p in pts if p.error is None]
            y = np.array([p.outputs[name] / display_factor(units[name]) for p in ok])
            label = ", ".join(f"{quantity_name(o)} = {_shown_value(o, v)}" for o, v in zip(others, combo)) or None
            ax.plot([position[id(p)] for p in ok], y, "o-", ms=4, label=label)
            shown.extend(y.tolist())
        ax.set_title(nav_title(name, quantity), fontsize=10)
        ax.set_ylabel(units.get(name, ""))
        ax.grid(True, alpha=0.3, which="both")
        if _spans_decades(shown):  # e.g. a first- against a second-order loop: orders of magnitude apart
            ax.set_yscale("log")
            readable_log_ticks(ax.yaxis)
        else:
            readable_ticks(ax.yaxis)
            value_limits(ax, max(shown, default=0.0))
        if k + 3 >= len(outputs):
            ax.set_xlabel(x_label)
        if others and k == 0:
            ax.legend(fontsize=7)
    _x_ticks(panels, x_all, ticks)
    if title:
        fig.suptitle(title)
    return save(fig, path)


def _spans_decades(values, ratio=100.0):
    # positive values whose largest is more than ``ratio`` times the smallest: a log axis reads them
    v = np.asarray(values, float)
    v = v[np.isfinite(v)]
    return v.size > 1 and bool(np.all(v > 0)) and v.max() > ratio * v.min()


def _x_ticks(panels, x, ticks):
    """Readable ticks on the shared horizontal axis, a margin at both ends, tilted labels if crowded."""
    lo, hi = min(x), max(x)
    pad = 0.06 * (hi - lo) if hi > lo else max(abs(lo) * 0.1, 0.5)
    for ax in panels:
        if ticks is not None:
            ax.set_xticks(range(len(ticks)), ticks)
        else:
            readable_ticks(ax.xaxis, nbins=5, powerlimits=(-4, 6))
        ax.set_xlim(lo - pad, hi + pad)
        ax.tick_params(axis="x", labelsize=8)
        longest = max((len(t) for t in ticks), default=0) if ticks is not None else 0
        if longest > 8:
            for label in ax.get_xticklabels():
                label.set_rotation(25)
                label.set_horizontalalignment("right")


def plot_sweep_histories(path, points, settings, states=NAV_STATES, title=None, quantity="RMS"):
    """RMS histories of chosen states, one line per sweep point (the nine navigation states: 3 × 3).

    The values of the first key are coloured in order along one colour map, so
    a single-source sensitivity study reads as a fan of curves; the
    combinations of the other keys, if any, get their own line styles.

    Parameters
    ----------
    path : path-like
        PNG to write.
    points : sequence of SweepPoint
        From :func:`micron_cov.analysis.sweep.run_sweep` with ``keep_results=True``;
        failed points are left out.
    settings : sequence of Setting
        The swept keys (for the legend).
    states : sequence of str
        States to draw, one panel each.
    title : str, optional
        Figure title.
    quantity : str
        What each history is, for the panel titles (:func:`plot_sweep`).

    Returns
    -------
    path-like
        ``path``.
    """
    plt = pyplot()
    ok = [p for p in points if p.error is None and p.result is not None]
    factor, t_name = time_unit(max(float(p.result.times[-1]) for p in ok))
    firsts = list(dict.fromkeys(str(p.values[settings[0].label]) for p in ok))
    rest = list(dict.fromkeys(tuple(str(p.values[s.label]) for s in settings[1:]) for p in ok))
    colours = plt.get_cmap("viridis")(np.linspace(0.0, 0.9, len(firsts)))
    styles = ("-", "--", ":", "-.")
    fig, panels = nav_figure(states, width=4.2, height=2.9)
    for k, (name, ax) in enumerate(zip(states, panels)):
        top = 0.0
        for p in ok:
            r = p.result
            j = r.index(name)
            y = r.rms[:, j] / display_factor(r.states[j].unit)
            colour = colours[firsts.index(str(p.values[settings[0].label]))]
            style = styles[rest.index(tuple(str(p.values[s.label]) for s in settings[1:])) % len(styles)]
            ax.plot(r.times / factor, y, color=colour, ls=style, lw=1.1, label=point_label(p, settings))
            top = max(top, float(y.max()))
        ax.set_title(nav_title(name, quantity), fontsize=10)
        ax.set_ylabel(ok[0].result.states[ok[0].result.index(name)].unit)
        ax.grid(True, alpha=0.3)
        readable_ticks(ax.yaxis)
        value_limits(ax, top)
        if k + 3 >= len(states):
            ax.set_xlabel(f"time [{t_name}]")
    events = {float(e.time): e for p in ok for e in p.result.scenario.events}
    mark_events(panels, [events[t] for t in sorted(events)], factor)
    panels[0].set_xlim(0.0, max(float(p.result.times[-1]) for p in ok) / factor)
    handles, labels = panels[0].get_legend_handles_labels()
    fig.legend(
        handles,
        labels,
        loc="outside right upper",
        fontsize=7,
        title_fontsize=8,
        title="\n".join(quantity_name(s) for s in settings),
    )
    if title:
        fig.suptitle(title)
    return save(fig, path)
