"""Both models on one scenario: the report's 45 states against the exact model.

:func:`compare_models` runs ``micron45`` and ``exact`` on the same scenario
(same sources, same raw covariance) and returns a :class:`Comparison` whose
ratio histories ``exact / micron45`` per navigation state are what
``micron-cov compare`` writes. A ratio is 1 where both RMS are zero (the two
models agree exactly) and NaN where only micron45's is zero.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import __version__
from ..io.results import inputs_hash, write_csv
from ..states import N_NAV
from ..units import display_factor

__all__ = ["Comparison", "compare_models", "compare_table", "compare_summary", "write_compare_csv"]

MODELS = ("micron45", "exact")


def rms_ratio(numerator, denominator):
    """``numerator / denominator`` with 1 where both are zero and NaN where only the denominator is.

    Parameters
    ----------
    numerator, denominator : ndarray
        Non-negative RMS values (same shape, same unit).

    Returns
    -------
    ndarray
        The ratio [-].
    """
    num, den = np.asarray(numerator, float), np.asarray(denominator, float)
    out = np.full(np.broadcast(num, den).shape, np.nan)
    np.divide(num, den, out=out, where=den > 0)
    return np.where((den == 0) & (num == 0), 1.0, out)


@dataclass
class Comparison:
    """Two covariance runs of one scenario.

    Parameters
    ----------
    scenario : Scenario
        What was run.
    micron45 : Result
        The report's 45-state model.
    exact : Result
        The exact 35-state model.
    """

    scenario: object
    micron45: object
    exact: object

    @property
    def times(self):
        """Output times [s]."""
        return self.micron45.times

    @property
    def nav_states(self):
        """The nine navigation StateInfos (display units as the scenario asks)."""
        return self.micron45.states[:N_NAV]

    def ratio(self):
        """RMS ratio exact / micron45 per navigation state, shape (N, 9) [-]."""
        return rms_ratio(self.exact.rms[:, :N_NAV], self.micron45.rms[:, :N_NAV])

    def rows(self):
        """Per navigation state: name, unit, terminal and peak RMS of each model (display units), ratios.

        Returns
        -------
        list of dict
            Keys ``state, unit, terminal_micron45, terminal_exact, terminal_ratio,
            peak_micron45, peak_exact, peak_ratio``.
        """
        out = []
        for j, s in enumerate(self.nav_states):
            f = display_factor(s.unit)
            a, b = self.micron45.rms[:, j], self.exact.rms[:, j]
            out.append({
                "state": s.name, "unit": s.unit,
                "terminal_micron45": a[-1] / f, "terminal_exact": b[-1] / f,
                "terminal_ratio": float(rms_ratio(b[-1], a[-1])),
                "peak_micron45": a.max() / f, "peak_exact": b.max() / f,
                "peak_ratio": float(rms_ratio(b.max(), a.max())),
            })
        return out


def compare_models(scenario, only=None, p_raw=None):
    """Run both models on one scenario.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario (its ``model`` key is ignored).
    only : str or iterable of str, optional
        Keep only these error sources (as ``propagate --only``).
    p_raw : ndarray, shape (29, 29), optional
        Raw-constant covariance for both runs.

    Returns
    -------
    Comparison
        Both results.

    Raises
    ------
    ScenarioError
        If the scenario does not suit micron45 (unequal accelerometer correlation times).
    """
    from .propagate import propagate

    runs = {m: propagate(scenario, model=m, only=only, p_raw=p_raw) for m in MODELS}
    return Comparison(scenario, runs["micron45"], runs["exact"])


def compare_table(comparison):
    """Header and rows of ``compare.csv``.

    Parameters
    ----------
    comparison : Comparison
        Both runs.

    Returns
    -------
    header : list of str
        ``t [s]``, then per navigation state ``STATE micron45 [UNIT]``,
        ``STATE exact [UNIT]``, ``STATE ratio [-]``.
    data : ndarray, shape (N, 1 + 27)
        Time [s], RMS in display units, ratios.
    """
    header, cols = ["t [s]"], [comparison.times]
    ratio = comparison.ratio()
    for j, s in enumerate(comparison.nav_states):
        f = display_factor(s.unit)
        header += [f"{s.name} micron45 [{s.unit}]", f"{s.name} exact [{s.unit}]", f"{s.name} ratio [-]"]
        cols += [comparison.micron45.rms[:, j] / f, comparison.exact.rms[:, j] / f, ratio[:, j]]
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
    runs = {"micron45": comparison.micron45, "exact": comparison.exact}
    names = [s.name for s in comparison.nav_states]
    rows = comparison.rows()
    return {
        "name": sc.name,
        "models": list(MODELS),
        "t_final_s": float(comparison.times[-1]),
        "n_outputs": int(comparison.times.size),
        "terminal_rms_si": {m: {n: float(r.rms[-1, j]) for j, n in enumerate(names)} for m, r in runs.items()},
        "peak_rms_si": {m: {n: float(r.rms[:, j].max()) for j, n in enumerate(names)} for m, r in runs.items()},
        "terminal_ratio": {row["state"]: _finite(row["terminal_ratio"]) for row in rows},
        "peak_ratio": {row["state"]: _finite(row["peak_ratio"]) for row in rows},
        "display_units": {s.name: s.unit for s in comparison.nav_states},
        "only": sorted(comparison.exact.only) if comparison.exact.only is not None else None,
        "checks": {m: r.diagnostics for m, r in runs.items()},
        "notes": list(sc.notes),
        "run": {
            "version": __version__,
            "scenario": sc.source,
            "inputs_sha256": inputs_hash(sc),
            "wall_time_s": {m: round(float(r.wall_time), 6) for m, r in runs.items()},
        },
    }
