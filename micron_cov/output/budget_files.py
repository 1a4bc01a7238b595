"""Result files of an error budget: budget.csv, budget_peak.csv, budget_groups.csv and the histories.

Each writer writes one file, at the path it is given (inside a
:class:`~micron_cov.output.outdir.ResultWriter`'s staging directory).
"""

from __future__ import annotations

import numpy as np

from .files import format_number

__all__ = ["budget_table", "write_budget_csv", "write_budget_histories"]


def budget_table(budget, at="end", grouped=False):
    """Header and rows of ``budget.csv`` (docs/scenario.md, "Error sources and budgets").

    Parameters
    ----------
    budget : Budget
        From :func:`micron_cov.analysis.budget.error_budget`.
    at : {"end", "peak"}
        Terminal contributions (``budget.csv``) or peak contributions (``budget_peak.csv``).
    grouped : bool
        One row per group (``budget_groups.csv``) instead of per source.

    Returns
    -------
    header : list of str
        ``source``, ``group``, then ``STATE [UNIT]`` per navigation state.
    rows : list of list
        One row per source (or group) in display units, then ``total`` — the
        full run's RMS (``budget.full``) when it was checked, else the root sum
        of squares of the rows.
    """
    factors = budget.display_factors()
    header = ["source", "group"] + [f"{s.name} [{s.unit}]" for s in budget.states]
    values = budget.rms(at, grouped) / factors
    labels = [(g, g) for g in budget.groups()] if grouped else [(s.name, s.group) for s in budget.sources]
    rows = [[name, group] + list(v) for (name, group), v in zip(labels, values)]
    total_var = budget.full if budget.full is not None else budget.total
    total = total_var[-1] if at == "end" else total_var.max(axis=0)
    rows.append(["total", ""] + list(np.sqrt(np.maximum(total, 0.0)) / factors))
    return header, rows


def write_budget_csv(path, budget, at="end", grouped=False):
    """Write ``budget.csv`` (or the peak / grouped variants) with 12 significant digits.

    Parameters
    ----------
    path : path-like
        Destination.
    budget : Budget
        From :func:`micron_cov.analysis.budget.error_budget`.
    at : {"end", "peak"}
        Which contributions.
    grouped : bool
        Rows per group.
    """
    header, rows = budget_table(budget, at, grouped)
    with open(path, "w", newline="") as fh:
        fh.write(",".join(header) + "\n")
        for row in rows:
            fh.write(",".join(row[:2] + [format_number(v) for v in row[2:]]) + "\n")


def write_budget_histories(csv_path, npz_path, budget):
    """Per-source RMS histories: a long CSV and a compact ``.npz``.

    Parameters
    ----------
    csv_path : path-like
        ``t [s],source,STATE [UNIT]…``: one row per output time per source with
        non-zero σ, display units.
    npz_path : path-like
        Arrays ``times`` [s], ``sources``, ``groups``, ``states``, ``units``,
        ``rms`` (N, n_sources, 9) [SI] for all sources, ``full_rms`` (N, 9) [SI].
    budget : Budget
        From :func:`micron_cov.analysis.budget.error_budget`.
    """
    rms = np.sqrt(np.maximum(budget.variance, 0.0))
    factors = budget.display_factors()
    with open(csv_path, "w", newline="") as fh:
        fh.write(",".join(["t [s]", "source"] + [f"{s.name} [{s.unit}]" for s in budget.states]) + "\n")
        for i, s in enumerate(budget.sources):
            if s.sigma == 0.0:
                continue
            for t, v in zip(budget.times, rms[:, i] / factors):
                fh.write(",".join([format_number(t), s.name] + [format_number(x) for x in v]) + "\n")
    full = budget.full if budget.full is not None else budget.total
    np.savez_compressed(
        npz_path,
        times=budget.times,
        sources=np.array(budget.names),
        groups=np.array([s.group for s in budget.sources]),
        states=np.array(budget.state_names),
        units=np.array([s.unit for s in budget.states]),
        rms=rms,
        full_rms=np.sqrt(np.maximum(full, 0.0)),
    )
