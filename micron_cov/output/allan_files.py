"""The result files of ``micron-cov allan`` (docs/cli.md, "allan").

``allan.csv``
    one row per fitted level: ``level``, ``value``, ``sigma`` (1σ), ``unit`` (datasheet units),
    ``value_si``, ``sigma_si``; the levels of :func:`micron_cov.analysis.allan.fit_levels`.
``fragment.yaml``
    the fitted levels as the scenario's ``errors`` block
    (:func:`micron_cov.analysis.allan.scenario_fragment`), in datasheet units.
``allan.png`` (``--plot``)
    the data and the fitted model's Allan deviation, with each term
    (:func:`micron_cov.output.plots.allan.plot_allan`).
"""

from __future__ import annotations

import csv

__all__ = ["write_allan_csv", "write_fragment", "ALLAN_COLUMNS"]

#: The columns of allan.csv.
ALLAN_COLUMNS = ("level", "value", "sigma", "unit", "value_si", "sigma_si")


def write_allan_csv(path, levels):
    """Write allan.csv.

    Parameters
    ----------
    path : path-like
        Destination.
    levels : sequence of tuple
        ``(level, value, sigma, unit, value_si, sigma_si)`` rows (``fit_levels``).
    """
    with open(path, "w", newline="", encoding="utf-8") as fh:
        out = csv.writer(fh, lineterminator="\n")
        out.writerow(ALLAN_COLUMNS)
        for name, value, sigma, unit, value_si, sigma_si in levels:
            out.writerow([name, f"{value:.6g}", f"{sigma:.3g}", unit, f"{value_si:.9g}", f"{sigma_si:.3g}"])


def write_fragment(path, text, source):
    """Write fragment.yaml: the scenario fragment, under a comment naming where it came from.

    Parameters
    ----------
    path : path-like
        Destination.
    text : str
        The ``errors:`` block (``scenario_fragment``).
    source : str
        What was fitted (the input file and how it was read), for the comment.
    """
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(f"# fitted by micron-cov allan to {source}; merge into a scenario's errors block\n")
        fh.write(text)
