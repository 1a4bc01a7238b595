"""The figure of ``micron-cov allan --plot``: the data's Allan deviation and the fitted model's, each term."""

from __future__ import annotations

import math

import numpy as np

from ...analysis.allan import allan_variance_model
from .layout import pyplot, save

__all__ = ["plot_allan"]

_DEG, _HR, _G = math.pi / 180.0, 3600.0, 9.80665


def plot_allan(fit, path, title=None):
    """Draw the data and the fitted model's Allan deviation (and each term) on log axes.

    Parameters
    ----------
    fit : AllanFit
        The fit (its ``tau``, ``adev`` are the data).
    path : str or Path
        The figure file (PNG, by its suffix).
    title : str, optional
        Figure title.

    Returns
    -------
    Path
        The file written.
    """
    plt = pyplot()
    unit, scale = ("deg/hr", _DEG / _HR) if fit.kind == "gyro" else ("ug", 1e-6 * _G)
    t = np.logspace(np.log10(fit.tau.min()), np.log10(fit.tau.max()), 200)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.loglog(fit.tau, fit.adev / scale, "o", ms=3, label="data")
    ax.loglog(t, fit.model(t) / scale, "-", lw=2, label="fitted model")
    parts = (
        ("white", np.sqrt(allan_variance_model(t, white=fit.white))),
        (
            "bias instability (Markov)",
            np.sqrt(
                allan_variance_model(t, bias_instability=fit.bias_instability, correlation_time=fit.correlation_time)
            ),
        ),
        ("rate random walk", np.sqrt(allan_variance_model(t, random_walk=fit.random_walk))),
    )
    for label, curve in parts:
        if np.any(curve > 0):
            ax.loglog(t, curve / scale, "--", lw=1, label=label)
    ax.set_xlabel("τ [s]")
    ax.set_ylabel(f"Allan deviation [{unit}]")
    ax.set_title(title or f"{fit.kind}: Allan deviation and the fitted model")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize=8)
    fig.tight_layout()
    return save(fig, path, dpi=120)
