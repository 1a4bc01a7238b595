"""Ensembles of MCSP trials, vectorised over trials (docs/mcsp.md, "Ensembles").

:func:`simulate_ensemble` flies N trials of the mechanization of :func:`micron_cov.mcsp.simulate`
together: the truth loop's and the navigation computer's state arrays carry a leading
trial axis, so each loop step is one array operation for every trial of a chunk. Trial
``i`` draws its errors from ``SeedSequence(seed, spawn_key=(i,))`` and its Markov noise from
``SeedSequence(seed, spawn_key=(i, 0))``: a trial's numbers do not depend on N or on the
chunk of trials it ran in, and the RMS over trials is accumulated trial by trial in order,
so the result is bit-identical whatever the chunk size, and whatever ran the chunks: a
``runner`` (:mod:`micron_cov.mcsp.distributed`) may fly them on a cluster, each chunk comes
back as its trials' signed errors and the squares are added here, in trial order.

The truth loop runs in fixed blocks of :data:`TRUTH_BLOCK` TLF steps whatever the number of
trials; a chunk of T trials holds about ``T ×`` :func:`trial_bytes` bytes.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..dataframes import TIME_INDEX, label, pandas_module, time_index, unit_factors, xarray_module
from ..errors import ArgumentTypeError, require_seed, shorten
from ..states import nav_states
from .compiled import fly, use_kernels
from .errors import draw_errors
from .free_rates import fly_free_trials
from .loops import TruthLoops
from .loops import fly as fly_numpy
from .simulate import (
    DEFAULT_RATES,
    DEFAULT_REDUNDANT_AXIS_GAIN,
    check_simulable,
    kernel_context,
    motion_of,
    output_nodes,
)
from .sizing import block_steps, check_client_fits, check_ensemble_fits, default_chunk

__all__ = [
    "trial_seed",
    "Ensemble",
    "TruthLoops",
    "simulate_trials",
    "trial_chunks",
    "TrialChunks",
    "fly_chunk",
    "fly_serially",
    "simulate_ensemble",
]


def trial_seed(seed, trial):
    """The seed sequence of one trial's error draw.

    Parameters
    ----------
    seed : int
        The ensemble's non-negative seed.
    trial : int
        Trial index (from 0).

    Returns
    -------
    numpy.random.SeedSequence
        ``SeedSequence(seed, spawn_key=(trial,))``; its Markov noise uses ``spawn_key=(trial, 0)``.
    """
    return np.random.SeedSequence(seed, spawn_key=(int(trial),))


@dataclass(frozen=True)
class Ensemble:
    """RMS over the trials of an ensemble (and, when kept, every trial's signed errors).

    Parameters
    ----------
    times : ndarray, shape (n,) [s]
        Output times.
    rms : ndarray, shape (n, 9) [rad, m/s, m]
        √(mean over trials of the squared error) of ψ, δv, δr in the true L.
    trials : int
        Number of trials N.
    seed : int or None
        Ensemble seed (None: errors given).
    rates : Rates
        Loop frequencies.
    chunk : int
        Trials per chunk.
    errors : ndarray, shape (N, n, 9), optional
        Signed errors of every trial (``keep=True``).
    """

    times: np.ndarray
    rms: np.ndarray
    trials: int
    seed: object
    rates: object
    chunk: int
    errors: object = None

    def to_dataframe(self, states=None, display=True):
        """The RMS over trials as a pandas DataFrame indexed by time [s] (the ensemble's ``rms.csv``).

        Parameters
        ----------
        states : sequence of StateInfo, optional
            The nine navigation states with their display units; default
            :func:`micron_cov.states.nav_states` (``nav_states(scenario.output_units)`` gives a
            scenario's).
        display : bool
            Columns ``STATE [UNIT]`` in display units (True) or SI with bare names.

        Returns
        -------
        pandas.DataFrame
            One column per navigation state.
        """
        pd = pandas_module("Ensemble.to_dataframe()")
        states = nav_states() if states is None else tuple(states)
        return pd.DataFrame(
            self.rms / unit_factors([s.unit for s in states], display),
            index=time_index(pd, self.times),
            columns=[label(s.name, s.unit, display) for s in states],
        )

    def to_xarray(self, states=None, display=True):
        """Every trial's signed errors (kept with ``keep=True``) as an xarray DataArray trial × time × state.

        Parameters
        ----------
        states : sequence of StateInfo, optional
            The nine navigation states with their display units; default
            :func:`micron_cov.states.nav_states`.
        display : bool
            Values in each state's display unit (True) or SI.

        Returns
        -------
        xarray.DataArray
            Named ``errors``; dimensions ``trial`` (0 … N−1), ``t [s]``, ``state``; coordinate
            ``unit`` along ``state`` (the display units, or ``"SI"``).

        Raises
        ------
        ValueError
            If the ensemble kept no errors (:func:`simulate_ensemble` without ``keep=True``).
        """
        xr = xarray_module("Ensemble.to_xarray()")
        if self.errors is None:
            raise ValueError("this ensemble kept no trial errors: run simulate_ensemble(..., keep=True)")
        states = nav_states() if states is None else tuple(states)
        errors = np.asarray(self.errors, float)
        coords = {
            "trial": np.arange(errors.shape[0]),
            TIME_INDEX: np.asarray(self.times, float),
            "state": [s.name for s in states],
            "unit": ("state", [s.unit if display else "SI" for s in states]),
        }
        return xr.DataArray(
            errors / unit_factors([s.unit for s in states], display),
            dims=("trial", TIME_INDEX, "state"),
            coords=coords,
            name="errors",
            attrs={"trials": self.trials, **({} if self.seed is None else {"seed": self.seed})},
        )


def simulate_trials(
    scenario,
    errors,
    times=None,
    rates=DEFAULT_RATES,
    redundant_axis_gain=DEFAULT_REDUNDANT_AXIS_GAIN,
    noise_seeds=None,
    progress=None,
):
    """Trials with given errors flown together (one chunk; the trial axis first).

    Parameters
    ----------
    scenario : Scenario
        As :func:`micron_cov.mcsp.simulate`.
    errors : sequence of TrialErrors
        One per trial.
    times : array_like, optional [s]
        Output times (whole multiples of the SLF step); default the scenario's.
    rates : Rates
        Loop frequencies; rates that are not whole multiples of each other fly
        :func:`micron_cov.mcsp.free_rates.fly_free`.
    redundant_axis_gain : float or None
        k_c of Eq. (C-3); None: the fixed point each step.
    noise_seeds : sequence of SeedSequence, optional
        One Markov-noise seed per trial; None: the Markov processes decay without noise.
    progress : callable, optional
        Called with the time flown [s] after each block of slow-loop steps.

    Returns
    -------
    ndarray, shape (T, n, 9) [rad, m/s, m]
        Signed ψ, δv, δr of every trial in the true L.

    Raises
    ------
    ScenarioError
        For a scenario with measurements, events or ``errors.initial: from_alignment``
        (:func:`micron_cov.mcsp.simulate.check_simulable`).
    """
    check_simulable(scenario, "simulate_trials")
    motion, C_MB = motion_of(scenario)
    times = scenario.output_times() if times is None else np.asarray(times, float)
    H = 1.0 / rates.slf
    idx = output_nodes(times, H, motion.duration)
    per_slow = rates.truth_per_fast * rates.fast_per_slow
    T = len(errors)
    rngs = None if noise_seeds is None else [np.random.default_rng(s) for s in noise_seeds]
    context = kernel_context(scenario, motion, C_MB, block_steps(rates) // per_slow)
    if not rates.whole:  # loops whose nodes do not nest: the interpolating driver
        return fly_free_trials(context, errors, times, rates, redundant_axis_gain, rngs, progress)
    flyer = fly if T and use_kernels(rates, T * per_slow * int(idx.max())) else fly_numpy
    return flyer(context, errors, times, rates, redundant_axis_gain, rngs, progress=progress)


def trial_chunks(trials, chunk):
    """The chunks of an ensemble: consecutive trial ranges, in trial order.

    Parameters
    ----------
    trials : int
        N.
    chunk : int
        Trials per chunk (the last may hold fewer).

    Returns
    -------
    TrialChunks
        A sequence of ``(start, stop)``, one per chunk: trials ``start … stop − 1``, made as it is
        read (never a list of every chunk: an ensemble of 10¹² trials has 10¹¹ of them).
    """
    return TrialChunks(int(trials), int(chunk))


class TrialChunks(Sequence):
    """The chunks of :func:`trial_chunks` as a sequence computed on demand (length, index, iteration).

    Parameters
    ----------
    trials : int
        N.
    chunk : int
        Trials per chunk, at least 1.
    """

    def __init__(self, trials, chunk):
        if chunk < 1:
            raise ValueError(f"chunk: expected at least 1, got {chunk}")
        self.trials, self.chunk = trials, chunk

    def __len__(self):
        return -(-self.trials // self.chunk)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        if i < 0:
            i += len(self)
        if not 0 <= i < len(self):
            raise IndexError("chunk index out of range")
        start = i * self.chunk
        return start, min(self.trials, start + self.chunk)

    def __eq__(self, other):
        return list(self) == list(other) if isinstance(other, (list, tuple, TrialChunks)) else NotImplemented

    def __repr__(self):
        return f"TrialChunks(trials={self.trials}, chunk={self.chunk})"


def fly_chunk(
    scenario,
    seed,
    start,
    stop,
    times,
    rates=DEFAULT_RATES,
    redundant_axis_gain=DEFAULT_REDUNDANT_AXIS_GAIN,
    noise=True,
    progress=None,
):
    """The signed errors of one chunk of an ensemble's trials (what a cluster's worker computes).

    Parameters
    ----------
    scenario : Scenario
        Motion, instruments and 1σ errors.
    seed : int
        The ensemble's seed; trial i draws from :func:`trial_seed` ``(seed, i)``.
    start, stop : int
        Trials ``start … stop − 1``.
    times : ndarray, shape (n,) [s]
        Output times.
    rates : Rates
        Loop frequencies.
    redundant_axis_gain : float or None
        k_c of Eq. (C-3).
    noise : bool
        Drive the Markov processes with seeded noise (``SeedSequence(seed, spawn_key=(i, 0))``).
    progress : callable, optional
        Called with the time the chunk has flown [s] after each block of slow-loop steps.

    Returns
    -------
    ndarray, shape (stop − start, n, 9) [rad, m/s, m]
        Signed ψ, δv, δr of each trial in the true L; a trial's rows do not depend on the chunk.
    """
    ids = range(int(start), int(stop))
    errs = [draw_errors(scenario, trial_seed(seed, i)) for i in ids]
    seeds = [np.random.SeedSequence(seed, spawn_key=(i, 0)) for i in ids] if noise else None
    return simulate_trials(scenario, errs, times, rates, redundant_axis_gain, seeds, progress)


def fly_serially(
    scenario,
    seed,
    chunks,
    times,
    rates=DEFAULT_RATES,
    redundant_axis_gain=DEFAULT_REDUNDANT_AXIS_GAIN,
    noise=True,
    flown=None,
):
    """Fly the chunks one after the other in this process (the default runner of :func:`simulate_ensemble`).

    Parameters
    ----------
    scenario : Scenario
        Motion, instruments and 1σ errors.
    seed : int
        The ensemble's seed.
    chunks : sequence of tuple of int
        ``(start, stop)`` of each chunk (:func:`trial_chunks`).
    times : ndarray, shape (n,) [s]
        Output times.
    rates : Rates
        Loop frequencies.
    redundant_axis_gain : float or None
        k_c of Eq. (C-3).
    noise : bool
        Drive the Markov processes with seeded noise.
    flown : callable, optional
        Called as ``flown(start, stop, t)`` while chunk ``start … stop − 1`` flies: the time it
        has reached [s], after each block of slow-loop steps.

    Yields
    ------
    ndarray, shape (stop − start, n, 9) [rad, m/s, m]
        :func:`fly_chunk` of each chunk, in the order of ``chunks``.
    """
    for start, stop in chunks:
        tick = None if flown is None else (lambda t, a=start, b=stop: flown(a, b, t))
        yield fly_chunk(scenario, seed, start, stop, times, rates, redundant_axis_gain, noise, tick)


def _count(value, name):
    """``value`` as an int when it is a whole number (an int, or an integral numpy integer); else refused."""
    import numbers

    if isinstance(value, numbers.Integral) and not isinstance(value, bool):
        return int(value)
    raise ArgumentTypeError(f"{name}: expected a whole number (an int), got {shorten(repr(value))}")


def simulate_ensemble(
    scenario,
    seed,
    trials,
    times=None,
    rates=DEFAULT_RATES,
    redundant_axis_gain=DEFAULT_REDUNDANT_AXIS_GAIN,
    chunk=None,
    keep=False,
    noise=True,
    available=None,
    runner=None,
    progress=None,
    flown=None,
):
    """N seeded trials in chunks, vectorised over the trials of a chunk; the RMS over trials.

    Parameters
    ----------
    scenario : Scenario
        Motion, instruments and 1σ errors.
    seed : int
        Non-negative seed; trial i uses :func:`trial_seed` ``(seed, i)``.
    trials : int
        N ≥ 1.
    times : array_like, optional [s]
        Output times; default the scenario's.
    rates : Rates
        Loop frequencies.
    redundant_axis_gain : float or None
        k_c of Eq. (C-3).
    chunk : int, optional
        Trials flown together; default as many as :data:`DEFAULT_CHUNK_BYTES` holds.
    keep : bool
        Keep every trial's signed errors (``Ensemble.errors``).
    noise : bool
        Drive the Markov processes with seeded noise (else they decay from their draws).
    available : int, optional
        Memory [bytes] the run may use; default :func:`micron_cov.resources.available_memory`.
    runner : callable, optional
        Where the chunks fly: called as :func:`fly_serially` is (the default, this process) and
        yielding each chunk's :func:`fly_chunk` in chunk order;
        :class:`micron_cov.mcsp.distributed.DaskRunner` sends them to a cluster. A runner other
        than the default checks the memory where the chunks run; this process then checks only
        what it holds (the sums, one chunk's errors and the kept errors).
    progress : callable, optional
        Called with no argument after each chunk has been added to the sums.
    flown : callable, optional
        Called as ``flown(start, stop, t)`` while the chunk of trials ``start … stop − 1`` flies in
        this process (the default runner): the time it has reached [s], after each block of
        slow-loop steps. A cluster's chunks fly elsewhere and report only through ``progress``.

    Returns
    -------
    Ensemble
        RMS over trials (and the errors when kept); identical for every ``chunk`` and runner:
        the squares are added trial by trial in trial order, here, whatever ran the chunks.

    Raises
    ------
    ResourceError
        Before anything is allocated, when the run would not fit in memory.
    ScenarioError
        For a scenario with measurements, events or ``errors.initial: from_alignment``
        (:func:`micron_cov.mcsp.simulate.check_simulable`).
    ArgumentTypeError
        For N or a chunk that is not a whole number (``2.9``, ``"3"``, True).
    ValueError
        For N < 1 or a chunk < 1.
    """
    check_simulable(scenario, "simulate_ensemble")
    trials = _count(trials, "trials")
    seed = require_seed(seed)
    if trials < 1:
        raise ValueError(f"trials: expected at least 1, got {trials}")
    times = scenario.output_times() if times is None else np.asarray(times, float)
    chunk = default_chunk(rates, times.size, trials) if chunk is None else min(_count(chunk, "chunk"), trials)
    if chunk < 1:
        raise ValueError(f"chunk: expected at least 1, got {chunk}")
    if runner is None:
        runner = fly_serially if flown is None else functools.partial(fly_serially, flown=flown)
        check_ensemble_fits(times.size, trials, chunk, rates, keep, available)
    else:
        check_client_fits(times.size, trials, chunk, keep, available)
    sumsq = np.zeros((times.size, 9))
    kept = np.empty((trials, times.size, 9)) if keep else None
    chunks = trial_chunks(trials, chunk)
    results = runner(scenario, seed, chunks, times, rates, redundant_axis_gain, noise)
    try:
        for (start, stop), out in zip(chunks, results):
            out = np.asarray(out)
            if out.shape != (stop - start, times.size, 9):
                raise RuntimeError(f"chunk of trials {start}-{stop - 1}: got errors of shape {out.shape}")
            for j, e in enumerate(out):  # trial by trial, in order: the sum does not depend on the chunk
                sumsq += e * e
                if keep:
                    kept[start + j] = e
            if progress is not None:
                progress()
    finally:
        getattr(results, "close", lambda: None)()  # a runner's pending chunks are cancelled on an error
    return Ensemble(times, np.sqrt(sumsq / trials), trials, seed, rates, chunk, kept)
