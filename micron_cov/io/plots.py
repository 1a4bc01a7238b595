"""Figures. matplotlib is imported here only, and only when a plot is asked for."""

from __future__ import annotations


from ..units import display_factor

__all__ = ["plot_rms", "time_axis"]

_ROWS = (("psi", "ψ"), ("dv", "velocity error"), ("dr", "position error"))
_AXES = ("N", "E", "D")
_AXIS_NAMES = {"N": "north", "E": "east", "D": "down"}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def time_axis(times):
    """Times in the unit a reader expects: minutes up to a day (the report's), hours beyond.

    Parameters
    ----------
    times : ndarray [s]
        Output times.

    Returns
    -------
    values : ndarray
        Times in the chosen unit.
    label : str
        Axis label.
    """
    if times[-1] <= 86400.0:
        return times / 60.0, "time [min]"
    return times / 3600.0, "time [hr]"


def plot_rms(path, results, labels=None, title=None):
    """RMS ψ, velocity and position histories in the report's layout (3 × 3 panels).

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
    """
    plt = _pyplot()
    results = [results] if not isinstance(results, (list, tuple)) else list(results)
    fig, axes = plt.subplots(3, 3, figsize=(12, 8.5), sharex=True, constrained_layout=True)
    for r_i, result in enumerate(results):
        t, tlabel = time_axis(result.times)
        for row, (prefix, what) in enumerate(_ROWS):
            for col, axis in enumerate(_AXES):
                name = f"{prefix}_{axis}"
                j = result.index(name)
                unit = result.states[j].unit
                ax = axes[row, col]
                label = labels[r_i] if labels else None
                ax.plot(t, result.rms[:, j] / display_factor(unit), lw=1.2, label=label)
                ax.set_title(f"RMS {_AXIS_NAMES[axis]} {what}", fontsize=10)
                ax.set_ylabel(unit)
                ax.grid(True, alpha=0.3)
                if row == 2:
                    ax.set_xlabel(tlabel)
    for ax in axes.flat:  # after every result is drawn: an earlier set_ylim would freeze the top
        ax.set_ylim(bottom=0)
    if labels:
        axes[0, 0].legend(fontsize=8)
    fig.suptitle(title or results[0].scenario.name)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
