"""Two models on one scenario: by default the report's 45 states against the exact model.

:func:`compare_models` runs two registered models (default: the first two of
:func:`micron_cov.models.registry.model_names`, ``micron45`` and ``exact``) on
the same scenario (same sources, same raw covariance) and returns a
:class:`Comparison` whose ratio histories ``candidate / baseline`` per
navigation state are what ``micron-cov compare`` writes. A ratio is 1 where
both RMS are zero (the two models agree exactly) and NaN where only the
baseline's is zero.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..dataframes import label, pandas_module, time_index
from ..models.registry import model_entry, model_names
from ..states import N_NAV
from ..units import display_factor
from .propagate import propagate

__all__ = ["Comparison", "compare_models", "rms_ratio", "default_pair"]


def default_pair():
    """The two models ``compare`` runs unless told otherwise: the registry's first two.

    Returns
    -------
    tuple of str
        (baseline, candidate), ``("micron45", "exact")``.
    """
    return model_names()[:2]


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
    runs : dict of str to Result
        Two runs keyed by model name, baseline first, then the candidate (the
        ratios are candidate / baseline). A run is also reachable as an
        attribute named after its model (``comparison.micron45``).
    """

    scenario: object
    runs: dict

    def __post_init__(self):
        if len(self.runs) != 2:
            raise ValueError(f"a comparison holds two runs, got {len(self.runs)}")

    def __getattr__(self, name):
        runs = self.__dict__.get("runs") or {}
        if name in runs:
            return runs[name]
        raise AttributeError(name)

    @property
    def models(self):
        """(baseline, candidate) model names."""
        return tuple(self.runs)

    @property
    def baseline(self):
        """The baseline run (the ratios' denominator)."""
        return self.runs[self.models[0]]

    @property
    def candidate(self):
        """The candidate run (the ratios' numerator)."""
        return self.runs[self.models[1]]

    @property
    def times(self):
        """Output times [s]."""
        return self.baseline.times

    @property
    def nav_states(self):
        """The nine navigation StateInfos (display units as the scenario asks)."""
        return self.baseline.states[:N_NAV]

    def ratio(self):
        """RMS ratio candidate / baseline per navigation state, shape (N, 9) [-]."""
        return rms_ratio(self.candidate.rms[:, :N_NAV], self.baseline.rms[:, :N_NAV])

    def rows(self):
        """Per navigation state: name, unit, terminal and peak RMS of each model (display units), ratios.

        Returns
        -------
        list of dict
            Keys ``state, unit, terminal_A, terminal_B, terminal_ratio, peak_A, peak_B,
            peak_ratio`` with A, B the baseline and candidate names (``terminal_micron45`` …).
        """
        (na, ra), (nb, rb) = self.runs.items()
        out = []
        for j, s in enumerate(self.nav_states):
            f = display_factor(s.unit)
            a, b = ra.rms[:, j], rb.rms[:, j]
            out.append(
                {
                    "state": s.name,
                    "unit": s.unit,
                    f"terminal_{na}": a[-1] / f,
                    f"terminal_{nb}": b[-1] / f,
                    "terminal_ratio": float(rms_ratio(b[-1], a[-1])),
                    f"peak_{na}": a.max() / f,
                    f"peak_{nb}": b.max() / f,
                    "peak_ratio": float(rms_ratio(b.max(), a.max())),
                }
            )
        return out

    def to_dataframe(self, display=True):
        """Both runs' RMS histories and their ratio, as a pandas DataFrame indexed by time [s].

        Parameters
        ----------
        display : bool
            Columns ``STATE MODEL [UNIT]`` in display units (True) or SI with bare names.

        Returns
        -------
        pandas.DataFrame
            The columns of ``compare.csv``: per navigation state ``STATE A``, ``STATE B`` (A, B
            the baseline and candidate: ``psi_N micron45 [arcsec]``, ``psi_N exact [arcsec]``)
            and ``STATE ratio [-]`` (candidate / baseline, in both unit systems).
        """
        pd = pandas_module("Comparison.to_dataframe()")
        (na, ra), (nb, rb) = self.runs.items()
        ratio = self.ratio()
        data = {}
        for j, s in enumerate(self.nav_states):
            f = display_factor(s.unit) if display else 1.0
            data[label(f"{s.name} {na}", s.unit, display)] = ra.rms[:, j] / f
            data[label(f"{s.name} {nb}", s.unit, display)] = rb.rms[:, j] / f
            data[f"{s.name} ratio [-]"] = ratio[:, j]
        return pd.DataFrame(data, index=time_index(pd, self.times))


def compare_models(scenario, only=None, p_raw=None, models=None):
    """Run two models on one scenario.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario (its ``model`` key is ignored).
    only : str or iterable of str, optional
        Keep only these error sources (as ``propagate --only``).
    p_raw : ndarray, shape (29, 29), optional
        Raw-constant covariance for both runs.
    models : sequence of str, optional
        Two registered names, baseline then candidate; default :func:`default_pair`.

    Returns
    -------
    Comparison
        Both results.

    Raises
    ------
    ScenarioError
        If a name is not registered or the scenario does not suit a model (micron45:
        unequal accelerometer correlation times).
    ValueError
        If ``models`` does not hold two distinct names.
    """
    models = tuple(default_pair() if models is None else models)
    if len(models) != 2 or models[0] == models[1]:
        raise ValueError(f"compare needs two distinct models, got {', '.join(map(str, models)) or 'none'}")
    for name in models:
        model_entry(name)
    return Comparison(scenario, {m: propagate(scenario, model=m, only=only, p_raw=p_raw) for m in models})
