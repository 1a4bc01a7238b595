"""Monte Carlo check of the covariance: sampled error histories against √diag(P).

The covariance of a linear error model is the second moment of its error
histories. Sampling those histories — the raw constants ``r ~ N(0, P_raw)``,
the Markov states from their steady state, the discrete process noise of every
step — and propagating them through the same model gives an ensemble whose
RMS must match the covariance RMS of :func:`micron_cov.analysis.propagate.propagate`
within sampling error. That is the check this module provides.

Each sample moves as ``x ← Φ x + w`` with ``w ~ N(0, Q_k)``, the exact discrete
noise of the step; at an attitude change ``x ← T_x x + T_r r`` with the raw
constants ``r`` carried beside ``x``. All samples move at once: the states of
a chunk of samples form an ``(n, samples)`` matrix and one step is one matrix
product. Only sums and sums of squares per output time are kept, so memory
does not grow with the number of samples.

Sampling band
    Every state of a sample is a zero-mean Gaussian with variance σ², so for N
    independent samples ``N·rms²/σ² ~ χ²_N`` exactly, and the two-sided band of
    level ``1 − α`` is ``σ √(χ²_{N,α/2}/N) ≤ rms ≤ σ √(χ²_{N,1−α/2}/N)``
    (≈ ``σ (1 ± z/√(2N))``). The sample mean is ``N(0, σ²/N)``.

Along a trajectory Φ and Q_k differ at every step: each step then has its own
factor ``L_k`` (``L_k L_kᵀ = Q_k``), and ``w = L_k z`` with ``z`` drawn exactly as
on a laboratory run (one draw of the factor's width per step, per block, in
step order).

Aided runs
    With ``measurements`` (docs/aided.md) every sample is corrected at each update time as the
    filter of the covariance run corrects it, with that run's gains:
    ``x ← (I − K H) x − K v``, ``v ~ N(0, R)`` drawn per sample (after the step's process
    noise, from the block's stream). The ensemble then estimates the true-error covariance of
    that filter, which for the optimal gains is the covariance run's P.

Randomness
    Samples are drawn in blocks of :data:`BLOCK`; block ``b`` has its own
    stream ``SeedSequence(seed, spawn_key=(b,))`` (the ``b``-th child of
    ``SeedSequence(seed)``) and every block is propagated as its own matrix
    product and summed into the totals in block order. The result is therefore
    bit-identical for a given seed whatever the chunk size.
"""

from __future__ import annotations

import functools
import time as _time
from dataclasses import dataclass, field

import numpy as np

from ..dataframes import label, pandas_module, time_index
from ..discretisation import psd_factor, sampling_factor
from ..engine.checks import PSD_TOLERANCE
from ..engine.plan import CHUNK
from ..engine.runner import Consumer, Run, walk
from ..errors import ArgumentValueError, require_seed, shorten
from ..models.measurements import measurement_noise
from ..resources import montecarlo_estimate
from ..states import N_NAV
from ..units import display_factor
from .alignment import run_start
from .propagate import propagate

__all__ = [
    "MonteCarloResult",
    "monte_carlo",
    "rms_band",
    "mean_band",
    "psd_factor",
    "sampling_factor",
    "handoff_factors",
    "BLOCK",
    "DEFAULT_CHUNK",
    "Sampler",
    "SampleChunk",
    "StepCache",
    "initial_factors",
    "noise_first_order",
]

#: Samples per random stream (and per matrix product within a chunk).
BLOCK = 1000
#: Default number of samples propagated together (rounded down to whole blocks).
DEFAULT_CHUNK = 5000
#: Eigenvalues of a noise correlation matrix below this fraction of the largest are dropped.
RANK_TOLERANCE = 1e-12


# --- statistics ----------------------------------------------------------------


def rms_band(sigma, n_samples, level=0.99):
    """Two-sided sampling band of the ensemble RMS of zero-mean Gaussian samples.

    Parameters
    ----------
    sigma : array_like [any unit]
        True RMS (here √diag(P)).
    n_samples : int
        Ensemble size N.
    level : float
        Probability that the ensemble RMS of one state at one time falls inside.

    Returns
    -------
    lo, hi : ndarray
        ``σ √(χ²_{N,α/2}/N)`` and ``σ √(χ²_{N,1−α/2}/N)`` with ``α = 1 − level``, same unit as σ.
    """
    from scipy.stats import chi2

    alpha = 1.0 - level
    sigma = np.asarray(sigma, float)
    lo = np.sqrt(chi2.ppf(0.5 * alpha, n_samples) / n_samples)
    hi = np.sqrt(chi2.isf(0.5 * alpha, n_samples) / n_samples)
    return sigma * lo, sigma * hi


def mean_band(sigma, n_samples, level=0.99):
    """Half-width of the two-sided band of the ensemble mean of zero-mean Gaussian samples.

    Parameters
    ----------
    sigma : array_like [any unit]
        True RMS.
    n_samples : int
        Ensemble size N.
    level : float
        Probability that the mean of one state at one time falls inside ``±`` the half-width.

    Returns
    -------
    ndarray
        ``z σ/√N`` with ``z`` the ``1 − α/2`` normal quantile, same unit as σ.
    """
    from scipy.stats import norm

    return norm.isf(0.5 * (1.0 - level)) * np.asarray(sigma, float) / np.sqrt(n_samples)


# --- result --------------------------------------------------------------------


@dataclass
class MonteCarloResult:
    """Ensemble statistics of one Monte Carlo run beside the covariance of the same run.

    Parameters
    ----------
    covariance : Result
        :func:`micron_cov.analysis.propagate.propagate` on the same scenario, model and sources.
    n_samples : int
        Ensemble size N.
    seed : int
        Seed of the random streams.
    rms : ndarray, shape (N_t, n) [SI]
        Ensemble RMS (about zero, the true mean) of every state at every output time.
    mean : ndarray, shape (N_t, n) [SI]
        Ensemble mean.
    wall_time : float [s]
        Time the sampling took (the covariance run not included).
    n_steps : int
        Propagation steps per sample.
    chunk : int
        Samples propagated together.
    diagnostics : dict
        Rank of the discrete-noise factor, rank of the raw-constant factor, block size.
    """

    covariance: object
    n_samples: int
    seed: int
    rms: np.ndarray
    mean: np.ndarray
    wall_time: float
    n_steps: int
    chunk: int
    diagnostics: dict = field(default_factory=dict)

    @property
    def scenario(self):
        """The scenario run."""
        return self.covariance.scenario

    @property
    def model(self):
        """Model name."""
        return self.covariance.model

    @property
    def states(self):
        """States with their display units (as the covariance result)."""
        return self.covariance.states

    @property
    def times(self):
        """Output times [s], shape (N_t,)."""
        return self.covariance.times

    @property
    def cov_rms(self):
        """√diag(P) [SI], shape (N_t, n)."""
        return self.covariance.rms

    @property
    def samples_steps_per_second(self):
        """Throughput: samples × steps per second of sampling wall time."""
        return self.n_samples * self.n_steps / max(self.wall_time, 1e-12)

    def band(self, level=0.99):
        """Sampling band of the ensemble RMS around √diag(P) (see :func:`rms_band`).

        Parameters
        ----------
        level : float
            Two-sided band level.

        Returns
        -------
        lo, hi : ndarray, shape (N_t, n) [SI]
            Band limits.
        """
        return rms_band(self.cov_rms, self.n_samples, level)

    def inside(self, level=0.99, states=None):
        """Whether the ensemble RMS lies in its band, per output time and state.

        Parameters
        ----------
        level : float
            Band level.
        states : sequence of str, optional
            State names; default every state.

        Returns
        -------
        ndarray of bool, shape (N_t, len(states))
            True inside. A point whose σ is zero (in round-off of the state's
            largest σ) is inside when the ensemble is zero there too.
        """
        cols = self._columns(states)
        lo, hi = self.band(level)
        tol = 1e-9 * np.max(self.cov_rms[:, cols], axis=0)
        mc = self.rms[:, cols]
        return (mc >= lo[:, cols] - tol) & (mc <= hi[:, cols] + tol)

    def mean_inside(self, level=0.99, states=None):
        """Whether the ensemble mean lies within ``±z σ/√N`` (see :func:`mean_band`).

        Parameters
        ----------
        level : float
            Band level.
        states : sequence of str, optional
            State names; default every state.

        Returns
        -------
        ndarray of bool, shape (N_t, len(states))
            True where the mean is inside.
        """
        cols = self._columns(states)
        half = mean_band(self.cov_rms[:, cols], self.n_samples, level)
        tol = 1e-9 * np.max(self.cov_rms[:, cols], axis=0)
        return np.abs(self.mean[:, cols]) <= half + tol

    def inside_fraction(self, level=0.99, states=None):
        """Fraction of (time, state) points whose ensemble RMS is inside the band.

        Parameters
        ----------
        level : float
            Band level.
        states : sequence of str, optional
            States; default the nine navigation states.

        Returns
        -------
        float
            Fraction in [0, 1].
        """
        return float(np.mean(self.inside(level, self._nav(states))))

    def familywise_level(self, false_alarm=1e-3, states=None):
        """Pointwise band level that holds the family-wise false-alarm rate over all points (Bonferroni).

        Parameters
        ----------
        false_alarm : float
            Probability that a correct covariance puts at least one point outside.
        states : sequence of str, optional
            States checked; default the navigation states.

        Returns
        -------
        float
            ``1 − false_alarm / K``, K the number of (time, state) points.
        """
        k = self.times.size * len(self._nav(states))
        return 1.0 - false_alarm / k

    def _nav(self, states):
        return states if states is not None else [s.name for s in self.states[:N_NAV]]

    def _columns(self, states):
        names = [s.name for s in self.states]
        return np.arange(len(names)) if states is None else np.array([names.index(s) for s in states])

    def to_dataframe(self, display=True, level=0.99, states=None):
        """Ensemble RMS beside √diag(P) and its sampling band, as a pandas DataFrame indexed by time [s].

        Parameters
        ----------
        display : bool
            Columns ``STATE QUANTITY [UNIT]`` in display units (True) or SI with bare names.
        level : float
            Level of the band (:meth:`band`; ``montecarlo.csv`` uses 0.99).
        states : sequence of str, optional
            States; default the nine navigation states.

        Returns
        -------
        pandas.DataFrame
            Per state, in this order: ``STATE mc`` (ensemble RMS), ``STATE cov`` (√diag P),
            ``STATE band_lo``, ``STATE band_hi`` (the columns of ``montecarlo.csv``) and
            ``STATE mean`` (ensemble mean).
        """
        pd = pandas_module("MonteCarloResult.to_dataframe()")
        cols = self._columns(self._nav(states))
        lo, hi = self.band(level)
        data = {}
        for j in cols:
            s = self.states[j]
            f = display_factor(s.unit) if display else 1.0
            for what, values in (
                ("mc", self.rms),
                ("cov", self.cov_rms),
                ("band_lo", lo),
                ("band_hi", hi),
                ("mean", self.mean),
            ):
                data[label(f"{s.name} {what}", s.unit, display)] = values[:, j] / f
        return pd.DataFrame(data, index=time_index(pd, self.times))


# --- the sampler -----------------------------------------------------------------


class StepCache:
    """Permuted transitions and noise factors of a run, shared by every chunk of samples.

    A time-invariant model's Φ and every noise factor are kept (one per step
    size). A time-varying model's per-step Φ are kept only while they number
    at most :data:`~micron_cov.engine.plan.CHUNK` in all; beyond that they are
    formed again for every chunk of samples, so memory stays bounded by a
    chunk of steps however long the run.

    Parameters
    ----------
    perm : ndarray of int, shape (n,)
        State order of the samples (noise subspace first).

    Attributes
    ----------
    kept_steps : int
        Per-step transitions held (at most ``CHUNK``).
    """

    def __init__(self, perm):
        self.perm = perm
        self._phis, self._factors, self._stretches = {}, {}, {}
        self.kept_steps = 0
        self.moving_rank = 0

    def noise_factor(self, transitions, dt):
        """Factor ``L`` (``L Lᵀ = Q_k`` on the noise subspace) of one step, None if there is no noise.

        Parameters
        ----------
        transitions : Transitions
            The segment's step matrices.
        dt : float [s]
            Step.

        Returns
        -------
        ndarray, shape (s, k) or None
            The factor.
        """
        key = (id(transitions), dt)
        if key not in self._factors:
            factor = sampling_factor(transitions.step(dt).q_s, RANK_TOLERANCE, PSD_TOLERANCE)
            self._factors[key] = (transitions, factor if factor.shape[1] else None)
        return self._factors[key][1]

    def noise_rank(self):
        """Largest rank of the noise factors used."""
        return max(max((f.shape[1] for _, f in self._factors.values() if f is not None), default=0), self.moving_rank)

    def steps(self, transitions, stretch):
        """Φ of every step of a stretch in the samples' state order.

        Parameters
        ----------
        transitions : Transitions
            The segment's step matrices.
        stretch : Stretch
            Fine steps.

        Returns
        -------
        iterable of ndarray, shape (n, n)
            One Φ per step.
        """
        key = (id(transitions), stretch.t, stretch.dt, stretch.count)
        if key in self._stretches:
            return self._stretches[key][1]
        phis = (self._permuted(phi) for phi in transitions.each_step(stretch))
        if self.kept_steps + stretch.count <= CHUNK:
            phis = list(phis)
            self._stretches[key] = (transitions, phis)
            self.kept_steps += stretch.count
        return phis

    def moving_steps(self, transitions, stretch):
        """Φ (samples' state order) and the noise factor of every step of a stretch on a moving vehicle.

        There Q_k differs at every step (:meth:`~micron_cov.engine.transitions.Transitions.each_noise`),
        so each step has its own factor ``L_k`` (``L_k L_kᵀ = Q_k`` on the noise subspace).
        Kept, like :meth:`steps`, while at most :data:`~micron_cov.engine.plan.CHUNK` steps are held.

        Parameters
        ----------
        transitions : Transitions
            The segment's step matrices.
        stretch : Stretch
            Fine steps.

        Returns
        -------
        iterable of (ndarray, ndarray or None)
            Φ, shape (n, n), and ``L_k``, shape (s, k), or None without noise, per step.
        """
        key = (id(transitions), stretch.t, stretch.dt, stretch.count, "moving")
        if key in self._stretches:
            return self._stretches[key][1]
        pairs = (
            (self._permuted(phi), self._step_factor(q))
            for phi, (_, q) in zip(transitions.each_step(stretch), transitions.each_noise(stretch))
        )
        if self.kept_steps + stretch.count <= CHUNK:
            pairs = list(pairs)
            self._stretches[key] = (transitions, pairs)
            self.kept_steps += stretch.count
        return pairs

    def _step_factor(self, q):
        factor = sampling_factor(q, RANK_TOLERANCE, PSD_TOLERANCE)
        if not factor.shape[1]:
            return None
        self.moving_rank = max(self.moving_rank, factor.shape[1])
        return factor

    def _permuted(self, phi):
        if id(phi) in self._phis:
            return self._phis[id(phi)][1]
        out = phi[np.ix_(self.perm, self.perm)]
        if len(self._phis) < 16:  # a time-invariant model repeats a few Φ objects
            self._phis[id(phi)] = (phi, out)
        return out


@dataclass
class Sampler:
    """What every chunk of samples needs: the run, the initial factors, the totals.

    Parameters
    ----------
    run : Run
        The run.
    cache : StepCache
        Transitions shared by the chunks.
    n_noise : int
        Size of the noise subspace, the leading block of the (permuted) states.
    g : ndarray, shape (n, 29)
        Initial map, permuted.
    r_factor : ndarray, shape (29, k_r)
        Factor of P_raw.
    m_factor : ndarray, shape (n, k_m)
        Markov directions × steady-state σ, permuted.
    seed : int
        Seed of the random streams.
    carry_r : bool
        Carry the raw constants (needed at attitude events).
    sum_sq, total : ndarray, shape (N_t, n)
        Running sums of squares and sums per output time.
    n_steps : int
        Steps per sample (set by the first chunk).
    updates : tuple of UpdateRecord
        The covariance run's measurement updates (an aided run; empty otherwise): the gains
        every sample is corrected with.
    handoff : tuple of ndarray or None
        ``errors.initial: from_alignment``: (L_x permuted, shape (n, k); L_r, shape (29, k)), the
        factor of the alignment's final covariance of ``[x; r]``; each sample starts from
        ``x = L_x ξ``, ``r = L_r ξ``, ξ ~ N(0, I_k) (the Markov states' covariance is inside L_x).
        None otherwise.
    """

    run: object
    cache: StepCache
    n_noise: int
    g: np.ndarray
    r_factor: np.ndarray
    m_factor: np.ndarray
    seed: int
    carry_r: bool
    sum_sq: np.ndarray
    total: np.ndarray
    n_steps: int = 0
    updates: tuple = ()
    handoff: tuple | None = None

    def run_chunk(self, blocks):
        """Propagate whole blocks ``[(index, size), …]`` of equal size and add them to the totals.

        Parameters
        ----------
        blocks : list of (int, int)
            Block indices and their (equal) sizes.
        """
        chunk = SampleChunk(self, blocks)
        self.n_steps = walk(self.run, chunk)
        if chunk.row + 1 != self.run.grid.size:
            raise AssertionError(f"recorded {chunk.row + 1} output rows for {self.run.grid.size} output times")

    def add(self, row, x):
        """Add each block's sums to the totals, in block order (chunk-independent rounding).

        Parameters
        ----------
        row : int
            Output row.
        x : ndarray, shape (blocks, n, size)
            The samples' states.
        """
        sq = np.einsum("bns,bns->bn", x, x)
        sm = x.sum(axis=2)
        for i in range(x.shape[0]):
            self.sum_sq[row] += sq[i]
            self.total[row] += sm[i]


class SampleChunk(Consumer):
    """The walk's consumer that moves one chunk of samples: ``x ← Φ x``, ``x[:s] += L z``, events.

    Parameters
    ----------
    sampler : Sampler
        Factors, cache and totals.
    blocks : list of (int, int)
        Block indices and their (equal) sizes.
    """

    coarse = False

    def __init__(self, sampler, blocks):
        self.sampler = sampler
        nb, size = len(blocks), blocks[0][1]
        self.rngs = [np.random.default_rng(np.random.SeedSequence(sampler.seed, spawn_key=(b,))) for b, _ in blocks]
        if sampler.handoff is not None:  # from the alignment: [x; r] = L ξ
            l_x, l_r = sampler.handoff
            xi = np.stack([g.standard_normal((l_x.shape[1], size)) for g in self.rngs])
            r, self.x = np.matmul(l_r, xi), np.matmul(l_x, xi)
        else:
            z_r = np.stack([g.standard_normal((sampler.r_factor.shape[1], size)) for g in self.rngs])
            z_m = np.stack([g.standard_normal((sampler.m_factor.shape[1], size)) for g in self.rngs])
            r = np.matmul(sampler.r_factor, z_r)  # (nb, 29, size)
            self.x = np.matmul(sampler.g, r) + np.matmul(sampler.m_factor, z_m)
        self.r = r if sampler.carry_r else None
        self.row = 0
        sampler.add(0, self.x)
        self.buf = np.empty_like(self.x)
        self.noise_buf = {}
        self.nb, self.size = nb, size
        self.corrections = _corrections(sampler)  # (time, K, H, R factor) per update, samples' state order
        self.next_update = 0

    def advance(self, stretch):
        """Every step of a stretch: transition, process noise, record.

        Parameters
        ----------
        stretch : Stretch
            Fine steps.
        """
        if self.transitions.moving:
            self._advance_moving(stretch)
            return
        cache, n_noise = self.sampler.cache, self.sampler.n_noise
        noise = cache.noise_factor(self.transitions, stretch.dt)
        z = None
        if noise is not None:
            z = self.noise_buf.get(noise.shape[1])
            if z is None:
                z = self.noise_buf[noise.shape[1]] = np.empty((self.nb, noise.shape[1], self.size))
        x, buf = self.x, self.buf
        for j, phi in enumerate(cache.steps(self.transitions, stretch)):
            np.matmul(phi, x, out=buf)
            x, buf = buf, x
            if noise is not None:
                for i, g in enumerate(self.rngs):
                    g.standard_normal(out=z[i])
                x[:, :n_noise] += np.matmul(noise, z)
            if self.corrections:
                self._correct(x, float(stretch.ends[j]))
            if stretch.record[j]:
                self.row += 1
                self.sampler.add(self.row, x)
        self.x, self.buf = x, buf

    def _correct(self, x, t):
        """The filter's corrections due at t, in place: ``x ← x − K (H x + v)``."""
        tol = self.sampler.run.tol
        while self.next_update < len(self.corrections) and self.corrections[self.next_update][0] <= t + tol:
            t_u, gain, h, r_factor = self.corrections[self.next_update]
            self.next_update += 1
            if t_u < t - tol:
                raise AssertionError(f"update at {t_u:g} s passed without a step ending there (at {t:g} s)")
            v = np.stack([r_factor @ g.standard_normal((r_factor.shape[1], self.size)) for g in self.rngs])
            x -= np.matmul(gain, np.matmul(h, x) + v)

    def _advance_moving(self, stretch):
        """Every step of a stretch on a moving vehicle: its own Φ and noise factor; draws as :meth:`advance`."""
        n_noise = self.sampler.n_noise
        x, buf = self.x, self.buf
        for j, (phi, noise) in enumerate(self.sampler.cache.moving_steps(self.transitions, stretch)):
            np.matmul(phi, x, out=buf)
            x, buf = buf, x
            if noise is not None:
                z = self.noise_buf.get(noise.shape[1])
                if z is None:
                    z = self.noise_buf[noise.shape[1]] = np.empty((self.nb, noise.shape[1], self.size))
                for i, g in enumerate(self.rngs):
                    g.standard_normal(out=z[i])
                x[:, :n_noise] += np.matmul(noise, z)
            if self.corrections:
                self._correct(x, float(stretch.ends[j]))
            if stretch.record[j]:
                self.row += 1
                self.sampler.add(self.row, x)
        self.x, self.buf = x, buf

    def event(self, segment, t_x, t_r):
        """``x ← T_x x + T_r r`` at the attitude change.

        Parameters
        ----------
        segment : Segment
            The segment that ends.
        t_x : ndarray, shape (n, n)
            Map of the states.
        t_r : ndarray, shape (n, 29)
            Map of the raw constants.
        """
        perm = self.sampler.cache.perm
        t_x = np.asarray(t_x, float)[np.ix_(perm, perm)]
        t_r = np.asarray(t_r, float)[perm]
        self.x = np.matmul(t_x, self.x) + np.matmul(t_r, self.r)

    def record(self, t):
        """Add the samples after an event at an output time to the totals.

        Parameters
        ----------
        t : float [s]
            The event time.
        """
        self.row += 1
        self.sampler.add(self.row, self.x)


def _corrections(sampler):
    """The covariance run's updates as ``(time, K, H, R^½)`` in the samples' state order."""
    if not sampler.updates:
        return ()

    perm = sampler.cache.perm
    specs = sampler.run.scenario.measurements
    return tuple(
        (u.time, u.gain[perm], u.H[:, perm], np.sqrt(measurement_noise(specs[u.index]))) for u in sampler.updates
    )


def _sampler(run, seed, carry_r):
    """The sampler of a run (states permuted: noise subspace first) and the permutation back."""
    g, r_factor, m_factor = _initial_factors(run)
    n = g.shape[0]
    perm = noise_first_order(run.idx, n)
    zeros = np.zeros((run.grid.size, n))
    sampler = Sampler(
        run, StepCache(perm), run.idx.size, g[perm], r_factor, m_factor[perm], seed, carry_r, zeros, zeros.copy()
    )
    if run.joint0 is not None:  # errors.initial: from_alignment
        sampler.handoff = handoff_factors(run, perm)
    return sampler, np.argsort(perm)


def handoff_factors(run, perm):
    """How a sample starts from the alignment: ``[x; r] = L ξ``, ``L`` the sampling factor of its covariance.

    ``L`` is :func:`~micron_cov.discretisation.sampling_factor` of the joint covariance of the
    states and the raw constants the alignment hands over (``run.joint0``), so the samples a
    seed draws do not depend on how the alignment's own factor came out.

    Parameters
    ----------
    run : Run
        A run started from its alignment (``run.joint0`` set).
    perm : ndarray of int, shape (n,)
        The samples' state order (:func:`noise_first_order`).

    Returns
    -------
    l_x : ndarray, shape (n, k)
        The states' rows, in the samples' order.
    l_r : ndarray, shape (29, k)
        The raw constants' rows.
    """
    n = perm.size
    joint = sampling_factor(run.joint0, RANK_TOLERANCE, None)
    return joint[:n][perm], joint[n:]


def _blocks(n_samples, chunk):
    """Chunks of whole blocks ``[[(index, size), …], …]``; a short last block runs alone."""
    sizes = [BLOCK] * (n_samples // BLOCK) + ([n_samples % BLOCK] if n_samples % BLOCK else [])
    per = max(1, int(chunk) // BLOCK)
    full = [(b, s) for b, s in enumerate(sizes) if s == BLOCK]
    out = [full[i : i + per] for i in range(0, len(full), per)]
    if sizes and sizes[-1] != BLOCK:
        out.append([(len(sizes) - 1, sizes[-1])])
    return out


def noise_first_order(idx, n):
    """The state order of the samplers: the noise subspace first, then the other states.

    Parameters
    ----------
    idx : ndarray of int
        The states the process noise reaches (``Run.idx``).
    n : int
        Number of states.

    Returns
    -------
    ndarray of int, shape (n,)
        A permutation; ``numpy.argsort`` of it maps back.
    """
    return np.concatenate([idx, np.setdiff1d(np.arange(n), idx)])


def _initial_factors(run):
    """The factors :func:`_sampler` starts from (:func:`initial_factors`; a seam the tests replace)."""
    return initial_factors(run)


def initial_factors(run):
    """How a sample starts: the initial map, a factor of P_raw and the Markov steady state.

    Every sample is ``x(0) = G r + M z`` with ``r = F u``, ``u`` and ``z`` standard normal.

    Parameters
    ----------
    run : Run
        The run (:class:`micron_cov.engine.runner.Run`: its scenario, model, ``p_raw``, ``mvar``).

    Returns
    -------
    g : ndarray, shape (n, 29)
        The model's initial map ``G`` at the scenario's attitude, t = 0.
    r_factor : ndarray, shape (29, k)
        ``F`` with ``F Fᵀ = P_raw`` (rank k).
    m_factor : ndarray, shape (n, m)
        The Markov directions scaled by their steady-state σ, zero-σ sources dropped.
    """
    c = run.scenario.C_ML
    r_factor = sampling_factor(run.p_raw, RANK_TOLERANCE, PSD_TOLERANCE)
    b = run.model.markov_map(c)
    keep = run.mstart > 0  # white noise and random walks start at zero
    return run.model.initial_map(c, 0.0), r_factor, b[:, keep] * np.sqrt(run.mstart[keep])


def _single_threaded_blas():
    """One BLAS thread for the sampling loop, if threadpoolctl is there.

    Each step is a few small matrix products (45 × 45 by 45 × 1000); a threaded
    BLAS gains nothing on them and, on a loaded 2-core machine, its spinning
    threads made the loop ten times slower.
    """
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - optional speed-up
        import contextlib

        return contextlib.nullcontext()
    return threadpool_limits(limits=1, user_api="blas")


def _check_arguments(n_samples, seed, chunk):
    require_seed(seed)
    for name, value, low, what in (
        ("n_samples", n_samples, 2, "an integer of at least 2"),
        ("chunk", chunk, 1, "a positive integer"),
    ):
        if name == "chunk" and value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
            raise ArgumentValueError(f"{name} must be {what}, got {shorten(repr(value))}")


def monte_carlo(scenario, n_samples, seed, model=None, only=None, chunk=None, progress=None, p_raw=None):
    """Sample error histories of a scenario and compare their RMS with the covariance.

    Parameters
    ----------
    scenario : Scenario
        A loaded scenario.
    n_samples : int
        Ensemble size N (at least 2).
    seed : int
        Non-negative seed; equal seeds give bit-identical results, whatever ``chunk``.
    model : str, optional
        ``"micron45"`` or ``"exact"``; default the scenario's.
    only : str or iterable of str, optional
        Keep only these error sources (as ``propagate --only`` takes them).
    chunk : int, optional
        Samples propagated together (memory ``~ 8 (n + 29) chunk`` bytes); rounded
        down to whole blocks of :data:`BLOCK`, default :data:`DEFAULT_CHUNK`.
    progress : callable, optional
        Called with the number of samples done after each chunk.
    p_raw : ndarray, shape (29, 29), optional
        Covariance of the raw constants (any symmetric PSD matrix), replacing the scenario's diagonal one.

    Returns
    -------
    MonteCarloResult
        Ensemble RMS and mean per output time and state, beside √diag(P) of
        :func:`micron_cov.analysis.propagate.propagate` on the same inputs.

    Raises
    ------
    ArgumentValueError
        If ``n_samples``, ``seed`` or ``chunk`` is not an integer in its range (a ValueError).
    ValueError
        If ``p_raw`` is not PSD.
    ResourceError
        If the run would not fit in memory (:func:`~micron_cov.resources.montecarlo_estimate`),
        before anything is propagated.

    Notes
    -----
    Every chunk of samples walks the run plan (:func:`micron_cov.engine.runner.walk`).
    Φ and the noise factor of a time-invariant model are computed once; a
    time-varying model's per-step Φ are kept for at most
    :data:`~micron_cov.engine.plan.CHUNK` steps (:class:`StepCache`) and
    formed again per chunk beyond that, so memory is bounded by a chunk of
    steps, not the length of the run.
    """
    _check_arguments(n_samples, seed, chunk)

    chunk = DEFAULT_CHUNK if chunk is None else int(chunk)
    size = functools.partial(montecarlo_estimate, n_samples=int(n_samples), chunk=chunk, block=BLOCK)
    start = _time.perf_counter()
    with _single_threaded_blas():
        run = Run(
            scenario,
            model,
            only,
            p_raw,
            estimate=size,  # refuses what cannot fit, before the covariance
            joint0=run_start(scenario, model, only, p_raw),
        )
    setup = _time.perf_counter() - start
    covariance = propagate(scenario, model=model, only=only, p_raw=p_raw)
    start = _time.perf_counter() - setup
    with _single_threaded_blas():
        sampler, back = _sampler(run, int(seed), bool(scenario.events))
        sampler.updates = covariance.updates  # an aided run: the filter's gains (empty otherwise)
        done = 0
        for blocks in _blocks(int(n_samples), chunk):
            sampler.run_chunk(blocks)
            done += sum(s for _, s in blocks)
            if progress is not None:
                progress(done)
    wall = _time.perf_counter() - start
    diagnostics = {"noise_rank": sampler.cache.noise_rank(), "raw_rank": int(sampler.r_factor.shape[1]), "block": BLOCK}
    return MonteCarloResult(
        covariance,
        int(n_samples),
        int(seed),
        np.sqrt(sampler.sum_sq[:, back] / n_samples),
        sampler.total[:, back] / n_samples,
        wall,
        sampler.n_steps,
        min(int(n_samples), max(BLOCK, chunk // BLOCK * BLOCK)),
        diagnostics,
    )
