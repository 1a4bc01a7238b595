"""Result files of a Monte Carlo check: montecarlo.csv and its summary.json.

Each writer writes one file, at the path it is given (inside a
:class:`~micron_cov.output.outdir.ResultWriter`'s staging directory).
"""

from __future__ import annotations

import numpy as np

from .. import __version__
from ..states import N_NAV
from ..units import display_factor
from .files import inputs_hash, write_csv, write_json

__all__ = [
    "MONTECARLO_BAND_LEVEL",
    "FAMILYWISE_FALSE_ALARM",
    "montecarlo_table",
    "write_montecarlo_csv",
    "montecarlo_summary",
    "write_montecarlo_summary",
]


#: Level of the sampling band written to ``montecarlo.csv`` and plotted.
MONTECARLO_BAND_LEVEL = 0.99


#: Family-wise false-alarm rate of the all-points check in the Monte Carlo ``summary.json``.
FAMILYWISE_FALSE_ALARM = 1e-3


def montecarlo_table(result, level=MONTECARLO_BAND_LEVEL):
    """Header and rows of ``montecarlo.csv``.

    Parameters
    ----------
    result : MonteCarloResult
        A Monte Carlo run (:func:`micron_cov.analysis.montecarlo.monte_carlo`).
    level : float
        Band level [-].

    Returns
    -------
    header : list of str
        ``t [s]``, then ``STATE mc [UNIT]``, ``STATE cov [UNIT]``, ``STATE band_lo [UNIT]``,
        ``STATE band_hi [UNIT]`` for each navigation state.
    data : ndarray, shape (N_t, 1 + 4·9)
        Time [s] and the four columns per state in display units.
    """
    lo, hi = result.band(level)
    header, cols = ["t [s]"], [result.times]
    for j, s in enumerate(result.states[:N_NAV]):
        f = display_factor(s.unit)
        for label, values in (("mc", result.rms), ("cov", result.cov_rms), ("band_lo", lo), ("band_hi", hi)):
            header.append(f"{s.name} {label} [{s.unit}]")
            cols.append(values[:, j] / f)
    return header, np.column_stack(cols)


def write_montecarlo_csv(path, result, level=MONTECARLO_BAND_LEVEL):
    """Write ``montecarlo.csv`` (see :func:`montecarlo_table`).

    Parameters
    ----------
    path : path-like
        Destination.
    result : MonteCarloResult
        A Monte Carlo run.
    level : float
        Band level [-].
    """
    write_csv(path, *montecarlo_table(result, level))


def montecarlo_summary(result):
    """Contents of the Monte Carlo ``summary.json``.

    Parameters
    ----------
    result : MonteCarloResult
        A Monte Carlo run.

    Returns
    -------
    dict
        N, seed, model, the fraction of (time, navigation state) points inside
        the :data:`MONTECARLO_BAND_LEVEL` band, the Bonferroni family-wise check,
        terminal RMS (SI), wall time [s] and samples × steps per second.
    """
    sc = result.scenario
    nav = [s.name for s in result.states[:9]]
    fw_level = result.familywise_level(FAMILYWISE_FALSE_ALARM)
    return {
        "name": sc.name,
        "model": result.model,
        "n_samples": result.n_samples,
        "seed": result.seed,
        "n_steps": result.n_steps,
        "t_final_s": float(result.times[-1]),
        "only": sorted(result.covariance.only) if result.covariance.only is not None else None,
        "band_level": MONTECARLO_BAND_LEVEL,
        "fraction_inside_band": result.inside_fraction(MONTECARLO_BAND_LEVEL),
        "fraction_mean_inside_band": float(result.mean_inside(MONTECARLO_BAND_LEVEL, nav).mean()),
        "familywise": {
            "false_alarm_rate": FAMILYWISE_FALSE_ALARM,
            "points": int(result.times.size * len(nav)),
            "pointwise_level": fw_level,
            "rms_all_inside": bool(result.inside(fw_level, nav).all()),
            "mean_all_inside": bool(result.mean_inside(fw_level, nav).all()),
        },
        "terminal_rms_si": {n: float(result.rms[-1, j]) for j, n in enumerate(nav)},
        "terminal_cov_rms_si": {n: float(result.cov_rms[-1, j]) for j, n in enumerate(nav)},
        "wall_time_s": round(result.wall_time, 6),
        "samples_steps_per_second": float(result.samples_steps_per_second),
        "chunk": result.chunk,
        "run": {
            "version": __version__,
            "scenario": sc.source,
            "inputs_sha256": inputs_hash(sc),
            "covariance_wall_time_s": round(float(result.covariance.wall_time), 6),
        },
    }


def write_montecarlo_summary(path, result):
    """Write the Monte Carlo ``summary.json`` (:func:`montecarlo_summary`, indented).

    Parameters
    ----------
    path : path-like
        Destination.
    result : MonteCarloResult
        A Monte Carlo run.
    """
    write_json(path, montecarlo_summary(result))
