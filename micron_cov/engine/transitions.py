"""Transition matrices and discrete noise of a stretch: the one place a model's time dependence is handled.

A time-invariant model (``model.time_invariant``) has one ``Φ = e^{FΔt}`` per
step size, and a stretch of equal steps is pushed by doubling with it (and,
between two recorded times L steps apart, with ``Φ^L`` and ``Q_L``). A
time-varying model has its own ``Φ(t + Δt, t)`` per step from
``model.transition``, applied step by step. In the laboratory the discrete noise
lives on the noise subspace, whose part of F does not depend on time, so
``Φ_s``, ``Q_s`` (and their L-step versions) are constant per step size.

On a moving vehicle (``model.moving``) the navigation and Markov blocks vary
too (ρ(t), f^L(t), C_M^L(t)): every fine step then has its own Φ and Q_k on
the noise subspace, both from the model's step builder (``model.moving_step``,
4th-order Magnus substeps and Van Loan on the Magnus generator, docs/model.md
§7), computed once per stretch and shared by :meth:`Transitions.each_step`,
:meth:`Transitions.push` and :meth:`Transitions.push_noise`. This is the only
place that difference is handled. A budget asks for one Q_k per Markov source and
fine step (:meth:`Transitions.each_source_noise`): Q_k is linear in the spectral
density, so each source's is the same Magnus Van Loan step with that source's
density alone, and the sources' Q_k sum to the full one in round-off.

Consumers ask :class:`Transitions` for what they need and never test
``time_invariant`` themselves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..discretisation import discrete_noise
from .factored import column_groups, doubling_m, doubling_psi, power_and_noise

__all__ = ["StepMatrices", "Transitions", "SOURCE_BATCH"]

#: Fine steps whose per-source Q_k are formed together on a moving vehicle (bounds memory).
SOURCE_BATCH = 256


@dataclass(frozen=True)
class StepMatrices:
    """One step's matrices.

    Parameters
    ----------
    phi : ndarray, shape (n, n) or None
        Φ of the step (a time-invariant model); None when every step has its own.
    q : ndarray, shape (n, n) [SI²]
        Discrete noise ``Q_k`` of the step (zero outside the noise subspace).
    phi_s : ndarray, shape (s, s)
        Φ on the noise subspace (time-invariant for every model).
    q_s : ndarray, shape (s, s) [SI²]
        ``Q_k`` on the noise subspace.
    """

    phi: np.ndarray | None
    q: np.ndarray
    phi_s: np.ndarray
    q_s: np.ndarray


class Transitions:
    """Transitions and noise of one segment (one attitude).

    Parameters
    ----------
    model : model object
        From :func:`micron_cov.models.build_model`.
    C_ML : ndarray, shape (3, 3)
        Case attitude of the segment.
    f : ndarray, shape (n, n)
        F at the segment start.
    qc : ndarray, shape (n, n)
        Noise spectral density.
    idx : ndarray of int, shape (s,)
        The noise subspace.
    """

    def __init__(self, model, C_ML, f, qc, idx):
        self.model, self.C_ML, self.f, self.qc, self.idx = model, C_ML, f, qc, idx
        self.time_invariant = bool(model.time_invariant)
        self.moving = bool(getattr(model, "moving", False))
        self._steps, self._coarse = {}, {}
        self._stretch = (None, None, None)
        self._builder, self._source_builders = None, {}
        if self.moving:
            s = np.ix_(idx, idx)
            self._builder = model.moving_step(qc[s], idx)

    def _moving_matrices(self, stretch):
        """Φ and Q_k (noise subspace) of every fine step of a stretch on a moving vehicle, once per stretch."""
        key = (float(stretch.t), float(stretch.dt), stretch.fine_steps, float(stretch.origin), stretch.first)
        if self._stretch[0] != key:
            steps = self._builder.steps([stretch.step_start(j) for j in range(stretch.fine_steps)], stretch.dt)
            self._stretch = (key, [phi for phi, _ in steps], [q for _, q in steps])
        return self._stretch[1], self._stretch[2]

    def step(self, dt):
        """Matrices of one step of ``dt``, computed once per step size.

        Parameters
        ----------
        dt : float [s]
            Step.

        Returns
        -------
        StepMatrices
            Φ (None for a time-varying model), Q_k and their noise-subspace blocks.
        """
        if dt not in self._steps:
            s = np.ix_(self.idx, self.idx)
            if self.moving:
                self._steps[dt] = self._moving_step(dt)
            elif self.time_invariant:
                phi, q = discrete_noise(self.f, self.qc, dt)
                self._steps[dt] = StepMatrices(phi, q, phi[s], q[s])
            else:
                phi_s, q_s = discrete_noise(self.f[s], self.qc[s], dt)
                q = np.zeros_like(self.f)
                q[s] = q_s
                self._steps[dt] = StepMatrices(None, q, phi_s, q_s)
        return self._steps[dt]

    def _moving_step(self, dt):
        """A moving vehicle has no one Q_k per step size: zero if there is no noise, else refused."""
        s = np.ix_(self.idx, self.idx)
        if np.any(self.qc[s]):
            raise NotImplementedError(
                "on a moving vehicle Q_k differs at every step: use Transitions.push_noise or Transitions.each_noise"
            )
        zero = np.zeros((self.idx.size, self.idx.size))
        return StepMatrices(None, np.zeros_like(self.f), None, zero)

    def coarse(self, dt, substeps):
        """Matrices of ``substeps`` steps of ``dt`` joined into one (``Φ^L``, ``Q_L``).

        Parameters
        ----------
        dt : float [s]
            Fine step.
        substeps : int
            L.

        Returns
        -------
        StepMatrices
            The L-step matrices (``phi`` None for a time-varying model).
        """
        fine = self.step(dt)
        if substeps == 1:
            return fine
        key = (dt, substeps)
        if key not in self._coarse:
            if self.time_invariant:
                phi, q = power_and_noise(fine.phi, fine.q, substeps)
                s = np.ix_(self.idx, self.idx)
                self._coarse[key] = StepMatrices(phi, q, phi[s], q[s])
            else:
                phi_s, q_s = power_and_noise(fine.phi_s, fine.q_s, substeps)
                q = np.zeros_like(self.f)
                q[np.ix_(self.idx, self.idx)] = q_s
                self._coarse[key] = StepMatrices(None, q, phi_s, q_s)
        return self._coarse[key]

    def each_step(self, stretch):
        """Φ of every fine step of a stretch, in order (one object repeated for a time-invariant model).

        Parameters
        ----------
        stretch : Stretch
            The steps (fine: ``substeps == 1``, or every fine step of a coarse one).

        Yields
        ------
        ndarray, shape (n, n)
            Φ of the step.
        """
        if self.moving:
            yield from self._moving_matrices(stretch)[0]
            return
        fine = self.step(stretch.dt)
        for j in range(stretch.fine_steps):
            if fine.phi is not None:
                yield fine.phi
            else:
                yield np.asarray(self.model.transition(self.C_ML, stretch.step_start(j), stretch.dt), float)

    def push(self, stretch, psi, active=None):
        """Push sensitivities ``Ψ ← Φ Ψ`` through a stretch; keep them at the recorded steps.

        Parameters
        ----------
        stretch : Stretch
            The steps.
        psi : ndarray, shape (n, c)
            Ψ at the start; columns of a group are updated in place for a
            time-invariant model.
        active : ndarray of bool, shape (c,), optional
            Columns to propagate, pushed in groups that stay on their own rows
            (:func:`~micron_cov.engine.factored.column_groups`); default all
            columns, as one group. A time-varying model pushes every column,
            as one group, step by step.

        Returns
        -------
        groups : list of (ndarray, ndarray, ndarray)
            ``(rows, cols, stack)``: ``stack[:, i]`` is ``Ψ[rows, cols]`` after
            the i-th recorded step, shape (len(rows), n_recorded, len(cols)).
        psi : ndarray, shape (n, c)
            Ψ at the end of the stretch.
        """
        rec = stretch.record
        every = bool(np.all(rec))
        if self.moving:
            return self._push_each(stretch, psi)
        fine = self.step(stretch.dt)
        if fine.phi is None:
            return self._push_each(stretch, psi)
        phi = self.coarse(stretch.dt, stretch.substeps).phi
        n, c = psi.shape
        groups = [(np.arange(n), np.arange(c))] if active is None else column_groups(fine.phi, psi, active)
        out = []
        for rows, cols in groups:
            sub = np.ix_(rows, cols)
            stack = doubling_psi(phi[np.ix_(rows, rows)], psi[sub], stretch.count)
            psi[sub] = stack[:, -1]
            out.append((rows, cols, stack if every else stack[:, rec]))
        return out, psi

    def _push_each(self, stretch, psi):
        """Ψ through every fine step of a time-varying model."""
        n, c = psi.shape
        stack = np.empty((n, int(np.count_nonzero(stretch.record)), c))
        r, L = 0, stretch.substeps
        for j, phi in enumerate(self.each_step(stretch)):
            psi = phi @ psi
            if (j + 1) % L == 0 and stretch.record[(j + 1) // L - 1]:
                stack[:, r] = psi
                r += 1
        return [(np.arange(n), np.arange(c), stack)], np.ascontiguousarray(psi)

    def each_noise(self, stretch):
        """Φ and Q_k on the noise subspace of every fine step of a stretch, in order.

        Parameters
        ----------
        stretch : Stretch
            The steps.

        Yields
        ------
        phi_s : ndarray, shape (s, s)
            Φ of the step on the noise subspace.
        q_s : ndarray, shape (s, s) [SI²]
            Q_k of the step there.
        """
        s = np.ix_(self.idx, self.idx)
        if not self.moving:
            fine = self.step(stretch.dt)
            for _ in range(stretch.fine_steps):
                yield fine.phi_s, fine.q_s
            return
        phis, qs = self._moving_matrices(stretch)
        zero = np.zeros((self.idx.size, self.idx.size))
        for phi, q in zip(phis, qs):
            yield phi[s], (zero if q is None else q)

    def push_noise(self, stretch, m):
        """Push the Markov part ``M ← Φ M Φᵀ + Q_k`` through a stretch.

        Parameters
        ----------
        stretch : Stretch
            The steps (coarse steps of ``substeps`` fine steps each).
        m : ndarray, shape (s, s) [SI²]
            M at the start, on the noise subspace.

        Returns
        -------
        ndarray, shape (count, s, s)
            M after each (coarse) step of the stretch: by doubling with ``Φ^L``, ``Q_L`` when
            the noise block is constant, step by step on a moving vehicle.
        """
        if not self.moving:
            noise = self.coarse(stretch.dt, stretch.substeps)
            return doubling_m(noise.phi_s, noise.q_s, m, stretch.count)
        out = np.empty((stretch.count,) + m.shape)
        L = stretch.substeps
        for j, (phi, q) in enumerate(self.each_noise(stretch)):
            m = phi @ m @ phi.T + q
            if (j + 1) % L == 0:
                out[(j + 1) // L - 1] = m
        return out

    def each_source_noise(self, stretch, qcs):
        """Q_k on the noise subspace of every fine step of a stretch, one per noise source, in order.

        Q_k is linear in the spectral density: source j's is the step's Van Loan
        (on a moving vehicle: Magnus Van Loan, the same substeps as the full run)
        with ``qcs[j]`` alone, and ``Σ_j`` of them is the step's Q_k.

        Parameters
        ----------
        stretch : Stretch
            The steps.
        qcs : ndarray, shape (B, s, s) [SI²/s]
            Spectral density of each source on the noise subspace.

        Yields
        ------
        ndarray, shape (B, s, s) [SI²]
            Each source's Q_k of the step. A constant noise block yields one array
            for every step; on a moving vehicle the steps are formed
            :data:`SOURCE_BATCH` at a time, so memory does not grow with the stretch.
        """
        qcs = np.asarray(qcs, float)
        if not self.moving:
            f_s = self.f[np.ix_(self.idx, self.idx)]
            q = np.array([discrete_noise(f_s, qc, stretch.dt)[1] for qc in qcs]).reshape(qcs.shape)
            for _ in range(stretch.fine_steps):
                yield q
            return
        builders = [self._source_builder(qc) for qc in qcs]
        zero = np.zeros(qcs.shape[1:])
        for lo in range(0, stretch.fine_steps, SOURCE_BATCH):
            starts = [stretch.step_start(j) for j in range(lo, min(lo + SOURCE_BATCH, stretch.fine_steps))]
            per_source = [[zero if q is None else q for _, q in b.steps(starts, stretch.dt)] for b in builders]
            for i in range(len(starts)):
                yield np.array([qs[i] for qs in per_source]).reshape(qcs.shape)

    def _source_builder(self, qc):
        """The model's step builder for one source's spectral density, once per density."""
        key = qc.tobytes()
        if key not in self._source_builders:
            self._source_builders[key] = self.model.moving_step(qc, self.idx)
        return self._source_builders[key]
