"""Error-budget figures: variance shares by group, per-source RMS histories."""

from __future__ import annotations

import numpy as np

from .layout import (
    AXIS_NAMES,
    NAV_ROWS,
    NAV_STATES,
    figure_legend,
    mark_events,
    nav_figure,
    nav_title,
    pyplot,
    readable_ticks,
    save,
    time_unit,
    value_limits,
)

__all__ = ["plot_budget_shares", "plot_budget_histories", "budget_histories_figure", "LABEL_SHARE"]

#: Share [-] of a state's variance above which a group's bar segment names its largest source.
LABEL_SHARE = 0.08


def _state_label(name):
    """``psi_N`` → ``psi_N`` over ``ψ north`` (tick label of a bar)."""
    prefix, _, axis = name.partition("_")
    what = {"psi": "ψ", "dv": "velocity", "dr": "position"}.get(prefix)
    return f"{name}\n{what} {AXIS_NAMES[axis]}" if what and axis in AXIS_NAMES else name


def _wrapped(name):
    """A dotted source name over two lines, split at the dot nearest its middle."""
    dots = [i for i, c in enumerate(name) if c == "."]
    if not dots:
        return name
    cut = min(dots, key=lambda i: abs(i - len(name) / 2)) + 1
    return name[:cut] + "\n" + name[cut:]


def _fit_labels(fig, ax, texts, width, smallest=5.5):
    """Fit every segment label into its bar (``width`` in data units): wrap the name, then shrink."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    x0, x1 = ax.transData.transform([(0, 0), (width, 0)])[:, 0]
    room = 0.94 * (x1 - x0)
    for text in texts:
        if text.get_window_extent(renderer).width > room:
            name, share = text.get_text().split("\n")
            text.set_text(f"{_wrapped(name)}\n{share}")
        size = text.get_fontsize()
        while text.get_window_extent(renderer).width > room and size > smallest:
            size -= 0.25
            text.set_fontsize(size)


def plot_budget_shares(path, budget, title=None):
    """Stacked bars: each source group's share of the terminal variance of each navigation state.

    A bar is one navigation state and sums to 100 %; its segments are the
    source groups (the names ``--only`` takes). A segment of at least
    :data:`LABEL_SHARE` names the group's largest source in that state and that
    source's own share of the state's variance (the figure says so under its title).

    Parameters
    ----------
    path : path-like
        PNG to write.
    budget : Budget
        From :func:`micron_cov.analysis.budget.error_budget`.
    title : str, optional
        Figure title; default the scenario name, the time and the model.

    Returns
    -------
    path-like
        ``path``.
    """
    plt = pyplot()
    groups = budget.groups()
    g_share = budget.shares(grouped=True)  # (n_groups, 9)
    s_share = budget.shares()  # (n_sources, 9)
    colours = plt.get_cmap("tab10")(np.arange(len(groups)) % 10)
    fig, ax = plt.subplots(figsize=(14, 6.8), constrained_layout=True)
    x = np.arange(len(budget.states))
    width = 0.86
    bottom = np.zeros(x.size)
    texts = []
    for gi, g in enumerate(groups):
        h = 100.0 * g_share[gi]
        if not np.any(h > 0):
            continue
        ax.bar(x, h, width, bottom=bottom, color=colours[gi], label=g, edgecolor="white", lw=0.5)
        members = [i for i, s in enumerate(budget.sources) if s.group == g]
        for j in np.flatnonzero(g_share[gi] >= LABEL_SHARE):
            top = members[int(np.argmax(s_share[members, j]))]
            texts.append(
                ax.text(
                    x[j],
                    bottom[j] + h[j] / 2,
                    f"{budget.sources[top].name}\n{100 * s_share[top, j]:.0f} %",
                    ha="center",
                    va="center",
                    fontsize=7.5,
                    linespacing=1.1,
                )
            )
        bottom += h
    ax.set_xticks(x, [_state_label(s.name) for s in budget.states])
    ax.set_xlim(-0.6, x[-1] + 0.6)
    ax.set_ylabel("share of the state's variance at the end of the run [%]")
    ax.set_ylim(0, 100)
    ax.legend(loc="upper left", bbox_to_anchor=(1.005, 1.0), fontsize=8, title="source group", title_fontsize=9)
    ax.set_title(
        f"in a segment: the group's largest source and that source's share of the state's variance "
        f"(segments of at least {100 * LABEL_SHARE:.0f} %)",
        fontsize=9,
    )
    fig.suptitle(
        title
        or f"{budget.scenario.name}: share of the terminal variance by source group, "
        f"t = {budget.times[-1] / 3600:g} hr ({budget.model})"
    )
    _fit_labels(fig, ax, texts, width)
    return save(fig, path)


def budget_histories_figure(budget, top=5, title=None):
    """The figure of :func:`plot_budget_histories`, not yet written (to inspect or write elsewhere).

    A source has one colour in every panel it is drawn in, and the one legend (every source
    drawn, in order of first appearance) sits right of the panels, off the curves.

    Parameters
    ----------
    budget : Budget
        From :func:`micron_cov.analysis.budget.error_budget`.
    top : int
        Sources drawn per panel (the largest at the end of the run).
    title : str, optional
        Figure title; default the scenario name and the model.

    Returns
    -------
    matplotlib Figure
        Nine panels and a figure legend.
    """
    plt = pyplot()
    factor, t_name = time_unit(float(budget.times[-1]))
    t = budget.times / factor
    rms = np.sqrt(np.maximum(budget.variance, 0.0))
    full = np.sqrt(np.maximum(budget.full if budget.full is not None else budget.total, 0.0))
    factors = budget.display_factors()
    fig, panels = nav_figure(width=4.0, height=3.0)
    drawn = {}  # source index → colour, in order of first appearance
    picks = []
    for name in NAV_STATES:
        j = budget.state_names.index(name)
        picks.append([i for i in np.argsort(-rms[-1, :, j], kind="stable")[:top] if rms[-1, i, j] > 0])
        for i in picks[-1]:
            drawn.setdefault(int(i), None)
    cmap = plt.get_cmap("tab20" if len(drawn) > 10 else "tab10")
    colours = {i: cmap(k % cmap.N) for k, i in enumerate(drawn)}
    for k, (name, ax, chosen) in enumerate(zip(NAV_STATES, panels, picks)):
        j = budget.state_names.index(name)
        ax.plot(t, full[:, j] / factors[j], color="black", lw=1.6, label="all sources")
        for i in chosen:
            ax.plot(t, rms[:, i, j] / factors[j], lw=1.0, color=colours[int(i)], label=budget.sources[i].name)
        ax.set_title(nav_title(name), fontsize=10)
        ax.set_ylabel(budget.states[j].unit)
        ax.grid(True, alpha=0.3)
        readable_ticks(ax.yaxis)
        value_limits(ax, float(full[:, j].max() / factors[j]))
        if k >= 3 * (len(NAV_ROWS) - 1):
            ax.set_xlabel(f"time [{t_name}]")
    mark_events(panels, budget.scenario.events, factor)
    figure_legend(fig, panels, ncols=1, loc="outside right upper")
    fig.legends[0].set_title(f"the {top} largest sources of each panel", prop={"size": 8})
    panels[0].set_xlim(0.0, t[-1])
    fig.suptitle(title or f"{budget.scenario.name}: largest error sources ({budget.model})")
    return fig


def plot_budget_histories(path, budget, top=5, title=None):
    """RMS histories of the full run and of the largest sources, 3 × 3 panels, one legend beside them.

    Parameters
    ----------
    path : path-like
        PNG to write.
    budget : Budget
        From :func:`micron_cov.analysis.budget.error_budget`.
    top : int
        Sources drawn per panel (the largest at the end of the run).
    title : str, optional
        Figure title; default the scenario name and the model.

    Returns
    -------
    path-like
        ``path``.
    """
    return save(budget_histories_figure(budget, top, title), path)
