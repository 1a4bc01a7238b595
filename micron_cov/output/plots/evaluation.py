"""Histograms of evaluated runs by test type, as Figs. 4.2-1 (radial error rate), 4.2-2 (velocity) and 4.2-3."""

from __future__ import annotations

import numpy as np

from .layout import pyplot, readable_ticks, save

__all__ = ["plot_evaluation", "evaluation_figure", "HISTOGRAM_TITLES"]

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


def _predicted_counts(edges, values, total):
    """Edges extended (same width) over the prediction's 0.5–99.5 % range, and its expected counts.

    The counts are those ``total`` values drawn from the prediction would give on average:
    ``total`` × the predicted fraction in each bin.
    """
    edges = np.asarray(edges, float)
    values = np.asarray(values, float)
    values = values[~np.isnan(values)]
    width = float(edges[1] - edges[0])
    lo, hi = np.quantile(values, [0.005, 0.995])
    below = int(np.ceil(max(0.0, edges[0] - lo) / width))
    above = int(np.ceil(max(0.0, hi - edges[-1]) / width))
    edges = np.concatenate(
        [edges[0] - width * np.arange(below, 0, -1), edges, edges[-1] + width * np.arange(1, above + 1)]
    )
    counts = np.histogram(values, edges)[0] * (total / values.size)
    return edges, counts


def evaluation_figure(document, title=None, predicted=None, model=None):
    """The figure of :func:`plot_evaluation`, not yet written (to inspect or write elsewhere).

    Parameters
    ----------
    document : dict
        The summary document (:func:`micron_cov.output.evaluation_files.summary_document`): its
        ``histograms`` (display units), figures and targets, and with ``evaluate --against`` its
        ``against`` (the predicted figures).
    title : str, optional
        Figure title; default the number of runs and, when known, the model.
    predicted : dict, optional
        ``evaluate --against``: the predicted values of each histogram in display units
        (:func:`micron_cov.analysis.evaluation.histogram_values` of the predict directory's
        metrics), drawn as a step outline scaled to the number of runs (the counts the runs would
        have on average if they followed the prediction), with the predicted figure dotted.
    model : str, optional
        The error model of a prediction, for the title.

    Returns
    -------
    matplotlib Figure
        One panel per histogram, a legend under each.
    """
    from matplotlib.ticker import MaxNLocator

    plt = pyplot()
    keys = [k for k in HISTOGRAM_TITLES if k in document["histograms"]]
    fig, axes = plt.subplots(1, len(keys), figsize=(4.8 * len(keys), 4.6), squeeze=False, constrained_layout=True)
    targets = {row["statistic"]: row for row in document["targets"]}
    against = document.get("against")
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
        what = "median" if key == "radial_error_rate" else "68 %"
        if predicted is not None and key in predicted:
            total = int(sum(bottom))
            p_edges, p_counts = _predicted_counts(edges, predicted[key][0], total)
            ax.step(
                p_edges,
                list(p_counts) + [p_counts[-1]],
                where="post",
                color="0.15",
                lw=1.3,
                label=f"predicted, scaled to {total} values",
            )
            p_figure = (against or {}).get("figures", {}).get(_FIGURE_OF[key])
            if p_figure is not None:
                ax.axvline(
                    p_figure, color="0.15", ls=":", lw=1.4, label=f"predicted {what} {p_figure:.3g} {hist['unit']}"
                )
        figure = document.get(_FIGURE_OF[key])
        if figure is not None:
            ax.axvline(figure, color="k", lw=1.2, label=f"{what} {figure:.3g} {hist['unit']}")
        target = targets.get(_TARGET_OF[key])
        if target is not None:
            ax.axvline(target["limit"], color="C3", ls="--", lw=1.2, label=f"target {target['limit_text']}")
        ax.set_xlabel(f"{HISTOGRAM_TITLES[key].split(' (')[0]} [{hist['unit']}]")
        ax.set_ylabel("number of runs" if key != "velocity_time_rms" else "number of run axes")
        ax.set_title(HISTOGRAM_TITLES[key], fontsize=9)
        readable_ticks(ax.xaxis)
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncols=2, frameon=False)
    model = model or (document.get("prediction") or {}).get("model")
    default = f"{document['runs']} runs" + (f" ({model})" if model else "")
    fig.suptitle(title or default, fontsize=10)
    return fig


def plot_evaluation(path, document, title=None, predicted=None, model=None):
    """Stacked histograms by symbol class, the figure over runs and its target marked.

    Bins by :data:`~micron_cov.analysis.evaluation.BIN_RULE` (the document's edges); with
    ``predicted`` (``evaluate --against``) the prediction beside the runs (:func:`evaluation_figure`).

    Parameters
    ----------
    path : path-like
        PNG to write.
    document : dict
        The summary document (:func:`micron_cov.output.evaluation_files.summary_document`): its
        ``histograms`` (display units), figures and targets.
    title : str, optional
        Figure title.
    predicted : dict, optional
        The predicted values of each histogram, display units (:func:`evaluation_figure`).
    model : str, optional
        The error model of a prediction, for the title.

    Returns
    -------
    path-like
        ``path``.
    """
    return save(evaluation_figure(document, title, predicted, model), path)
