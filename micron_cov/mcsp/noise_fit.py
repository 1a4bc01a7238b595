"""Equivalent white noise of an ensemble: from the direct simulation back to the covariance (docs/mcsp.md).

An ensemble's mean square error is, to first order, the covariance of the scenario's own error
sources plus what the covariance does not hold (the mechanization's own errors, vibration,
sampling). :func:`fit_white_noise` fits that excess with the two IMU-noise sources the covariance
already carries, ``errors.angle_random_walk`` N and ``errors.velocity_random_walk`` W (the same
level on the three case axes): the variance of each is linear in its level squared, so

    RMS_ens²(t) ≈ σ²_scenario(t) + N² V_N(t) + W² V_W(t),

with V_N, V_W the variances of ``propagate`` for a unit level alone. N², W² ≥ 0 are the
non-negative least squares over the fitted span's ψ and horizontal δv, δr, each point divided by
RMS_ens² (a relative fit: the χ² band of an RMS is relative). Their 1σ comes from a bootstrap over
the trials (the points of one ensemble share its trials, so they are not independent).
:func:`noise_fragment` writes the levels as an instrument file that a scenario merges
(``instruments: [..., noise_fit.yaml]``) to carry them into a long covariance run.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import nnls

from ..analysis.propagate import propagate
from ..dataframes import pandas_module

__all__ = ["NoiseFit", "fit_white_noise", "noise_fragment", "FIT_STATES"]

#: States the fit compares: the attitude and the horizontal velocity and position errors (the
#: vertical channel is damped by the altimeter and is not a random walk).
FIT_STATES = ("psi_N", "psi_E", "psi_D", "dv_N", "dv_E", "dr_N", "dr_E")
_ORDER = ("psi_N", "psi_E", "psi_D", "dv_N", "dv_E", "dv_D", "dr_N", "dr_E", "dr_D")
#: Unit levels the basis runs are propagated at (their variances are then scaled) [rad/√s, m/s/√s].
_UNIT = {"angle_random_walk": math.radians(1e-3) / 60.0, "velocity_random_walk": 1e-5 * 9.80665}
_BOOTSTRAP = 200


@dataclass(frozen=True)
class NoiseFit:
    """Equivalent angle and velocity random walks of an ensemble.

    Parameters
    ----------
    angle_random_walk, velocity_random_walk : float [rad/√s], [m/s/√s]
        The fitted levels N and W (on each case axis).
    angle_random_walk_sigma, velocity_random_walk_sigma : float
        Their 1σ (bootstrap over the trials), same units.
    span : tuple of float [s]
        First and last output time fitted.
    trials : int
        Trials of the ensemble.
    residual : float [-]
        RMS over the fitted points of (model variance − ensemble mean square) / ensemble mean square.
    """

    angle_random_walk: float
    velocity_random_walk: float
    angle_random_walk_sigma: float
    velocity_random_walk_sigma: float
    span: tuple
    trials: int
    residual: float

    def to_dataframe(self):
        """The two levels as a pandas DataFrame, as ``noise_fit.yaml`` states them.

        Returns
        -------
        pandas.DataFrame
            Index ``level`` (``angle_random_walk``, ``velocity_random_walk``); columns ``value``
            and ``sigma`` in datasheet units, ``unit`` (``deg/sqrt(hr)``, ``ug/sqrt(Hz)``),
            ``value_si`` and ``sigma_si`` (rad/√s, m/s/√s).
        """
        pd = pandas_module("NoiseFit.to_dataframe()")
        rows = []
        for key, unit, factor in (
            ("angle_random_walk", "deg/sqrt(hr)", math.radians(1.0) / 60.0),
            ("velocity_random_walk", "ug/sqrt(Hz)", 9.80665e-6),
        ):
            value, sigma = getattr(self, key), getattr(self, f"{key}_sigma")
            rows.append((key, value / factor, sigma / factor, unit, value, sigma))
        columns = ["level", "value", "sigma", "unit", "value_si", "sigma_si"]
        return pd.DataFrame(rows, columns=columns).set_index("level")


def _with_only(scenario, key=None):
    """The scenario with every 1σ zero but ``key`` at its unit level (None: the scenario as it is)."""
    if key is None:
        return scenario
    errors = {k: np.zeros_like(np.asarray(v, float)) for k, v in scenario.errors.items()}
    errors[key] = np.full(3, _UNIT[key])
    return dataclasses.replace(scenario, errors=errors)


def _variances(scenario, times, key=None):
    """(n, 7) variance of the fitted states of ``propagate`` at ``times``."""
    result = propagate(_with_only(scenario, key))
    cols = [result.index(s) for s in FIT_STATES]
    var = result.rms[:, cols] ** 2
    if len(result.times) == len(times) and np.allclose(result.times, times):
        return var
    return np.column_stack([np.interp(times, result.times, v) for v in var.T])


def fit_white_noise(scenario, times, errors, span=None):
    """Fit N (ARW) and W (VRW) so that the covariance reproduces an ensemble's RMS growth.

    Parameters
    ----------
    scenario : Scenario
        The ensemble's scenario (its own error sources are the covariance's σ_scenario).
    times : ndarray, shape (n,) [s]
        Output times of the ensemble.
    errors : ndarray, shape (N, n, 9) [rad, m/s, m]
        Every trial's signed errors (``simulate_ensemble(..., keep=True).errors``).
    span : tuple of float, optional [s]
        First and last time fitted; default after t = 0 to the end.

    Returns
    -------
    NoiseFit
        The levels, their 1σ and the fit's residual.

    Raises
    ------
    ValueError
        For fewer than 2 trials or no output time in the span.
    """
    errors = np.asarray(errors, float)
    if errors.shape[0] < 2:
        raise ValueError("fit_white_noise: expected an ensemble of at least 2 trials")
    lo, hi = span if span is not None else (times[1] if len(times) > 1 else times[0], times[-1])
    keep = (times >= lo) & (times <= hi) & (times > 0)
    if not keep.any():
        raise ValueError(f"fit_white_noise: no output time in the span {lo:g}-{hi:g} s after t = 0")
    cols = [_ORDER.index(s) for s in FIT_STATES]
    sq = errors[:, keep][:, :, cols] ** 2
    base = _variances(scenario, times)[keep]
    basis = [_variances(scenario, times, key)[keep] for key in ("angle_random_walk", "velocity_random_walk")]

    def solve(ms):
        ok = ms > 0
        w = 1.0 / ms[ok]
        A = np.column_stack([b[ok] * w for b in basis])
        x, _ = nnls(A, (ms[ok] - base[ok]) * w)
        return x, A @ x - (ms[ok] - base[ok]) * w

    x, res = solve(sq.mean(axis=0))
    rng = np.random.default_rng(np.random.SeedSequence(0))
    boot = np.array([solve(sq[rng.integers(0, len(sq), len(sq))].mean(axis=0))[0] for _ in range(_BOOTSTRAP)])
    levels = np.sqrt(x) * np.array([_UNIT["angle_random_walk"], _UNIT["velocity_random_walk"]])
    sigmas = np.sqrt(boot).std(axis=0, ddof=1) * np.array([_UNIT["angle_random_walk"], _UNIT["velocity_random_walk"]])
    return NoiseFit(
        float(levels[0]),
        float(levels[1]),
        float(sigmas[0]),
        float(sigmas[1]),
        (float(times[keep][0]), float(times[keep][-1])),
        int(errors.shape[0]),
        float(np.sqrt(np.mean(res**2))),
    )


def noise_fragment(fit, scenario_name):
    """The fitted levels as an instrument file (YAML text) that a scenario merges under its own.

    Parameters
    ----------
    fit : NoiseFit
        The fit.
    scenario_name : str
        The ensemble's scenario, for the header.

    Returns
    -------
    str
        ``name``, ``description`` and ``errors: {angle_random_walk, velocity_random_walk}`` in
        deg/sqrt(hr) and ug/sqrt(Hz), with their 1σ in comments.
    """
    arw = math.degrees(fit.angle_random_walk) * 60.0
    arw_s = math.degrees(fit.angle_random_walk_sigma) * 60.0
    vrw = fit.velocity_random_walk / 9.80665e-6
    vrw_s = fit.velocity_random_walk_sigma / 9.80665e-6
    return (
        f"# Equivalent white noise of {fit.trials} trials of the direct simulation of {scenario_name}\n"
        f'# (micron-cov simulate --fit-noise; docs/mcsp.md, "From simulation back to covariance"): the levels\n'
        f"# with which propagate's RMS, beside the scenario's own sources, follows the ensemble's RMS over\n"
        f"# {fit.span[0]:g}-{fit.span[1]:g} s (relative residual {fit.residual:.3g}). Merge it under a scenario:\n"
        f"#   instruments: [<the scenario's instrument file>, noise_fit.yaml]\n"
        f"name: noise_fit_{scenario_name}\n"
        f"description: equivalent ARW and VRW of the direct simulation of {scenario_name}, {fit.trials} trials\n"
        f"errors:\n"
        f'  angle_random_walk: "{arw:.6g} deg/sqrt(hr)"      # 1σ of the fit {arw_s:.3g} deg/sqrt(hr)\n'
        f'  velocity_random_walk: "{vrw:.6g} ug/sqrt(Hz)"     # 1σ of the fit {vrw_s:.3g} ug/sqrt(Hz)\n'
    )
