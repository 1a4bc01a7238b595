"""Error-budget figures: variance shares by group, per-source RMS histories (matplotlib lazily)."""

from __future__ import annotations

import numpy as np

from .plots import _AXES, _AXIS_NAMES, _ROWS, _pyplot, time_axis

__all__ = ["plot_budget_shares", "plot_budget_histories"]

#: Share [-] above which a bar segment is labelled with its largest source.
LABEL_SHARE = 0.08


def plot_budget_shares(path, budget, title=None):
    """Stacked bars: terminal variance share of each group in each navigation state.

    Each segment of at least :data:`LABEL_SHARE` is labelled with the largest
    source of that group in that state.

    Parameters
    ----------
    path : path-like
        PNG to write.
    budget : Budget
        From :func:`micron_cov.analysis.budget.error_budget`.
    title : str, optional
        Figure title; default the scenario name.
    """
    plt = _pyplot()
    groups = budget.groups()
    g_share = budget.shares(grouped=True)  # (n_groups, 9)
    s_share = budget.shares()  # (n_sources, 9)
    colours = plt.get_cmap("tab10")(np.arange(len(groups)) % 10)
    fig, ax = plt.subplots(figsize=(12, 6), constrained_layout=True)
    x = np.arange(len(budget.states))
    bottom = np.zeros(x.size)
    for gi, g in enumerate(groups):
        h = 100.0 * g_share[gi]
        if not np.any(h > 0):
            continue
        ax.bar(x, h, bottom=bottom, color=colours[gi], label=g, edgecolor="white", lw=0.5)
        members = [i for i, s in enumerate(budget.sources) if s.group == g]
        for j in np.flatnonzero(g_share[gi] >= LABEL_SHARE):
            top = members[int(np.argmax(s_share[members, j]))]
            ax.text(x[j], bottom[j] + h[j] / 2, f"{budget.sources[top].name}\n{100 * s_share[top, j]:.0f}%",
                    ha="center", va="center", fontsize=6.5)
        bottom += h
    ax.set_xticks(x, [f"{s.name}" for s in budget.states])
    ax.set_ylabel("share of terminal variance [%]")
    ax.set_ylim(0, 100)
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8, title="group")
    ax.set_title(title or f"{budget.scenario.name}: error budget at t = {budget.times[-1] / 3600:g} hr "
                          f"({budget.model})")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_budget_histories(path, budget, top=5, title=None):
    """RMS histories of the full run and of the largest sources, 3 × 3 panels.

    Parameters
    ----------
    path : path-like
        PNG to write.
    budget : Budget
        From :func:`micron_cov.analysis.budget.error_budget`.
    top : int
        Sources drawn per panel (the largest at the end of the run).
    title : str, optional
        Figure title.
    """
    plt = _pyplot()
    t, tlabel = time_axis(budget.times)
    rms = np.sqrt(np.maximum(budget.variance, 0.0))
    full = np.sqrt(np.maximum(budget.full if budget.full is not None else budget.total, 0.0))
    factors = budget.display_factors()
    fig, axes = plt.subplots(3, 3, figsize=(13, 9), sharex=True, constrained_layout=True)
    for row, (prefix, what) in enumerate(_ROWS):
        for col, axis in enumerate(_AXES):
            j = budget.state_names.index(f"{prefix}_{axis}")
            ax = axes[row, col]
            ax.plot(t, full[:, j] / factors[j], color="black", lw=1.6, label="all sources")
            for i in np.argsort(-rms[-1, :, j])[:top]:
                if rms[-1, i, j] > 0:
                    ax.plot(t, rms[:, i, j] / factors[j], lw=1.0, label=budget.sources[i].name)
            ax.set_title(f"RMS {_AXIS_NAMES[axis]} {what}", fontsize=10)
            ax.set_ylabel(budget.states[j].unit)
            ax.set_ylim(bottom=0)
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=6)
            if row == 2:
                ax.set_xlabel(tlabel)
    fig.suptitle(title or f"{budget.scenario.name}: largest error sources ({budget.model})")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
