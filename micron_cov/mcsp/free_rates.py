"""Loop rates that are not whole multiples of each other (docs/mcsp.md, "Free loop rates").

When TLF/FLF or FLF/SLF is not a whole number the loops' nodes do not nest, and the truth is
interpolated to each loop's times:

* the truth loop integrates as :class:`~micron_cov.mcsp.loops.TruthLoops` does, at the
  TLF, and keeps at its nodes the cumulative accelerometer increment ``V(t) = ∫ f̃^M dt``
  (trapezoid, as there) and the spin axes γ_i^I;
* at each fast-loop node τ, ``V(τ)`` is the cubic Hermite interpolant of the truth step that
  holds τ, through the step's ends and their slopes f̃^M (the right value at the step's start,
  the left limit at its end: a jump at a node stays a jump); its error within a step is
  O(h_T⁴ d³f/dt³), below the trapezoid's own O(h_T³) per step. γ_i(τ) is γ_i at the step's
  start turned by the fraction (τ − t_j)/h_T of the step's rotation (the truth's own model of the
  step; unit length kept, and renormalised). The case attitude C_M^I(τ) is the motion's,
  exactly. The fast loop's ``Δv^M = V(τ_{k+1}) − V(τ_k)`` then goes through the pulse counters,
  the readouts and the projection of the whole-multiple loops;
* a slow node σ between fast nodes splits the fast increment that straddles it: the part up to σ
  is the cubic Hermite interpolant of the cumulative ``W = Σ Δv^S`` over that fast interval, with
  slopes ``Γc(τ) dV/dτ`` at its ends; the slow loop receives the tail of the previous straddling
  increment, the whole increments between and the head of the next, summed in order (in the
  computer's word with ``arithmetic: float32``). The readout dot product, the true spin axes
  and the altimeter are taken at σ itself.

The driver carries a trial axis throughout (:class:`~micron_cov.mcsp.navigator.SlowLoops`):
:func:`micron_cov.mcsp.simulate` and :func:`micron_cov.mcsp.ensemble.simulate_trials` set up the
truth, the computers and the recording as for nested loops and hand them to :func:`fly_free`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..rotations import cross, rotate, rotate_through
from .batch import matvec, transpose
from .implementation import IDEAL, count_pulses, quantize_readouts, slow_sum
from .loops import TruthLoops, ordered_sum, output_rows, project, record_errors, stack_errors, start_computers
from .sizing import free_block
from .truth_nodes import truth_nodes

__all__ = ["TruthSteps", "FreeTruthLoops", "hermite", "fly_free", "fly_free_trials", "stack_errors"]

_NODE_TOLERANCE = 1e-9  # a query within this fraction of a step of a node is taken on it


def hermite(s, h, dx, d0, d1):
    """Cubic Hermite interpolant over one step: the part of the step's increment up to s, and the slope there.

    Parameters
    ----------
    s : ndarray, shape (m,) [-]
        Fraction of the step, in [0, 1].
    h : float or ndarray, shape (m,) [s]
        Step length (of each query's step).
    dx : ndarray, shape (..., m, 3)
        The step's increment x(1) − x(0).
    d0, d1 : ndarray, shape (..., m, 3)
        Slopes dx/dt at the step's start and end [per s].

    Returns
    -------
    part : ndarray, shape (..., m, 3)
        x(s) − x(0), exact for a cubic x (the step's ends and slopes reproduced).
    slope : ndarray, shape (..., m, 3)
        dx/dt at s.
    """
    s = np.asarray(s, float)[:, None]
    if np.ndim(h):  # a step length per query (truth nodes at a rate per segment)
        h = np.asarray(h, float)[:, None]
    s2 = s * s
    part = (3.0 * s2 - 2.0 * s2 * s) * dx + h * ((s2 * s - 2.0 * s2 + s) * d0 + (s2 * s - s2) * d1)
    slope = (6.0 * (s - s2) / h) * dx + (3.0 * s2 - 4.0 * s + 1.0) * d0 + (3.0 * s2 - 2.0 * s) * d1
    return part, slope


def _locate(q, n):
    """Step index (0 … n − 1) and fraction of each position q in step units (nodes at whole q)."""
    j = np.clip(np.floor(q + _NODE_TOLERANCE).astype(int), 0, n - 1)
    return j, q - j


@dataclass
class TruthSteps:
    """The truth at consecutive truth nodes of every trial, for interpolation.

    Parameters
    ----------
    j0 : int
        Index of the first node (time ``j0 h``, or ``t[0]``).
    h : float or ndarray, shape (n,) [s]
        TLF step, or each step's length when the nodes are not uniform.
    gamma : ndarray, shape (2T, n + 1, 3) [-]
        Spin axes in I at the nodes (rotor 1's trials, then rotor 2's).
    theta : ndarray, shape (2T, n, 3) [rad]
        Each step's rotation of the spin axes.
    V : ndarray, shape (T, n + 1, 3) [m/s]
        Cumulative accelerometer increment at the nodes (from t = 0).
    dv : ndarray, shape (T, n, 3) [m/s]
        Each step's increment (trapezoid).
    d0, d1 : ndarray, shape (T, n, 3) [m/s²]
        f̃^M at each step's start (right value) and end (left limit).
    t : ndarray, shape (n + 1,) [s] or None
        Node times when they are not ``j h`` (:class:`~micron_cov.mcsp.truth_nodes.TruthNodes`).
    """

    j0: int
    h: float
    gamma: np.ndarray
    theta: np.ndarray
    V: np.ndarray
    dv: np.ndarray
    d0: np.ndarray
    d1: np.ndarray
    t: np.ndarray | None = None

    @property
    def n(self):
        """Steps held."""
        return self.dv.shape[1]

    def last(self):
        """The last step alone (the overlap the next block keeps)."""
        n = self.n
        return TruthSteps(
            self.j0 + n - 1,
            self.h if self.t is None else self.h[n - 1 :],
            self.gamma[:, n - 1 :],
            self.theta[:, n - 1 :],
            self.V[:, n - 1 :],
            self.dv[:, n - 1 :],
            self.d0[:, n - 1 :],
            self.d1[:, n - 1 :],
            None if self.t is None else self.t[n - 1 :],
        )

    def after(self, previous):
        """These steps preceded by another block's.

        Parameters
        ----------
        previous : TruthSteps or None
            Steps ending on this block's first node (None: these alone).

        Returns
        -------
        TruthSteps
            ``previous``'s steps, then these.
        """
        if previous is None:
            return self
        uniform = self.t is None
        return TruthSteps(
            previous.j0,
            self.h if uniform else np.concatenate([previous.h, self.h]),
            np.concatenate([previous.gamma[:, :-1], self.gamma], axis=1),
            np.concatenate([previous.theta, self.theta], axis=1),
            np.concatenate([previous.V[:, :-1], self.V], axis=1),
            np.concatenate([previous.dv, self.dv], axis=1),
            np.concatenate([previous.d0, self.d0], axis=1),
            np.concatenate([previous.d1, self.d1], axis=1),
            None if uniform else np.concatenate([previous.t[:-1], self.t]),
        )

    def at(self, times, velocity=True):
        """The truth interpolated to times inside these steps.

        Parameters
        ----------
        times : ndarray, shape (m,) [s]
            Query times, within the steps' first and last nodes.
        velocity : bool
            Also interpolate V and its slope.

        Returns
        -------
        V : ndarray, shape (T, m, 3) [m/s] or None
            Cumulative accelerometer increment (cubic Hermite).
        dV : ndarray, shape (T, m, 3) [m/s²] or None
            Its slope.
        gamma : ndarray, shape (T, 2, m, 3) [-]
            Spin axes in I (the step's start turned by its fraction of the step's rotation).
        """
        j, s, h = self._locate(np.asarray(times, float))
        V = dV = None
        if velocity:
            part, dV = hermite(s, h, self.dv[:, j], self.d0[:, j], self.d1[:, j])
            V = self.V[:, j] + part
        T2, m = len(self.gamma), len(j)
        g = rotate((self.theta[:, j] * s[None, :, None]).reshape(-1, 3), self.gamma[:, j].reshape(-1, 1, 3))
        g = g.reshape(T2, m, 3)
        g = g / np.sqrt(np.sum(g * g, axis=-1))[..., None]
        return V, dV, g.reshape(2, T2 // 2, m, 3).swapaxes(0, 1)

    def _locate(self, times):
        """Step (0 … n − 1), fraction and length of the step that holds each time (a node's own step)."""
        if self.t is None:
            j, s = _locate(times / self.h - self.j0, self.n)
            return j, s, self.h
        tol = _NODE_TOLERANCE * float(np.min(self.h))
        j = np.clip(np.searchsorted(self.t, times + tol, side="right") - 1, 0, self.n - 1)
        return j, (times - self.t[j]) / self.h[j], self.h[j]


class FreeTruthLoops(TruthLoops):
    """The truth loop of every trial, kept at its own nodes for interpolation.

    :class:`~micron_cov.mcsp.loops.TruthLoops`' equations, Markov processes, frames and
    rotations (inherited: the same draws from each trial's generator in the same order);
    :meth:`steps` returns node-level arrays that :class:`TruthSteps` interpolates to the fast and
    slow loops' times.

    Parameters
    ----------
    motion : Motion
        The true motion.
    C_MB : ndarray, shape (3, 3)
        Case frame in B.
    gammas_L : tuple of ndarray, shape (3,)
        Spin axes in L at t = 0.
    errors : dict of ndarray
        TrialErrors fields, each with a leading trial axis (:func:`stack_errors`).
    mass_unbalance_coefficient : float [rad·s/m]
        P_g.
    markov : tuple
        ``(beta_drift, sigma_drift, beta_acc, sigma_acc)`` (3,) each.
    rngs : list of numpy.random.Generator or None
        One noise generator per trial; None: the Markov processes decay without noise.
    truth_step : float [s]
        h_T.
    per_fast : int
        Unused (the fast nodes need not fall on truth nodes).
    mechanization : Mechanization
        Pulse weight, readout resolution and projection of the fast loop.
    nodes : TruthNodes, optional
        Truth node times at a rate per trajectory segment (:mod:`micron_cov.mcsp.truth_nodes`):
        each step its own length h in the Markov factors exp(−βh), the √h noise scalings and the
        trapezoids; None: the nodes ``j h_T``.
    """

    def __init__(
        self,
        motion,
        C_MB,
        gammas_L,
        errors,
        mass_unbalance_coefficient,
        markov,
        rngs,
        truth_step,
        per_fast=1,
        mechanization=IDEAL,
        nodes=None,
    ):
        super().__init__(
            motion, C_MB, gammas_L, errors, mass_unbalance_coefficient, markov, rngs, truth_step, per_fast,
            mechanization,
        )  # fmt: skip
        self.nodes, self.V_end = nodes, np.zeros((len(self.gamma), 3))

    def steps(self, j0, n):
        """Advance every trial over truth steps j0 … j0 + n.

        Parameters
        ----------
        j0 : int
            First truth node.
        n : int
            Truth steps.

        Returns
        -------
        TruthSteps
            Nodes j0 … j0 + n.
        """
        if self.nodes is None:
            h = hb = self.h
            t = h * np.arange(j0, j0 + n + 1)
        else:  # each step its own length, broadcast over (…, n, 3) as hb
            t, h = self.nodes.times(j0, n), self.nodes.steps(j0, n)
            hb = h[:, None]
        acc_r, C_MI_r, C_MI_l, f_r, f_l, theta = self._drive(t, h, hb)
        vrw, T = self.white[1], len(self.gamma)
        d0 = self._sensed(f_r, acc_r[:, :-1])
        d1 = self._sensed(f_l, acc_r[:, 1:])
        if self.rngs is not None and np.any(vrw):  # white specific-force noise: constant over each step
            a_w = np.stack([r.standard_normal((n, 3)) for r in self.rngs]) * (vrw / np.sqrt(hb))
            d0, d1 = d0 + a_w, d1 + a_w
        gammas = rotate_through(theta, np.concatenate([self.gamma[:, 0], self.gamma[:, 1]]))
        self.gamma = gammas[:, -1].reshape(2, T, 3).swapaxes(0, 1).copy()
        dv = 0.5 * hb * (d0 + d1)
        V = np.empty((T, n + 1, 3))
        V[:, 0] = self.V_end
        V[:, 1:] = V[:, :1] + np.cumsum(dv, axis=1)
        self.V_end = V[:, -1].copy()
        return TruthSteps(j0, h, gammas, theta, V, dv, d0, d1, None if self.nodes is None else t)

    def _sensed(self, f_M, acc_r):
        """f̃^M (T, n, 3) of every trial from the common f^M (n, 3)."""
        e = self.e
        out = f_M[None] + e["acc_bias"][:, None] + e["acc_scale"][:, None] * f_M[None]
        return out + acc_r if np.any(acc_r) else out

    def readouts(self, times, gamma):
        """The rotor readouts at given times, the case attitude exact from the motion.

        Parameters
        ----------
        times : ndarray, shape (m,) [s]
            Times.
        gamma : ndarray, shape (T, 2, m, 3) [-]
            True spin axes in I there.

        Returns
        -------
        ndarray, shape (T, 2, m, 3) [-]
            γc_1^M, γc_2^M (ARO scale factors and readout quanta applied).
        """
        state = self.motion.state(np.minimum(times, self.motion.duration))
        C_MI, _ = self._frames(state, np.asarray(times, float))
        e = self.e
        out = matvec(transpose(C_MI)[None, None], gamma) * (1.0 + np.stack([e["aro1"], e["aro2"]], 1))[:, :, None, :]
        return quantize_readouts(out, self.mech.resolution)


def _basis_dot(readouts, x):
    """[γc1·x, γc2·x, (γc1×γc2)·x] of readouts (T, 2, m, 3) and vectors (T, m, 3)."""
    a, b = readouts[:, 0], readouts[:, 1]
    return np.stack([np.sum(a * x, -1), np.sum(b * x, -1), np.sum(cross(a, b) * x, -1)], axis=-1)


@dataclass
class _FastNode:
    """The last fast node flown: its index, V, slope, readouts (the next interval's start)."""

    k: int
    V: np.ndarray
    dV: np.ndarray
    readouts: np.ndarray


def fly_free(truth, nav, rates, motion, alt_bias, n_slow, record, progress=None):
    """Fly slow steps 1 … n_slow at loop rates that need not be whole multiples of each other.

    Parameters
    ----------
    truth : FreeTruthLoops
        The truth loop at t = 0.
    nav : SlowLoops
        The navigation computers at t = 0 (initial redundant-axis pass and storage done).
    rates : Rates
        Loop frequencies, TLF ≥ FLF ≥ SLF.
    motion : Motion
        The true motion.
    alt_bias : ndarray, shape (T,) [m]
        Altimeter bias of each trial.
    n_slow : int
        Slow steps to fly.
    record : callable
        Called as ``record(k, gamma_I)`` after slow step k, with the true spin axes in I there,
        shape (T, 2, 3).
    progress : callable, optional
        Called with the time flown [s] after each block of slow-loop steps.
    """
    flight = _Flight(truth, nav, rates, truth.mech, motion, np.asarray(alt_bias, float))
    m, block = 0, free_block(rates)[0]
    while m < n_slow:
        M = min(block, n_slow - m)
        for i, gamma in flight.block(m, M):
            record(m + i + 1, gamma)
        m += M
        if progress is not None:
            progress(min(m / rates.slf, motion.duration))


class _Flight:
    """The carried state between blocks: the last truth step, the last fast node, the straddling tail."""

    def __init__(self, truth, nav, rates, mech, motion, alt_bias):
        self.truth, self.nav, self.rates, self.mech, self.motion = truth, nav, rates, mech, motion
        self.alt_bias = alt_bias
        self.j, self.previous, self.fast = 0, None, None
        self.rest = np.zeros((len(alt_bias), 3))  # Δv^S from the last slow node to the last fast node

    def block(self, m, M):
        """Fly slow steps m … m + M; yield (i, true spin axes (T, 2, 3)) after each step."""
        r = self.rates
        k1 = int(np.ceil((m + M) * r.flf / r.slf - _NODE_TOLERANCE))
        nodes = self.truth.nodes
        reach = (
            int(np.ceil(k1 * r.tlf / r.flf - _NODE_TOLERANCE)) if nodes is None else nodes.node_at_or_after(k1 / r.flf)
        )
        j1 = max(self.j + 1, reach)
        new = self.truth.steps(self.j, j1 - self.j)
        steps = new.after(self.previous)
        self.previous, self.j = new.last(), j1
        k0, dv_S, slope = self._fast(steps, k1)
        sigma = np.arange(m + 1, m + M + 1) / r.slf
        c, s = _locate(sigma * r.flf - k0, dv_S.shape[1])
        part, _ = hermite(s, 1.0 / r.flf, dv_S[:, c], slope[:, c], slope[:, c + 1])
        _, _, gamma = steps.at(sigma, velocity=False)
        readouts = self.truth.readouts(sigma, gamma)
        targets = np.sum(readouts[:, 0] * readouts[:, 1], axis=-1)
        heights = self.motion.state(np.minimum(np.concatenate([[m / r.slf], sigma]), self.motion.duration)).altitude
        before = -1
        for i in range(M):
            pieces = np.concatenate([self.rest[:, None], dv_S[:, before + 1 : c[i]], part[:, i : i + 1]], axis=1)
            self.rest, before = dv_S[:, c[i]] - part[:, i], c[i]
            total = slow_sum(pieces) if self.mech.float32 else ordered_sum(pieces)
            alt = (heights[i] + self.alt_bias, heights[i + 1] + self.alt_bias)
            self.nav.step(total, alt, targets[:, i])
            yield i, gamma[:, :, i]

    def _fast(self, steps, k1):
        """The fast intervals up to node k1: (first node index, Δv^S (T, f, 3), W slopes (T, f + 1, 3))."""
        r, last = self.rates, self.fast
        ks = np.arange(0 if last is None else last.k + 1, k1 + 1)
        tau = ks / r.flf
        V, dV, gamma = steps.at(tau)
        readouts = self.truth.readouts(tau, gamma)
        if last is not None:
            V = np.concatenate([last.V[:, None], V], axis=1)
            dV = np.concatenate([last.dV[:, None], dV], axis=1)
            readouts = np.concatenate([last.readouts[:, :, None], readouts], axis=2)
        k0 = k1 - (V.shape[1] - 1)
        self.fast = _FastNode(k1, V[:, -1].copy(), dV[:, -1].copy(), readouts[:, :, -1].copy())
        dv_M = np.diff(V, axis=1)
        truth, mech = self.truth, self.mech
        if mech.pulse:  # the pulse counters, read at each fast node
            dv_M, truth.pulse_residual = count_pulses(dv_M, truth.pulse_residual, mech.pulse)
        return k0, project(readouts, dv_M, mech.average), _basis_dot(readouts, dV)


def fly_free_trials(context, errors, times, rates, redundant_axis_gain, rngs=None, progress=None):
    """Trials with given errors flown together at loop rates that do not nest (:func:`fly_free`).

    Parameters
    ----------
    context : dict
        What the loops take of the scenario (:func:`micron_cov.mcsp.simulate.kernel_context`).
    errors : sequence of TrialErrors
        One per trial.
    times : ndarray, shape (n,) [s]
        Output times (whole multiples of the SLF step).
    rates : Rates
        Loop frequencies, TLF ≥ FLF ≥ SLF, or a truth-loop rate per trajectory segment.
    redundant_axis_gain : float or None
        k_c of Eq. (C-3); None: the fixed point each step.
    rngs : list of numpy.random.Generator, optional
        Each trial's noise generator; None: no noise.
    progress : callable, optional
        Called with the time flown [s] after each block.

    Returns
    -------
    ndarray, shape (T, n, 9) [rad, m/s, m]
        Signed ψ, δv, δr of every trial in the true L.
    """
    motion, E, T = context["motion"], stack_errors(errors), len(errors)
    earth, H = motion.earth, 1.0 / rates.slf
    idx = np.rint(np.asarray(times, float) / H).astype(int)  # checked by the caller (output_nodes)
    truth = FreeTruthLoops.from_context(context, E, rates, rngs, nodes=truth_nodes(rates))
    nav, _ = start_computers(context, E, rates, redundant_axis_gain)
    want, out = output_rows(idx), np.empty((T, len(times), 9))
    record_errors(want, 0, out, earth, motion, truth.gamma, nav)
    record = lambda k, gamma: record_errors(want, k, out, earth, motion, gamma, nav)  # noqa: E731
    fly_free(truth, nav, rates, motion, E["alt_bias"], int(idx.max()), record, progress)
    return out
