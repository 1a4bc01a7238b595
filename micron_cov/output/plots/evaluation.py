"""Histograms of evaluated runs by test type, as Figs. 4.2-1 (radial error rate), 4.2-2 (velocity) and 4.2-3."""

from __future__ import annotations

from .layout import pyplot, readable_ticks, save

__all__ = ["plot_evaluation", "HISTOGRAM_TITLES"]

#: Panel titles, by histogram key of the summary document.
HISTOGRAM_TITLES = {
    "radial_error_rate": "radial error rate (Fig. 4.2-1)",
    "velocity_time_rms": "time RMS velocity error, per axis (Fig. 4.2-2)",
    "initial_azimuth": "initial azimuth error (Fig. 4.2-3)",
}
_FIGURE_OF = {
    "radial_error_rate": "cep_rate_nm_per_hr",
    "velocity_time_rms": "velocity_time_rms_68_ft_per_s",
    "initial_azimuth": "initial_azimuth_68_arcmin",
}
_TARGET_OF = {
    "radial_error_rate": "cep_rate",
    "velocity_time_rms": "velocity_time_rms_68",
    "initial_azimuth": "initial_azimuth_68",
}


def plot_evaluation(path, document, title=None):
    """Stacked histograms by symbol class, the figure over runs and its target marked.

    Parameters
    ----------
    path : path-like
        PNG to write.
    document : dict
        The summary document (:func:`micron_cov.output.evaluation_files.summary_document`): its
        ``histograms`` (display units), figures and targets.
    title : str, optional
        Figure title.

    Returns
    -------
    path-like
        ``path``.
    """
    from matplotlib.ticker import MaxNLocator

    plt = pyplot()
    keys = [k for k in HISTOGRAM_TITLES if k in document["histograms"]]
    fig, axes = plt.subplots(1, len(keys), figsize=(4.6 * len(keys), 3.6), squeeze=False)
    targets = {row["statistic"]: row for row in document["targets"]}
    for ax, key in zip(axes[0], keys):
        hist = document["histograms"][key]
        edges = hist["edges"]
        widths = [b - a for a, b in zip(edges[:-1], edges[1:])]
        bottom = [0] * len(widths)
        for k, (group, counts) in enumerate(hist["counts"].items()):
            ax.bar(
                edges[:-1],
                counts,
                widths,
                bottom=bottom,
                align="edge",
                color=f"C{k}",
                edgecolor="white",
                lw=0.5,
                label=group,
            )
            bottom = [b + c for b, c in zip(bottom, counts)]
        figure = document.get(_FIGURE_OF[key])
        if figure is not None:
            what = "median" if key == "radial_error_rate" else "68 %"
            ax.axvline(figure, color="k", lw=1.2, label=f"{what} {figure:.3g} {hist['unit']}")
        target = targets.get(_TARGET_OF[key])
        if target is not None:
            ax.axvline(target["limit"], color="C3", ls="--", lw=1.2, label=f"target {target['limit_text']}")
        ax.set_xlabel(f"{HISTOGRAM_TITLES[key].split(' (')[0]} [{hist['unit']}]")
        ax.set_ylabel("number of runs" if key != "velocity_time_rms" else "number of run axes")
        ax.set_title(HISTOGRAM_TITLES[key], fontsize=9)
        readable_ticks(ax.xaxis)
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        ax.legend(fontsize=7)
    fig.suptitle(title or f"{document['runs']} runs", fontsize=10)
    fig.tight_layout()
    return save(fig, path)
