"""The figure of ``micron-cov align --plot``: tilt and azimuth σ against time, with their closed-form limits."""

from __future__ import annotations

import numpy as np

from ...states import NAV_DEFAULT_UNITS
from ...units import display_factor
from .layout import pyplot, readable_log_ticks, readable_ticks, save, time_axis

__all__ = ["plot_alignment", "alignment_units", "ARCSEC", "ARCMIN"]

ARCSEC = np.pi / (180.0 * 3600.0)  # [rad]
ARCMIN = 60.0 * ARCSEC  # [rad]


def alignment_units(result):
    """The units an alignment's tilt (ψ_N, ψ_E) and azimuth (ψ_D) are shown in.

    The run's display units (``output.units``, ``--units``), but for ψ_D at the default, arcsec,
    which an alignment shows in arcmin (its σ is minutes of arc where the tilt's is seconds).

    Parameters
    ----------
    result : AlignmentResult
        The alignment.

    Returns
    -------
    dict of str to str
        ``psi_N``, ``psi_E``, ``psi_D`` → unit.
    """
    units = {s.name: s.unit for s in result.states if s.name in ("psi_N", "psi_E", "psi_D")}
    if units["psi_D"] == NAV_DEFAULT_UNITS["psi"]:
        units["psi_D"] = "arcmin"
    return units


def plot_alignment(path, result):
    """Write the tilt (ψ_N, ψ_E, arcsec) and azimuth (ψ_D, arcmin) σ histories of an alignment.

    In the units of :func:`alignment_units` (the tilt panel in ψ_N's).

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
    units = alignment_units(result)
    tilt_unit, azimuth_unit = units["psi_N"], units["psi_D"]
    tilt_f, azimuth_f = display_factor(tilt_unit), display_factor(azimuth_unit)
    t, label = time_axis(result.times)
    fig, (tilt, azimuth) = plt.subplots(1, 2, figsize=(10.0, 4.0), constrained_layout=True)
    for name, colour in (("psi_N", "C0"), ("psi_E", "C1")):
        tilt.semilogy(t, result.rms_of(name) / tilt_f, color=colour, label=f"σ {name}")
        tilt.axhline(
            result.limits[name] / tilt_f,
            color=colour,
            ls="--",
            lw=0.9,
            label=f"limit {result.limits[name] / tilt_f:.3g} {tilt_unit}",
        )
    azimuth.semilogy(t, result.rms_of("psi_D") / azimuth_f, color="C2", label="σ psi_D")
    azimuth.axhline(
        result.limits["psi_D"] / azimuth_f,
        color="C2",
        ls="--",
        lw=0.9,
        label=f"limit {result.limits['psi_D'] / azimuth_f:.3g} {azimuth_unit}",
    )
    panels = ((tilt, "tilt (levelling)", tilt_unit), (azimuth, "azimuth (gyrocompassing)", azimuth_unit))
    for ax, title, unit in panels:
        ax.set_title(title)
        ax.set_xlabel(label)
        ax.set_ylabel(f"1σ [{unit}]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
        readable_ticks(ax.xaxis)
        readable_log_ticks(ax.yaxis)
    fig.suptitle(f"{result.scenario.name}: model {result.model}, zero-velocity updates")
    return save(fig, path)
