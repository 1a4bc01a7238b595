"""The figure of ``micron-cov align --plot``: tilt and azimuth σ against time, with their closed-form limits."""

from __future__ import annotations

import numpy as np

from .layout import pyplot, readable_log_ticks, readable_ticks, save, time_axis

__all__ = ["plot_alignment", "ARCSEC", "ARCMIN"]

ARCSEC = np.pi / (180.0 * 3600.0)  # [rad]
ARCMIN = 60.0 * ARCSEC  # [rad]


def plot_alignment(path, result):
    """Write the tilt (ψ_N, ψ_E, arcsec) and azimuth (ψ_D, arcmin) σ histories of an alignment.

    Each panel is logarithmic in σ, its ticks plain numbers (``3``, ``5``, ``10``, ``20``), and carries
    the closed-form limits
    (:func:`micron_cov.analysis.alignment.closed_form_limits`) as horizontal lines.

    Parameters
    ----------
    path : path-like
        PNG to write.
    result : AlignmentResult
        From :func:`micron_cov.analysis.alignment.align`.

    Returns
    -------
    path-like
        ``path``.
    """
    plt = pyplot()
    t, label = time_axis(result.times)
    fig, (tilt, azimuth) = plt.subplots(1, 2, figsize=(10.0, 4.0), constrained_layout=True)
    for name, colour in (("psi_N", "C0"), ("psi_E", "C1")):
        tilt.semilogy(t, result.rms_of(name) / ARCSEC, color=colour, label=f"σ {name}")
        tilt.axhline(
            result.limits[name] / ARCSEC,
            color=colour,
            ls="--",
            lw=0.9,
            label=f"limit {result.limits[name] / ARCSEC:.3g} arcsec",
        )
    azimuth.semilogy(t, result.rms_of("psi_D") / ARCMIN, color="C2", label="σ psi_D")
    azimuth.axhline(
        result.limits["psi_D"] / ARCMIN,
        color="C2",
        ls="--",
        lw=0.9,
        label=f"limit {result.limits['psi_D'] / ARCMIN:.3g} arcmin",
    )
    for ax, title, unit in ((tilt, "tilt (levelling)", "arcsec"), (azimuth, "azimuth (gyrocompassing)", "arcmin")):
        ax.set_title(title)
        ax.set_xlabel(label)
        ax.set_ylabel(f"1σ [{unit}]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
        readable_ticks(ax.xaxis)
        readable_log_ticks(ax.yaxis)
    fig.suptitle(f"{result.scenario.name}: model {result.model}, zero-velocity updates")
    return save(fig, path)
