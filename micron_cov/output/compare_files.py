"""Result files of a model comparison: compare.csv and its summary.json.

Each writer writes one file, at the path it is given (inside a
:class:`~micron_cov.output.outdir.ResultWriter`'s staging directory).
"""

from __future__ import annotations

import numpy as np

from .. import __version__
from ..units import display_factor
from .files import inputs_hash, write_csv, write_json

__all__ = ["compare_table", "write_compare_csv", "compare_summary", "write_compare_summary"]


def compare_table(comparison):
    """Header and rows of ``compare.csv``.

    Parameters
    ----------
    comparison : Comparison
        Both runs (:func:`micron_cov.analysis.compare.compare_models`).

    Returns
    -------
    header : list of str
        ``t [s]``, then per navigation state ``STATE A [UNIT]``, ``STATE B [UNIT]``,
        ``STATE ratio [-]`` (A, B the baseline and candidate names: micron45, exact).
    data : ndarray, shape (N, 1 + 27)
        Time [s], RMS in display units, ratios.
    """
    (na, ra), (nb, rb) = comparison.runs.items()
    header, cols = ["t [s]"], [comparison.times]
    ratio = comparison.ratio()
    for j, s in enumerate(comparison.nav_states):
        f = display_factor(s.unit)
        header += [f"{s.name} {na} [{s.unit}]", f"{s.name} {nb} [{s.unit}]", f"{s.name} ratio [-]"]
        cols += [ra.rms[:, j] / f, rb.rms[:, j] / f, ratio[:, j]]
    return header, np.column_stack(cols)


def write_compare_csv(path, comparison):
    """Write ``compare.csv`` (see :func:`compare_table`).

    Parameters
    ----------
    path : path-like
        Destination.
    comparison : Comparison
        Both runs.
    """
    write_csv(path, *compare_table(comparison))


def _finite(x):
    return float(x) if np.isfinite(x) else None


def compare_summary(comparison):
    """Contents of the comparison's ``summary.json`` (SI; ratios dimensionless, null if undefined).

    Parameters
    ----------
    comparison : Comparison
        Both runs.

    Returns
    -------
    dict
        ``name``, ``models``, ``t_final_s``, ``n_outputs``, ``terminal_rms_si`` and
        ``peak_rms_si`` per model (navigation states), ``terminal_ratio``, ``peak_ratio``,
        ``display_units``, ``checks`` per model, ``notes``, ``run``.
    """
    sc = comparison.scenario
    runs = comparison.runs
    names = [s.name for s in comparison.nav_states]
    rows = comparison.rows()
    return {
        "name": sc.name,
        "models": list(comparison.models),
        "t_final_s": float(comparison.times[-1]),
        "n_outputs": int(comparison.times.size),
        "terminal_rms_si": {m: {n: float(r.rms[-1, j]) for j, n in enumerate(names)} for m, r in runs.items()},
        "peak_rms_si": {m: {n: float(r.rms[:, j].max()) for j, n in enumerate(names)} for m, r in runs.items()},
        "terminal_ratio": {row["state"]: _finite(row["terminal_ratio"]) for row in rows},
        "peak_ratio": {row["state"]: _finite(row["peak_ratio"]) for row in rows},
        "display_units": {s.name: s.unit for s in comparison.nav_states},
        "only": sorted(comparison.candidate.only) if comparison.candidate.only is not None else None,
        "checks": {m: r.diagnostics for m, r in runs.items()},
        "notes": list(sc.notes),
        "run": {
            "version": __version__,
            "scenario": sc.source,
            "inputs_sha256": inputs_hash(sc),
            "wall_time_s": {m: round(float(r.wall_time), 6) for m, r in runs.items()},
        },
    }


def write_compare_summary(path, comparison):
    """Write the comparison's ``summary.json`` (:func:`compare_summary`, indented).

    Parameters
    ----------
    path : path-like
        Destination.
    comparison : Comparison
        Both runs.
    """
    write_json(path, compare_summary(comparison))
