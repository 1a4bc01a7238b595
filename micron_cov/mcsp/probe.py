"""How long a simulation will take, timed on this machine before it starts (docs/cli.md, "Size limits").

A probe flies the scenario's first :data:`PROBE_TRUTH_STEPS` truth steps (whole slow-loop steps)
twice: one trial, then a chunk of :data:`PROBE_TRIALS` (at most the run's chunk), and fits the
cost of a truth step of a chunk of ``n`` trials, ``a + b n`` [s]; a flight of no step times what a
chunk costs before its first step, ``s`` (the motion, the draws). The run's time is then
``chunks · s + steps · (chunks · a + trials · b)``, ``steps`` the truth steps of one trial. Where one slow-loop step holds more
truth steps than the probe flies (a TLF far above the SLF), there is nothing cheap to time, and
the per-step cost model of :func:`micron_cov.resources.simulate_estimate` stands. The probe flies
the path the run will take (the compiled kernels or numpy, :func:`micron_cov.mcsp.compiled.use_kernels`
of the whole run), the kernels compiled or loaded before anything is timed. With a truth
rate per trajectory segment the probe's slow steps are chosen at the fastest segment's TLF and
its truth steps counted segment by segment (:func:`micron_cov.mcsp.truth_nodes.truth_steps`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from .compiled import kernels_forced, use_kernels
from .ensemble import simulate_trials, trial_seed
from .errors import draw_errors
from .simulate import simulate
from .truth_nodes import truth_nodes, truth_steps

__all__ = ["PROBE_TRUTH_STEPS", "PROBE_TRIALS", "ProbeCost", "probe_cost"]

#: Truth steps a probe flies (rounded down to whole slow-loop steps): about 30 ms of one trial.
PROBE_TRUTH_STEPS = 1024
#: Trials of the probe's second flight (the chunk's size when it is smaller).
PROBE_TRIALS = 64


@dataclass(frozen=True)
class ProbeCost:
    """Cost of a truth step of a chunk of ``n`` trials, ``per_chunk + per_trial · n`` [s].

    Parameters
    ----------
    per_chunk : float [s]
        What a truth step costs whatever the chunk's size (the motion, C_M^I, the slow loop).
    per_trial : float [s]
        What each trial of the chunk adds.
    setup : float [s]
        What a chunk costs before its first step.
    wall : float [s]
        The probe's own time.
    """

    per_chunk: float
    per_trial: float
    setup: float
    wall: float

    def seconds(self, truth_steps, trials, chunk):
        """Time of ``trials`` trials of ``truth_steps`` steps each, flown ``chunk`` at a time [s].

        Parameters
        ----------
        truth_steps : float
            Truth steps of one trial.
        trials, chunk : int
            Trials in all, and per chunk.

        Returns
        -------
        float [s]
        """
        chunks = math.ceil(trials / max(1, chunk))
        return chunks * self.setup + float(truth_steps) * (chunks * self.per_chunk + trials * self.per_trial)


def probe_cost(scenario, rates, chunk, trials):
    """Time the scenario's first truth steps here (:class:`ProbeCost`), or None when a slow step is too long.

    Parameters
    ----------
    scenario : Scenario
        The scenario to fly (checked simulable).
    rates : Rates
        Loop frequencies.
    chunk : int
        Trials the run flies together.
    trials : int
        Trials in all: one is flown by :func:`micron_cov.mcsp.simulate` (the one-trial loop),
        more in chunks by :func:`micron_cov.mcsp.ensemble.simulate_trials`, and so is each probe.

    Returns
    -------
    ProbeCost or None
        None when one slow-loop step holds more than :data:`PROBE_TRUTH_STEPS` truth steps.
    """
    nodes = truth_nodes(rates)
    fastest = rates.tlf if nodes is None else nodes.fastest
    per_slow = rates.truth_per_fast * rates.fast_per_slow if rates.whole else fastest / rates.slf
    slow = min(int(PROBE_TRUTH_STEPS // per_slow), int(scenario.duration * rates.slf))
    if slow < 1:
        return None
    steps = slow * per_slow if nodes is None else truth_steps(rates, slow / rates.slf)
    times = np.array([0.0, slow / rates.slf])
    start = time.perf_counter()
    n = 1 if trials == 1 else min(max(1, int(chunk)), PROBE_TRIALS)
    single = trials == 1
    compiled = use_kernels(rates, min(chunk, trials) * truth_steps(rates, scenario.duration))  # the run's path
    with kernels_forced(compiled):
        if compiled:  # numba imported and the kernels compiled (or loaded) before anything is timed
            _flight(scenario, rates, times, n, single)
        setup = _flight(scenario, rates, times[:1], n, single)
        one = max(_flight(scenario, rates, times, 1, single) - setup, 0.0)
        if n == 1:
            return ProbeCost(one / steps, 0.0, setup, time.perf_counter() - start)
        many = max(_flight(scenario, rates, times, n, False) - setup, 0.0)
    per_trial = max(0.0, (many - one) / (n - 1)) / steps
    per_chunk = max(one / steps - per_trial, 0.0)
    return ProbeCost(per_chunk, per_trial, setup, time.perf_counter() - start)


def _flight(scenario, rates, times, n, single):
    """Wall time [s] of ``n`` trials (drawn, with noise) flown together to ``times[-1]`` (``single``:
    one trial by the one-trial loop)."""
    errors = [draw_errors(scenario, trial_seed(0, i)) for i in range(n)]
    seeds = [np.random.SeedSequence(0, spawn_key=(i, 0)) for i in range(n)]
    start = time.perf_counter()
    if single:
        simulate(scenario, errors[0], times, rates=rates, noise_seed=seeds[0])
    else:
        simulate_trials(scenario, errors, times, rates, noise_seeds=seeds)
    return time.perf_counter() - start
