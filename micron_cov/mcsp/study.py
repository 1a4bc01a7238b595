"""One point of a mechanization-error study: a scenario flown by ``simulate`` (docs/cli.md, "sweep").

``micron-cov sweep`` with ``simulation.*`` keys (or ``--simulate``) flies each point through the
direct simulation instead of the covariance: one deterministic trial (the scenario's
``simulation.errors``, or errors drawn with the seed exactly as ``micron-cov simulate --seed S``
draws them; with perfect instruments, none) or an ensemble of ``trials``. :func:`simulated_point`
returns what the sweep tabulates, in the shape of a propagation result (``times``, ``rms``,
``states``, ``names``, ``index``), the magnitude of one trial's signed errors standing for its RMS.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ScenarioError
from ..states import nav_states
from ..units import display_factor
from .ensemble import simulate_ensemble
from .errors import draw_errors, fixed_errors
from .simulate import Rates, check_simulable
from .simulate import simulate as fly_trial

__all__ = ["SimulatedPoint", "simulated_point"]


@dataclass(frozen=True)
class SimulatedPoint:
    """The navigation errors of one sweep point flown by the direct simulation.

    Parameters
    ----------
    times : ndarray, shape (n,) [s]
        Output times.
    rms : ndarray, shape (n, 9) [rad, m/s, m]
        |error| of the one trial, or the RMS over the trials, of ψ, δv, δr in the true L.
    errors : ndarray, shape (n, 9) or None
        The signed errors of the one trial (None for an ensemble).
    states : tuple of StateInfo
        The nine navigation states with the scenario's display units.
    scenario : Scenario
        The point's scenario.
    trials : int
        Trials flown.
    model : str
        ``"mcsp"``: what flew the point (a propagation result names its error model here).
    """

    times: np.ndarray
    rms: np.ndarray
    errors: np.ndarray | None
    states: tuple
    scenario: object
    trials: int
    model: str = "mcsp"

    @property
    def names(self):
        """State names, in column order."""
        return tuple(s.name for s in self.states)

    def index(self, name):
        """Column of a state.

        Parameters
        ----------
        name : str
            A navigation state (``dr_N``).

        Returns
        -------
        int
            Its column.
        """
        return self.names.index(name)

    def rms_display(self):
        """``rms`` in the display units of ``states`` (as ``rms.csv`` writes it)."""
        return self.rms / np.array([display_factor(s.unit) for s in self.states])


def simulated_point(scenario, trials=1, seed=0):
    """Fly one sweep point through the direct simulation.

    Parameters
    ----------
    scenario : Scenario
        The point's scenario (its ``simulation`` block: rates, implementation, start).
    trials : int
        1: one trial, its errors the scenario's ``simulation.errors`` or drawn with ``seed`` (as
        ``micron-cov simulate --seed``); above 1: an ensemble (trial i from
        ``SeedSequence(seed, spawn_key=(i,))``).
    seed : int
        Non-negative seed.

    Returns
    -------
    SimulatedPoint
        Its error magnitudes (or RMS) at the scenario's output times.

    Raises
    ------
    ScenarioError
        For what ``simulate`` refuses (measurements, events, from_alignment; ``simulation.errors``
        with ``trials`` above 1).
    ValueError
        For output times off the slow-loop grid.
    """
    check_simulable(scenario, "sweep")
    rates = Rates(**scenario.simulation.rates)
    states = nav_states(scenario.output_units)
    fixed = fixed_errors(scenario)
    if trials > 1:
        if fixed is not None:
            raise ScenarioError("simulation.errors", "fixes one trial's errors; an ensemble (--trials) draws them")
        ens = simulate_ensemble(scenario, seed=seed, trials=trials, rates=rates)
        return SimulatedPoint(ens.times, ens.rms, None, states, scenario, trials)
    errors = draw_errors(scenario, seed) if fixed is None else fixed
    trial = fly_trial(scenario, errors, rates=rates, noise_seed=np.random.SeedSequence(seed).spawn(1)[0])
    return SimulatedPoint(trial.times, np.abs(trial.errors), trial.errors, states, scenario, 1)
