"""Reference propagation: the textbook loop ``P ← Φ P Φᵀ + Q_k`` on the augmented state, step by step.

It walks the same run plan as :func:`micron_cov.analysis.propagate.propagate`
(:func:`micron_cov.engine.runner.walk`, every step on its own) and exists to
check the factored, doubled propagation.
"""

from __future__ import annotations

import time as _time

import numpy as np

from ..analysis.alignment import run_start
from ..analysis.propagate import Result
from ..engine.checks import CANCELLATION, CovarianceChecks, check_rows
from ..engine.factored import markov_start
from ..engine.runner import Consumer, Run, display_states, walk

__all__ = ["propagate_direct", "DirectConsumer"]


class DirectConsumer(Consumer):
    """The walk's consumer for ``P_z ← Φ_z P_z Φ_zᵀ + Q_k`` on ``z = [x; r]``.

    Parameters
    ----------
    run : Run
        The run.
    """

    coarse = False

    def __init__(self, run):
        self.run = run
        c = run.scenario.C_ML
        g = run.model.initial_map(c, 0.0)
        self.n, nc = g.shape
        n = self.n
        b = run.model.markov_map(c)
        big = np.zeros((n + nc, n + nc))
        big[:n, :n] = g @ run.p_raw @ g.T + markov_start(b, run.mstart)
        big[:n, n:] = g @ run.p_raw
        big[n:, :n] = big[:n, n:].T
        big[n:, n:] = run.p_raw
        self.big = big
        self.rows = [np.diag(big)[:n].copy()]
        self.checks = CovarianceChecks()
        # |Ψ| σ_raw: the size of the terms each variance is summed from (cancellation floor)
        self.psi, self.sd_raw = g.copy(), np.sqrt(np.diag(run.p_raw))
        self.floor = np.zeros(n)

    def advance(self, stretch):
        """Step P through every step of the stretch; record and check at the output times.

        Parameters
        ----------
        stretch : Stretch
            Fine steps.
        """
        n = self.n
        qk = self.transitions.step(stretch.dt).q
        phi_z = np.eye(self.big.shape[0])
        for j, phi in enumerate(self.transitions.each_step(stretch)):
            phi_z[:n, :n] = phi
            big = phi_z @ self.big @ phi_z.T
            big[:n, :n] += qk
            self.big = 0.5 * (big + big.T)
            self.psi = phi @ self.psi
            if stretch.record[j]:
                self.rows.append(np.diag(self.big)[:n].copy())
                self.floor = np.maximum(self.floor, CANCELLATION * (np.abs(self.psi) @ self.sd_raw) ** 2)
                self.checks.check(self.big[:n, :n], 0.0, float(stretch.ends[j]), self.floor)

    def event(self, segment, t_x, t_r):
        """``P_z ← T P_z Tᵀ`` at the attitude change.

        Parameters
        ----------
        segment : Segment
            The segment that ends.
        t_x : ndarray, shape (n, n)
            Map of the states.
        t_r : ndarray, shape (n, 29)
            Map of the raw constants.
        """
        n = self.n
        t_z = np.eye(self.big.shape[0])
        t_z[:n, :n], t_z[:n, n:] = t_x, t_r
        self.big = t_z @ self.big @ t_z.T
        self.psi = t_x @ self.psi + t_r

    def record(self, t):
        """Record the row after an event at an output time.

        Parameters
        ----------
        t : float [s]
            The event time.
        """
        self.rows.append(np.diag(self.big)[: self.n].copy())


def propagate_direct(scenario, model=None, only=None, p_raw=None):
    """Reference propagation: ``P ← Φ P Φᵀ + Q_k`` on the augmented state, step by step.

    The plain textbook loop of Eqs. (3.3-4)–(3.3-6), on ``z = [x; r]`` so that
    attitude changes remap exactly (``P_z ← T P_z Tᵀ``). It is slower than
    :func:`~micron_cov.analysis.propagate.propagate` and exists to check it.

    Parameters
    ----------
    scenario : Scenario
        The scenario.
    model : str, optional
        Model name; default the scenario's.
    only : str or iterable of str, optional
        Keep only these sources.
    p_raw : ndarray, shape (29, 29), optional
        Raw-constant covariance.

    Returns
    -------
    Result
        Same layout as :func:`~micron_cov.analysis.propagate.propagate`.
    """
    start = _time.perf_counter()
    run = Run(scenario, model, only, p_raw, joint0=run_start(scenario, model, only, p_raw))
    consumer = DirectConsumer(run)
    walk(run, consumer)
    variance = np.array(consumer.rows)
    n = consumer.n
    check_rows(variance, run.grid, consumer.floor)
    consumer.checks.check(consumer.big[:n, :n], 0.0, float(run.grid[-1]), consumer.floor)
    return Result(
        scenario,
        run.model.name,
        display_states(run.model, scenario),
        run.grid,
        variance,
        consumer.big[:n, :n],
        {},
        dict(consumer.checks.summary(), method="direct"),
        run.only,
        _time.perf_counter() - start,
    )
